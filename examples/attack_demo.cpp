// The attack-and-recovery demo: an x500 hovers, then flies a 10 m tracking mission, while each of
// the paper's four IMU attacks is injected. Undefended (PX4-like standard estimator) it crashes;
// with MARS it detects, brakes, restores hover and finishes the mission.
#include <cstdio>

#include <mars/sim.hpp>

namespace {
using namespace mars;
using namespace mars::sim;

/// MARS flight computer that also records when the alarm first rose.
class TimedMars : public MarsComputer<4> {
 public:
  using MarsComputer<4>::MarsComputer;
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    MarsComputer<4>::onTachometers(tUs, w);
    if (lastOutput().alarm && firstAlarmS < 0) firstAlarmS = double(tUs) * 1e-6;
  }
  double firstAlarmS{-1};
};
}  // namespace

int main() {
  const auto af = x500<double>();
  MarsParams<double, 4> mp;
  mp.resilient.airframe = af;
  const AttackKind attacks[] = {AttackKind::AcousticDoS, AttackKind::AcousticSideSwing, AttackKind::AcousticSwitch,
                                AttackKind::EmiSaturation};
  std::printf("Hover at 10 m, attack on accelerometer and gyroscope (all axes) from t = 10 s for 20 s\n");
  std::printf("%-15s | %-28s | %-40s\n", "attack", "undefended (standard EKF)", "MARS");
  bool marsHeld = true;  // exit status 1 when MARS crashes, misses the mission or stays off the IMU
  for (AttackKind k : attacks) {
    TrialConfig cfg;
    cfg.durationS = 35;
    cfg.attacks[0] = AttackConfig::paper(k, 10.0, 20.0);
    Mission m1 = Mission::hover(cfg.start, 1.0), m2 = Mission::hover(cfg.start, 1.0);
    StandardComputer<4> standard;
    TimedMars mars(mp);
    const TrialResult a = runTrial(af, cfg, m1, standard);
    const TrialResult b = runTrial(af, cfg, m2, mars);
    char left[64], right[96];
    std::snprintf(left, sizeof left, a.crashed ? "crashed after %.2f s" : "survived (%.0f s)", a.survivalS);
    const bool backToImu = mars.lastOutput().policy.mode == RecoveryMode::Nominal;
    marsHeld = marsHeld && !b.crashed && backToImu;
    std::snprintf(right, sizeof right, "%s, detected in %.3f s, back to IMU: %s", b.crashed ? "CRASHED" : "survived",
                  mars.firstAlarmS - 10.0, backToImu ? "yes" : "no");
    std::printf("%-15s | %-28s | %-40s\n", toString(k), left, right);
  }
  std::printf("\n10 m tracking along north at 1 m/s, attack from t = 6 s (mid-leg) until the end\n");
  std::printf("%-15s | %-28s | %-40s\n", "attack", "undefended (standard EKF)", "MARS: brake, restore, resume");
  TrialConfig clean;
  clean.durationS = 40;
  {
    Mission m = Mission::trackingX(clean.start);
    TimedMars mars(mp);
    const TrialResult r = runTrial(af, clean, m, mars);
    marsHeld = marsHeld && r.missionComplete;
    std::printf("%-15s | %-28s | completed in %.2f s, lateral RMSE %.3f m\n", "none", "-", r.completionTimeS,
                r.lateralRmse);
  }
  for (AttackKind k : attacks) {
    TrialConfig cfg = clean;
    cfg.attacks[0] = AttackConfig::paper(k, 6.0);
    Mission m1 = Mission::trackingX(cfg.start), m2 = Mission::trackingX(cfg.start);
    StandardComputer<4> standard;
    TimedMars mars(mp);
    const TrialResult a = runTrial(af, cfg, m1, standard);
    const TrialResult b = runTrial(af, cfg, m2, mars);
    char left[64], right[96];
    std::snprintf(left, sizeof left, a.crashed ? "crashed after %.2f s" : "completed", a.survivalS);
    marsHeld = marsHeld && b.missionComplete;
    if (b.missionComplete)
      std::snprintf(right, sizeof right, "completed in %.2f s, lateral RMSE %.3f m", b.completionTimeS, b.lateralRmse);
    else
      std::snprintf(right, sizeof right, "%s", b.crashed ? "CRASHED" : "did not complete");
    std::printf("%-15s | %-28s | %-40s\n", toString(k), left, right);
  }
  return marsHeld ? 0 : 1;
}
