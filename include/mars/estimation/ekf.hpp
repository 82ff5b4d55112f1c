#pragma once
/// @file Generic extended Kalman filter over a manifold state (appendix eqs. 10-13).
///
/// A State type provides
///   using Scalar = ...;  static constexpr int DoF = n;          // tangent dimension
///   State plus(const Eigen::Matrix<Scalar, DoF, 1>& dx) const;  // x [+] dx
///   Eigen::Matrix<Scalar, DoF, 1> minus(const State& y) const;  // x [-] y
///   bool allFinite() const;
/// A process model provides
///   using Input = ...;  bool inputFinite(const Input&) const;
///   State propagate(const State& x, const Input& u, Scalar dt,
///                   Eigen::Matrix<Scalar, DoF, DoF>* F, Eigen::Matrix<Scalar, DoF, DoF>* Q) const;
/// and a measurement model provides
///   static constexpr int Dim = m;  using Measurement = ...;
///   Eigen::Matrix<Scalar, m, 1> predict(const State& x, Eigen::Matrix<Scalar, m, DoF>* H) const;
///   Eigen::Matrix<Scalar, m, 1> residual(const Measurement& z, const Eigen::Matrix<Scalar, m, 1>& zHat) const;
///   bool finite(const Measurement& z) const;
/// A process model may also declare the 3x3 block structure of F for states made of 3-vectors,
///   static constexpr unsigned char kJacobianBlocks[DoF / 3][DoF / 3] = {...};  // BlockKind values
/// so that the covariance propagation touches only the non-zero blocks (no scan of F).
/// Predict and update are separate calls, so each sensor is fused when it arrives.
/// Products use Eigen's coefficient-based (lazy) kernels or sparse-aware loops: no GEMM
/// blocking code is instantiated, which keeps compile time and flash small on flight controllers.

#include <array>
#include <type_traits>

#include <Eigen/Core>

#include "mars/core/cholesky.hpp"
#include "mars/core/status.hpp"

namespace mars {

/// Innovation of the last update: what detectors consume.
template <typename Scalar, int M> struct Innovation {
  Eigen::Matrix<Scalar, M, 1> nu{Eigen::Matrix<Scalar, M, 1>::Zero()};  ///< z [-] h(x)
  Eigen::Matrix<Scalar, M, M> S{Eigen::Matrix<Scalar, M, M>::Identity()};  ///< H P H^T + R
  Scalar nis{0};       ///< normalised innovation squared nu^T S^-1 nu (chi-square, M dof)
  bool gated{false};   ///< true when the chi-square gate rejected the measurement
};

/// Kind of a 3x3 block of a Jacobian.
enum BlockKind : unsigned char {
  kZero = 0,     ///< all zeros (not read)
  kIdentity = 1, ///< exactly the identity
  kScaled = 2,   ///< s * I, s read from the block's (0, 0) entry
  kGeneral = 3   ///< anything
};

namespace detail {
template <typename P, typename = void> struct HasJacobianBlocks : std::false_type {};
template <typename P> struct HasJacobianBlocks<P, std::void_t<decltype(P::kJacobianBlocks)>> : std::true_type {};
}  // namespace detail

template <typename State> class Ekf {
 public:
  using Scalar = typename State::Scalar;
  static constexpr int N = State::DoF;
  using Tangent = Eigen::Matrix<Scalar, N, 1>;
  using Covariance = Eigen::Matrix<Scalar, N, N>;
  /// 3x3 block kinds of a Jacobian (see BlockKind), N/3 x N/3; used when N is a multiple of 3.
  using BlockKinds = std::array<std::array<unsigned char, (N % 3 == 0 ? N / 3 : 1)>, (N % 3 == 0 ? N / 3 : 1)>;

  /// Sets the state and covariance. Rejects non-finite or non-positive-definite input.
  Status reset(const State& x0, const Covariance& P0) {
    if (!x0.allFinite() || !P0.allFinite()) return Status::NonFinite;
    Covariance Ps = P0;
    symmetrise(Ps);
    if (!SmallCholesky<Scalar, N>().compute(Ps)) return Status::Singular;
    x_ = x0;
    P_ = Ps;
    initialized_ = true;
    return Status::Ok;
  }

  /// x <- f(x, u), P <- F P F^T + Q (eq. 11). dt must be in (0, maxDt].
  template <typename Process>
  Status predict(const Process& model, const typename Process::Input& u, Scalar dt, Scalar maxDt = Scalar(0.1)) {
    if (!initialized_) return Status::NotInitialized;
    if (!(dt == dt) || !model.inputFinite(u)) return Status::NonFinite;
    if (!(dt > Scalar(0)) || dt > maxDt) return Status::BadTimeStep;
    Covariance F, Q;
    const State x = model.propagate(x_, u, dt, &F, &Q);
    Covariance P;
    if constexpr (N % 3 == 0 && detail::HasJacobianBlocks<Process>::value) P = sandwichBlocks(F, P_, Process::kJacobianBlocks);
    else P = sandwich(F, P_);
    P += Q;
    if (!x.allFinite() || !P.allFinite()) return Status::NonFinite;
    x_ = x;
    P_ = P;
    return Status::Ok;
  }

  /// Measurement update (eq. 13) in Joseph form with symmetrisation. With gate > 0 a
  /// measurement whose NIS exceeds it is rejected (Status::Rejected, state untouched). The
  /// innovation is written to *info whenever it could be computed, also when gated.
  template <typename Meas, int M = Meas::Dim>
  Status update(const Meas& model, const typename Meas::Measurement& z, const Eigen::Matrix<Scalar, M, M>& R,
                Innovation<Scalar, M>* info = nullptr, Scalar gate = Scalar(0)) {
    if (!initialized_) return Status::NotInitialized;
    if (!model.finite(z) || !R.allFinite()) return Status::NonFinite;
    Eigen::Matrix<Scalar, M, N> H;
    const Eigen::Matrix<Scalar, M, 1> zHat = model.predict(x_, &H);
    const Eigen::Matrix<Scalar, M, 1> nu = model.residual(z, zHat);
    // block columns of the state that H reads (most measurements read one or two 3-vectors)
    bool used[N % 3 == 0 ? N / 3 : 1] = {};
    if constexpr (N % 3 == 0)
      for (int J = 0; J < N / 3; ++J) used[J] = !H.template middleCols<3>(3 * J).isZero(Scalar(0));
    Eigen::Matrix<Scalar, N, M> PHt;
    Eigen::Matrix<Scalar, M, M> S = R;
    if constexpr (N % 3 == 0) {
      PHt.setZero();
      for (int J = 0; J < N / 3; ++J)
        if (used[J]) PHt.noalias() += P_.template middleCols<3>(3 * J).lazyProduct(H.template middleCols<3>(3 * J).transpose());
      for (int J = 0; J < N / 3; ++J)
        if (used[J]) S.noalias() += H.template middleCols<3>(3 * J).lazyProduct(PHt.template middleRows<3>(3 * J));
    } else {
      PHt.noalias() = P_.lazyProduct(H.transpose());
      S.noalias() += H.lazyProduct(PHt);
    }
    symmetrise(S);
    SmallCholesky<Scalar, M> chol;
    if (!chol.compute(S)) return Status::Singular;
    const Scalar nis = nu.dot(chol.solve(nu));
    if (info) {
      info->nu = nu;
      info->S = S;
      info->nis = nis;
      info->gated = false;
    }
    if (!(nis == nis)) return Status::NonFinite;
    if (gate > Scalar(0) && nis > gate) {
      if (info) info->gated = true;
      return Status::Rejected;
    }
    const Eigen::Matrix<Scalar, M, N> Kt = chol.solve(Eigen::Matrix<Scalar, M, N>(PHt.transpose()));  // S^-1 H P
    const Eigen::Matrix<Scalar, N, M> K = Kt.transpose();
    Covariance IKH = Covariance::Identity();
    Covariance P;  // Joseph form: (I-KH) P (I-KH)^T + K R K^T
    if constexpr (N % 3 == 0) {
      // I - K H is the identity except in the block columns that H reads
      BlockKinds kinds{};
      for (int J = 0; J < N / 3; ++J) {
        if (used[J]) IKH.template middleCols<3>(3 * J).noalias() -= K.lazyProduct(H.template middleCols<3>(3 * J));
        for (int I = 0; I < N / 3; ++I) kinds[I][J] = used[J] ? kGeneral : (I == J ? kIdentity : kZero);
      }
      P = sandwichBlocks(IKH, P_, kinds);
    } else {
      IKH.noalias() -= K.lazyProduct(H);
      P = sandwich(IKH, P_);
    }
    Eigen::Matrix<Scalar, N, M> KR;
    KR.noalias() = K.lazyProduct(R);
    for (int i = 0; i < N; ++i)
      for (int j = i; j < N; ++j) {
        Scalar acc = Scalar(0);
        for (int m = 0; m < M; ++m) acc += KR(i, m) * K(j, m);
        P(i, j) += acc;
        if (j != i) P(j, i) = P(i, j);
      }
    const State x = x_.plus(K.lazyProduct(nu));
    if (!x.allFinite() || !P.allFinite()) return Status::NonFinite;
    x_ = x;
    P_ = P;
    return Status::Ok;
  }

  const State& state() const { return x_; }
  const Covariance& covariance() const { return P_; }
  bool initialized() const { return initialized_; }

 private:
  /// A P A^T for a symmetric P, exactly symmetric, skipping the zeros of A: the Jacobians here
  /// are identity plus a few blocks (F) or identity plus a few dense columns (I - K H). States
  /// made of 3-vectors go block by block (3x3 blocks classified zero / identity / general, fixed
  /// size products: no index arrays in the inner loops); others element by element.
  static Covariance sandwich(const Covariance& A, const Covariance& P) {
    if constexpr (N % 3 == 0) return sandwichBlocks(A, P);
    else return sandwichElements(A, P);
  }

  // 3x3 block kernels on column-major storage (leading dimension l), written out so that -O2
  // and -Os compilers for flight controllers emit straight-line code. c is a local 3x3 block.
  /// c += a b
  static void mac3(const Scalar* a, int la, const Scalar* b, int lb, Scalar* c) {
    const Scalar a00 = a[0], a10 = a[1], a20 = a[2], a01 = a[la], a11 = a[la + 1], a21 = a[la + 2], a02 = a[2 * la],
                 a12 = a[2 * la + 1], a22 = a[2 * la + 2];
    const Scalar* b0 = b;
    const Scalar* b1 = b + lb;
    const Scalar* b2 = b + 2 * lb;
    c[0] += a00 * b0[0] + a01 * b0[1] + a02 * b0[2];
    c[1] += a10 * b0[0] + a11 * b0[1] + a12 * b0[2];
    c[2] += a20 * b0[0] + a21 * b0[1] + a22 * b0[2];
    c[3] += a00 * b1[0] + a01 * b1[1] + a02 * b1[2];
    c[4] += a10 * b1[0] + a11 * b1[1] + a12 * b1[2];
    c[5] += a20 * b1[0] + a21 * b1[1] + a22 * b1[2];
    c[6] += a00 * b2[0] + a01 * b2[1] + a02 * b2[2];
    c[7] += a10 * b2[0] + a11 * b2[1] + a12 * b2[2];
    c[8] += a20 * b2[0] + a21 * b2[1] + a22 * b2[2];
  }
  /// c += a b^T
  static void mac3t(const Scalar* a, int la, const Scalar* b, int lb, Scalar* c) {
    const Scalar a00 = a[0], a10 = a[1], a20 = a[2], a01 = a[la], a11 = a[la + 1], a21 = a[la + 2], a02 = a[2 * la],
                 a12 = a[2 * la + 1], a22 = a[2 * la + 2];
    const Scalar b00 = b[0], b10 = b[1], b20 = b[2], b01 = b[lb], b11 = b[lb + 1], b21 = b[lb + 2], b02 = b[2 * lb],
                 b12 = b[2 * lb + 1], b22 = b[2 * lb + 2];
    c[0] += a00 * b00 + a01 * b01 + a02 * b02;
    c[1] += a10 * b00 + a11 * b01 + a12 * b02;
    c[2] += a20 * b00 + a21 * b01 + a22 * b02;
    c[3] += a00 * b10 + a01 * b11 + a02 * b12;
    c[4] += a10 * b10 + a11 * b11 + a12 * b12;
    c[5] += a20 * b10 + a21 * b11 + a22 * b12;
    c[6] += a00 * b20 + a01 * b21 + a02 * b22;
    c[7] += a10 * b20 + a11 * b21 + a12 * b22;
    c[8] += a20 * b20 + a21 * b21 + a22 * b22;
  }
  /// c += s b
  static void axpy3(Scalar sc, const Scalar* b, int lb, Scalar* c) {
    c[0] += sc * b[0];
    c[1] += sc * b[1];
    c[2] += sc * b[2];
    c[3] += sc * b[lb];
    c[4] += sc * b[lb + 1];
    c[5] += sc * b[lb + 2];
    c[6] += sc * b[2 * lb];
    c[7] += sc * b[2 * lb + 1];
    c[8] += sc * b[2 * lb + 2];
  }
  /// c += b
  static void add3(const Scalar* b, int lb, Scalar* c) {
    c[0] += b[0];
    c[1] += b[1];
    c[2] += b[2];
    c[3] += b[lb];
    c[4] += b[lb + 1];
    c[5] += b[lb + 2];
    c[6] += b[2 * lb];
    c[7] += b[2 * lb + 1];
    c[8] += b[2 * lb + 2];
  }

  static Covariance sandwichBlocks(const Covariance& A, const Covariance& P) {
    BlockKinds kinds{};
    for (int I = 0; I < N / 3; ++I)
      for (int J = 0; J < N / 3; ++J) {
        bool zero = true, identity = true;
        for (int c = 0; c < 3; ++c)
          for (int r = 0; r < 3; ++r) {
            const Scalar v = A(3 * I + r, 3 * J + c);
            zero = zero && v == Scalar(0);
            identity = identity && v == (r == c ? Scalar(1) : Scalar(0));
          }
        kinds[I][J] = zero ? kZero : identity ? kIdentity : kGeneral;
      }
    return sandwichBlocks(A, P, kinds);
  }

  /// A P A^T with A's 3x3 block structure given (kinds[I][J]: kZero, kIdentity, kScaled = a
  /// multiple of the identity, read from A, or kGeneral). Blocks declared zero are not read.
  template <typename Kinds> static Covariance sandwichBlocks(const Covariance& A, const Covariance& P, const Kinds& kinds) {
    constexpr int B = N / 3;
    int nnz[B], col[B][B];
    unsigned char kind[B][B];
    for (int I = 0; I < B; ++I) {
      nnz[I] = 0;
      for (int J = 0; J < B; ++J)
        if (kinds[I][J] != kZero) {
          kind[I][nnz[I]] = kinds[I][J];
          col[I][nnz[I]++] = J;
        }
    }
    const Scalar* a = A.data();
    const Scalar* p = P.data();
    Covariance AP;  // A P, block by block
    Scalar* ap = AP.data();
    for (int I = 0; I < B; ++I)
      for (int K = 0; K < B; ++K) {
        Scalar c[9] = {};
        for (int t = 0; t < nnz[I]; ++t) {
          const int J = col[I][t];
          const Scalar* pb = p + 3 * J + 3 * K * N;
          if (kind[I][t] == kGeneral) mac3(a + 3 * I + 3 * J * N, N, pb, N, c);
          else if (kind[I][t] == kIdentity) add3(pb, N, c);
          else axpy3(a[3 * I + 3 * J * N], pb, N, c);
        }
        Scalar* d = ap + 3 * I + 3 * K * N;
        d[0] = c[0], d[1] = c[1], d[2] = c[2];
        d[N] = c[3], d[N + 1] = c[4], d[N + 2] = c[5];
        d[2 * N] = c[6], d[2 * N + 1] = c[7], d[2 * N + 2] = c[8];
      }
    Covariance out;  // (A P) A^T, upper block triangle, mirrored
    Scalar* o = out.data();
    for (int I = 0; I < B; ++I)
      for (int K = I; K < B; ++K) {
        Scalar c[9] = {};
        for (int t = 0; t < nnz[K]; ++t) {
          const int J = col[K][t];
          const Scalar* apb = ap + 3 * I + 3 * J * N;
          if (kind[K][t] == kGeneral) mac3t(apb, N, a + 3 * K + 3 * J * N, N, c);
          else if (kind[K][t] == kIdentity) add3(apb, N, c);
          else axpy3(a[3 * K + 3 * J * N], apb, N, c);
        }
        for (int k = 0; k < 3; ++k)
          for (int r = 0; r < 3; ++r) {
            // exact symmetry: the diagonal block keeps its upper triangle
            const Scalar v = (K == I && r > k) ? c[3 * r + k] : c[3 * k + r];
            o[3 * I + r + (3 * K + k) * N] = v;
            o[3 * K + k + (3 * I + r) * N] = v;
          }
      }
    return out;
  }

  static Covariance sandwichElements(const Covariance& A, const Covariance& P) {
    int nnz[N];
    int col[N][N];
    for (int i = 0; i < N; ++i) {
      nnz[i] = 0;
      for (int k = 0; k < N; ++k)
        if (A(i, k) != Scalar(0)) col[i][nnz[i]++] = k;
    }
    Covariance AP;
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) {
        Scalar acc = Scalar(0);
        for (int t = 0; t < nnz[i]; ++t) acc += A(i, col[i][t]) * P(col[i][t], j);
        AP(i, j) = acc;
      }
    Covariance out;
    for (int i = 0; i < N; ++i)
      for (int j = i; j < N; ++j) {
        Scalar acc = Scalar(0);
        for (int t = 0; t < nnz[j]; ++t) acc += AP(i, col[j][t]) * A(j, col[j][t]);
        out(i, j) = acc;
        out(j, i) = acc;
      }
    return out;
  }

  /// A <- (A + A^T) / 2, in place, element by element.
  template <int M> static void symmetrise(Eigen::Matrix<Scalar, M, M>& A) {
    for (int i = 0; i < M; ++i)
      for (int j = i + 1; j < M; ++j) A(i, j) = A(j, i) = Scalar(0.5) * (A(i, j) + A(j, i));
  }

  State x_{};
  Covariance P_{Covariance::Identity()};
  bool initialized_{false};
};

}  // namespace mars
