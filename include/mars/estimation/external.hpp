#pragma once
/// @file
/// The autopilot's own estimator (PX4's EKF2, ArduPilot's EKF3, ...) as the standard
/// estimator of mars::Mars. An autopilot already runs an IMU-driven EKF; with this type Mars runs
/// none of its own: the autopilot hands its estimate over every control tick with set(), and
/// Mars's hand-back after an attack (restart the IMU-driven estimator from the resilient
/// estimate) becomes a reset request the autopilot reads with resetRequested().

#include <cstdint>

#include "mars/core/status.hpp"
#include "mars/estimation/aided_filter.hpp"
#include "mars/estimation/standard.hpp"
#include "mars/estimation/state.hpp"

namespace mars {

template <typename Scalar> class ExternalEstimator {
 public:
  using State = ImuNavState<Scalar>;
  /// What a reset request carries besides the state: the hand-over uncertainty.
  using Covariance = InitSigmas<Scalar>;
  using Params = StandardParams<Scalar>;

  /// The parameters of the bundled standard estimator do not apply; accepted so that
  /// MarsParams is the same for either standard estimator.
  explicit ExternalEstimator(const Params& = Params{}) {}

  /// The autopilot's current estimate (earth NED position and velocity, body-to-earth attitude,
  /// body rate). Rejects non-finite values (NonFinite) and a time stamp older than the last
  /// accepted one (OutOfOrder), leaving the held estimate untouched.
  Status set(const Estimate<Scalar>& e) {
    if (!e.p.allFinite() || !e.v.allFinite() || !e.q.coeffs().allFinite() || !e.Omega.allFinite())
      return Status::NonFinite;
    if (e_.valid && e.timeUs < e_.timeUs) return Status::OutOfOrder;
    e_ = e;
    e_.q.normalize();
    e_.valid = true;
    return Status::Ok;
  }

  /// Called by Mars to restart the IMU-driven estimator at x: held as a reset request (and as
  /// the estimate until the autopilot's next set()).
  Status initialize(std::int64_t tUs, const State& x, const Covariance& sigmas) {
    if (!x.allFinite()) return Status::NonFinite;
    Estimate<Scalar> e;
    e.timeUs = tUs;
    e.p = x.p;
    e.v = x.v;
    e.q = x.q.normalized();
    e.Omega = e_.Omega;
    e.valid = true;
    e_ = e;
    reset_ = e;
    resetSigmas_ = sigmas;
    resetRequested_ = true;
    return Status::Ok;
  }
  Covariance covarianceFrom(const InitSigmas<Scalar>& s) const { return s; }

  /// The autopilot predicts and fuses: these accept and do nothing.
  Status predict(std::int64_t, const ImuSample<Scalar>&) { return Status::Ok; }
  Status updatePositionVelocity(std::int64_t, const Vector3<Scalar>&, const Vector3<Scalar>&,
                                Innovation<Scalar, 6>* = nullptr) {
    return Status::Ok;
  }
  Status updateHeading(std::int64_t, Scalar, Innovation<Scalar, 1>* = nullptr) { return Status::Ok; }
  template <typename Meas, int M = Meas::Dim>
  Status update(std::int64_t, const Meas&, const typename Meas::Measurement&, const Eigen::Matrix<Scalar, M, M>&,
                MeasurementChannel<Scalar>&, Innovation<Scalar, M>* = nullptr) {
    return Status::Ok;
  }

  /// The estimate last set (or the reset state after a hand-back); valid once either happened.
  Estimate<Scalar> estimate() const { return e_; }
  bool initialized() const { return e_.valid; }
  /// The autopilot's EKF reports its own health; here: Ok while set() keeps it valid.
  Health health() const { return e_.valid ? Health::Ok : Health::Diverged; }
  std::int64_t timeUs() const { return e_.timeUs; }

  /// Whether Mars asked for the autopilot's estimator to be reset; the state and sigmas to reset
  /// it to; clearResetRequest() once done.
  bool resetRequested() const { return resetRequested_; }
  const Estimate<Scalar>& resetState() const { return reset_; }
  const InitSigmas<Scalar>& resetSigmas() const { return resetSigmas_; }
  void clearResetRequest() { resetRequested_ = false; }

 private:
  Estimate<Scalar> e_{};
  Estimate<Scalar> reset_{};
  InitSigmas<Scalar> resetSigmas_{};
  bool resetRequested_{false};
};

using ExternalEstimatord = ExternalEstimator<double>;
using ExternalEstimatorf = ExternalEstimator<float>;

}  // namespace mars
