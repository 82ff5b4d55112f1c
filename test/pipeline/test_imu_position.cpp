// An IMU off the centre of mass (Airframe::imuPosition). Its accelerometer senses the lever arm,
// Omega_dot x r + Omega x (Omega x r), besides the centre's specific force; the resilient
// estimator's IMU prediction adds it when the airframe says where the IMU sits (mars-identify
// fits it: the shared real 5-inch flights put theirs 1.2 cm left of the centre of mass, where a
// yaw onset of 130 rad/s^2 gives 1.4 m/s^2 and the replay of okt25 alarmed).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>

#include <mars/mars.hpp>
#include <mars/sim.hpp>

#include "../support/alarm_counter.hpp"

namespace {
using namespace mars;
using namespace mars::sim;

/// An x500 whose flight controller sits above and ahead of the centre of mass.
Airframe<double, 4> offsetImu() {
  Airframe<double, 4> af = x500<double>();
  af.imuPosition = Vector3<double>(0.06, 0.04, -0.08);
  return af;
}

struct Flight {
  int alarms{0};
  bool crashed{false};
  double firstAlarmS{-1};
};

Flight fly(std::uint64_t seed, bool told, AttackKind attack = AttackKind::None) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = attack == AttackKind::None ? 60 : 12;
  if (attack != AttackKind::None) cfg.attacks[0] = AttackConfig::paper(attack, 8.0);
  MarsParams<double, 4> p;
  p.resilient.airframe = told ? offsetImu() : x500<double>();
  mars::test::AlarmCounter fc(p);
  Mission m = attack == AttackKind::None ? Mission::randomWaypoints(cfg.start, 300 + seed, 12, 10.0, 4.0, true)
                                         : Mission::hover(cfg.start, 1.0);
  const TrialResult r = runTrial(offsetImu(), cfg, m, fc);
  return {fc.alarms, r.crashed, fc.firstAlarmS};
}

TEST(ImuPosition, TheSimulatedAccelerometerSensesTheLeverArm) {
  Airframe<double, 4> af = x500<double>();
  af.imuPosition = Vector3<double>(0.1, 0, 0);
  Plant<4> centre(x500<double>(), {}, 1), off(af, {}, 1);
  RigidBodyState<double> x;
  x.p = Vector3<double>(0, 0, -10);
  x.Omega = Vector3<double>(0, 0, 10);  // a yaw spin: equal rotors, no torque about z beyond drag
  const RotorSpeeds<double, 4> w = RotorSpeeds<double, 4>::Constant(af.hoverSpeed());
  centre.reset(x, w);
  off.reset(x, w);
  const Vector3<double> d = off.specificForce() - centre.specificForce();
  EXPECT_NEAR(d.x(), -10.0, 1e-9);  // centripetal: Omega x (Omega x r) = -100 * 0.1 along x
  EXPECT_NEAR(d.z(), 0.0, 1e-9);
}

// Random way-points with yaw steps, a healthy IMU 11 cm from the centre of mass: told where the
// IMU is, no alarm; not told, the lever arm is a residual the detector sees.
TEST(ImuPosition, DynamicFlightWithTheImuOffTheCentreRaisesNoAlarmWhenTheAirframeSaysWhere) {
  int alarmsNotTold = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const Flight told = fly(seed, true), notTold = fly(seed, false);
    std::printf("seed %d: told %d alarms (first %.2f s), not told %d alarms (first %.2f s)\n", int(seed), told.alarms,
                told.firstAlarmS, notTold.alarms, notTold.firstAlarmS);
    EXPECT_EQ(told.alarms, 0) << "seed " << seed;
    EXPECT_FALSE(told.crashed) << "seed " << seed;
    alarmsNotTold += notTold.alarms;
  }
  std::printf("not told: %d alarms in 3 minutes\n", alarmsNotTold);
  EXPECT_GT(alarmsNotTold, 3);  // the flights exercise the arm (measured: 51)
}

TEST(ImuPosition, TheAttacksAreStillAlarmedAtOnce) {
  for (const AttackKind kind : {AttackKind::AcousticDoS, AttackKind::AcousticSideSwing, AttackKind::AcousticSwitch,
                                AttackKind::EmiSaturation}) {
    const Flight f = fly(4, true, kind);
    std::printf("attack %d: first alarm %.3f s\n", int(kind), f.firstAlarmS);
    EXPECT_GE(f.firstAlarmS, 8.0) << int(kind);
    EXPECT_LT(f.firstAlarmS, 8.05) << int(kind);
    EXPECT_FALSE(f.crashed) << int(kind);
  }
}

}  // namespace
