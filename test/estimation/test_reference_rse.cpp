// The dynamic-size reference RSE the benchmarks compare against (bench/reference_rse.hpp)
// computes what ResilientEstimator computes: same state and covariance after a flight of
// predictions and GPS fixes, so the measured speed-up is for the same work.
#include <gtest/gtest.h>

#include <mars/estimation/resilient.hpp>

#include "../../bench/reference_rse.hpp"

namespace {
using namespace mars;

TEST(ReferenceRse, MatchesTheFixedSizeEstimatorStepForStep) {
  RseParams<double, 4> prm;
  prm.airframe = x500<double>();
  prm.airframe.drag.kdx = prm.airframe.drag.kdy = 0.2;
  prm.propagationInterval = 1;  // the reference propagates the covariance on every prediction
  prm.compensation =
      TorqueCompensation<double>::diagonal(Vector3<double>(0.02, -0.03, 0.0), Vector3<double>(1e-3, 0, 0));
  prm.aiding.positionVelocityGate = prm.aiding.headingGate =
      0;                                        // the synthetic fixes follow no dynamics; the reference has no gate
  PaperResilientEstimator<double, 4> rse(prm);  // the reference is the paper's 12-state filter
  ASSERT_EQ(rse.initializeStationary(0, Vector3<double>::Zero(), 0.0), Status::Ok);
  bench::ReferenceRse ref(prm);
  const double h = prm.airframe.hoverSpeed();
  const RotorSpeeds<double, 4> w(1.02 * h, 0.99 * h, 1.01 * h, 0.995 * h);  // climbs, rolls, yaws
  std::int64_t t = 0;
  for (int k = 1; k <= 250; ++k) {
    t += 4000;
    ASSERT_EQ(rse.predict(t, w), Status::Ok);
    ref.predict(w, 0.004);
    if (k % 10 == 0) {
      const Vector3<double> p(0.01 * k / 10, -0.02, -0.001 * k), v(0.05, 0.0, -0.1);
      ASSERT_EQ(rse.updatePositionVelocity(t, p, v), Status::Ok);
      ref.updateGps(p, v);
    }
  }
  const NavState<double>& x = rse.state();
  const Eigen::VectorXd& r = ref.state();
  EXPECT_GT(x.Omega.norm(), 0.05);  // the flight exercised the rate and attitude blocks
  EXPECT_LT((x.p - r.segment<3>(0)).norm(), 1e-9);
  EXPECT_LT((x.v - r.segment<3>(3)).norm(), 1e-9);
  EXPECT_LT(x.q.angularDistance(Quaternion<double>(r(6), r(7), r(8), r(9))), 1e-9);
  EXPECT_LT((x.Omega - r.segment<3>(10)).norm(), 1e-9);
  const Eigen::MatrixXd dP = rse.covariance() - ref.covariance();
  EXPECT_LT(dP.cwiseAbs().maxCoeff(), 1e-9 * ref.covariance().cwiseAbs().maxCoeff());
}

// The 21-state reference against the default (disturbance-aware) estimator, with wind, force and
// torque disturbances in the state and a climbing, rolling, yawing flight in moving air, so that
// every block of F and Q is exercised.
TEST(ReferenceRse, TheDisturbedReferenceMatchesTheDefaultEstimatorStepForStep) {
  RseParams<double, 4> prm;
  prm.airframe = x500<double>();
  prm.airframe.drag.kdx = prm.airframe.drag.kdy = 0.2;
  prm.propagationInterval = 1;
  prm.aiding.positionVelocityGate = prm.aiding.headingGate = 0;
  prm.aiding.maxFixNoiseScale = 1;  // the reference fuses every fix at its configured sigmas
  ResilientEstimator<double, 4> rse(prm);
  static_assert(decltype(rse)::kDisturbance, "the default RSE is the disturbance-aware one");
  DisturbedNavState<double> x0;
  x0.p = Vector3<double>(0.1, -0.2, -3.0);
  x0.v = Vector3<double>(0.4, -0.3, 0.1);
  x0.q = quatFromEuler(0.05, -0.04, 0.3);
  x0.Omega = Vector3<double>(0.05, -0.02, 0.1);
  x0.wind = Vector3<double>(2.0, -1.0, 0.0);
  x0.force = Vector3<double>(0.1, -0.05, 0.3);
  x0.torque = Vector3<double>(0.002, -0.001, 0.0005);
  const auto P0 = rse.covarianceFrom(InitSigmas<double>{});
  ASSERT_EQ(rse.initialize(0, x0, P0), Status::Ok);
  bench::ReferenceDisturbedRse ref(prm);
  Eigen::VectorXd xr(22);
  xr << x0.p, x0.v, x0.q.w(), x0.q.x(), x0.q.y(), x0.q.z(), x0.Omega, x0.wind, x0.force, x0.torque;
  ref.reset(xr, P0);
  const double h = prm.airframe.hoverSpeed();
  const RotorSpeeds<double, 4> w(1.02 * h, 0.99 * h, 1.01 * h, 0.995 * h);
  std::int64_t t = 0;
  for (int k = 1; k <= 250; ++k) {
    t += 4000;
    const RseInput<double> in = rse.inputFrom(w);
    ASSERT_EQ(rse.predict(t, in), Status::Ok);
    ref.predict(in, 0.004);
    if (k % 10 == 0) {
      const Vector3<double> p(0.1 + 0.016 * k, -0.2 - 0.012 * k, -3.0 + 0.0004 * k), v(0.4, -0.3, 0.1);
      ASSERT_TRUE(accepted(rse.updatePositionVelocity(t, p, v)));
      ref.updateGps(p, v);
    }
  }
  const DisturbedNavState<double>& x = rse.state();
  const Eigen::VectorXd& r = ref.state();
  EXPECT_GT(x.Omega.norm(), 0.05);
  EXPECT_GT(rse.lastInput().velocityJacobian.norm(), 0.0);  // the air-velocity blocks are in play
  EXPECT_LT((x.p - r.segment<3>(0)).norm(), 1e-9);
  EXPECT_LT((x.v - r.segment<3>(3)).norm(), 1e-9);
  EXPECT_LT(x.q.angularDistance(Quaternion<double>(r(6), r(7), r(8), r(9))), 1e-9);
  EXPECT_LT((x.Omega - r.segment<3>(10)).norm(), 1e-9);
  EXPECT_LT((x.wind - r.segment<3>(13)).norm(), 1e-9);
  EXPECT_LT((x.force - r.segment<3>(16)).norm(), 1e-9);
  EXPECT_LT((x.torque - r.segment<3>(19)).norm(), 1e-9);
  const Eigen::MatrixXd dP = rse.covariance() - ref.covariance();
  EXPECT_LT(dP.cwiseAbs().maxCoeff(), 1e-9 * ref.covariance().cwiseAbs().maxCoeff());
}

}  // namespace
