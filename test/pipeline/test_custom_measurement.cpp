// The generic measurement entry (any model, its own clock, gate and staleness) on both
// estimators and on Mars; the model checkers of mars/testing against the shipped models and
// against models that are wrong on purpose; a Mars composed with the paper's 12-state filter.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include <mars/mars.hpp>
#include <mars/sim.hpp>
#include <mars/testing.hpp>

#include "../scalar_types.hpp"
#include "../support/random_states.hpp"

namespace custom_measurement_test {  // named: test_pipeline compiles as one unity translation unit
using namespace mars;

/// A barometer: altitude above the NED origin, h = -p_z (m); predict is a template over the state,
/// so one model serves both estimators.
template <typename Scalar> struct Altitude {
  static constexpr int Dim = 1;
  using Measurement = Eigen::Matrix<Scalar, 1, 1>;
  template <typename State> Measurement predict(const State& x, Eigen::Matrix<Scalar, 1, State::DoF>* H) const {
    if (H) {
      H->setZero();
      (*H)(0, State::kPos + 2) = Scalar(-1);
    }
    return Measurement(-x.p.z());
  }
  Measurement residual(const Measurement& z, const Measurement& zHat) const { return z - zHat; }
  bool finite(const Measurement& z) const { return z.allFinite(); }
};

template <typename S> Eigen::Matrix<S, 1, 1> one(double v) { return Eigen::Matrix<S, 1, 1>(S(v)); }

template <typename S> MarsParams<S, 4> x500Params() {
  MarsParams<S, 4> p;
  p.resilient.airframe = x500<S>();
  return p;
}

template <typename S> Estimate<S> hoverAt(std::int64_t tUs, double down) {
  Estimate<S> e;
  e.timeUs = tUs;
  e.p = Vector3<S>(S(0), S(0), S(down));
  e.valid = true;
  return e;
}

template <typename T> class CustomMeasurement : public ::testing::Test {};
TYPED_TEST_SUITE(CustomMeasurement, test::Scalars);

TYPED_TEST(CustomMeasurement, MarsFusesABarometerIntoBothEstimatorsAndReportsBoth) {
  using S = TypeParam;
  Mars<S, 4> mars(x500Params<S>());
  SensorChannels<S> baro;
  // refused before initialize, by both
  FusionStatus s = mars.onMeasurement(1000, Altitude<S>{}, one<S>(10), one<S>(0.01), baro);
  EXPECT_EQ(s.resilient, Status::NotInitialized);
  EXPECT_EQ(s.standard, Status::NotInitialized);
  ASSERT_EQ(mars.initialize(hoverAt<S>(1000, -10)), Status::Ok);
  // 0.5 m higher than the estimate, with a variance below the estimate's: both move up
  s = mars.onMeasurement(1000, Altitude<S>{}, one<S>(10.5), one<S>(0.0025), baro);
  EXPECT_EQ(s.resilient, Status::Ok);
  EXPECT_EQ(s.standard, Status::Ok);
  EXPECT_EQ(Status(s), Status::Ok);
  EXPECT_TRUE(s.bothAccepted());
  EXPECT_LT(mars.resilient().estimate().p.z(), S(-10.3));
  EXPECT_LT(mars.standard().estimate().p.z(), S(-10.3));
  EXPECT_GT(mars.resilient().estimate().p.z(), S(-10.5));
  // the channel clocks are the barometer's own: a GPS fix at the same stamp is still accepted
  EXPECT_EQ(Status(mars.onPositionVelocity(1000, Vector3<S>(0, 0, -10), Vector3<S>::Zero())), Status::Ok);
}

TYPED_TEST(CustomMeasurement, BadSamplesAreRefusedWithAStatusAndLeaveBothEstimatesUntouched) {
  using S = TypeParam;
  Mars<S, 4> mars(x500Params<S>());
  ASSERT_EQ(mars.initialize(hoverAt<S>(1000000, -10)), Status::Ok);
  SensorChannels<S> baro;
  ASSERT_TRUE(mars.onMeasurement(1000000, Altitude<S>{}, one<S>(10), one<S>(0.01), baro).bothAccepted());
  const Estimate<S> r0 = mars.resilient().estimate(), s0 = mars.standard().estimate();
  const auto P0 = mars.resilient().covariance();
  auto expectBoth = [&](FusionStatus f, Status want) {
    EXPECT_EQ(f.resilient, want);
    EXPECT_EQ(f.standard, want);
    EXPECT_EQ(mars.resilient().estimate().p, r0.p);
    EXPECT_EQ(mars.standard().estimate().p, s0.p);
    EXPECT_TRUE(mars.resilient().covariance() == P0);
  };
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  expectBoth(mars.onMeasurement(1000100, Altitude<S>{}, one<S>(nan), one<S>(0.01), baro), Status::NonFinite);
  expectBoth(mars.onMeasurement(1000100, Altitude<S>{}, one<S>(10), one<S>(inf), baro), Status::NonFinite);
  expectBoth(mars.onMeasurement(1000000, Altitude<S>{}, one<S>(10), one<S>(0.01), baro), Status::OutOfOrder);
  expectBoth(mars.onMeasurement(999999, Altitude<S>{}, one<S>(10), one<S>(0.01), baro), Status::OutOfOrder);
  expectBoth(mars.onMeasurement(-5, Altitude<S>{}, one<S>(10), one<S>(0.01), baro), Status::BadTimestamp);
  expectBoth(
      mars.onMeasurement(std::numeric_limits<std::int64_t>::max(), Altitude<S>{}, one<S>(10), one<S>(0.01), baro),
      Status::BadTimestamp);
  expectBoth(mars.onMeasurement(1000000 + 250001, Altitude<S>{}, one<S>(10), one<S>(0.01), baro), Status::BadTimestamp);
  // a non-positive variance cannot be factorised
  expectBoth(mars.onMeasurement(1000200, Altitude<S>{}, one<S>(10), one<S>(-1e6), baro), Status::Singular);
  // an invalid channel is refused, not used
  SensorChannels<S> broken;
  broken.resilient.maxAgeUs = broken.standard.maxAgeUs = -1;
  expectBoth(mars.onMeasurement(1000300, Altitude<S>{}, one<S>(10), one<S>(0.01), broken), Status::InvalidArgument);
  // the next good sample is fused
  EXPECT_TRUE(mars.onMeasurement(1000400, Altitude<S>{}, one<S>(10), one<S>(0.01), baro).bothAccepted());
}

TYPED_TEST(CustomMeasurement, StaleSamplesAreRefusedAndAReinitialisedEstimatorRestartsTheChannelClock) {
  using S = TypeParam;
  StandardEstimator<S> est;
  ImuNavState<S> x0;
  ASSERT_EQ(est.initialize(1000000, x0, est.covarianceFrom(InitSigmas<S>{})), Status::Ok);
  MeasurementChannel<S> ch;
  ch.maxAgeUs = 20000;
  const ImuSample<S> still{Vector3<S>::Zero(), Vector3<S>(S(0), S(0), -kGravity<S>)};
  for (int k = 1; k <= 25; ++k) ASSERT_TRUE(accepted(est.predict(1000000 + 4000 * k, still)));
  EXPECT_EQ(est.update(1000000 + 4000 * 25 - 20001, Altitude<S>{}, one<S>(0), one<S>(0.01), ch), Status::Stale);
  EXPECT_EQ(est.update(1000000 + 4000 * 25 - 20000, Altitude<S>{}, one<S>(0), one<S>(0.01), ch), Status::Ok);
  EXPECT_EQ(ch.lastUs, 1000000 + 4000 * 25 - 20000);
  // re-initialised earlier: the channel's clock belongs to the old run and is restarted
  ASSERT_EQ(est.initialize(500000, x0, est.covarianceFrom(InitSigmas<S>{})), Status::Ok);
  EXPECT_EQ(est.update(500000, Altitude<S>{}, one<S>(0), one<S>(0.01), ch), Status::Ok);
}

TYPED_TEST(CustomMeasurement, AGatedSensorRejectsOutliersAndIsNeverLockedOut) {
  using S = TypeParam;
  StandardEstimator<S> est;
  ImuNavState<S> x0;
  x0.p = Vector3<S>(S(0), S(0), S(-10));
  ASSERT_EQ(est.initialize(0, x0, est.covarianceFrom(InitSigmas<S>{})), Status::Ok);
  MeasurementChannel<S> ch;
  ch.gate = S(10.83);  // 1 dof, false rejection 1e-3
  ch.gateTimeoutUs = 500000;
  const ImuSample<S> still{Vector3<S>::Zero(), Vector3<S>(S(0), S(0), -kGravity<S>)};
  // one outlier: rejected, state untouched
  ASSERT_TRUE(accepted(est.predict(4000, still)));
  const S z0 = est.estimate().p.z();
  Innovation<S, 1> info;
  EXPECT_EQ(est.update(4000, Altitude<S>{}, one<S>(1000), one<S>(0.01), ch, &info), Status::Rejected);
  EXPECT_TRUE(info.gated);
  EXPECT_EQ(est.estimate().p.z(), z0);
  EXPECT_EQ(est.update(4001, Altitude<S>{}, one<S>(10), one<S>(0.01), ch), Status::Ok);
  // the altitude really is 3 m higher (the estimate is wrong): after the gate timeout the
  // sensor is fused past the gate (Ungated) until a sample falls within it again
  int ungated = 0, rejected = 0;
  Status last = Status::Ok;
  for (int k = 2; k <= 400; ++k) {
    const std::int64_t t = 4000 * k;
    ASSERT_TRUE(accepted(est.predict(t, still)));
    if (k % 5) continue;
    last = est.update(t, Altitude<S>{}, one<S>(13), one<S>(0.0001), ch);
    ungated += last == Status::Ungated;
    rejected += last == Status::Rejected;
  }
  EXPECT_GT(rejected, 0);
  EXPECT_GT(ungated, 0);
  EXPECT_EQ(last, Status::Ok);
  EXPECT_NEAR(double(est.estimate().p.z()), -13.0, 0.1);
  EXPECT_LT(double(ch.averageNis), 10.0);
}

TEST(CustomMeasurement, ExternalEstimatorAcceptsAndLeavesTheFusionToTheAutopilot) {
  Mars<double, 4, Cusum<double>, 250, ExternalEstimatord> mars(x500Params<double>());
  ASSERT_EQ(mars.initialize(hoverAt<double>(1000, -10)), Status::Ok);
  SensorChannels<double> baro;
  const FusionStatus s = mars.onMeasurement(1000, Altitude<double>{}, one<double>(10.2), one<double>(0.01), baro);
  EXPECT_EQ(s.resilient, Status::Ok);
  EXPECT_EQ(s.standard, Status::Ok);
  EXPECT_EQ(mars.standard().estimate().p.z(), -10.0);
}

// ---- model checkers (mars/testing)

/// The Jacobian (finite differences) and block-pattern checks of one process model at x, u.
template <typename Model, typename State, typename Input>
void expectModelPasses(const Model& model, const State& x, const Input& u, double dt) {
  const auto r = mars::testing::checkProcessJacobian(model, x, u, dt);
  EXPECT_TRUE(r.ok) << r.row << "," << r.col << ": " << r.maxError;
  EXPECT_TRUE(mars::testing::checkJacobianBlocks(model, x, u, dt).ok);
}

TEST(ModelCheckers, TheShippedProcessModelsPassTheJacobianAndBlockChecks) {
  auto af = x500<double>();
  af.drag = {0.3, 0.25, 0.4, 0.05};
  RseDisturbanceModel<double> rse;
  rse.body = RigidBodyParams<double>::fromAirframe(af);
  rse.disturbance = RseDisturbanceNoise<double>{}.withDefaults(af.mass, 0.25);
  RseProcessModel<double> paper;
  paper.body = rse.body;
  ImuProcessModel<double> imu;
  test::RandomDraw rnd(7);
  for (int trial = 0; trial < 5; ++trial) {
    const DisturbedNavState<double> x = rnd.disturbedState();
    const RseInput<double> in = rnd.rseInput();
    expectModelPasses(rse, x, in, 0.005);
    NavState<double> n;
    n.p = x.p;
    n.v = x.v;
    n.q = x.q;
    n.Omega = x.Omega;
    expectModelPasses(paper, n, in, 0.005);
    ImuNavState<double> s;
    s.p = x.p;
    s.v = x.v;
    s.q = x.q;
    s.bg = rnd.vec(0.01);
    s.ba = rnd.vec(0.1);
    expectModelPasses(imu, s, ImuSample<double>{rnd.vec(1), Vector3<double>(0, 0, -9.8) + rnd.vec(1)}, 0.004);
    // measurement models, one of them a template over the state
    EXPECT_TRUE(mars::testing::checkMeasurementJacobian(HeadingMeasurement<DisturbedNavState<double>>{}, x).ok);
    EXPECT_TRUE(mars::testing::checkMeasurementJacobian(HeadingMeasurement<ImuNavState<double>>{}, s).ok);
    EXPECT_TRUE(mars::testing::checkMeasurementJacobian(PositionVelocityMeasurement<NavState<double>>{}, n).ok);
    EXPECT_TRUE(mars::testing::checkMeasurementJacobian(Altitude<double>{}, x).ok);
    EXPECT_TRUE(mars::testing::checkMeasurementJacobian(MagneticFieldMeasurement<DisturbedNavState<double>>{}, x).ok);
    EXPECT_TRUE(mars::testing::checkMeasurementJacobian(MagneticFieldMeasurement<ImuNavState<double>>{}, s).ok);
    EXPECT_TRUE(mars::testing::checkMeasurementJacobian(Altitude<double>{}, s).ok);
  }
}

/// The IMU model with one wrong Jacobian entry and one wrong block declaration.
struct WrongImuModel {
  using State = ImuNavState<double>;
  using Input = ImuSample<double>;
  using Matrix15 = Eigen::Matrix<double, 15, 15>;
  ImuProcessModel<double> inner;
  // velocity-on-attitude declared zero, which it is not
  static constexpr BlockPattern<5> kJacobianBlocks = blockPattern("IS000", "0I00G", "00GG0", "000I0", "0000I");
  bool inputFinite(const Input& u) const { return inner.inputFinite(u); }
  State propagate(const State& x, const Input& u, double dt, Matrix15* F, Matrix15* Q) const {
    const State y = inner.propagate(x, u, dt, F, Q);
    if (F) (*F)(3, 7) += 0.5;  // dv/dtheta_y off by 0.5: wrong
    return y;
  }
};

/// The IMU model with the position block of Q declared zero, which it is not.
struct WrongNoiseImuModel : ImuProcessModel<double> {
  static constexpr BlockPattern<5> kNoiseBlocks = blockPattern("00000", "0G000", "00G00", "000G0", "0000G");
};

/// A heading model whose H has the wrong sign.
struct WrongHeading {
  static constexpr int Dim = 1;
  using Measurement = Eigen::Matrix<double, 1, 1>;
  HeadingMeasurement<ImuNavState<double>> inner;
  Measurement predict(const ImuNavState<double>& x, Eigen::Matrix<double, 1, 15>* H) const {
    const Measurement z = inner.predict(x, H);
    if (H) *H = -*H;
    return z;
  }
  Measurement residual(const Measurement& z, const Measurement& zHat) const { return inner.residual(z, zHat); }
  bool finite(const Measurement& z) const { return z.allFinite(); }
};

TEST(ModelCheckers, AWrongJacobianOrBlockDeclarationIsCaught) {
  ImuNavState<double> s;
  s.q = quatExp(Vector3<double>(0.2, -0.1, 0.7));
  const ImuSample<double> u{Vector3<double>(0.1, 0.2, 0.3), Vector3<double>(0.5, 0, -9.8)};
  const auto a = mars::testing::checkProcessJacobian(WrongImuModel{}, s, u, 0.01);
  EXPECT_FALSE(a.ok);
  EXPECT_EQ(a.row, 3);
  EXPECT_EQ(a.col, 7);
  const auto b = mars::testing::checkJacobianBlocks(WrongImuModel{}, s, u, 0.01);
  EXPECT_FALSE(b.ok);
  EXPECT_EQ(b.blockRow, 1);
  EXPECT_EQ(b.blockCol, 2);
  EXPECT_FALSE(b.noise);
  const auto q = mars::testing::checkJacobianBlocks(WrongNoiseImuModel{}, s, u, 0.01);
  EXPECT_FALSE(q.ok);
  EXPECT_TRUE(q.noise);
  EXPECT_EQ(q.blockRow, 0);
  EXPECT_EQ(q.blockCol, 0);
  EXPECT_FALSE(mars::testing::checkMeasurementJacobian(WrongHeading{}, s).ok);
}

// ---- composition: Mars with the paper's 12-state resilient estimator

struct PaperRse : MarsConfig<double, 4> {
  using Resilient = ResilientEstimator<double, 4, RseProcessModel<double>>;
};

TEST(MarsConfiguration, ThePapers12StateFilterFliesInsideMars) {
  using namespace mars::sim;
  class PaperComputer : public FlightComputer<4> {
   public:
    explicit PaperComputer(const MarsParams<double, 4>& p) : mars_(p) {}
    void start(std::int64_t tUs, const RigidBodyState<double>& x0) override {
      mars_.initialize(estimateOf(tUs, x0));
      out_ = mars_.step(tUs);
    }
    void onImu(const ImuReading& r, bool delivered) override {
      if (delivered) mars_.onImu(r.timeUs, r.gyro, r.accel);
    }
    void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
      mars_.onTachometers(tUs, w);
      out_ = mars_.step(tUs);
      alarms += out_.alarm;
    }
    void onGps(const GpsFix& f) override { mars_.onPositionVelocity(f.timeUs, f.p, f.v); }
    void onCompass(std::int64_t tUs, double psi) override { mars_.onHeading(tUs, psi); }
    Estimate<double> estimate() const override {
      return out_.policy.source == EstimateSource::Resilient ? mars_.resilient().estimate()
                                                             : mars_.standard().estimate();
    }
    int rateLoopHz() const override { return out_.policy.rateLoopHz; }
    MissionOverride missionOverride() const override { return out_.policy.mission; }
    bool alarm() const override { return out_.alarm; }
    MarsPipeline<double, 4, PaperRse> mars_;
    MarsOutput<double> out_{};
    long alarms{0};
  };
  static_assert(PaperRse::Resilient::State::DoF == 12, "the paper's filter");
  const auto af = x500<double>();
  MarsParams<double, 4> p;
  p.resilient.airframe = af;
  TrialConfig clean;
  clean.durationS = 15;
  Mission hover = Mission::hover(clean.start, 1.0);
  PaperComputer fc(p);
  const TrialResult r = runTrial(af, clean, hover, fc);
  EXPECT_FALSE(r.crashed);
  EXPECT_EQ(fc.alarms, 0);
  EXPECT_LT(r.positionRmse, 0.3);
  // and it detects an AR-DoS, brakes and survives
  TrialConfig attacked = clean;
  attacked.durationS = 25;
  attacked.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, 8.0, 10.0);
  Mission hover2 = Mission::hover(attacked.start, 1.0);
  PaperComputer fa(p);
  const TrialResult ra = runTrial(af, attacked, hover2, fa);
  EXPECT_FALSE(ra.crashed);
  EXPECT_GT(fa.alarms, 0);
}

}  // namespace custom_measurement_test
