#pragma once
/// @file What both estimators share: an EKF with a clock (prediction steps, out-of-order and
/// stale measurements), measurement noise and gates, and the position/velocity and compass
/// updates. Every call returns a Status; anything but Ok leaves state, covariance and clock as
/// they were.

#include <cstdint>

#include "mars/core/math.hpp"
#include "mars/core/status.hpp"
#include "mars/estimation/ekf.hpp"
#include "mars/estimation/measurements.hpp"

namespace mars {

/// Measurement noise and timing limits shared by both estimators.
template <typename Scalar> struct AidingParams {
  Scalar positionSigma{Scalar(0.05)};   ///< m, per axis
  Scalar velocitySigma{Scalar(0.05)};   ///< m/s, per axis
  Scalar headingSigma{Scalar(0.02)};    ///< rad
  Scalar positionVelocityGate{Scalar(0)};  ///< chi-square gate on the 6-dof NIS, 0 = off
  Scalar headingGate{Scalar(0)};           ///< chi-square gate on the 1-dof NIS, 0 = off
  Scalar maxDt{Scalar(0.1)};               ///< s, largest accepted prediction step
  std::int64_t maxMeasurementAgeUs{250000};  ///< older measurements are Stale
};

/// Initial standard deviations for (re-)initialisation.
template <typename Scalar> struct InitSigmas {
  Scalar position{Scalar(0.1)};   ///< m
  Scalar velocity{Scalar(0.1)};   ///< m/s
  Scalar attitude{Scalar(0.1)};   ///< rad, roll/pitch/yaw (tangent)
  Scalar rate{Scalar(0.1)};       ///< rad/s
};

namespace detail {
/// Time bookkeeping of an estimator: state time and last accepted time per aiding sensor.
struct EstimatorClock {
  std::int64_t stateUs{0};
  std::int64_t lastPosVelUs{INT64_MIN};
  std::int64_t lastHeadingUs{INT64_MIN};

  /// dt of a prediction to tUs, or a status.
  template <typename Scalar> Status stepTo(std::int64_t tUs, Scalar maxDt, Scalar* dt) const {
    if (tUs < stateUs) return Status::OutOfOrder;
    *dt = Scalar(double(tUs - stateUs) * 1e-6);
    if (!(*dt > Scalar(0)) || *dt > maxDt) return Status::BadTimeStep;
    return Status::Ok;
  }
  /// Whether a measurement stamped tUs (last accepted: last) may be fused now.
  Status admit(std::int64_t tUs, std::int64_t last, std::int64_t maxAgeUs) const {
    if (tUs <= last) return Status::OutOfOrder;
    if (stateUs - tUs > maxAgeUs) return Status::Stale;
    return Status::Ok;
  }
};

template <typename State, int N>
Eigen::Matrix<typename State::Scalar, N, N> diagonalCovariance(const Eigen::Matrix<typename State::Scalar, N, 1>& sig) {
  return sig.cwiseProduct(sig).asDiagonal();
}
}  // namespace detail

/// An EKF over State plus its clock and the shared aiding updates.
template <typename State> class AidedFilter {
 public:
  using Scalar = typename State::Scalar;
  using Filter = Ekf<State>;
  using Covariance = typename Filter::Covariance;

  Status initialize(std::int64_t tUs, const State& x0, const Covariance& P0) {
    const Status s = ekf_.reset(x0, P0);
    if (s != Status::Ok) return s;
    clock_ = detail::EstimatorClock{};
    clock_.stateUs = tUs;
    return Status::Ok;
  }

  /// Predicts to tUs with the process model and its input.
  template <typename Process>
  Status predict(const Process& model, const typename Process::Input& u, std::int64_t tUs, const AidingParams<Scalar>& a) {
    if (!ekf_.initialized()) return Status::NotInitialized;
    if (!model.inputFinite(u)) return Status::NonFinite;
    Scalar dt{};
    const Status ts = clock_.stepTo(tUs, a.maxDt, &dt);
    if (ts != Status::Ok) return ts;
    const Status s = ekf_.predict(model, u, dt, a.maxDt);
    if (s == Status::Ok) clock_.stateUs = tUs;
    return s;
  }

  /// Fuses one position + velocity fix (earth frame) stamped tUs.
  Status updatePositionVelocity(std::int64_t tUs, const Vector3<Scalar>& p, const Vector3<Scalar>& v,
                                const AidingParams<Scalar>& a, Innovation<Scalar, 6>* info) {
    const Status adm = clock_.admit(tUs, clock_.lastPosVelUs, a.maxMeasurementAgeUs);
    if (adm != Status::Ok) return adm;
    Eigen::Matrix<Scalar, 6, 1> z, sig;
    z.template head<3>() = p;
    z.template tail<3>() = v;
    sig.template head<3>().setConstant(a.positionSigma);
    sig.template tail<3>().setConstant(a.velocitySigma);
    const Status s = ekf_.update(PositionVelocityMeasurement<State>{}, z, detail::diagonalCovariance<State, 6>(sig), info,
                                 a.positionVelocityGate);
    if (s == Status::Ok || s == Status::Rejected) clock_.lastPosVelUs = tUs;
    return s;
  }

  /// Fuses one compass heading (rad) stamped tUs.
  Status updateHeading(std::int64_t tUs, Scalar psi, const AidingParams<Scalar>& a, Innovation<Scalar, 1>* info) {
    const Status adm = clock_.admit(tUs, clock_.lastHeadingUs, a.maxMeasurementAgeUs);
    if (adm != Status::Ok) return adm;
    const Eigen::Matrix<Scalar, 1, 1> z(psi);
    const Eigen::Matrix<Scalar, 1, 1> R(a.headingSigma * a.headingSigma);
    const Status s = ekf_.update(HeadingMeasurement<State>{}, z, R, info, a.headingGate);
    if (s == Status::Ok || s == Status::Rejected) clock_.lastHeadingUs = tUs;
    return s;
  }

  const State& state() const { return ekf_.state(); }
  const Covariance& covariance() const { return ekf_.covariance(); }
  std::int64_t timeUs() const { return clock_.stateUs; }
  bool initialized() const { return ekf_.initialized(); }

 private:
  Filter ekf_{};
  detail::EstimatorClock clock_{};
};

}  // namespace mars
