// Closed-loop acceptance of the simulator: hover and tracking without attack, the paper's premise
// (the undefended standard estimator crashes under each main attack), determinism.
#include <gtest/gtest.h>

#include <mars/sim.hpp>

namespace {
using namespace mars;
using namespace mars::sim;

TrialResult hover(FlightComputer<4>& fc, const TrialConfig& cfg, CsvLog<4>* log = nullptr) {
  Mission m = Mission::hover(cfg.start, 1.0);
  return runTrial(x500<double>(), cfg, m, fc, log);
}

TEST(ClosedLoop, HoverHoldsPositionWithTruthAndWithStandardEstimator) {
  TrialConfig cfg;
  cfg.durationS = 30;
  TruthComputer<4> truth;
  StandardComputer<4> standard;
  const TrialResult a = hover(truth, cfg), b = hover(standard, cfg);
  std::printf("hover RMS: truth %.3f m, standard %.3f m\n", a.positionRmse, b.positionRmse);
  EXPECT_FALSE(a.crashed);
  EXPECT_FALSE(b.crashed);
  EXPECT_LT(a.positionRmse, 0.1);
  EXPECT_LT(b.positionRmse, 0.1);
}

TEST(ClosedLoop, TrackingMissionCompletes) {
  TrialConfig cfg;
  cfg.durationS = 40;
  for (int which = 0; which < 2; ++which) {
    TruthComputer<4> truth;
    StandardComputer<4> standard;
    FlightComputer<4>& fc = which ? static_cast<FlightComputer<4>&>(standard) : truth;
    Mission m = Mission::trackingX(cfg.start);
    const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
    std::printf("tracking (%s): complete %d at %.2f s, lateral RMSE %.3f m\n", which ? "standard" : "truth",
                r.missionComplete, r.completionTimeS, r.lateralRmse);
    EXPECT_TRUE(r.missionComplete);
    EXPECT_LT(r.lateralRmse, 0.1);
  }
}

TEST(ClosedLoop, ResilientEstimatorAloneFliesTheVehicle) {
  TrialConfig cfg;
  cfg.durationS = 30;
  RseParams<double, 4> p;
  p.airframe = x500<double>();
  ResilientComputer<4> rse(p);
  const TrialResult r = hover(rse, cfg);
  std::printf("hover on the RSE (200 Hz rate loop): RMS %.3f m\n", r.positionRmse);
  EXPECT_FALSE(r.crashed);
  EXPECT_LT(r.positionRmse, 0.2);
}

TEST(ClosedLoop, PaperPremiseEachAttackCrashesTheUndefendedVehicle) {
  for (AttackKind k : {AttackKind::AcousticDoS, AttackKind::AcousticSideSwing, AttackKind::AcousticSwitch,
                       AttackKind::EmiSaturation}) {
    TrialConfig cfg;
    cfg.durationS = 20;
    cfg.attacks[0] = AttackConfig::paper(k, 5.0);
    StandardComputer<4> standard;
    const TrialResult r = hover(standard, cfg);
    std::printf("%-15s standard estimator, no defence: crashed %d (%s) after %.2f s\n", toString(k), r.crashed,
                toString(r.cause), r.survivalS);
    EXPECT_TRUE(r.crashed) << toString(k);
    EXPECT_LT(r.survivalS, 6.0) << toString(k);
  }
}

TEST(ClosedLoop, SameSeedGivesABitIdenticalLog) {
  TrialConfig cfg;
  cfg.durationS = 8;
  cfg.seed = 77;
  cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, 4.0);
  cfg.wind.windAt6m = 3;
  CsvLog<4> a, b, c;
  StandardComputer<4> s1, s2, s3;
  hover(s1, cfg, &a);
  hover(s2, cfg, &b);
  cfg.seed = 78;
  hover(s3, cfg, &c);
  EXPECT_GT(a.rows(), 1000);
  EXPECT_EQ(a.text(), b.text());
  EXPECT_NE(a.text(), c.text());
  // the header documents every column; every row has as many fields
  const std::string& t = a.text();
  const std::size_t eol = t.find('\n');
  const auto fields = [](const std::string& line) { return std::count(line.begin(), line.end(), ',') + 1; };
  const std::string header = t.substr(0, eol);
  const std::string first = t.substr(eol + 1, t.find('\n', eol + 1) - eol - 1);
  EXPECT_EQ(fields(header), fields(first));
  EXPECT_EQ(header.rfind("t_s,true_px", 0), 0u);
}
}  // namespace
