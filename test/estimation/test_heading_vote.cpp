// HeadingVote: the compass against the gyroscope's and the rotor model's yaw tracks. A compass
// that drifts off both while they agree is held out; a gyroscope that drifts off (an attack), a
// compass that jumps (the estimators' case), a turning or tilted vehicle and an IMU under alarm
// give no verdict; a hold ends when the compass is back on the gyroscope's track or after holdS.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <mars/estimation/aided_filter.hpp>
#include <mars/estimation/heading_vote.hpp>
#include <mars/estimation/resilient.hpp>

#include "../scalar_types.hpp"

namespace {
using namespace mars;

template <typename S> class HeadingVoteTest : public ::testing::Test {};
TYPED_TEST_SUITE(HeadingVoteTest, mars::test::Scalars);

/// A level hover at heading 0, 20 s: gyroscope at 250 Hz, model at 250 Hz, compass at 20 Hz.
/// compassErr(t), gyroErr(t) (rad/s) and modelErr(t) (rad/s^2) are the sensors' errors.
template <typename S, typename C, typename G, typename M>
HeadingVote<S> fly(C compassErr, G gyroErr, M modelErr, double seconds = 20, bool level = true, bool trusted = true,
                   double yawRate = 0) {
  HeadingVote<S> v;
  const double dt = 0.004;
  for (int k = 0; k * dt < seconds; ++k) {
    const double t = k * dt;
    v.gyro(S(dt), S(yawRate + gyroErr(t)));
    v.model(S(dt), S(modelErr(t)), S(0), S(1));
    if (k % 12 == 0)
      v.compass(std::int64_t(t * 1e6), S(wrapPi(yawRate * t + compassErr(t))), S(yawRate), level, trusted);
  }
  return v;
}
const auto none = [](double) { return 0.0; };
/// 0 to 90 deg over 10 s from 10 s, then right again, as the campaign's "compass drift".
const auto drift = [](double t) { return t < 10 || t >= 20 ? 0.0 : 0.5 * kPi * (t - 10) / 10.0; };

TYPED_TEST(HeadingVoteTest, ACompassDriftingOffTheGyroscopeAndTheModelIsHeld) {
  using S = TypeParam;
  HeadingVote<S> v = fly<S>(drift, none, none, 11.5);
  EXPECT_TRUE(v.held());
  EXPECT_EQ(v.verdicts(), 1u);
  EXPECT_LT(std::abs(double(v.gyroHeading())), 0.03);  // the tracks ran open: still near the truth
  EXPECT_LT(std::abs(double(v.modelHeading())), 0.05);
  // the first verdict, not later than 1.5 s into the drift
  bool heldBy = false;
  for (double s : {10.5, 11.0, 11.5}) heldBy = heldBy || fly<S>(drift, none, none, s).held();
  EXPECT_TRUE(heldBy);
  EXPECT_FALSE(fly<S>(drift, none, none, 10.2).held());
}

TYPED_TEST(HeadingVoteTest, AGyroscopeThatDriftsOffIsNotTheCompass) {
  using S = TypeParam;
  // a gyro-z bias ramping 0.02 rad/s per second from 5 s (the stealth campaign's attack), and a
  // constant 0.2 rad/s bias: the compass and the model agree, the gyroscope is the odd one out
  const auto ramp = [](double t) { return t < 5 ? 0.0 : 0.02 * (t - 5); };
  EXPECT_EQ(fly<S>(none, ramp, none).verdicts(), 0u);
  EXPECT_EQ(fly<S>(
                none, [](double) { return 0.2; }, none)
                .verdicts(),
            0u);
  // a model whose yaw acceleration is off: no verdict either (the tracks disagree)
  EXPECT_EQ(fly<S>(none, none, [](double t) { return t < 5 ? 0.0 : 0.05; }).verdicts(), 0u);
}

TYPED_TEST(HeadingVoteTest, AJumpTurningTiltAndAnIMUUnderAlarmGiveNoVerdict) {
  using S = TypeParam;
  const auto jump = [](double t) { return t >= 10 && t < 15 ? 1.5 : 0.0; };
  EXPECT_EQ(fly<S>(jump, none, none).verdicts(), 0u);                    // the estimators' jump hold
  EXPECT_EQ(fly<S>(drift, none, none, 20, false).verdicts(), 0u);        // tilted
  EXPECT_EQ(fly<S>(drift, none, none, 20, true, false).verdicts(), 0u);  // the IMU under alarm
  // turning at 0.5 rad/s: a compass late on the IMU is off by the turn
  EXPECT_EQ(fly<S>(drift, none, none, 20, true, true, 0.5).verdicts(), 0u);
  // a noisy healthy compass (0.02 rad, as the simulator's) for 200 s: nothing
  std::uint32_t state = 12345;
  const auto noise = [&state](double) {
    double sum = 0;  // Irwin-Hall: 12 uniforms, unit variance
    for (int i = 0; i < 12; ++i) {
      state = state * 1664525u + 1013904223u;
      sum += double(state) / 4294967296.0;
    }
    return 0.02 * (sum - 6.0);
  };
  EXPECT_EQ(fly<S>(noise, none, none, 200).verdicts(), 0u);
}

TYPED_TEST(HeadingVoteTest, AHoldEndsWhenTheCompassIsBackOrAfterHoldS) {
  using S = TypeParam;
  // the campaign's drift: back at 20 s, released within a second
  HeadingVote<S> v = fly<S>(drift, none, none, 20.9);
  EXPECT_FALSE(v.held());
  EXPECT_EQ(v.verdicts(), 1u);
  // a compass that stays off: held, then released after holdS (30 s), and not held again
  const auto stays = [](double t) { return t < 10 ? 0.0 : 0.5 * kPi * std::min(t - 10, 10.0) / 10.0; };
  EXPECT_TRUE(fly<S>(stays, none, none, 40.0).held());
  EXPECT_FALSE(fly<S>(stays, none, none, 41.6).held());
  EXPECT_EQ(fly<S>(stays, none, none, 60).verdicts(), 1u);
}

TYPED_TEST(HeadingVoteTest, BadSamplesAreIgnored) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  HeadingVote<S> v;
  v.compass(0, S(0.1), S(0));
  v.gyro(S(0.004), nan);
  v.gyro(S(-1), S(0.1));
  v.model(S(0.004), nan, S(0), S(1));
  v.model(S(0.004), S(0), S(0), S(0));  // b outside (0.1, inf): ignored
  EXPECT_FALSE(v.compass(50000, nan, S(0)));
  EXPECT_FALSE(v.compass(40000, S(0.1), S(0)));  // out of order
  EXPECT_NEAR(double(v.gyroHeading()), 0.1, 1e-6);
  EXPECT_NEAR(double(v.modelHeading()), 0.1, 1e-6);
  EXPECT_EQ(v.verdicts(), 0u);
}

// The resilient estimate a drifting compass turned is turned back about the vertical: heading,
// earth yaw rate and torque disturbance; tilt, position and velocity are left as they were.
TYPED_TEST(HeadingVoteTest, TurnHeadingTurnsOnlyAboutTheVertical) {
  using S = TypeParam;
  RseParams<S, 4> p;
  p.airframe = x500<S>();
  ResilientEstimator<S, 4> r(p);
  Estimate<S> e0;
  e0.p = Vector3<S>(1, 2, -5);
  e0.v = Vector3<S>(0.5, 0, 0);
  e0.q = Quaternion<S>(Eigen::AngleAxis<S>(S(0.1), Vector3<S>::UnitX()));
  ASSERT_EQ(r.initialize(e0), Status::Ok);
  const auto before = r.state();
  const Vector3<S> torque(S(0.001), S(-0.002), S(0.003));
  EXPECT_EQ(r.turnHeading(S(0.3), S(0.05), &torque), Status::Ok);
  const auto after = r.state();
  EXPECT_NEAR(double(wrapPi(S(yawOf(after.q) - yawOf(before.q)))), 0.3, 1e-4);
  const Vector3<S> z0 = before.q * Vector3<S>::UnitZ(), z1 = after.q * Vector3<S>::UnitZ();
  EXPECT_NEAR(double(z0.z()), double(z1.z()), 1e-5);  // the tilt kept
  EXPECT_NEAR(double((after.q * after.Omega).z() - (before.q * before.Omega).z()), 0.05, 1e-5);
  EXPECT_LT(double((after.p - before.p).norm()), 1e-6);
  EXPECT_LT(double((after.v - before.v).norm()), 1e-6);
  EXPECT_LT(double((after.torque - torque).norm()), 1e-7);
  EXPECT_TRUE(r.covariance().allFinite());
  // not finite: refused, nothing changed
  const S nan = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(r.turnHeading(nan, S(0)), Status::NonFinite);
  EXPECT_EQ(r.turnHeading(S(0), nan), Status::NonFinite);
  EXPECT_LT(double((r.state().q.coeffs() - after.q.coeffs()).norm()), 1e-7);
  // a delayed horizon is not turned
  ResilientEstimator<S, 4, RseDisturbanceModel<S>, kCompactDefault, 32> d(p);
  ASSERT_EQ(d.initialize(e0), Status::Ok);
  EXPECT_EQ(d.turnHeading(S(0.3), S(0)), Status::InvalidArgument);
}

}  // namespace
