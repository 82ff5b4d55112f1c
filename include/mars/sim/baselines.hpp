#pragma once
/// @file
/// The paper's baseline recovery methods as flight computers, for a like-for-like
/// comparison with MARS in the same closed loop:
///  - LPF: PX4's second-order low-pass (30 Hz cut-off) on gyroscope and accelerometer ahead of
///    the standard estimator, always on (as PX4's built-in filters are).
///  - CAF (complementary attitude feedback, after Tu et al.): roll and pitch from the
///    acceleration implied by successive GPS velocities, yaw from the compass, updated at GPS
///    rate and held between fixes. It reconstructs attitude only: the rate loop keeps the
///    gyroscope (bias-corrected), which is why it flies without attack and fails under one.
/// A baseline that replaces the estimate (CAF) is engaged by the same MARS detector, so the
/// comparison isolates the recovery method; `alwaysEngaged` flies on it from the start.

#include <cmath>

#include "mars/pipeline.hpp"
#include "mars/sim/computer.hpp"
#include "mars/sim/mars_computer.hpp"

namespace mars::sim {

/// PX4's LowPassFilter2p: a second-order Butterworth biquad, per axis.
class LowPass2p {
 public:
  LowPass2p() = default;
  LowPass2p(double sampleHz, double cutoffHz) {
    const double fr = sampleHz / cutoffHz;
    const double ohm = std::tan(kPi / fr);
    const double c = 1.0 + 2.0 * std::cos(kPi / 4.0) * ohm + ohm * ohm;
    b0_ = ohm * ohm / c;
    b1_ = 2.0 * b0_;
    b2_ = b0_;
    a1_ = 2.0 * (ohm * ohm - 1.0) / c;
    a2_ = (1.0 - 2.0 * std::cos(kPi / 4.0) * ohm + ohm * ohm) / c;
  }
  Vector3<double> apply(const Vector3<double>& x) {
    if (!init_) {  // start at steady state on the first sample
      d1_ = d2_ = x / (b0_ + b1_ + b2_);
      init_ = true;
    }
    const Vector3<double> d0 = x - a1_ * d1_ - a2_ * d2_;
    const Vector3<double> y = b0_ * d0 + b1_ * d1_ + b2_ * d2_;
    d2_ = d1_;
    d1_ = d0;
    return y;
  }

 private:
  double b0_{1}, b1_{0}, b2_{0}, a1_{0}, a2_{0};
  Vector3<double> d1_{Vector3<double>::Zero()}, d2_{Vector3<double>::Zero()};
  bool init_{false};
};

/// LPF baseline: filtered IMU into the standard estimator.
template <int N> class LpfComputer : public StandardComputer<N> {
 public:
  LpfComputer(int imuHz = 250, double cutoffHz = 30.0) : gyro_(imuHz, cutoffHz), accel_(imuHz, cutoffHz) {}
  void onImu(const ImuReading& r, bool delivered) override {
    if (!delivered) return;
    ImuReading f = r;
    f.gyro = gyro_.apply(r.gyro);
    f.accel = accel_.apply(r.accel);
    StandardComputer<N>::onImu(f, true);
  }

 private:
  LowPass2p gyro_, accel_;
};

/// CAF attitude from GPS velocity differences and compass heading.
class CafEstimator {
 public:
  explicit CafEstimator(double accelTau = 0.15) : tau_(accelTau) {}
  void reset(const Estimate<double>& e) {
    est_ = e;
    lastV_ = e.v;
    lastT_ = e.timeUs;
    acc_.setZero();
    have_ = true;
  }
  void onGps(const GpsFix& f) {
    if (!have_) return;
    const double dt = double(f.timeUs - lastT_) * 1e-6;
    if (dt <= 0) return;
    const Vector3<double> a = (f.v - lastV_) / dt;
    const double k = 1.0 - std::exp(-dt / tau_);
    acc_ += k * (a - acc_);
    lastV_ = f.v;
    lastT_ = f.timeUs;
    // thrust direction: body z opposes the specific force a - g
    const Vector3<double> fsp = acc_ - Vector3<double>(0, 0, kGravity<double>);
    const Vector3<double> zB = -fsp.normalized();
    const Vector3<double> xC(std::cos(yaw_), std::sin(yaw_), 0.0);
    Vector3<double> yB = zB.cross(xC).normalized();
    Matrix3<double> R;
    R << yB.cross(zB), yB, zB;
    est_.q = Quaternion<double>(R);
    est_.p = f.p;
    est_.v = f.v;
    est_.timeUs = f.timeUs;
  }
  void onCompass(double psi) { yaw_ = psi; }
  const Estimate<double>& estimate() const { return est_; }

 private:
  double tau_;
  Estimate<double> est_{};
  Vector3<double> lastV_{Vector3<double>::Zero()}, acc_{Vector3<double>::Zero()};
  std::int64_t lastT_{0};
  double yaw_{0};
  bool have_{false};
};

/// CAF baseline: MARS detection, CAF estimate once alarmed (or always when alwaysEngaged).
template <int N> class CafComputer : public MarsComputer<N> {
 public:
  CafComputer(const typename MarsComputer<N>::Pipeline::Params& p, bool alwaysEngaged = false)
      : MarsComputer<N>(p), always_(alwaysEngaged) {}
  void start(std::int64_t tUs, const RigidBodyState<double>& x0) override {
    MarsComputer<N>::start(tUs, x0);
    caf_.onCompass(yawOf(x0.q));
    caf_.reset(estimateOf(tUs, x0));
  }
  void onGps(const GpsFix& f) override {
    MarsComputer<N>::onGps(f);
    caf_.onGps(f);
  }
  void onCompass(std::int64_t tUs, double psi) override {
    MarsComputer<N>::onCompass(tUs, psi);
    caf_.onCompass(psi);
  }
  Estimate<double> estimate() const override {
    const Estimate<double> standard = this->pipeline().standard().estimate();
    if (!engaged()) return standard;
    Estimate<double> e = caf_.estimate();
    e.Omega = standard.Omega;  // gyro minus estimated bias
    e.timeUs = standard.timeUs;
    return e;
  }
  int rateLoopHz() const override { return 250; }
  MissionOverride missionOverride() const override { return MissionOverride::None; }
  bool engaged() const {
    return always_ || this->lastOutput().alarm || this->lastOutput().policy.mode != RecoveryMode::Nominal;
  }

 private:
  CafEstimator caf_{};
  bool always_;
};

}  // namespace mars::sim
