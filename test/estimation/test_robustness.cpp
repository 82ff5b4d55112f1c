// Bad input never changes an estimator: every rejected call leaves state, covariance and time
// exactly as they were. Long runs keep the covariance symmetric positive definite.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include <mars/mars.hpp>

#include "../scalar_types.hpp"

namespace {
using namespace mars;

template <typename S> class Robust : public ::testing::Test {};
TYPED_TEST_SUITE(Robust, mars::test::Scalars);

template <typename E> struct Snapshot {
  typename E::State x;
  typename E::Covariance P;
  std::int64_t t;
  explicit Snapshot(const E& e) : x(e.state()), P(e.covariance()), t(e.timeUs()) {}
  bool same(const E& e) const {
    return e.state().minus(x).isZero(0) && e.covariance() == P && e.timeUs() == t &&
           e.state().q.coeffs() == x.q.coeffs();
  }
};

template <typename S> ResilientEstimator<S, 4> hoveringRse() {
  RseParams<S, 4> p;
  p.airframe = x500<S>();
  ResilientEstimator<S, 4> rse(p);
  EXPECT_EQ(rse.initializeStationary(1000000, Vector3<S>(0, 0, -5), S(0.2)), Status::Ok);
  return rse;
}

TYPED_TEST(Robust, ResilientEstimatorRejectsBadInput) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  ResilientEstimator<S, 4> fresh(RseParams<S, 4>{});
  const RotorSpeeds<S, 4> hover = RotorSpeeds<S, 4>::Constant(x500<S>().hoverSpeed());
  EXPECT_EQ(fresh.predict(1000, hover), Status::NotInitialized);
  EXPECT_EQ(fresh.updateHeading(1000, S(0)), Status::NotInitialized);

  auto rse = hoveringRse<S>();
  ASSERT_EQ(rse.predict(1004000, hover), Status::Ok);
  ASSERT_EQ(rse.updatePositionVelocity(1004000, Vector3<S>(0, 0, -5), Vector3<S>::Zero()), Status::Ok);
  ASSERT_EQ(rse.updateHeading(1004000, S(0.2)), Status::Ok);
  const Snapshot<ResilientEstimator<S, 4>> snap(rse);

  RotorSpeeds<S, 4> bad = hover;
  bad(2) = nan;
  EXPECT_EQ(rse.predict(1008000, bad), Status::NonFinite);
  bad(2) = inf;
  EXPECT_EQ(rse.predict(1008000, bad), Status::NonFinite);
  RseInput<S> in;
  in.u.force = Vector3<S>(0, 0, -S(19.6));
  in.u.torque(1) = nan;
  EXPECT_EQ(rse.predict(1008000, in), Status::NonFinite);
  in.u.torque(1) = 0;
  in.covariance(3, 3) = inf;
  EXPECT_EQ(rse.predict(1008000, in), Status::NonFinite);
  EXPECT_EQ(rse.predict(1004000, hover), Status::BadTimeStep);  // dt = 0
  EXPECT_EQ(rse.predict(1000000, hover), Status::OutOfOrder);   // back in time
  EXPECT_EQ(rse.predict(1104001, hover), Status::BadTimeStep);  // dt > 0.1 s
  EXPECT_EQ(rse.updatePositionVelocity(1004500, Vector3<S>(nan, 0, 0), Vector3<S>::Zero()), Status::NonFinite);
  EXPECT_EQ(rse.updatePositionVelocity(1004500, Vector3<S>::Zero(), Vector3<S>(0, inf, 0)), Status::NonFinite);
  EXPECT_EQ(rse.updatePositionVelocity(1004000, Vector3<S>(0, 0, -5), Vector3<S>::Zero()), Status::OutOfOrder);
  EXPECT_EQ(rse.updatePositionVelocity(1003000, Vector3<S>(0, 0, -5), Vector3<S>::Zero()), Status::OutOfOrder);
  EXPECT_EQ(rse.updateHeading(1004500, nan), Status::NonFinite);
  EXPECT_EQ(rse.updateHeading(1004000, S(0.2)), Status::OutOfOrder);
  EXPECT_TRUE(snap.same(rse));

  // A fix older than maxMeasurementAgeUs is stale.
  for (std::int64_t t = 1008000; t <= 1400000; t += 4000) ASSERT_EQ(rse.predict(t, hover), Status::Ok);
  const Snapshot<ResilientEstimator<S, 4>> snap2(rse);
  EXPECT_EQ(rse.updatePositionVelocity(1100000, Vector3<S>(0, 0, -5), Vector3<S>::Zero()), Status::Stale);
  EXPECT_EQ(rse.updateHeading(1100000, S(0.2)), Status::Stale);
  EXPECT_TRUE(snap2.same(rse));
  EXPECT_EQ(rse.updatePositionVelocity(1390000, Vector3<S>(0, 0, -5), Vector3<S>::Zero()), Status::Ok);
}

TYPED_TEST(Robust, ResilientEstimatorGateRejectsJumpedFix) {
  using S = TypeParam;
  RseParams<S, 4> p;
  p.airframe = x500<S>();
  p.aiding.positionVelocityGate = S(22.46);  // chi2(6) at 99.9%
  ResilientEstimator<S, 4> rse(p);
  ASSERT_EQ(rse.initializeStationary(0, Vector3<S>(0, 0, -5), S(0)), Status::Ok);
  const Snapshot<ResilientEstimator<S, 4>> snap(rse);
  Innovation<S, 6> info;
  EXPECT_EQ(rse.updatePositionVelocity(0, Vector3<S>(30, 0, -5), Vector3<S>::Zero(), &info), Status::Rejected);
  EXPECT_TRUE(info.gated);
  EXPECT_GT(info.nis, S(22.46));
  EXPECT_TRUE(snap.same(rse));
}

TYPED_TEST(Robust, StandardEstimatorRejectsBadInput) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  StandardEstimator<S> est;
  ImuSample<S> rest;
  rest.accel = Vector3<S>(0, 0, -kGravity<S>);
  EXPECT_EQ(est.predict(1000, rest), Status::NotInitialized);
  StationaryInitializer<S> init;
  EXPECT_EQ(est.initializeStationary(0, init, Vector3<S>::Zero(), S(0)), Status::InvalidArgument);
  ImuSample<S> badSample = rest;
  badSample.gyro(0) = nan;
  EXPECT_EQ(init.add(badSample), Status::NonFinite);
  EXPECT_EQ(init.count(), 0);
  for (int i = 0; i < 100; ++i) ASSERT_EQ(init.add(rest), Status::Ok);
  ASSERT_EQ(est.initializeStationary(0, init, Vector3<S>::Zero(), S(0)), Status::Ok);
  ASSERT_EQ(est.predict(4000, rest), Status::Ok);
  const Snapshot<StandardEstimator<S>> snap(est);
  EXPECT_EQ(est.predict(8000, badSample), Status::NonFinite);
  ImuSample<S> badAcc = rest;
  badAcc.accel(2) = std::numeric_limits<S>::infinity();
  EXPECT_EQ(est.predict(8000, badAcc), Status::NonFinite);
  EXPECT_EQ(est.predict(4000, rest), Status::BadTimeStep);
  EXPECT_EQ(est.predict(0, rest), Status::OutOfOrder);
  EXPECT_EQ(est.predict(200000, rest), Status::BadTimeStep);
  EXPECT_EQ(est.updatePositionVelocity(4000, Vector3<S>(nan, 0, 0), Vector3<S>::Zero()), Status::NonFinite);
  EXPECT_EQ(est.updateHeading(4000, nan), Status::NonFinite);
  EXPECT_TRUE(snap.same(est));
}

// 1 hour at 250 Hz (900,000 steps) with tachometer noise, GPS and compass at 20 Hz.
TYPED_TEST(Robust, OneHourRunKeepsCovarianceSpdAndQuaternionUnit) {
  using S = TypeParam;
  auto rse = hoveringRse<S>();
  std::mt19937 g(3);
  std::normal_distribution<S> n(S(0), S(1));
  const S hover = x500<S>().hoverSpeed();
  std::int64_t t = 1000000;
  int failures = 0;
  S worstAsym = 0, worstQ = 0;
  for (int k = 1; k <= 900000; ++k) {
    t += 4000;
    RotorSpeeds<S, 4> w;
    for (int i = 0; i < 4; ++i) w(i) = hover + S(2) * n(g);
    failures += rse.predict(t, w) != Status::Ok;
    if (k % 12 == 0) {
      const Vector3<S> p(S(0.05) * n(g), S(0.05) * n(g), S(-5) + S(0.05) * n(g));
      const Vector3<S> v(S(0.05) * n(g), S(0.05) * n(g), S(0.05) * n(g));
      failures += rse.updatePositionVelocity(t, p, v) != Status::Ok;
      failures += rse.updateHeading(t, S(0.2) + S(0.02) * n(g)) != Status::Ok;
    }
    if (k % 9000 == 0) {
      const auto& P = rse.covariance();
      worstAsym = std::max(worstAsym, (P - P.transpose()).cwiseAbs().maxCoeff());
      using Cov = typename ResilientEstimator<S, 4>::Covariance;
      EXPECT_EQ(Eigen::LLT<Cov>(P).info(), Eigen::Success) << "step " << k;
      worstQ = std::max(worstQ, std::abs(rse.state().q.norm() - S(1)));
    }
  }
  EXPECT_EQ(failures, 0);
  EXPECT_EQ(worstAsym, S(0));
  EXPECT_LT(worstQ, S(1e-5));
  EXPECT_LT(rse.state().p.norm(), S(5.5));
  // navigation states well inside 1; the disturbance states no larger than they started
  EXPECT_LT(rse.covariance().diagonal().template head<12>().maxCoeff(), S(1));
  // the disturbance states bounded by the larger of their initial and stationary variances
  const auto P0 = rse.covarianceFrom(InitSigmas<S>{});
  S arm(0);
  for (const auto& r : rse.params().airframe.rotors) arm = std::max(arm, S(r.position.norm()));
  const auto dn = rse.params().disturbance.withDefaults(rse.params().airframe.mass, arm);
  Eigen::Matrix<S, 9, 1> q, T;
  q << dn.wind, dn.force, dn.torque;
  T << Vector3<S>::Constant(dn.windTimeS), Vector3<S>::Constant(dn.forceTimeS), Vector3<S>::Constant(dn.torqueTimeS);
  for (int i = 12; i < rse.covariance().rows(); ++i) {
    const S stationary = q(i - 12) * q(i - 12) * T(i - 12) / S(2);
    EXPECT_LE(rse.covariance()(i, i), S(1.01) * std::max(P0(i, i), stationary)) << i;
  }
}

TYPED_TEST(Robust, StandardEstimatorOneHourRunStaysSpd) {
  using S = TypeParam;
  StandardEstimator<S> est;
  StationaryInitializer<S> init;
  ImuSample<S> rest;
  rest.accel = Vector3<S>(0, 0, -kGravity<S>);
  init.add(rest);
  ASSERT_EQ(est.initializeStationary(0, init, Vector3<S>::Zero(), S(0)), Status::Ok);
  std::mt19937 g(5);
  std::normal_distribution<S> n(S(0), S(1));
  int failures = 0;
  for (int k = 1; k <= 900000; ++k) {
    ImuSample<S> s;
    s.gyro = Vector3<S>(S(0.003) * n(g), S(0.003) * n(g), S(0.003) * n(g));
    s.accel = Vector3<S>(S(0.03) * n(g), S(0.03) * n(g), -kGravity<S> + S(0.03) * n(g));
    failures += est.predict(std::int64_t(k) * 4000, s) != Status::Ok;
    if (k % 12 == 0) {
      failures += est.updatePositionVelocity(std::int64_t(k) * 4000, Vector3<S>(S(0.05) * n(g), 0, 0),
                                             Vector3<S>::Zero()) != Status::Ok;
      failures += est.updateHeading(std::int64_t(k) * 4000, S(0.02) * n(g)) != Status::Ok;
    }
  }
  EXPECT_EQ(failures, 0);
  using Cov = typename StandardEstimator<S>::Covariance;
  EXPECT_EQ(Eigen::LLT<Cov>(est.covariance()).info(), Eigen::Success);
  EXPECT_LT(std::abs(est.state().q.norm() - S(1)), S(1e-5));
}
/// Every coefficient of a state set to NaN, +Inf or -Inf, alone or beside the opposite value
/// in the next coefficient, makes allFinite false (it is one sum: +Inf and -Inf must not cancel).
template <typename State, typename Coefficients> void expectEveryNonFiniteCaught(Coefficients coefficients) {
  using S = typename State::Scalar;
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  const State x0;
  EXPECT_TRUE(x0.allFinite());
  const int n = int(coefficients(State{}).size());
  for (int i = 0; i < n; ++i)
    for (const S bad : {nan, inf, -inf}) {
      State x;
      *coefficients(x)[i] = bad;
      EXPECT_FALSE(x.allFinite()) << "coefficient " << i << " = " << bad;
      *coefficients(x)[(i + 1) % n] = -bad;
      EXPECT_FALSE(x.allFinite()) << "coefficient " << i << " = " << bad << " beside its opposite";
    }
}

TYPED_TEST(Robust, StateFinitenessCatchesEveryCoefficient) {
  using S = TypeParam;
  auto vec3 = [](std::vector<S*>& c, Vector3<S>& v) {
    for (int k = 0; k < 3; ++k) c.push_back(&v(k));
  };
  expectEveryNonFiniteCaught<NavState<S>>([&](auto&& x) {
    std::vector<S*> c;
    vec3(c, x.p), vec3(c, x.v), vec3(c, x.Omega);
    for (int k = 0; k < 4; ++k) c.push_back(&x.q.coeffs()(k));
    return c;
  });
  expectEveryNonFiniteCaught<ImuNavState<S>>([&](auto&& x) {
    std::vector<S*> c;
    vec3(c, x.p), vec3(c, x.v), vec3(c, x.bg), vec3(c, x.ba);
    for (int k = 0; k < 4; ++k) c.push_back(&x.q.coeffs()(k));
    return c;
  });
}
}  // namespace
