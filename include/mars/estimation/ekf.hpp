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
/// Predict and update are separate calls, so each sensor is fused when it arrives.
/// Products use Eigen's coefficient-based (lazy) kernels or sparse-aware loops: no GEMM
/// blocking code is instantiated, which keeps compile time and flash small on flight controllers.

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

template <typename State> class Ekf {
 public:
  using Scalar = typename State::Scalar;
  static constexpr int N = State::DoF;
  using Tangent = Eigen::Matrix<Scalar, N, 1>;
  using Covariance = Eigen::Matrix<Scalar, N, N>;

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
    Covariance P = sandwich(F, P_);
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
    Eigen::Matrix<Scalar, N, M> PHt;
    PHt.noalias() = P_.lazyProduct(H.transpose());
    Eigen::Matrix<Scalar, M, M> S = R;
    S.noalias() += H.lazyProduct(PHt);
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
    IKH.noalias() -= K.lazyProduct(H);
    Covariance P = sandwich(IKH, P_);  // Joseph form: (I-KH) P (I-KH)^T + K R K^T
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

  static Covariance sandwichBlocks(const Covariance& A, const Covariance& P) {
    constexpr int B = N / 3;
    using M3 = Eigen::Matrix<Scalar, 3, 3>;
    unsigned char kind[B][B];  // 0: zero block, 1: identity, 2: general
    for (int I = 0; I < B; ++I)
      for (int J = 0; J < B; ++J) {
        const auto blk = A.template block<3, 3>(3 * I, 3 * J);
        bool zero = true, identity = true;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) {
            const Scalar v = blk(r, c);
            zero = zero && v == Scalar(0);
            identity = identity && v == (r == c ? Scalar(1) : Scalar(0));
          }
        kind[I][J] = zero ? 0 : identity ? 1 : 2;
      }
    Covariance AP;
    for (int I = 0; I < B; ++I)
      for (int K = 0; K < B; ++K) {
        M3 acc = M3::Zero();
        for (int J = 0; J < B; ++J) {
          if (kind[I][J] == 1) acc += P.template block<3, 3>(3 * J, 3 * K);
          else if (kind[I][J] == 2)
            acc.noalias() += A.template block<3, 3>(3 * I, 3 * J).lazyProduct(P.template block<3, 3>(3 * J, 3 * K));
        }
        AP.template block<3, 3>(3 * I, 3 * K) = acc;
      }
    Covariance out;
    for (int I = 0; I < B; ++I)
      for (int K = I; K < B; ++K) {
        M3 acc = M3::Zero();
        for (int J = 0; J < B; ++J) {
          if (kind[K][J] == 1) acc += AP.template block<3, 3>(3 * I, 3 * J);
          else if (kind[K][J] == 2)
            acc.noalias() +=
                AP.template block<3, 3>(3 * I, 3 * J).lazyProduct(A.template block<3, 3>(3 * K, 3 * J).transpose());
        }
        if (K == I)  // exact symmetry inside the diagonal block
          for (int r = 0; r < 3; ++r)
            for (int c = r + 1; c < 3; ++c) acc(c, r) = acc(r, c);
        out.template block<3, 3>(3 * I, 3 * K) = acc;
        if (K != I) out.template block<3, 3>(3 * K, 3 * I) = acc.transpose();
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
