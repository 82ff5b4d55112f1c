// The IMU-driven standard estimator on the synthetic flight, and hand-over to the RSE.
#include <limits>

#include <gtest/gtest.h>

#include "../scalar_types.hpp"
#include "rse_harness.hpp"

namespace {
using namespace mars;

template <typename S> class Standard : public ::testing::Test {};
TYPED_TEST_SUITE(Standard, mars::test::Scalars);

/// Runs the standard estimator beside a simulated flight.
template <typename S> struct StandardRun {
  mars::test::SimFlight flight;
  StandardEstimator<S> est;
  /// headingOffset: the compass the estimator starts from reads this much (rad) off.
  explicit StandardRun(unsigned seed, const StandardParams<S>& p = {}, double headingOffset = 0)
      : flight(seed), est(p) {
    StationaryInitializer<S> init;
    for (int i = 0; i < 250; ++i) init.add(castImu(flight.imu()));  // hovering, nearly still
    EXPECT_EQ(est.initializeStationary(flight.timeUs(), init, flight.truth().p.template cast<S>(),
                                       S(wrapPi(flight.compass() + headingOffset))),
              Status::Ok);
  }
  /// One tick with the compass read off by offset (rad); the heading's status when one was due.
  Status stepWithCompass(double offset) {
    const ImuSample<double> imu = flight.imu();
    const bool gps = flight.tick();
    const std::int64_t t = flight.timeUs();
    EXPECT_EQ(est.predict(t, castImu(imu)), Status::Ok);
    if (!gps) return Status::NotInitialized;  // no heading this tick
    EXPECT_TRUE(accepted(est.updatePositionVelocity(t, flight.gpsPosition().template cast<S>(),
                                                    flight.gpsVelocity().template cast<S>())));
    return est.updateHeading(t, S(wrapPi(flight.compass() + offset)));
  }
  double headingError() const {
    return std::abs(wrapPi(yawOf(est.state().q.template cast<double>()) - yawOf(flight.truth().q)));
  }
  static ImuSample<S> castImu(const ImuSample<double>& s) {
    return {s.gyro.template cast<S>(), s.accel.template cast<S>()};
  }
  void step() {
    const ImuSample<double> imu = flight.imu();  // sampled over the interval about to be flown
    const bool gps = flight.tick();
    const std::int64_t t = flight.timeUs();
    EXPECT_EQ(est.predict(t, castImu(imu)), Status::Ok);
    if (gps) {
      EXPECT_EQ(est.updatePositionVelocity(t, flight.gpsPosition().template cast<S>(),
                                           flight.gpsVelocity().template cast<S>()),
                Status::Ok);
      EXPECT_EQ(est.updateHeading(t, S(flight.compass())), Status::Ok);
    }
  }
  double tiltError() const {
    const Vector3<double> e =
        quatLog(Quaternion<double>(est.state().q.template cast<double>().conjugate() * flight.truth().q));
    return std::hypot(e.x(), e.y());
  }
};

TYPED_TEST(Standard, TracksAttitudeClosely) {
  using S = TypeParam;
  StandardRun<S> run(21);
  double sq = 0, rateSq = 0;
  int n = 0;
  for (int k = 0; k < 250 * 30; ++k) {
    run.step();
    if (k < 250 * 5) continue;
    sq += run.tiltError() * run.tiltError();
    rateSq += (run.est.estimate().Omega.template cast<double>() - run.flight.truth().Omega).squaredNorm();
    ++n;
  }
  const double rmse = std::sqrt(sq / n), rateRmse = std::sqrt(rateSq / (3.0 * n));
  std::printf("standard estimator: tilt RMSE %.4f rad, rate RMSE %.4f rad/s\n", rmse, rateRmse);
  EXPECT_LT(rmse, 0.01);
  EXPECT_LT(rateRmse, 0.01);
}

// The paper's filter stays under 0.05 rad; the disturbance-aware one swings up to 0.089 rad in
// the first seconds (measured), while its disturbance states, started at zero, settle.
template <typename Rse> void handOverConverges(double bound) {
  using S = typename Rse::State::Scalar;
  StandardRun<S> run(23);
  for (int k = 0; k < 250 * 10; ++k) run.step();
  Rse rse(mars::test::x500RseParams<S>());
  InitSigmas<S> sig;
  sig.attitude = S(0.02);
  sig.rate = S(0.05);
  ASSERT_EQ(rse.initialize(run.est.estimate(), sig), Status::Ok);
  EXPECT_EQ(rse.timeUs(), run.est.timeUs());
  double worst = 0;
  for (int k = 0; k < 250 * 5; ++k) {
    const bool gps = run.flight.tick();
    const std::int64_t t = run.flight.timeUs();
    ASSERT_EQ(rse.predict(t, run.flight.tachometers().template cast<S>()), Status::Ok);
    if (gps) {
      ASSERT_EQ(rse.updatePositionVelocity(t, run.flight.gpsPosition().template cast<S>(),
                                           run.flight.gpsVelocity().template cast<S>()),
                Status::Ok);
      ASSERT_EQ(rse.updateHeading(t, S(run.flight.compass())), Status::Ok);
    }
    const Vector3<double> e =
        quatLog(Quaternion<double>(rse.state().q.template cast<double>().conjugate() * run.flight.truth().q));
    worst = std::max(worst, std::hypot(e.x(), e.y()));
  }
  std::printf("RSE after hand-over: worst tilt error over 5 s %.4f rad\n", worst);
  EXPECT_LT(worst, bound);
}
TYPED_TEST(Standard, HandOverInitialisesAConvergedRse) { handOverConverges<ResilientEstimator<TypeParam, 4>>(0.1); }
TYPED_TEST(Standard, HandOverInitialisesAConvergedPaperRse) {
  handOverConverges<PaperResilientEstimator<TypeParam, 4>>(0.05);
}

// A compass that jumps (steel, a current near it): before, it was fused past the gate once the
// gate's timeout ran out, and 90 deg for 10 s crashed every simulated flight (x500, 3 m/s of
// wind, 12 seeds, hover and way-points). A jump out of the gate after a long calm run is the
// compass's, not the estimate's: it is fused with the jump taken off.
TYPED_TEST(Standard, ACompassThatJumpsIsFusedWithTheJumpTakenOffUntilItFitsAsReadAgain) {
  using S = TypeParam;
  for (const double jump : {0.5, 1.5, 3.0}) {
    StandardRun<S> run(31);
    for (int k = 0; k < 250 * 8; ++k) ASSERT_NE(run.stepWithCompass(0), Status::Rejected) << k;
    EXPECT_FALSE(run.est.headingHeld());
    int debiased = 0, headings = 0;
    double worst = 0;
    Status first = Status::NotInitialized;
    for (int k = 0; k < 250 * 10; ++k) {  // 10 s off by jump
      const Status s = run.stepWithCompass(jump);
      if (s == Status::NotInitialized) continue;
      if (first == Status::NotInitialized) first = s;
      ++headings;
      debiased += s == Status::Debiased;
      EXPECT_TRUE(s == Status::Debiased || s == Status::Rejected) << toString(s) << " at " << k;
      worst = std::max(worst, run.headingError());
    }
    EXPECT_EQ(first, Status::Rejected) << jump;  // the jump itself
    EXPECT_EQ(run.est.headingJumps(), 1u) << jump;
    EXPECT_TRUE(run.est.headingHeld()) << jump;
    EXPECT_GT(debiased, headings * 9 / 10) << jump;
    EXPECT_LT(worst, 0.05) << jump;
    first = Status::NotInitialized;
    for (int k = 0; k < 250 * 5; ++k) {  // the compass right again
      const Status s = run.stepWithCompass(0);
      if (s == Status::NotInitialized) continue;
      if (first == Status::NotInitialized) first = s;
      EXPECT_EQ(s, Status::Ok) << k;
      EXPECT_LT(run.headingError(), 0.05) << k;
    }
    EXPECT_EQ(first, Status::Ok) << jump;
    EXPECT_FALSE(run.est.headingHeld()) << jump;
    std::printf("compass %.1f rad off for 10 s: %d of %d headings fused debiased, heading error at most %.3f rad\n",
                jump, debiased, headings, worst);
  }
}

// A compass fused loosely (headingSigma 0.3 rad, as PX4's EKF2_HEAD_NOISE default, so that the
// fixes can correct a slowly drifting heading) is still gated by its own noise with
// AidingParams::headingGateSigma: a 0.5 rad jump is told. Gated by the loose sigma (NIS 24 on a
// 0.3 rad reading: 1.5 rad wide), the same jump is fused as a heading.
TYPED_TEST(Standard, ALooselyFusedCompassIsGatedByItsGateSigma) {
  using S = TypeParam;
  for (const double gateSigma : {0.02, 0.0}) {
    StandardParams<S> p;
    p.aiding.headingSigma = S(0.3);
    p.aiding.headingGateSigma = S(gateSigma);
    StandardRun<S> run(31, p);
    for (int k = 0; k < 250 * 8; ++k) ASSERT_NE(run.stepWithCompass(0), Status::Rejected) << k;
    Status first = Status::NotInitialized;
    for (int k = 0; k < 250 * 2 && first == Status::NotInitialized; ++k) first = run.stepWithCompass(0.5);
    if (gateSigma > 0) {
      EXPECT_EQ(first, Status::Rejected);
      EXPECT_EQ(run.est.headingJumps(), 1u);
      EXPECT_TRUE(run.est.headingHeld());
    } else {
      EXPECT_EQ(first, Status::Ok);
      EXPECT_EQ(run.est.headingJumps(), 0u);
    }
  }
}

// A compass that jumps again while held (1 rad, then 2.5 rad), and one that switches between right
// and 1.5 rad off every 1.5 s: the run within the gate goes on through a hold, so each jump is
// told and taken off. Before, the second jump was not judged (no hold could start on a hold) and
// the switching compass's run since the last hold was too short to judge one: the gate opened
// after its timeout and the wrong compass was fused past it.
TYPED_TEST(Standard, ACompassThatJumpsAgainOrSwitchesBackAndForthIsDebiasedAtEachJump) {
  using S = TypeParam;
  {
    StandardRun<S> run(34);
    for (int k = 0; k < 250 * 8; ++k) run.stepWithCompass(0);
    int headings = 0, debiased = 0;
    double worst = 0;
    for (int k = 0; k < 250 * 10; ++k) {
      const Status s = run.stepWithCompass(k < 250 * 5 ? 1.0 : 2.5);
      if (s == Status::NotInitialized) continue;
      ++headings;
      debiased += s == Status::Debiased;
      EXPECT_TRUE(s == Status::Debiased || s == Status::Rejected) << toString(s) << " at " << k;
      worst = std::max(worst, run.headingError());
    }
    EXPECT_EQ(run.est.headingJumps(), 2u);
    EXPECT_GE(debiased, headings - 2);  // all but the two jumps
    EXPECT_LT(worst, 0.05);
    for (int k = 0; k < 250 * 3; ++k) {
      const Status s = run.stepWithCompass(0);
      if (s != Status::NotInitialized) {
        EXPECT_EQ(s, Status::Ok) << k;
      }
    }
    std::printf("jumped 1 rad, then 2.5 rad: %d of %d headings debiased, heading error at most %.3f rad\n", debiased,
                headings, worst);
  }
  {
    StandardRun<S> run(35);
    for (int k = 0; k < 250 * 8; ++k) run.stepWithCompass(0);
    double worst = 0;
    int wrong = 0;
    for (int k = 0; k < 250 * 12; ++k) {
      const bool off = (k / (250 * 3 / 2)) % 2 == 0;
      const Status s = run.stepWithCompass(off ? 1.5 : 0.0);
      if (s == Status::NotInitialized) continue;
      wrong += s == Status::Ungated || (!off && s == Status::Debiased);
      worst = std::max(worst, run.headingError());
    }
    EXPECT_EQ(run.est.headingJumps(), 4u);  // every time it went off
    EXPECT_EQ(wrong, 0);
    EXPECT_LT(worst, 0.05);
    std::printf("switching 1.5 rad every 1.5 s: %u jumps, heading error at most %.3f rad\n", run.est.headingJumps(),
                worst);
  }
}

// A heading that is not finite, or stamped out of order, while the compass is held as jumped is
// refused and leaves the hold as it was: the jump's offset, still being refined over its first
// headings, must not take a NaN (it would refuse every heading for the rest of the hold).
TYPED_TEST(Standard, ABadHeadingDuringAHoldIsRefusedAndLeavesTheHoldAsItWas) {
  using S = TypeParam;
  StandardRun<S> run(36);
  for (int k = 0; k < 250 * 8; ++k) run.stepWithCompass(0);
  int headings = 0;
  while (headings < 2) headings += run.stepWithCompass(1.0) != Status::NotInitialized;  // the jump, one more
  ASSERT_TRUE(run.est.headingHeld());
  const std::int64_t t = run.flight.timeUs();
  EXPECT_EQ(run.est.updateHeading(t + 1, std::numeric_limits<S>::quiet_NaN()), Status::NonFinite);
  EXPECT_EQ(run.est.updateHeading(t + 2, std::numeric_limits<S>::infinity()), Status::NonFinite);
  EXPECT_EQ(run.est.updateHeading(t - 10, S(0)), Status::OutOfOrder);
  EXPECT_TRUE(run.est.headingHeld());
  int debiased = 0;
  headings = 0;
  for (int k = 0; k < 250 * 3; ++k) {
    const Status s = run.stepWithCompass(1.0);
    if (s == Status::NotInitialized) continue;
    ++headings;
    debiased += s == Status::Debiased;
  }
  EXPECT_EQ(debiased, headings);
  EXPECT_LT(run.headingError(), 0.05);
  EXPECT_EQ(run.est.headingJumps(), 1u);
}

// The other case the heading alone cannot tell from it: the estimate off and the compass right.
// Never within the gate, the compass did not jump: the gate opens after its timeout, as before.
TYPED_TEST(Standard, AnEstimateThatStartedOffIsPulledToTheCompassAfterTheGateTimeout) {
  using S = TypeParam;
  StandardRun<S> run(32, StandardParams<S>{}, 1.5);
  int rejected = 0, ungated = 0;
  for (int k = 0; k < 250 * 5; ++k) {
    const Status s = run.stepWithCompass(0);
    rejected += s == Status::Rejected;
    ungated += s == Status::Ungated;
    EXPECT_NE(s, Status::Debiased) << k;
  }
  EXPECT_EQ(run.est.headingJumps(), 0u);
  EXPECT_GE(rejected, 18);  // 1 s at 20 Hz
  EXPECT_LE(rejected, 22);
  EXPECT_GE(ungated, 1);
  EXPECT_LT(run.headingError(), 0.05);
}

// A compass that stays off past the hold is taken as read: the hold bounds how long a compass that
// jumped is distrusted, so no estimate is held off a compass for good.
TYPED_TEST(Standard, ACompassOffPastTheHoldIsFusedAsRead) {
  using S = TypeParam;
  StandardParams<S> p;
  p.aiding.headingJumpHoldUs = 3000000;
  StandardRun<S> run(33, p);
  for (int k = 0; k < 250 * 8; ++k) run.stepWithCompass(0);
  int ungated = 0;
  for (int k = 0; k < 250 * 10; ++k) ungated += run.stepWithCompass(1.0) == Status::Ungated;
  EXPECT_EQ(run.est.headingJumps(), 1u);
  EXPECT_FALSE(run.est.headingHeld());
  EXPECT_GE(ungated, 1);
  EXPECT_LT(std::abs(wrapPi(yawOf(run.est.state().q.template cast<double>()) - yawOf(run.flight.truth().q) - 1.0)),
            0.05);
}

}  // namespace
