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
  RecoveryEvents events;  // expected events this step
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
      {0.00, false, 3.0, 0.3, M::Nominal, RecoveryEvents{}},
      {1.00, true, 3.0, 0.3, M::Braking, RecoveryEvent::AlarmRaised},
      {1.50, true, 1.0, 0.2, M::Braking, RecoveryEvents{}},
      {2.00, true, 0.4, 0.2, M::NearHoverRestore, RecoveryEvent::BrakingDone},
      {2.50, true, 0.2, 0.05, M::NearHoverRestore, RecoveryEvents{}},  // near hover from here
      {3.40, true, 0.2, 0.05, M::NearHoverRestore, RecoveryEvents{}},
      {3.50, true, 0.2, 0.05, M::RecoveredFlight, RecoveryEvent::HoverRestored},  // 1 s dwell
      {10.0, true, 2.0, 0.3, M::RecoveredFlight, RecoveryEvents{}},               // mission resumed: speed is fine now
      {20.0, false, 1.0, 0.1, M::RecoveredFlight, RecoveryEvent::AlarmCleared},
      {21.9, false, 1.0, 0.1, M::RecoveredFlight, RecoveryEvents{}},
      {22.0, false, 1.0, 0.1, M::Nominal, RecoveryEvent::BackToNominal},  // clear for 2 s
  });
}

TEST(RecoveryPolicy, DwellRestartsWhenNearHoverIsLost) {
  runTable({
      {0.0, true, 0.2, 0.0, M::Braking, RecoveryEvent::AlarmRaised},
      {0.1, true, 0.2, 0.0, M::NearHoverRestore, RecoveryEvent::BrakingDone},
      {0.2, true, 0.2, 0.0, M::NearHoverRestore, RecoveryEvents{}},
      {0.9, true, 0.2, 0.4, M::NearHoverRestore, RecoveryEvents{}},  // tilt beyond hoverTilt: dwell restarts
      {1.0, true, 0.2, 0.0, M::NearHoverRestore, RecoveryEvents{}},
      {1.9, true, 0.2, 0.0, M::NearHoverRestore, RecoveryEvents{}},
      {2.0, true, 0.2, 0.0, M::RecoveredFlight, RecoveryEvent::HoverRestored},
  });
}

// Steady wind: the trim tilt (0.2 rad here) is far from level, and near hover is still judged
// by velocity and body rate converging: restored after the 1 s dwell.
TEST(RecoveryPolicy, WindTrimTiltStillRestores) {
  runTable({
      {0.0, true, 0.2, 0.2, M::Braking, RecoveryEvent::AlarmRaised},
      {0.1, true, 0.2, 0.2, M::NearHoverRestore, RecoveryEvent::BrakingDone},
      {0.2, true, 0.1, 0.2, M::NearHoverRestore, RecoveryEvents{}},
      {1.2, true, 0.1, 0.2, M::RecoveredFlight, RecoveryEvent::HoverRestored},
  });
}

// Gusts keep the speed above brakeSpeed: braking ends after maxBrakeS (5 s) all the same.
TEST(RecoveryPolicy, BrakingEndsAfterMaxBrakeS) {
  runTable({
      {0.0, true, 1.0, 0.1, M::Braking, RecoveryEvent::AlarmRaised},
      {4.9, true, 1.0, 0.1, M::Braking, RecoveryEvents{}},
      {5.0, true, 1.0, 0.1, M::NearHoverRestore, RecoveryEvent::BrakingDone | RecoveryEvent::BrakeTimeout},
  });
}

// The speed never settles under hoverSpeed: the restore stage ends after maxRestoreS (8 s).
TEST(RecoveryPolicy, RestoreEndsAfterMaxRestoreS) {
  runTable({
      {0.0, true, 0.4, 0.1, M::Braking, RecoveryEvent::AlarmRaised},
      {0.1, true, 0.4, 0.1, M::NearHoverRestore, RecoveryEvent::BrakingDone},
      {8.0, true, 0.4, 0.1, M::NearHoverRestore, RecoveryEvents{}},
      {8.1, true, 0.4, 0.1, M::RecoveredFlight, RecoveryEvent::HoverRestored | RecoveryEvent::RestoreTimeout},
  });
}

TEST(RecoveryPolicy, AlarmDuringBrakingKeepsBraking) {
  runTable({
      {0.0, true, 4.0, 0.3, M::Braking, RecoveryEvent::AlarmRaised},
      {0.1, false, 3.0, 0.3, M::Braking, RecoveryEvent::AlarmCleared},  // clearing does not abort the recovery
      {0.2, true, 2.0, 0.3, M::Braking, RecoveryEvent::AlarmReasserted},
      {0.3, true, 1.0, 0.3, M::Braking, RecoveryEvents{}},
      {0.4, true, 0.3, 0.1, M::NearHoverRestore, RecoveryEvent::BrakingDone},
  });
}

TEST(RecoveryPolicy, FlappingAlarmStaysResilient) {
  std::vector<Step> t = {
      {0.0, true, 0.1, 0.0, M::Braking, RecoveryEvent::AlarmRaised},
      {0.1, true, 0.1, 0.0, M::NearHoverRestore, RecoveryEvent::BrakingDone},
      {0.2, true, 0.1, 0.0, M::NearHoverRestore, RecoveryEvents{}},
      {1.2, true, 0.1, 0.0, M::RecoveredFlight, RecoveryEvent::HoverRestored},
  };
  // the alarm toggles every 0.5 s for 10 s: never clear for 2 s, so never back to Nominal
  bool a = true;
  for (double s = 1.5; s < 11.5; s += 0.5) {
    a = !a;
    t.push_back({s, a, 1.0, 0.1, M::RecoveredFlight, a ? RecoveryEvent::AlarmReasserted : RecoveryEvent::AlarmCleared});
  }
  t.push_back({11.5, false, 1.0, 0.1, M::RecoveredFlight, RecoveryEvent::AlarmCleared});
  t.push_back({13.4, false, 1.0, 0.1, M::RecoveredFlight, RecoveryEvents{}});
  t.push_back({13.5, false, 1.0, 0.1, M::Nominal, RecoveryEvent::BackToNominal});
  t.push_back({14.0, true, 1.0, 0.1, M::Braking, RecoveryEvent::AlarmRaised});  // a new attack starts over
  runTable(t);
}
}  // namespace
