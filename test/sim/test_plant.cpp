// The simulated vehicle: motors, ground contact, crash rule, wind, sensors.
#include <gtest/gtest.h>

#include <mars/sim.hpp>

namespace {
using namespace mars;
using namespace mars::sim;

Plant<4> hovering(const WindConfig& w = {}) {
  Plant<4> p(x500<double>(), w, 1);
  RigidBodyState<double> x;
  x.p = Vector3<double>(0, 0, -10);
  p.reset(x, RotorSpeeds<double, 4>::Constant(x500<double>().hoverSpeed()));
  return p;
}

TEST(Plant, HoverIsSteadyOnTheFullModel) {
  Plant<4> p = hovering();
  for (int i = 0; i < 5000; ++i) p.step(1000);
  EXPECT_LT((p.state().p - Vector3<double>(0, 0, -10)).norm(), 1e-6);
  EXPECT_FALSE(p.crashed());
  EXPECT_NEAR(p.specificForce().z(), -kGravity<double>, 1e-9);
}

TEST(Plant, MotorsFollowFirstOrderWithSeparateTimeConstants) {
  Plant<4> p = hovering();
  const double w0 = x500<double>().hoverSpeed();
  p.command(RotorSpeeds<double, 4>::Constant(w0 + 100));
  for (int i = 0; i < 125; ++i) p.step(100);  // 12.5 ms = tau_up
  EXPECT_NEAR(p.rotorSpeeds()(0), w0 + 100 * (1 - std::exp(-1.0)), 0.05);
  p.reset(p.state(), RotorSpeeds<double, 4>::Constant(w0));
  p.command(RotorSpeeds<double, 4>::Constant(w0 - 100));
  for (int i = 0; i < 250; ++i) p.step(100);  // 25 ms = tau_down
  EXPECT_NEAR(p.rotorSpeeds()(0), w0 - 100 * (1 - std::exp(-1.0)), 0.05);
  p.command(RotorSpeeds<double, 4>::Constant(5000));
  EXPECT_EQ(p.commandedSpeeds()(0), 1000.0);  // speed limit
}

// With a rotor inertia the body and its rotors exchange angular momentum: with every
// aerodynamic coefficient zero (no external torque) the total, R (I Omega + h) with
// h = J_r sum eps_i omega_i k_i, is conserved while the rotors change speed and the body tumbles.
TEST(Plant, RotorInertiaConservesTotalAngularMomentum) {
  Airframe<double, 4> af = x500<double>();
  af.rotor = RotorCoefficients<double>{};
  af.rotor.rotorInertia = 6e-5;
  af.rotors[2].normal = Vector3<double>(0.1, -0.05, 1).normalized();  // off-axis too: roll/pitch coupling
  Plant<4> p(af, {}, 1);
  RigidBodyState<double> x;
  x.p = Vector3<double>(0, 0, -40);
  x.Omega = Vector3<double>(0.3, -0.2, 0.1);
  const double w0 = 700;
  p.reset(x, RotorSpeeds<double, 4>::Constant(w0));
  auto total = [&] {
    Vector3<double> h = Vector3<double>::Zero();
    for (int i = 0; i < 4; ++i)
      h += af.rotor.rotorInertia * p.rotorSpeeds()(i) * af.rotors[i].epsilon * af.rotors[i].normal;
    return Vector3<double>(p.state().q * (af.inertia * p.state().Omega + h));
  };
  const Vector3<double> L0 = total();
  RotorSpeeds<double, 4> cmd;
  cmd << 900, 850, 500, 600;  // the CCW rotors (1, 2) speed up, the CW ones slow down
  p.command(cmd);
  double worst = 0;
  for (int i = 0; i < 2000; ++i) {  // 0.2 s at 0.1 ms
    p.step(100);
    worst = std::max(worst, (total() - L0).norm());
  }
  ASSERT_FALSE(p.crashed());
  // J_r sum eps_i d omega_i = 6e-5 * -650 N m s: the body yaws nose-right (+z) by ~0.98 rad/s,
  // the way a CCW rotor's drag reaction turns it
  EXPECT_NEAR(p.state().Omega.z() - x.Omega.z(), 6e-5 * 650 / 0.04, 0.1);
  EXPECT_LT(worst, 1e-3 * L0.norm());  // ... and the total stayed put
  // the mean acceleration of the last step is what the plant applied
  EXPECT_GT(p.rotorAccelerations()(0), 0.0);
  EXPECT_LT(p.rotorAccelerations()(2), 0.0);
}

TEST(Plant, GroundImpactFasterThanOneMeterPerSecondIsACrash) {
  Plant<4> p(x500<double>(), {}, 1);
  RigidBodyState<double> x;
  x.p = Vector3<double>(0, 0, -0.5);  // free fall from 0.5 m hits at 3.1 m/s
  p.reset(x, RotorSpeeds<double, 4>::Zero());
  for (int i = 0; i < 1000 && !p.crashed(); ++i) p.step(1000);
  EXPECT_TRUE(p.crashed());
  EXPECT_EQ(p.crashCause(), CrashCause::GroundImpact);
  EXPECT_NEAR(p.crashTimeUs() * 1e-6, std::sqrt(2 * 0.5 / kGravity<double>), 0.002);
}

TEST(Plant, GentleTouchdownRests) {
  Plant<4> p(x500<double>(), {}, 1);
  RigidBodyState<double> x;
  x.p = Vector3<double>(0, 0, -0.2);
  x.v = Vector3<double>(0, 0, 0.5);
  const double w = x500<double>().hoverSpeed();
  p.reset(x, RotorSpeeds<double, 4>::Constant(w));  // hover thrust: keeps descending at 0.5 m/s
  for (int i = 0; i < 2000; ++i) p.step(1000);
  EXPECT_FALSE(p.crashed());
  EXPECT_TRUE(p.onGround());
  EXPECT_EQ(p.state().p.z(), 0.0);
}

TEST(Plant, TiltAndBoxCrashes) {
  Plant<4> p = hovering();
  RigidBodyState<double> x = p.state();
  x.q = quatFromEuler(1.7, 0.0, 0.0);  // beyond 90 deg
  p.reset(x, p.rotorSpeeds());
  p.step(1000);
  EXPECT_EQ(p.crashCause(), CrashCause::Tilt);
  x.q = Quaternion<double>::Identity();
  x.p = Vector3<double>(49.99, 0, -10);
  x.v = Vector3<double>(5, 0, 0);
  p.reset(x, p.rotorSpeeds());
  for (int i = 0; i < 100; ++i) p.step(1000);
  EXPECT_EQ(p.crashCause(), CrashCause::OutOfBounds);
}

TEST(Plant, WindPushesThroughRotorDrag) {
  WindConfig w;
  w.mean = Vector3<double>(3, 0, 0);  // 3 m/s from the south, blowing north
  Plant<4> p = hovering(w);
  for (int i = 0; i < 500; ++i) p.step(1000);
  EXPECT_GT(p.state().v.x(), 0.05);  // dragged downwind by the lambda1 term
  WindConfig gusty = w;
  gusty.windAt6m = 5;
  Plant<4> g = hovering(gusty);
  double spread = 0;
  for (int i = 0; i < 2000; ++i) {
    g.step(1000);
    spread = std::max(spread, (g.wind() - w.mean).norm());
  }
  EXPECT_GT(spread, 0.1);
  EXPECT_LT(spread, 10.0);
}

TEST(Sensors, ImuSaturatesAtFullScale) {
  const SensorProfile sp = SensorProfile::sitl();
  ImuSensor imu(sp, 2);
  ImuReading r = imu.sample(0, Vector3<double>(100, -100, 0), Vector3<double>(500, -500, 0));
  imu.saturate(r);
  EXPECT_EQ(r.gyro.x(), 70.0);
  EXPECT_EQ(r.gyro.y(), -70.0);
  EXPECT_EQ(r.accel.x(), 300.0);
  EXPECT_EQ(r.accel.y(), -300.0);
}

TEST(Sensors, GpsLatencyAndTachometerQuantisation) {
  SensorProfile sp = SensorProfile::sitl();
  sp.gpsLatencyUs = 100000;
  Gps gps(sp, 3);
  gps.measure(0, Vector3<double>::Zero(), Vector3<double>::Zero());
  GpsFix f;
  EXPECT_FALSE(gps.poll(99000, &f));
  EXPECT_TRUE(gps.poll(100000, &f));
  EXPECT_EQ(f.timeUs, 0);
  sp.tachNoise = 0;
  sp.tachQuantum = 10;
  Tachometers<4> tach(sp, 4);
  const RotorSpeeds<double, 4> m = tach.sample(RotorSpeeds<double, 4>::Constant(757.3));
  EXPECT_EQ(m(0), 760.0);
}
}  // namespace

namespace {
TEST(Mixer, RespectsLimitsAndSacrificesYawFirst) {
  const auto af = mars::x500<double>();
  mars::sim::Mixer<double, 4> mix(af);
  const double T = af.mass * mars::kGravity<double>;
  // achievable demand: exact allocation
  const auto w = mix.mix(T, mars::Vector3<double>(0.05, -0.03, 0.01));
  const auto u = mars::netWrenchNearHover(af, w, mars::Vector3<double>::Zero());
  EXPECT_NEAR(-u.force.z(), T, 1e-6);
  EXPECT_NEAR(u.torque.x(), 0.05, 1e-6);
  EXPECT_NEAR(u.torque.z(), 0.01, 1e-6);
  // huge yaw demand: roll/pitch kept, yaw clipped, every rotor inside its limits
  const auto s = mix.mix(T, mars::Vector3<double>(0.2, 0.0, 5.0));
  const auto us = mars::netWrenchNearHover(af, s, mars::Vector3<double>::Zero());
  EXPECT_NEAR(us.torque.x(), 0.2, 1e-6);
  EXPECT_GT(us.torque.z(), 0.0);
  EXPECT_LT(us.torque.z(), 5.0);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LE(s(i), af.motor.maxSpeed + 1e-9);
    EXPECT_GE(s(i), 0.15 * af.motor.maxSpeed - 1e-9);
  }
}

TEST(ClosedLoop, X500HardwareProfileHovers) {
  using namespace mars::sim;
  TrialConfig cfg;
  cfg.sensors = SensorProfile::x500Hardware();  // IMU 800 Hz, tachometers 200 Hz, mocap 10 Hz
  cfg.durationS = 20;
  StandardComputer<4> standard;
  mars::RseParams<double, 4> rp;
  rp.airframe = mars::x500<double>();
  ResilientComputer<4> resilient(rp);
  for (FlightComputer<4>* fc :
       {static_cast<FlightComputer<4>*>(&standard), static_cast<FlightComputer<4>*>(&resilient)}) {
    Mission m = Mission::hover(cfg.start, 1.0);
    const TrialResult r = runTrial(mars::x500<double>(), cfg, m, *fc);
    std::printf("x500 hardware profile: RMS %.3f m\n", r.positionRmse);
    EXPECT_FALSE(r.crashed);
    EXPECT_LT(r.positionRmse, 0.2);
  }
}
}  // namespace
