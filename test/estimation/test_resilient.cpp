// Accuracy, convergence and robustness of the resilient state estimator.
#include <gtest/gtest.h>

#include "../scalar_types.hpp"
#include "rse_harness.hpp"

namespace {
using namespace mars;
using mars::test::RseRun;

template <typename S> class Rse : public ::testing::Test {};
TYPED_TEST_SUITE(Rse, mars::test::Scalars);

TYPED_TEST(Rse, NearHoverAccuracyWithX500Noise) {
  using S = TypeParam;
  RseRun<S> run(7);
  ASSERT_EQ(run.start(), Status::Ok);
  mars::test::RseRunStats st;
  for (int k = 0; k < 250 * 60; ++k) {
    run.step();
    if (k < 250 * 5) continue;
    const Vector3<double> e = run.attitudeError();
    st.rollPitchSq += e.x() * e.x() + e.y() * e.y();
    st.rateSq += run.rateError().squaredNorm();
    ++st.samples;
  }
  this->RecordProperty("roll_pitch_rmse_rad", std::to_string(st.rollPitchRmse()));
  this->RecordProperty("rate_rmse_rad_s", std::to_string(st.rateRmse()));
  std::printf("RSE near hover: roll/pitch RMSE %.4f rad, body-rate RMSE %.4f rad/s\n", st.rollPitchRmse(),
              st.rateRmse());
  EXPECT_LE(st.rollPitchRmse(), 0.02);
  EXPECT_LE(st.rateRmse(), 0.05);
}

// The paper's 12-state filter settles under 0.05 rad within 3 s; the disturbance-aware one
// takes a little longer (0.049-0.054 rad measured at 3 s), as part of a tilt error looks like a
// horizontal wind or force to the fixes at first.
template <typename Rse> void convergesFrom20Degrees(double bound) {
  using S = typename Rse::State::Scalar;
  for (const Vector3<double>& err :
       {Vector3<double>(0.349, 0, 0), Vector3<double>(0, -0.349, 0), Vector3<double>(0.247, 0.247, 0)}) {
    RseRun<S, Rse> run(11);
    ASSERT_EQ(run.start(err, 0.35), Status::Ok);
    double worstAfter3s = 0;
    for (int k = 0; k < 250 * 6; ++k) {
      run.step();
      const Vector3<double> e = run.attitudeError();
      if (k >= 250 * 3) worstAfter3s = std::max(worstAfter3s, std::hypot(e.x(), e.y()));
    }
    std::printf("20 deg start (%+.2f %+.2f): worst tilt error after 3 s %.4f rad\n", err.x(), err.y(), worstAfter3s);
    EXPECT_LT(worstAfter3s, bound);
  }
}
TYPED_TEST(Rse, ConvergesFrom20DegreeAttitudeError) { convergesFrom20Degrees<ResilientEstimator<TypeParam, 4>>(0.06); }
TYPED_TEST(Rse, PaperFilterConvergesFrom20DegreeAttitudeError) {
  convergesFrom20Degrees<PaperResilientEstimator<TypeParam, 4>>(0.05);
}
}  // namespace
