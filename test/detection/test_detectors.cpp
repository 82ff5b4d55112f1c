// Point detectors, the sliding window and the residual generator.
#include <gtest/gtest.h>

#include <mars/mars.hpp>

#include "../scalar_types.hpp"

namespace {
using namespace mars;

template <typename S> class Detectors : public ::testing::Test {};
TYPED_TEST_SUITE(Detectors, mars::test::Scalars);

TYPED_TEST(Detectors, CusumFollowsThePaperRecursionAndResets) {
  using S = TypeParam;
  Cusum<S> c(typename Cusum<S>::Params{S(1), S(3)});
  // S_k = max(0, S_{k-1} + r_{k-1} - b): the first residual only enters at the next step.
  EXPECT_FALSE(c.update(S(4)));
  EXPECT_EQ(c.statistic(), S(0));  // r_{-1} = 0
  EXPECT_FALSE(c.update(S(2)));
  EXPECT_EQ(c.statistic(), S(3));  // 0 + 4 - 1
  EXPECT_TRUE(c.update(S(0)));     // 3 + 2 - 1 = 4 > 3: anomaly, reset
  EXPECT_EQ(c.statistic(), S(0));
  EXPECT_FALSE(c.update(S(0)));  // 0 + 0 - 1 -> clamped at 0
  EXPECT_EQ(c.statistic(), S(0));
  EXPECT_FALSE(c.update(S(NAN)));  // NaN is treated as a huge residual...
  EXPECT_TRUE(c.update(S(0)));     // ...which trips the next step
}

TYPED_TEST(Detectors, TwoSidedCusumSeesBothSigns) {
  using S = TypeParam;
  TwoSidedCusum<S> c(typename TwoSidedCusum<S>::Params{S(0.5), S(2)});
  int up = 0, down = 0;
  for (int i = 0; i < 10; ++i) up += c.update(S(1.5));
  c.reset();
  for (int i = 0; i < 10; ++i) down += c.update(S(-1.5));
  EXPECT_GE(up, 3);
  EXPECT_EQ(up, down);
  c.reset();
  for (int i = 0; i < 100; ++i) EXPECT_FALSE(c.update(S(i % 2 ? 0.4 : -0.4)));
}

TYPED_TEST(Detectors, ChiSquareThreshold) {
  using S = TypeParam;
  ChiSquareDetector<S> d(typename ChiSquareDetector<S>::Params{S(22.46)});
  EXPECT_FALSE(d.update(S(10)));
  EXPECT_TRUE(d.update(S(30)));
  EXPECT_TRUE(d.update(S(NAN)));
}

TYPED_TEST(Detectors, ChiSquareThresholdFollowsTheDegreesOfFreedom) {
  using S = TypeParam;
  // 99.9% quantiles: chi2(6) 22.458, chi2(8) 26.124, chi2(3) 16.266, chi2(12) 32.909
  ChiSquareDetector<S> d(typename ChiSquareDetector<S>::Params{S(22.458), 6});
  EXPECT_EQ(d.thresholdFor(6), S(22.458));
  EXPECT_NEAR(d.thresholdFor(8), S(26.124), S(0.02 * 26.124));  // Wilson-Hilferty, within 2%
  EXPECT_NEAR(d.thresholdFor(3), S(16.266), S(0.02 * 16.266));
  EXPECT_NEAR(d.thresholdFor(12), S(32.909), S(0.02 * 32.909));
  EXPECT_FALSE(d.update(S(25), 8));  // above the 6-dof threshold, below the 8-dof one
  EXPECT_TRUE(d.update(S(25), 6));
  EXPECT_TRUE(d.update(S(NAN), 8));
  EXPECT_FALSE(d.update(S(25), 8));  // the cached threshold follows dof back and forth
  static_assert(ChiSquareDetector<S>::kInput == DetectorInput::ChiSquare);
  static_assert(Cusum<S>::kInput == DetectorInput::Score);
}

TYPED_TEST(Detectors, SlidingWindowRateAndAlarm) {
  using S = TypeParam;
  SlidingWindow<S, 200> w(S(0.005));  // alarm above 1 anomaly in 200
  EXPECT_FALSE(w.push(true));         // DR = 0.005, not above p
  EXPECT_TRUE(w.push(true));          // DR = 0.01
  for (int i = 0; i < 198; ++i) w.push(false);
  EXPECT_TRUE(w.alarm());       // 200 pushes: both anomalies still inside
  EXPECT_FALSE(w.push(false));  // push 201: the first anomaly left the window
  EXPECT_NEAR(w.rate(), S(0.005), S(1e-6));
  EXPECT_FALSE(w.push(false));
  EXPECT_EQ(w.count(), 0);
}

TYPED_TEST(Detectors, AnyPointDetectorComposesWithAWindow) {
  using S = TypeParam;
  WindowedDetector<Cusum<S>, S, 50> a(Cusum<S>(typename Cusum<S>::Params{S(1), S(2)}), S(0.02));
  WindowedDetector<ChiSquareDetector<S>, S, 50> b(ChiSquareDetector<S>(typename ChiSquareDetector<S>::Params{S(9)}),
                                                  S(0.02));
  WindowedDetector<TwoSidedCusum<S>, S, 50> c(TwoSidedCusum<S>(typename TwoSidedCusum<S>::Params{S(1), S(2)}), S(0.02));
  for (int i = 0; i < 50; ++i) {
    EXPECT_FALSE(a.update(S(0.5)));
    EXPECT_FALSE(b.update(S(1)));
    EXPECT_FALSE(c.update(S(0.5)));
  }
  bool ra = false, rb = false, rc = false;
  for (int i = 0; i < 10; ++i) {
    ra = a.update(S(20));
    rb = b.update(S(20));
    rc = c.update(S(20));
  }
  EXPECT_TRUE(ra);
  EXPECT_TRUE(rb);
  EXPECT_TRUE(rc);
  a.reset();
  EXPECT_FALSE(a.alarm());
}

TYPED_TEST(Detectors, ResidualIsWhitenedByThePredictedCovariance) {
  using S = TypeParam;
  ResidualGenerator<S> g{ResidualScale<S>{}};
  ImuPrediction<S> p;
  EXPECT_FALSE(g.prepare(p));  // an invalid prediction is refused
  EXPECT_FALSE(g.ready());
  p.valid = true;
  p.gyro = Vector3<S>(S(0.2), S(-0.1), S(0.05));
  p.accel = Vector3<S>(0, 0, -kGravity<S>);
  ASSERT_TRUE(g.prepare(p));
  const ImuResidual<S> r0 = g.compute(p.gyro, p.accel);
  EXPECT_LT(r0.score, S(1e-5));
  EXPECT_EQ(r0.dof, 6);
  // no estimate uncertainty: only the floor, 0.3 rad/s = 10 sigma
  const ImuResidual<S> r1 = g.compute(Vector3<S>(p.gyro + Vector3<S>(S(0.3), 0, 0)), p.accel);
  EXPECT_NEAR(r1.gyro.x(), S(0.3), S(1e-6));
  EXPECT_NEAR(r1.chiSquare, S(100), S(1e-2));
  EXPECT_NEAR(r1.score, std::sqrt(S(100) / S(6)), S(1e-3));
  // a body rate the estimator is unsure of (0.3 rad/s sigma) widens the band: sigma^2 0.09 + 0.0009
  p.covariance(0, 0) = S(0.09);
  ASSERT_TRUE(g.prepare(p));
  const ImuResidual<S> r2 = g.compute(Vector3<S>(p.gyro + Vector3<S>(S(0.3), 0, 0)), p.accel);
  EXPECT_NEAR(r2.chiSquare, S(0.09) / S(0.0909), S(1e-3));
  // the tilt channel: the standard estimate 0.06 rad off in roll against a 0.03 floor
  p.covariance(0, 0) = S(0);
  ASSERT_TRUE(g.prepare(p));
  const Quaternion<S> qs = p.q * quatExp(Vector3<S>(S(0.06), 0, 0));
  const ImuResidual<S> r3 = g.compute(p.gyro, p.accel, &qs);
  EXPECT_EQ(r3.dof, 8);
  EXPECT_NEAR(r3.attitude.x(), S(0.06), S(1e-5));
  EXPECT_NEAR(r3.chiSquare, S(4), S(1e-3));
  // correlated errors are whitened jointly: an accelerometer error the attitude error explains
  // (cross-covariance) costs less than the two apart
  p.attitudeCovariance = Matrix3<S>::Identity() * S(0.0009);
  p.covariance.template block<3, 3>(3, 3) = Matrix3<S>::Identity() * S(0.0081);
  p.attitudeCross.template bottomRows<3>() = Matrix3<S>::Identity() * S(0.0027);  // correlation 1
  ASSERT_TRUE(g.prepare(p));
  const ImuResidual<S> r4 = g.compute(p.gyro, Vector3<S>(p.accel + Vector3<S>(S(0.18), 0, 0)), &qs);
  const S apart = (S(0.18) * S(0.18)) / (S(0.0081) + S(0.0225)) + S(0.0036) / S(0.0018);
  EXPECT_LT(r4.chiSquare, apart);
}
}  // namespace
