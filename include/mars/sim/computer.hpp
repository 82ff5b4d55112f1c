#pragma once
/// @file
/// The flight computer under test: it receives every sensor sample and hands the controller
/// an Estimate, a rate-loop frequency and a mission override. One closed loop (trial.hpp) serves
/// every method: ground truth, the standard estimator, the resilient estimator, and (in the
/// recovery layer) MARS and the paper's baselines.

#include <cstdint>

#include "mars/estimation/resilient.hpp"
#include "mars/estimation/standard.hpp"
#include "mars/sim/mission.hpp"
#include "mars/sim/sensors.hpp"

namespace mars::sim {

/// The true state as an Estimate (for starting estimators on a known state).
inline Estimate<double> estimateOf(std::int64_t tUs, const RigidBodyState<double>& x) {
  Estimate<double> e;
  e.timeUs = tUs;
  e.p = x.p;
  e.v = x.v;
  e.q = x.q;
  e.Omega = x.Omega;
  e.valid = true;
  return e;
}

/// Starts a standard estimator on the true state (attitude sigma 0.02 rad).
inline void startOnTruth(StandardEstimator<double>& est, std::int64_t tUs, const RigidBodyState<double>& x0) {
  ImuNavState<double> s;
  s.p = x0.p;
  s.v = x0.v;
  s.q = x0.q;
  InitSigmas<double> sig;
  sig.attitude = 0.02;
  est.initialize(tUs, s, est.covarianceFrom(sig));
}

template <int N> class FlightComputer {
 public:
  virtual ~FlightComputer() = default;
  /// Called once before the first sample with the true initial state (the vehicle is hovering
  /// on its set-point, as after a normal take-off, so estimators start converged).
  virtual void start(std::int64_t tUs, const RigidBodyState<double>& x0) = 0;
  /// Oracle channel: the true state and rotor speeds before every control tick. Only reference
  /// computers (ground truth) and evaluation wrappers may read it; a flight computer must not.
  virtual void onTruth(const RigidBodyState<double>& x, const RotorSpeeds<double, N>& rotors) {
    (void)x;
    (void)rotors;
  }
  /// IMU sample (after any attack); delivered is false when EMI dropped the packet.
  virtual void onImu(const ImuReading& r, bool delivered) {
    (void)r;
    (void)delivered;
  }
  virtual void onTachometers(std::int64_t tUs, const RotorSpeeds<double, N>& w) {
    (void)tUs;
    (void)w;
  }
  /// The rotor-speed commands the controller sent the motors at tUs (after each rate-loop step).
  virtual void onMotorCommands(std::int64_t tUs, const RotorSpeeds<double, N>& cmd) {
    (void)tUs;
    (void)cmd;
  }
  virtual void onGps(const GpsFix& f) { (void)f; }
  virtual void onCompass(std::int64_t tUs, double psi) {
    (void)tUs;
    (void)psi;
  }
  /// 3-axis magnetometer reading (body frame), delivered instead of onCompass when the sensor
  /// profile has a magnetometer; a computer that does not override it flies without heading.
  virtual void onMagnetometer(std::int64_t tUs, const Vector3<double>& field) {
    (void)tUs;
    (void)field;
  }
  /// The estimate the controller uses now.
  virtual Estimate<double> estimate() const = 0;
  /// Rate-loop frequency (Hz) to run now (the paper: 250 Hz, 200 Hz in resilient mode).
  virtual int rateLoopHz() const { return 250; }
  virtual MissionOverride missionOverride() const { return MissionOverride::None; }
  /// Detector and mode state for the log (0 when the computer has none).
  virtual double detectorScore() const { return 0; }
  virtual bool alarm() const { return false; }
  virtual int mode() const { return 0; }
  /// The resilient estimate, if this computer runs one (for logs and evaluation).
  virtual Estimate<double> resilientEstimate() const { return Estimate<double>{}; }
};

/// Perfect state knowledge through the oracle channel (controller tuning, reference runs).
template <int N> class TruthComputer : public FlightComputer<N> {
 public:
  void start(std::int64_t tUs, const RigidBodyState<double>& x0) override {
    t_ = tUs;
    x_ = x0;
  }
  void onTruth(const RigidBodyState<double>& x, const RotorSpeeds<double, N>&) override { x_ = x; }
  void onImu(const ImuReading& r, bool) override { t_ = r.timeUs; }
  Estimate<double> estimate() const override {
    Estimate<double> e;
    e.timeUs = t_;
    e.p = x_.p;
    e.v = x_.v;
    e.q = x_.q;
    e.Omega = x_.Omega;
    e.valid = true;
    return e;
  }

 private:
  RigidBodyState<double> x_{};
  std::int64_t t_{0};
};

/// The IMU-driven standard estimator feeding the controller (what PX4 does without MARS).
template <int N> class StandardComputer : public FlightComputer<N> {
 public:
  explicit StandardComputer(const StandardParams<double>& p = {}) : est_(p) {}
  void start(std::int64_t tUs, const RigidBodyState<double>& x0) override { startOnTruth(est_, tUs, x0); }
  void onImu(const ImuReading& r, bool delivered) override {
    if (delivered) est_.predict(r.timeUs, ImuSample<double>{r.gyro, r.accel});
  }
  void onGps(const GpsFix& f) override { est_.updatePositionVelocity(f.timeUs, f.p, f.v, &gps_); }
  void onCompass(std::int64_t tUs, double psi) override { est_.updateHeading(tUs, psi); }
  Estimate<double> estimate() const override { return est_.estimate(); }
  double detectorScore() const override { return gps_.nis; }
  const StandardEstimator<double>& estimator() const { return est_; }

 private:
  StandardEstimator<double> est_;
  Innovation<double, 6> gps_{};
};

/// The resilient estimator alone feeding the controller (no IMU at all), at the slower rate loop.
template <int N> class ResilientComputer : public FlightComputer<N> {
 public:
  explicit ResilientComputer(const RseParams<double, N>& p, int rateHz = 200) : rse_(p), rateHz_(rateHz) {}
  void start(std::int64_t tUs, const RigidBodyState<double>& x0) override {
    InitSigmas<double> sig;
    sig.attitude = 0.02;
    sig.rate = 0.05;
    rse_.initialize(estimateOf(tUs, x0), sig);
  }
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, N>& w) override { rse_.predict(tUs, w); }
  void onGps(const GpsFix& f) override { rse_.updatePositionVelocity(f.timeUs, f.p, f.v); }
  void onCompass(std::int64_t tUs, double psi) override { rse_.updateHeading(tUs, psi); }
  Estimate<double> estimate() const override { return rse_.estimate(); }
  Estimate<double> resilientEstimate() const override { return rse_.estimate(); }
  int rateLoopHz() const override { return rateHz_; }
  const ResilientEstimator<double, N>& estimator() const { return rse_; }

 private:
  ResilientEstimator<double, N> rse_;
  int rateHz_;
};

}  // namespace mars::sim
