#pragma once
/// @file
/// Generic extended Kalman filter over a manifold state (appendix eqs. 10-13).
///
/// The State, process-model and measurement-model contracts are in mars/concepts.hpp (checked
/// here by static_assert); a process model that declares the 3x3 block structure of F
/// (kJacobianBlocks, kNoiseBlocks) has its covariance propagation touch only those blocks.
/// Predict and update are separate calls, so each sensor is fused when it arrives.
/// Products use Eigen's coefficient-based (lazy) kernels or sparse-aware loops: no GEMM
/// blocking code is instantiated, which keeps compile time and flash small on flight controllers.

#include <array>
#include <cstdint>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "mars/core/block3.hpp"
#include "mars/core/cholesky.hpp"
#include "mars/core/compiler.hpp"
#include "mars/concepts.hpp"
#include "mars/core/status.hpp"
#include "mars/estimation/detail/compact_kernels.hpp"
#include "mars/estimation/detail/ekf_kernels.hpp"

namespace mars {

namespace detail {
/// Whether State names an attitude block (State::kAtt, three tangent entries).
template <typename State, typename = void> constexpr bool hasAttitudeBlock = false;
template <typename State> constexpr bool hasAttitudeBlock<State, std::void_t<decltype(State::kAtt)>> = true;
}  // namespace detail

/// Innovation of the last update: what detectors consume.
template <typename Scalar, int M> struct Innovation {
  Eigen::Matrix<Scalar, M, 1> nu{Eigen::Matrix<Scalar, M, 1>::Zero()};     ///< z [-] h(x)
  Eigen::Matrix<Scalar, M, M> S{Eigen::Matrix<Scalar, M, M>::Identity()};  ///< H P H^T + R
  Scalar nis{0};      ///< normalised innovation squared nu^T S^-1 nu (chi-square, M dof)
  bool gated{false};  ///< true when the chi-square gate rejected the measurement
};

/// Compact: the size-optimised, run-time-dimension kernels (detail/compact_kernels.hpp; same
/// results to rounding, smaller code, more instructions) instead of the fixed-size ones.
template <typename State, bool Compact = kCompactDefault> class Ekf {
  static_assert(isState<State>,
                "State must meet the state contract (mars/concepts.hpp): Scalar, DoF, plus(dx), allFinite()");

 public:
  using Scalar = typename State::Scalar;
  static constexpr int N = State::DoF;
  using Tangent = Eigen::Matrix<Scalar, N, 1>;
  using Covariance = Eigen::Matrix<Scalar, N, N>;
  /// 3x3 block kinds of a Jacobian (see BlockKind), N/3 x N/3; used when N is a multiple of 3.
  using BlockKinds = typename detail::EkfKernels<Scalar, N>::BlockKinds;

  /// Size-optimised kernels (the Compact parameter; default MARS_COMPACT, core/compiler.hpp).
  static constexpr bool kCompact = Compact;

  /// Sets the state and covariance. Rejects non-finite or non-positive-definite input. Out of
  /// line: initialisations and resets are rare, and each inlined copy held an N x N Cholesky.
  MARS_NOINLINE Status reset(const State& x0, const Covariance& P0) {
    if (!x0.allFinite() || !P0.allFinite()) return Status::NonFinite;
    Covariance Ps = P0;
    if constexpr (kCompact) {
      Covariance L;
      detail::compactSymmetrise(N, Ps.data());
      if (!detail::compactCholesky(N, Ps.data(), L.data())) return Status::Singular;
    } else {
      Kernels::symmetrise(Ps);
      if (!SmallCholesky<Scalar, N>().compute(Ps)) return Status::Singular;
    }
    x_ = x0;
    P_[cur_] = Ps;
    pending_ = 0;
    ++covarianceRevision_;
    initialized_ = true;
    return Status::Ok;
  }

  /// x <- f(x, u), P <- F P F^T + Q (eq. 11). dt must be in (0, maxDt]. With a propagation
  /// interval k > 1 the state is predicted on every call and the covariance on every k-th (see
  /// setPropagationInterval); a call that only accumulates returns Ok once its state is finite.
  template <typename Process>
  MARS_FLATTEN Status predict(const Process& model, const typename Process::Input& u, Scalar dt,
                              Scalar maxDt = Scalar(0.1)) {
    static_assert(isProcessModel<Process, State>,
                  "Process must meet the process-model contract (mars/concepts.hpp): Input, inputFinite, propagate");
    static_assert(detail::validJacobianBlocks<Process, N / 3>(),
                  "kJacobianBlocks must be a valid BlockPattern<DoF/3> (blockPattern rows of 0 I S G)");
    static_assert(detail::validNoiseBlocks<Process, N / 3>(),
                  "kNoiseBlocks must be a valid, symmetric BlockPattern<DoF/3> (blockPattern rows of 0 G)");
    if (!initialized_) return Status::NotInitialized;
    if (!(dt == dt) || !model.inputFinite(u)) return Status::NonFinite;
    if (!(dt > Scalar(0)) || dt > maxDt) return Status::BadTimeStep;
    // steps of another process model are not summed with this one's (their block patterns may
    // differ): what they left pending is propagated first
    if (pending_ > 0 && propagate_ != &propagateWith<Process>) propagate_(*this);
    // the first step of an interval writes F and Q into the sums, later ones into locals
    const bool first = pending_ == 0;
    Covariance Fl, Ql;
    Covariance& F = first ? Fsum_ : Fl;
    Covariance& Q = first ? Qsum_ : Ql;
    State x;
    if constexpr (kBlocksOf<Process> && detail::WritesBlocksOnly<Process, State, Covariance>::value)
      x = model.propagate(x_, u, dt, &F, &Q, true);  // no dense fill of F and Q
    else
      x = model.propagate(x_, u, dt, &F, &Q);
    if (!x.allFinite()) return Status::NonFinite;
    if (!first) accumulate<Process>(Fl, Ql);
    propagate_ = &propagateWith<Process>;
    if (++pending_ < (decimable<Process>() ? interval_ : 1)) {
      x_ = x;
      return Status::Ok;
    }
    const Status s = propagateWith<Process>(*this);
    if (s == Status::Ok) x_ = x;
    return s;
  }

  /// Largest propagation interval (setPropagationInterval).
  static constexpr int kMaxPropagationInterval = 16;

  /// Propagates the covariance once every k predictions (1, the default: every one). Between
  /// propagations the steps' Jacobians and noises are summed, F_k...F_1 ~ I + sum(F_i - I) and
  /// Q ~ sum Q_i: exact to first order in the interval, the error of one Euler step of k dt, so
  /// k dt must stay well below the model's time constants. covariance() is the covariance as of
  /// the last propagation; update() and completePrediction() propagate what is pending first. A
  /// model with an off-diagonal identity block (not kept by the sum) propagates every step.
  /// k outside [1, kMaxPropagationInterval]: InvalidArgument, nothing changed.
  Status setPropagationInterval(int k) {
    if (k < 1 || k > kMaxPropagationInterval) return Status::InvalidArgument;
    const Status s = completePrediction();
    interval_ = k;
    return s;
  }
  int propagationInterval() const { return interval_; }
  /// Predictions whose covariance propagation is still pending (0 .. interval - 1).
  int pendingPredictions() const { return pending_; }

  /// Propagates the covariance over the pending predictions now (Ok when none is pending). A
  /// propagation that is not finite drops them (NonFinite): the covariance stays as it was.
  Status completePrediction() { return pending_ > 0 ? propagate_(*this) : Status::Ok; }

  /// Measurement update (eq. 13). With S = H P H^T + R = L L^T (Cholesky), w = L^-1 nu and
  /// U = P H^T L^-T: dx = U w, P <- P - U U^T (symmetric, upper triangle mirrored), NIS = |w|^2.
  /// The same posterior as K = P H^T S^-1 at a third of the Joseph form's cost; an update that
  /// would leave a variance non-positive or non-finite returns Status::Singular, state untouched.
  /// With gate > 0 a measurement whose NIS exceeds it is rejected (Status::Rejected, state
  /// untouched). With maxAttitudeStep > 0 (a State with an attitude block kAtt) an update that
  /// would turn the attitude by more than that (rad) is refused (Status::Nonlinear, state
  /// untouched): the linearisation does not reach that far. The innovation is written to *info
  /// whenever it could be computed, also when refused.
  template <typename Meas, int M = Meas::Dim>
  Status update(const Meas& model, const typename Meas::Measurement& z, const Eigen::Matrix<Scalar, M, M>& R,
                Innovation<Scalar, M>* info = nullptr, Scalar gate = Scalar(0), Scalar maxAttitudeStep = Scalar(0)) {
    static_assert(isMeasurementModel<Meas, State>,
                  "Meas must meet the measurement-model contract (mars/concepts.hpp): Dim, Measurement, predict, "
                  "residual, finite");
    if (!initialized_) return Status::NotInitialized;
    if (!model.finite(z) || !R.allFinite()) return Status::NonFinite;
    if (pending_ > 0) {
      const Status s = propagate_(*this);
      if (s != Status::Ok) return s;
    }
    Eigen::Matrix<Scalar, M, N> H;
    const Eigen::Matrix<Scalar, M, 1> zHat = model.predict(x_, &H);
    const Eigen::Matrix<Scalar, M, 1> nu = model.residual(z, zHat);
    if constexpr (kCompact) return compactUpdate(H, nu, R, info, gate, maxAttitudeStep);
    // P H^T and S = H P H^T + R over the non-zero entries of H only: measurement Jacobians
    // select or combine a few states (a GPS fix reads 6 of the 90 entries of its H)
    Covariance& P0 = P_[cur_];  // updated in place
    Eigen::Matrix<Scalar, N, M> PHt = Eigen::Matrix<Scalar, N, M>::Zero();
    for (int m = 0; m < M; ++m)
      for (int j = 0; j < N; ++j) {
        const Scalar h = H(m, j);
        if (h != Scalar(0))
          for (int i = 0; i < N; ++i) PHt(i, m) += P0(i, j) * h;
      }
    Eigen::Matrix<Scalar, M, M> S = R;
    for (int m = 0; m < M; ++m)
      for (int j = 0; j < N; ++j) {
        const Scalar h = H(m, j);
        if (h != Scalar(0))
          for (int k = 0; k < M; ++k) S(m, k) += h * PHt(j, k);
      }
    Kernels::symmetrise(S);
    SmallCholesky<Scalar, M> chol;
    if (!chol.compute(S)) return Status::Singular;
    const Eigen::Matrix<Scalar, M, 1> w = chol.solveLower(nu);  // L^-1 nu, so that dx = U w
    const Scalar nis = w.squaredNorm();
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
    // U = P H^T L^-T column by column (forward substitution over the columns of L^T), then
    // dx = U w and the posterior variances diag(P) - rowsum(U .* U); one pass down each column,
    // each entry of U formed in a register (a scalar FPU loads and stores it once)
    const auto& L = chol.matrixL();
    Eigen::Matrix<Scalar, N, M> U;
    Tangent dx = Tangent::Zero();
    Tangent var = P0.diagonal();
    for (int m = 0; m < M; ++m) {
      const Scalar inv = Scalar(1) / L(m, m);
      const Scalar wm = w(m);
      for (int i = 0; i < N; ++i) {
        Scalar u = PHt(i, m);
        for (int k = 0; k < m; ++k) u -= U(i, k) * L(m, k);
        u *= inv;
        U(i, m) = u;
        dx(i) += u * wm;
        var(i) -= u * u;
      }
    }
    // a posterior variance that is not positive and finite: the update would break P
    for (int i = 0; i < N; ++i)
      if (!(var(i) > Scalar(0)) || !(var(i) <= std::numeric_limits<Scalar>::max())) return Status::Singular;
    if (beyondAttitudeStep(dx, maxAttitudeStep)) {
      if (info) info->gated = true;
      return Status::Nonlinear;
    }
    const State x = x_.plus(dx);
    if (!x.allFinite()) return Status::NonFinite;
    // P <- P - U U^T on the upper triangle, then mirrored; finite diagonal entries bound the
    // off-diagonal ones (|(U U^T)_ij| <= |U_i| |U_j|). Row j of U is held in registers and each
    // entry of P is loaded and stored once, not M times (the cost: docs/performance.md)
    for (int j = 0; j < N; ++j) {
      const Eigen::Matrix<Scalar, 1, M> uj = U.row(j);
      for (int i = 0; i <= j; ++i) P0(i, j) -= U.row(i).dot(uj);  // fixed-size: unrolled
    }
    for (int j = 0; j < N; ++j)
      for (int i = j + 1; i < N; ++i) P0(i, j) = P0(j, i);
    x_ = x;
    ++covarianceRevision_;
    return Status::Ok;
  }

  /// Holds every variance at or under its ceiling maxVariance[i] (one entry per tangent index):
  /// an entry above it has its row and column scaled by sqrt(maxVariance / variance) (P <- D P D,
  /// D diagonal and positive), which keeps P symmetric positive definite and every correlation as
  /// it was. Returns whether any variance was capped. A non-finite variance is left for the
  /// caller's finiteness checks. The check is one comparison per variance; the scaling, which a
  /// flight never reaches, is out of line.
  bool capVariances(const Scalar* maxVariance) {
    const Covariance& P = P_[cur_];
    bool above = false;
    for (int i = 0; i < N; ++i) above |= P(i, i) > maxVariance[i];
    return above && scaleToCeilings(maxVariance);
  }

  const State& state() const { return x_; }
  const Covariance& covariance() const { return P_[cur_]; }
  /// Counts changes of covariance(): what depends on it alone need be formed again only then.
  std::uint32_t covarianceRevision() const { return covarianceRevision_; }
  bool initialized() const { return initialized_; }

 private:
  /// The correction turns the attitude (a State with kAtt) by more than limit > 0.
  static bool beyondAttitudeStep(const Tangent& dx, Scalar limit) {
    if constexpr (detail::hasAttitudeBlock<State>) {
      return limit > Scalar(0) && !(dx.template segment<3>(State::kAtt).squaredNorm() <= limit * limit);
    } else {
      (void)dx;
      (void)limit;
      return false;
    }
  }

  using Kernels = detail::EkfKernels<Scalar, N>;
  template <typename Process> static constexpr bool kBlocksOf = N % 3 == 0 && detail::HasJacobianBlocks<Process>::value;
  template <typename Process>
  static constexpr bool kNoiseBlocksOf = kBlocksOf<Process>&& detail::HasNoiseBlocks<Process>::value;

  /// No off-diagonal identity block: the sum of the steps keeps the declared block pattern.
  template <typename Process> static constexpr bool decimable() {
    if constexpr (kBlocksOf<Process>) {
      for (int I = 0; I < N / 3; ++I)
        for (int J = 0; J < N / 3; ++J)
          if (I != J && Process::kJacobianBlocks(I, J) == BlockKind::Identity) return false;
    }
    return true;
  }

  /// Fsum += F - I and Qsum += Q on the entries the propagation reads (eq. 11 summed).
  template <typename Process> void accumulate(const Covariance& F, const Covariance& Q) {
    if constexpr (kBlocksOf<Process>) {
      for (int I = 0; I < N / 3; ++I)
        for (int J = 0; J < N / 3; ++J) {
          const BlockKind kind = Process::kJacobianBlocks(I, J);
          if (kind == BlockKind::Scaled) {
            for (int c = 0; c < 3; ++c)
              Fsum_(3 * I + c, 3 * J + c) += F(3 * I + c, 3 * J + c) - (I == J ? Scalar(1) : Scalar(0));
          } else if (kind == BlockKind::General) {
            Fsum_.template block<3, 3>(3 * I, 3 * J) += F.template block<3, 3>(3 * I, 3 * J);
            if (I == J) Fsum_.template block<3, 3>(3 * I, 3 * J).diagonal().array() -= Scalar(1);
          }
          if constexpr (kNoiseBlocksOf<Process>) {
            if (!Process::kNoiseBlocks.zero(I, J))
              Qsum_.template block<3, 3>(3 * I, 3 * J) += Q.template block<3, 3>(3 * I, 3 * J);
          }
        }
      if constexpr (!kNoiseBlocksOf<Process>) Qsum_ += Q;
    } else {
      Fsum_ += F;
      Fsum_.diagonal().array() -= Scalar(1);
      Qsum_ += Q;
    }
  }

  /// P <- Fsum P Fsum^T + Qsum into the spare buffer, flipped on success; drops what is pending.
  /// Out of line: one copy for predict and update.
  template <typename Process> MARS_NOINLINE MARS_FLATTEN static Status propagateWith(Ekf& e) {
    e.pending_ = 0;
    Covariance& P = e.P_[e.cur_ ^ 1];  // the spare buffer: becomes the covariance on success
    if constexpr (kBlocksOf<Process>) {
      Scalar sum;
      if constexpr (kCompact) {
        const unsigned char* noise = nullptr;
        if constexpr (detail::HasNoiseBlocks<Process>::value) noise = Process::kNoiseBlocks.data();
        Covariance V;
        sum = detail::compactSandwich(N, Process::kJacobianBlocks.data(), noise, e.Fsum_.data(), e.P_[e.cur_].data(),
                                      e.Qsum_.data(), V.data(), P.data());
      } else {
        sum = Kernels::template columnSandwich<Process>(e.Fsum_, e.P_[e.cur_], e.Qsum_, P);
      }
      if (!std::isfinite(sum)) return Status::NonFinite;
    } else {
      P = Kernels::sandwich(e.Fsum_, e.P_[e.cur_]);
      P += e.Qsum_;
      if (!P.allFinite()) return Status::NonFinite;
    }
    e.cur_ ^= 1;
    ++e.covarianceRevision_;
    return Status::Ok;
  }

  /// update() in the size-optimised build: the shared run-time-dimension kernels.
  template <int M>
  Status compactUpdate(const Eigen::Matrix<Scalar, M, N>& H, const Eigen::Matrix<Scalar, M, 1>& nu,
                       const Eigen::Matrix<Scalar, M, M>& R, Innovation<Scalar, M>* info, Scalar gate,
                       Scalar maxAttitudeStep) {
    static_assert(M <= 8, "compactGain holds at most 8 measurement rows");
    Eigen::Matrix<Scalar, M, M> S = R, L;
    Eigen::Matrix<Scalar, N, M> U;
    Tangent dx;
    Scalar nis = Scalar(0);
    bool innovation = false;
    const Status s = detail::compactGain(N, M, H.data(), P_[cur_].data(), nu.data(), gate, S.data(), L.data(), U.data(),
                                         dx.data(), &nis, &innovation);
    if (info && innovation) {
      info->nu = nu;
      info->S = S;
      info->nis = nis;
      info->gated = s == Status::Rejected;
    }
    if (s != Status::Ok) return s;
    if (beyondAttitudeStep(dx, maxAttitudeStep)) {
      if (info) info->gated = true;
      return Status::Nonlinear;
    }
    const State x = x_.plus(dx);
    if (!x.allFinite()) return Status::NonFinite;
    detail::compactDowndate(N, M, U.data(), P_[cur_].data());
    x_ = x;
    ++covarianceRevision_;
    return Status::Ok;
  }

  /// The initial covariance: Eigen's identity expression, or one rolled loop (compact build).
  static auto identity() {
    if constexpr (kCompact) {
      Covariance I;
      detail::compactIdentity(N, I.data());
      return I;
    } else {
      return Covariance::Identity();
    }
  }

  State x_{};
  /// Two buffers: a prediction writes the spare one and flips cur_ on success, so a rejected
  /// prediction leaves the covariance untouched without copying it.
  Covariance P_[2]{identity(), identity()};
  int cur_{0};
  MARS_NOINLINE bool scaleToCeilings(const Scalar* maxVariance) {
    using std::sqrt;
    Covariance& P = P_[cur_];
    bool capped = false;
    for (int i = 0; i < N; ++i) {
      const Scalar var = P(i, i);
      if (!(var > maxVariance[i]) || !std::isfinite(var)) continue;
      const Scalar d = sqrt(maxVariance[i] / var);
      for (int j = 0; j < N; ++j) {  // a plain loop: one copy of it, not N unrolled products
        P(i, j) *= d;
        P(j, i) *= d;
      }
      P(i, i) = maxVariance[i];
      capped = true;
      ++covarianceRevision_;
    }
    return capped;
  }

  /// Summed Jacobian and noise of the pending predictions (setPropagationInterval).
  Covariance Fsum_, Qsum_;
  Status (*propagate_)(Ekf&){nullptr};
  int pending_{0}, interval_{1};
  std::uint32_t covarianceRevision_{0};
  bool initialized_{false};
};

}  // namespace mars
