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

}  // namespace
