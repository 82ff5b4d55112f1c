#pragma once
// The estimation tests' flight source, built from mars::sim: the x500 plant on the full rotor
// model with motor dynamics, the PX4-style cascade flown on ground truth through a wandering
// set-point (near-hover), and the simulator's sensor models with x500-like noise (tachometers
// 250 Hz, sigma 2 rad/s; GPS and compass 20 Hz, 0.05 m, 0.05 m/s, 0.02 rad; IMU 250 Hz).
#include <cstdint>

#include <mars/sim.hpp>

namespace mars::test {

class SimFlight {
 public:
  using S = double;

  explicit SimFlight(unsigned seed) : SimFlight(seed, x500<S>()) {}
  /// The same flight of another airframe; yawStepS > 0 steps the yaw set-point by +-0.6 rad
  /// every yawStepS seconds; sensors: another profile (e.g. lagged tachometers).
  SimFlight(unsigned seed, const Airframe<S, 4>& af, double yawStepS = 0,
            const sim::SensorProfile& sensors = sim::SensorProfile::sitl())
      : sp_(sensors),
        plant_(af, {}, sim::substream(seed, 1)),
        imu_(sp_, sim::substream(seed, 2)),
        tach_(sp_, sim::substream(seed, 3)),
        gps_(sp_, sim::substream(seed, 4)),
        compass_(sp_, sim::substream(seed, 5)),
        ctrl_(af),
        yawStepS_(yawStepS) {
    RigidBodyState<S> x;
    x.p = Vector3<S>(0, 0, -10);
    x.q = quatFromEuler(0.0, 0.0, 0.3);
    plant_.reset(x, RotorSpeeds<S, 4>::Constant(af.hoverSpeed()));
    control();
  }

  /// Advances one control tick (4 ms); true when a GPS/compass sample is due at the new time.
  bool tick() {
    bool gps = false;
    for (int i = 0; i < 4; ++i) {
      plant_.step(1000);
      ++base_;
      if (base_ % 50 == 0) gps = true;
    }
    control();
    return gps;
  }

  std::int64_t timeUs() const { return base_ * 1000; }
  const RigidBodyState<S>& truth() const { return plant_.state(); }
  RotorSpeeds<S, 4> tachometers() { return tach_.sample(plant_.rotorSpeeds()); }
  Vector3<S> gpsPosition() {
    measure();
    return fix_.p;
  }
  Vector3<S> gpsVelocity() {
    measure();
    return fix_.v;
  }
  S compass() { return compass_.sample(plant_.state().q); }
  ImuSample<S> imu() {
    const sim::ImuReading r = imu_.sample(timeUs(), plant_.state().Omega, plant_.specificForce());
    return {r.gyro, r.accel};
  }

 private:
  void measure() {  // one fix per GPS epoch, shared by gpsPosition() and gpsVelocity()
    if (fixUs_ == timeUs()) return;
    gps_.measure(timeUs(), plant_.state().p, plant_.state().v);
    gps_.poll(timeUs(), &fix_);
    fixUs_ = timeUs();
  }
  void control() {
    const double t = base_ * 1e-3, ph = 2.0 * kPi * t / 8.0;
    sim::Setpoint sp;
    sp.p = Vector3<S>(0.5 * std::sin(ph), 0.5 * std::sin(0.7 * ph), -10 + 0.15 * std::sin(1.3 * ph));
    sp.yaw = 0.3;
    if (yawStepS_ > 0) sp.yaw += int(t / yawStepS_) % 2 ? 0.6 : -0.6;
    const Estimate<S> e = sim::estimateOf(timeUs(), plant_.state());
    if (base_ % 20 == 0) ctrl_.positionStep(e, sp, 0.02);
    plant_.command(ctrl_.attitudeRateStep(e, 0.004));
  }

  sim::SensorProfile sp_;
  sim::Plant<4> plant_;
  sim::ImuSensor imu_;
  sim::Tachometers<4> tach_;
  sim::Gps gps_;
  sim::Compass compass_;
  sim::CascadeController<4> ctrl_;
  sim::GpsFix fix_{};
  std::int64_t fixUs_{-1};
  std::int64_t base_{0};
  double yawStepS_{0};
};

}  // namespace mars::test
