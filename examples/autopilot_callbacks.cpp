// How an autopilot feeds MARS: sensor drivers call one entry point each, the control loop calls
// step() once per tick and uses the estimate, the mission override and the rate-loop frequency
// it returns. Here the "hardware" is mars::sim (plant, sensors, an acoustic attack from t = 5 s);
// on a flight controller the same callbacks are wired to the IMU, ESC-telemetry, GPS and
// magnetometer drivers and to the mixer's output. MARS runs in float, as it would on a Cortex-M7.
#include <cstdio>

#include <mars/mars.hpp>
#include <mars/sim.hpp>

namespace {
constexpr float kRpmToRadS = 2.0f * 3.14159265f / 60.0f;

/// The part of an autopilot that talks to MARS.
class Autopilot {
 public:
  explicit Autopilot(const mars::MarsParams<float, 4>& p) : mars_(p) {}
  void init(const mars::Estimate<float>& e) { mars_.initialize(e); }

  // --- sensor driver callbacks (time stamps in microseconds) ---
  void onImu(std::int64_t t, const float gyro[3], const float accel[3]) {
    mars_.onImu(t, mars::Vector3<float>(gyro[0], gyro[1], gyro[2]), mars::Vector3<float>(accel[0], accel[1], accel[2]));
  }
  void onEscTelemetry(std::int64_t t, const float rpm[4]) {  // ESC/DShot telemetry reports rpm
    mars::RotorSpeeds<float, 4> w;
    for (int i = 0; i < 4; ++i) w(i) = rpm[i] * kRpmToRadS;
    mars_.onTachometers(t, w);
  }
  void onGps(std::int64_t t, const float p[3], const float v[3]) {
    mars_.onPositionVelocity(t, mars::Vector3<float>(p[0], p[1], p[2]), mars::Vector3<float>(v[0], v[1], v[2]));
  }
  void onHeading(std::int64_t t, float psi) { mars_.onHeading(t, psi); }
  // --- mixer output: the rotor-speed set-points sent to the ESCs (tachometer fault checks) ---
  void onMotorCommands(std::int64_t t, const float radS[4]) {
    mars_.onMotorCommands(t, mars::RotorSpeeds<float, 4>(radS[0], radS[1], radS[2], radS[3]));
  }

  // --- control loop ---
  mars::MarsOutput<float> controlTick(std::int64_t t) {
    const mars::MarsOutput<float> out = mars_.step(t);
    if (out.policy.events.has(mars::RecoveryEvent::AlarmRaised))
      std::printf("  %.3f s: IMU attack detected, braking on the resilient estimate\n", t * 1e-6);
    if (out.policy.events.has(mars::RecoveryEvent::HoverRestored))
      std::printf("  %.3f s: near hover restored, mission resumes (recovered flight)\n", t * 1e-6);
    if (out.policy.events.has(mars::RecoveryEvent::AlarmCleared)) std::printf("  %.3f s: alarm cleared\n", t * 1e-6);
    if (out.policy.events.has(mars::RecoveryEvent::BackToNominal))
      std::printf("  %.3f s: back to normal flight on the IMU\n", t * 1e-6);
    return out;
  }

 private:
  mars::Mars<float, 4> mars_;
};
}  // namespace

int main() {
  using namespace mars::sim;
  const auto af = mars::x500<double>();
  mars::MarsParams<float, 4> params;
  params.resilient.airframe = af.cast<float>();
  Autopilot ap(params);

  SensorProfile sp = SensorProfile::sitl();
  Plant<4> plant(af);
  ImuSensor imu(sp, 2);
  Tachometers<4> tach(sp, 3);
  Gps gps(sp, 4);
  Compass compass(sp, 5);
  AttackInjector attack(AttackConfig::paper(AttackKind::AcousticDoS, 5.0, 10.0), sp, 6);
  CascadeController<4> ctrl(af);
  mars::RigidBodyState<double> x0;
  x0.p = mars::Vector3<double>(0, 0, -10);
  plant.reset(x0, mars::RotorSpeeds<double, 4>::Constant(af.hoverSpeed()));
  mars::Estimate<float> e0;
  e0.p = x0.p.cast<float>();
  ap.init(e0);
  Setpoint sp0;
  sp0.p = x0.p;

  std::printf("x500 hovering at 10 m; AR-DoS on gyro and accelerometer from 5 s to 15 s\n");
  mars::MarsOutput<float> out;
  for (long k = 0; k < 25000; ++k) {  // 25 s at 1 kHz
    const std::int64_t t = k * 1000;
    if (k % 4 == 0) {  // 250 Hz IMU and ESC telemetry
      ImuReading r = imu.sample(t, plant.state().Omega, plant.specificForce());
      attack.apply(r);
      imu.saturate(r);
      const float g[3] = {float(r.gyro.x()), float(r.gyro.y()), float(r.gyro.z())};
      const float a[3] = {float(r.accel.x()), float(r.accel.y()), float(r.accel.z())};
      ap.onImu(t, g, a);
      const mars::RotorSpeeds<double, 4> w = tach.sample(plant.rotorSpeeds());
      float rpm[4];
      for (int i = 0; i < 4; ++i) rpm[i] = float(w(i)) / kRpmToRadS;
      ap.onEscTelemetry(t, rpm);
      out = ap.controlTick(t);
    }
    if (k % 50 == 0) {  // 20 Hz GPS and compass
      gps.measure(t, plant.state().p, plant.state().v);
      GpsFix f;
      while (gps.poll(t, &f)) {
        const float p[3] = {float(f.p.x()), float(f.p.y()), float(f.p.z())};
        const float v[3] = {float(f.v.x()), float(f.v.y()), float(f.v.z())};
        ap.onGps(f.timeUs, p, v);
      }
      ap.onHeading(t, float(compass.sample(plant.state().q)));
    }
    mars::Estimate<double> e;  // the controller runs in double here; MARS output is float
    e.p = out.estimate.p.cast<double>();
    e.v = out.estimate.v.cast<double>();
    e.q = out.estimate.q.cast<double>();
    e.Omega = out.estimate.Omega.cast<double>();
    if (k % 20 == 0) ctrl.positionStep(e, sp0, 0.02);
    const int div = 1000 / out.policy.rateLoopHz;
    if (k % div == 0) {
      plant.command(ctrl.attitudeRateStep(e, div * 1e-3));
      float cmd[4];
      for (int i = 0; i < 4; ++i) cmd[i] = float(plant.commandedSpeeds()(i));
      ap.onMotorCommands(t, cmd);
    }
    plant.step(1000);
    if (plant.crashed()) {
      std::printf("crashed: %s at %.2f s\n", toString(plant.crashCause()), plant.crashTimeUs() * 1e-6);
      return 1;
    }
  }
  std::printf("still flying after 25 s, %.2f m from the hover point\n", (plant.state().p - x0.p).norm());
  return 0;
}
