// Lagged tachometers (sim::SensorProfile::tachLagS). ESC telemetry is filtered: on the two shared
// real 5-inch flights the rotor speeds lag the motion by 10-15 ms (the best alignment of the
// rotor model's torque with the gyro's rate of change). RseParams::tachometerDelayS
// extrapolates the readings by their filtered rate. Measured on the simulated x500 (random
// waypoints, yaw steps, 60 s): with motor commands the tachometer monitor compared the lagged
// readings with its motor model itself; in manoeuvres they fell outside its gate, the model
// speeds were substituted and extrapolated once more, and the residual tripped: 1-3 false
// alarms a minute at a 15 ms lag (0-1 at 8 ms, 3 at 30 ms). The monitor now compares them with
// its model through the same lag (TachometerMonitorParams::readingLagS).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>

#include <mars/mars.hpp>
#include <mars/sim.hpp>

#include "../support/alarm_counter.hpp"

namespace {
using namespace mars;
using namespace mars::sim;

constexpr double kTachLagS = 0.015;

TEST(TachometerLag, TheSensorIsAFirstOrderLag) {
  SensorProfile p;
  p.tachNoise = 0;
  p.tachLagS = kTachLagS;
  Tachometers<4> tach(p, 1);
  RotorSpeeds<double, 4> w = RotorSpeeds<double, 4>::Constant(500.0);
  EXPECT_DOUBLE_EQ(tach.sample(w)(0), 500.0);  // the first sample is taken as settled
  w.setConstant(600.0);
  const int n = int(std::lround(kTachLagS * p.tachHz));  // about one time constant of samples
  RotorSpeeds<double, 4> m;
  for (int k = 0; k < n; ++k) m = tach.sample(w);
  EXPECT_NEAR(m(0), 500.0 + 100.0 * (1.0 - std::exp(-n / (p.tachHz * kTachLagS))), 1e-9);
  for (int k = 0; k < 20 * n; ++k) m = tach.sample(w);
  EXPECT_NEAR(m(3), 600.0, 1e-6);
}

MarsParams<double, 4> lagParams(double lagS) {
  MarsParams<double, 4> p;
  p.resilient.airframe = x500<double>();
  p.resilient.tachometerDelayS = lagS;  // what mars-identify --rotor-delay records
  return p;
}

TEST(TachometerLag, DynamicFlightWithLaggedTachometersAndCommandsRaisesNoAlarm) {
  for (const double lag : {0.008, 0.015, 0.03})
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      TrialConfig cfg;
      cfg.seed = seed;
      cfg.durationS = 60;
      cfg.sensors.tachLagS = lag;
      mars::test::AlarmCounter fc(lagParams(lag));
      Mission m = Mission::randomWaypoints(cfg.start, 200 + seed, 12, 10.0, 4.0, true);
      const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
      std::printf("lag %.3f s, seed %d: %d alarms, first %.3f s\n", lag, int(seed), fc.alarms, fc.firstAlarmS);
      EXPECT_EQ(fc.alarms, 0) << "lag " << lag << " s, seed " << seed << ": first at " << fc.firstAlarmS << " s";
      EXPECT_FALSE(r.crashed) << "lag " << lag << " s, seed " << seed;
    }
}

TEST(TachometerLag, TheAttacksAreStillAlarmedAtOnce) {
  for (const AttackKind kind : {AttackKind::AcousticDoS, AttackKind::AcousticSideSwing, AttackKind::AcousticSwitch,
                                AttackKind::EmiSaturation}) {
    TrialConfig cfg;
    cfg.seed = 4;
    cfg.durationS = 12;
    cfg.sensors.tachLagS = kTachLagS;
    cfg.attacks[0] = AttackConfig::paper(kind, 8.0);
    mars::test::AlarmCounter fc(lagParams(kTachLagS));
    Mission m = Mission::hover(cfg.start, 1.0);
    const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
    std::printf("attack %d: first alarm %.3f s\n", int(kind), fc.firstAlarmS);
    EXPECT_GE(fc.firstAlarmS, 8.0) << int(kind);
    EXPECT_LT(fc.firstAlarmS, 8.05) << int(kind);
    EXPECT_FALSE(r.crashed) << int(kind);
  }
}

}  // namespace
