// Every shipped point detector plugged into Mars: each gets the statistic it is built for
// (issue 22: the chi-square detector was fed the RMS score and never alarmed), detects a weak
// attack and stays quiet in clean, windy, dynamic flight.
#include <gtest/gtest.h>

#include <mars/detection.hpp>
#include <mars/sim.hpp>

namespace {
using namespace mars;
using namespace mars::sim;

template <typename Point> struct Run {
  TrialResult result;
  double firstAlarmS{-1};
};

template <typename Point> class AlarmRecorder : public MarsComputer<4, Point> {
 public:
  AlarmRecorder(const MarsParams<double, 4>& p, double* firstAlarmS) : MarsComputer<4, Point>(p), first_(firstAlarmS) {}
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    MarsComputer<4, Point>::onTachometers(tUs, w);
    if (this->lastOutput().alarm && *first_ < 0) *first_ = double(tUs) * 1e-6;
  }

 private:
  double* first_;
};

template <typename Point> Run<Point> fly(const TrialConfig& cfg, Mission m) {
  MarsParams<double, 4> p;
  p.resilient.airframe = x500<double>();
  Run<Point> run;
  AlarmRecorder<Point> fc(p, &run.firstAlarmS);
  run.result = runTrial(x500<double>(), cfg, m, fc);
  return run;
}

/// A user's own point detector: a plain score threshold with a hold-off (mars/concepts.hpp).
struct ScoreThreshold {
  static constexpr DetectorInput kInput = DetectorInput::Score;
  bool update(double score) {
    last = score;
    return !(score <= 4.5);
  }
  double statistic() const { return last; }
  void reset() { last = 0; }
  double last{0};
};

// The contracts, at compile time: Mars accepts the score and chi-square detectors and a user's
// own; the two-sided CUSUM needs a signed residual, which the IMU residual does not have.
static_assert(isImuResidualDetector<Cusum<double>, double>);
static_assert(isImuResidualDetector<ChiSquareDetector<float>, float>);
static_assert(isImuResidualDetector<ScoreThreshold, double>);
static_assert(isPointDetector<TwoSidedCusum<double>, double> && !isImuResidualDetector<TwoSidedCusum<double>, double>);
struct NoInputKind {
  bool update(double) { return false; }
  double statistic() const { return 0; }
  void reset() {}
};
static_assert(!isPointDetector<NoInputKind, double>);  // must say what it consumes
struct WrongArity {
  static constexpr DetectorInput kInput = DetectorInput::ChiSquare;
  bool update(double) { return false; }  // a chi-square detector needs (chiSquare, dof)
  double statistic() const { return 0; }
  void reset() {}
};
static_assert(!isPointDetector<WrongArity, double>);

template <typename Point> class PointDetectorsInMars : public ::testing::Test {};
using Shipped = ::testing::Types<Cusum<double>, ChiSquareDetector<double>, ScoreThreshold>;
TYPED_TEST_SUITE(PointDetectorsInMars, Shipped);

TYPED_TEST(PointDetectorsInMars, DetectAWeakAcousticAttackInHover) {
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    TrialConfig cfg;
    cfg.seed = seed;
    cfg.durationS = 14;
    AttackConfig a = AttackConfig::paper(AttackKind::AcousticDoS, 8.0);
    a.modulation = Modulation::Step;
    a.k = 0.03;  // 3% of the paper's amplitude
    cfg.attacks[0] = a;
    const Run<TypeParam> r = fly<TypeParam>(cfg, Mission::hover(cfg.start, 1.0));
    std::printf("seed %d: first alarm %.3f s\n", int(seed), r.firstAlarmS);
    EXPECT_GE(r.firstAlarmS, 8.0) << "seed " << seed;  // nothing before the attack
    EXPECT_LT(r.firstAlarmS, 8.5) << "seed " << seed;
    EXPECT_FALSE(r.result.crashed) << "seed " << seed;
  }
}

TYPED_TEST(PointDetectorsInMars, StayQuietInCleanWindyDynamicFlight) {
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    TrialConfig cfg;
    cfg.seed = seed;
    cfg.durationS = 60;
    cfg.wind.mean = Vector3<double>(3.0, 1.0, 0.0);
    cfg.wind.windAt6m = 3.0;  // Dryden turbulence
    const Run<TypeParam> r = fly<TypeParam>(cfg, Mission::randomWaypoints(cfg.start, 100 + seed));
    std::printf("seed %d: first alarm %.3f s\n", int(seed), r.firstAlarmS);
    EXPECT_LT(r.firstAlarmS, 0.0) << "seed " << seed << ": false alarm at " << r.firstAlarmS << " s";
    EXPECT_FALSE(r.result.crashed) << "seed " << seed;
  }
}

}  // namespace
