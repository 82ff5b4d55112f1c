// Acceptance of the composed MARS pipeline in the closed-loop simulator.
#include <gtest/gtest.h>

#include <mars/sim.hpp>

namespace {
using namespace mars;
using namespace mars::sim;

MarsParams<double, 4> x500Mars() {
  MarsParams<double, 4> p;
  p.resilient.airframe = x500<double>();
  return p;
}

/// Flies a trial with MARS and records the first alarm time and every mode visited.
struct MarsRun {
  TrialResult result;
  double firstAlarmS{-1};
  bool visited[4]{};
  bool falseAlarm{false};
  int handBacks{0}, failedHandBacks{0};  // restarts of the standard estimator from the resilient one
};

class RecordingMars : public MarsComputer<4> {
 public:
  explicit RecordingMars(MarsRun* out) : MarsComputer<4>(x500Mars()), out_(out) {}
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    MarsComputer<4>::onTachometers(tUs, w);
    const MarsOutput<double>& o = lastOutput();
    out_->visited[int(o.policy.mode)] = true;
    if (o.alarm && out_->firstAlarmS < 0) out_->firstAlarmS = double(tUs) * 1e-6;
    out_->handBacks += o.handBack;
    out_->failedHandBacks += o.handBack && o.handBackStatus != Status::Ok;
  }

 private:
  MarsRun* out_;
};

MarsRun fly(const TrialConfig& cfg, Mission m) {
  MarsRun run;
  RecordingMars fc(&run);
  run.result = runTrial(x500<double>(), cfg, m, fc);
  return run;
}

constexpr AttackKind kMain[] = {AttackKind::AcousticDoS, AttackKind::AcousticSideSwing, AttackKind::AcousticSwitch,
                                AttackKind::EmiSaturation};

TEST(MarsClosedLoop, HoverSurvivesEachAttackInTenOfTenTrials) {
  for (AttackKind k : kMain) {
    double delaySum = 0;
    int survived = 0;
    for (int seed = 1; seed <= 10; ++seed) {
      TrialConfig cfg;
      cfg.seed = std::uint64_t(seed);
      cfg.durationS = 30;
      cfg.attacks[0] = AttackConfig::paper(k, 8.0, 20.0);
      const MarsRun r = fly(cfg, Mission::hover(cfg.start, 1.0));
      survived += !r.result.crashed;
      ASSERT_GE(r.firstAlarmS, 8.0) << toString(k) << " seed " << seed;  // no alarm before the attack
      delaySum += r.firstAlarmS - 8.0;
    }
    std::printf("%-15s survived %d/10, mean detection delay %.3f s\n", toString(k), survived, delaySum / 10);
    EXPECT_EQ(survived, 10) << toString(k);
    EXPECT_LT(delaySum / 10, 0.05) << toString(k);
  }
}

TEST(MarsClosedLoop, NoFalseAlarmInTenAttackFreeHovers) {
  for (int seed = 101; seed <= 110; ++seed) {
    TrialConfig cfg;
    cfg.seed = std::uint64_t(seed);
    cfg.durationS = 60;
    const MarsRun r = fly(cfg, Mission::hover(cfg.start, 1.0));
    EXPECT_LT(r.firstAlarmS, 0) << "seed " << seed << " alarm at " << r.firstAlarmS;
    EXPECT_FALSE(r.result.crashed);
  }
}

TEST(MarsClosedLoop, TrackingUnderEachAttackBrakesRestoresAndCompletes) {
  for (AttackKind k : kMain) {
    TrialConfig cfg;
    cfg.durationS = 45;
    cfg.attacks[0] = AttackConfig::paper(k, 6.0);  // mid-leg, and never stops
    const MarsRun r = fly(cfg, Mission::trackingX(cfg.start));
    std::printf("%-15s tracking: complete %d at %.2f s, lateral RMSE %.3f m\n", toString(k), r.result.missionComplete,
                r.result.completionTimeS, r.result.lateralRmse);
    EXPECT_TRUE(r.visited[int(RecoveryMode::Braking)]) << toString(k);
    EXPECT_TRUE(r.visited[int(RecoveryMode::NearHoverRestore)]) << toString(k);
    EXPECT_TRUE(r.visited[int(RecoveryMode::RecoveredFlight)]) << toString(k);
    EXPECT_TRUE(r.result.missionComplete) << toString(k);
    EXPECT_FALSE(r.result.crashed) << toString(k);
  }
}

TEST(MarsClosedLoop, ReturnsToNominalAfterTheAttack) {
  TrialConfig cfg;
  cfg.durationS = 30;
  cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, 5.0, 5.0);
  MarsRun run;
  RecordingMars fc(&run);
  Mission m = Mission::hover(cfg.start, 1.0);
  runTrial(x500<double>(), cfg, m, fc);
  EXPECT_EQ(fc.lastOutput().policy.mode, RecoveryMode::Nominal);
  EXPECT_FALSE(fc.lastOutput().alarm);
  EXPECT_TRUE(run.visited[int(RecoveryMode::RecoveredFlight)]);
  EXPECT_GE(run.handBacks, 1);  // the standard estimator restarted from the resilient estimate, and said so
  EXPECT_EQ(run.failedHandBacks, 0);
}

TEST(Baselines, LpfAndCafFlyStablyWithoutAttack) {
  TrialConfig cfg;
  cfg.durationS = 30;
  LpfComputer<4> lpf;
  CafComputer<4> caf(x500Mars(), /*alwaysEngaged=*/true);
  for (FlightComputer<4>* fc : {static_cast<FlightComputer<4>*>(&lpf), static_cast<FlightComputer<4>*>(&caf)}) {
    Mission m = Mission::hover(cfg.start, 1.0);
    const TrialResult r = runTrial(x500<double>(), cfg, m, *fc);
    std::printf("baseline hover without attack: RMSE %.3f m, rotor fluctuation %.1f rad/s\n", r.positionRmse,
                r.rotorFluctuationRms);
    EXPECT_FALSE(r.crashed);
    EXPECT_LT(r.positionRmse, 0.2);
  }
}

TEST(Baselines, LowPass2pHasUnityDcGainAndAttenuatesTheAttackBand) {
  LowPass2p f(250.0, 30.0);
  Vector3<double> y;
  for (int i = 0; i < 500; ++i) y = f.apply(Vector3<double>(1, 2, 3));
  EXPECT_NEAR(y.x(), 1.0, 1e-9);
  LowPass2p g(250.0, 30.0);
  double peak = 0;
  for (int i = 0; i < 1000; ++i) {
    y = g.apply(Vector3<double>::Constant(std::sin(2 * kPi * 100.0 * i / 250.0)));
    if (i > 100) peak = std::max(peak, std::abs(y.x()));
  }
  EXPECT_LT(peak, 0.15);  // about -18 dB at 100 Hz
}
}  // namespace
