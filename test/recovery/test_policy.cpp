// Table-driven tests of the recovery state machine: every transition, an alarm during braking,
// and a flapping alarm.
#include <gtest/gtest.h>

#include <vector>

#include <mars/recovery.hpp>

namespace {
using namespace mars;

struct Step {
  double t;  // s
  bool alarm;
  double speed;  // m/s (along x)
  double tilt;   // rad (roll)
  RecoveryMode expect;
  std::uint8_t events;  // expected event bits this step
};

PolicyOutput run(RecoveryPolicy<double>& p, const Step& s) {
  Estimate<double> e;
  e.v = Vector3<double>(s.speed, 0, 0);
  e.q = quatFromEuler(s.tilt, 0.0, 0.0);
  return p.update(std::int64_t(s.t * 1e6), s.alarm, e);
}

void runTable(const std::vector<Step>& table) {
  RecoveryPolicy<double>
      p;  // brake 0.5 m/s (5 s at most), hover 0.3 m/s, 0.3 rad/s and 0.35 rad for 1 s (8 s at most), clear hold 2 s
  for (const Step& s : table) {
    const PolicyOutput o = run(p, s);
    EXPECT_EQ(o.mode, s.expect) << "t=" << s.t;
    EXPECT_EQ(o.events, s.events) << "t=" << s.t;
    EXPECT_EQ(o.source, s.expect == RecoveryMode::Nominal ? EstimateSource::Standard : EstimateSource::Resilient);
    const MissionOverride m = s.expect == RecoveryMode::Braking            ? MissionOverride::Brake
                              : s.expect == RecoveryMode::NearHoverRestore ? MissionOverride::Hold
                                                                           : MissionOverride::None;
    EXPECT_EQ(o.mission, m) << "t=" << s.t;
    EXPECT_EQ(o.rateLoopHz, s.expect == RecoveryMode::Nominal ? 250 : 200);
  }
}

using M = RecoveryMode;

TEST(RecoveryPolicy, FullSequence) {
  runTable({
      {0.00, false, 3.0, 0.3, M::Nominal, kEventNone},
      {1.00, true, 3.0, 0.3, M::Braking, kEventAlarmRaised},
      {1.50, true, 1.0, 0.2, M::Braking, kEventNone},
      {2.00, true, 0.4, 0.2, M::NearHoverRestore, kEventBrakingDone},
      {2.50, true, 0.2, 0.05, M::NearHoverRestore, kEventNone},  // near hover from here
      {3.40, true, 0.2, 0.05, M::NearHoverRestore, kEventNone},
      {3.50, true, 0.2, 0.05, M::RecoveredFlight, kEventHoverRestored},  // 1 s dwell
      {10.0, true, 2.0, 0.3, M::RecoveredFlight, kEventNone},            // mission resumed: speed is fine now
      {20.0, false, 1.0, 0.1, M::RecoveredFlight, kEventAlarmCleared},
      {21.9, false, 1.0, 0.1, M::RecoveredFlight, kEventNone},
      {22.0, false, 1.0, 0.1, M::Nominal, kEventBackToNominal},  // clear for 2 s
  });
}

TEST(RecoveryPolicy, DwellRestartsWhenNearHoverIsLost) {
  runTable({
      {0.0, true, 0.2, 0.0, M::Braking, kEventAlarmRaised},
      {0.1, true, 0.2, 0.0, M::NearHoverRestore, kEventBrakingDone},
      {0.2, true, 0.2, 0.0, M::NearHoverRestore, kEventNone},
      {0.9, true, 0.2, 0.4, M::NearHoverRestore, kEventNone},  // tilt beyond hoverTilt: dwell restarts
      {1.0, true, 0.2, 0.0, M::NearHoverRestore, kEventNone},
      {1.9, true, 0.2, 0.0, M::NearHoverRestore, kEventNone},
      {2.0, true, 0.2, 0.0, M::RecoveredFlight, kEventHoverRestored},
  });
}

// Steady wind: the trim tilt (0.2 rad here) is far from level, and near hover is still judged
// by velocity and body rate converging: restored after the 1 s dwell.
TEST(RecoveryPolicy, WindTrimTiltStillRestores) {
  runTable({
      {0.0, true, 0.2, 0.2, M::Braking, kEventAlarmRaised},
      {0.1, true, 0.2, 0.2, M::NearHoverRestore, kEventBrakingDone},
      {0.2, true, 0.1, 0.2, M::NearHoverRestore, kEventNone},
      {1.2, true, 0.1, 0.2, M::RecoveredFlight, kEventHoverRestored},
  });
}

// Gusts keep the speed above brakeSpeed: braking ends after maxBrakeS (5 s) all the same.
TEST(RecoveryPolicy, BrakingEndsAfterMaxBrakeS) {
  runTable({
      {0.0, true, 1.0, 0.1, M::Braking, kEventAlarmRaised},
      {4.9, true, 1.0, 0.1, M::Braking, kEventNone},
      {5.0, true, 1.0, 0.1, M::NearHoverRestore, std::uint8_t(kEventBrakingDone | kEventBrakeTimeout)},
  });
}

// The speed never settles under hoverSpeed: the restore stage ends after maxRestoreS (8 s).
TEST(RecoveryPolicy, RestoreEndsAfterMaxRestoreS) {
  runTable({
      {0.0, true, 0.4, 0.1, M::Braking, kEventAlarmRaised},
      {0.1, true, 0.4, 0.1, M::NearHoverRestore, kEventBrakingDone},
      {8.0, true, 0.4, 0.1, M::NearHoverRestore, kEventNone},
      {8.1, true, 0.4, 0.1, M::RecoveredFlight, std::uint8_t(kEventHoverRestored | kEventRestoreTimeout)},
  });
}

TEST(RecoveryPolicy, AlarmDuringBrakingKeepsBraking) {
  runTable({
      {0.0, true, 4.0, 0.3, M::Braking, kEventAlarmRaised},
      {0.1, false, 3.0, 0.3, M::Braking, kEventAlarmCleared},  // clearing does not abort the recovery
      {0.2, true, 2.0, 0.3, M::Braking, kEventAlarmReasserted},
      {0.3, true, 1.0, 0.3, M::Braking, kEventNone},
      {0.4, true, 0.3, 0.1, M::NearHoverRestore, kEventBrakingDone},
  });
}

TEST(RecoveryPolicy, FlappingAlarmStaysResilient) {
  std::vector<Step> t = {
      {0.0, true, 0.1, 0.0, M::Braking, kEventAlarmRaised},
      {0.1, true, 0.1, 0.0, M::NearHoverRestore, kEventBrakingDone},
      {0.2, true, 0.1, 0.0, M::NearHoverRestore, kEventNone},
      {1.2, true, 0.1, 0.0, M::RecoveredFlight, kEventHoverRestored},
  };
  // the alarm toggles every 0.5 s for 10 s: never clear for 2 s, so never back to Nominal
  bool a = true;
  for (double s = 1.5; s < 11.5; s += 0.5) {
    a = !a;
    t.push_back({s, a, 1.0, 0.1, M::RecoveredFlight, std::uint8_t(a ? kEventAlarmReasserted : kEventAlarmCleared)});
  }
  t.push_back({11.5, false, 1.0, 0.1, M::RecoveredFlight, kEventAlarmCleared});
  t.push_back({13.4, false, 1.0, 0.1, M::RecoveredFlight, kEventNone});
  t.push_back({13.5, false, 1.0, 0.1, M::Nominal, kEventBackToNominal});
  t.push_back({14.0, true, 1.0, 0.1, M::Braking, kEventAlarmRaised});  // a new attack starts over
  runTable(t);
}
}  // namespace
