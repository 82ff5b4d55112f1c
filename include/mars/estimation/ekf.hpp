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
  /// are identity plus a few blocks (F) or identity plus a few dense columns (I - K H), so their
  /// rows hold a handful of non-zeros and this costs a fraction of two dense products.
  static Covariance sandwich(const Covariance& A, const Covariance& P) {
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
