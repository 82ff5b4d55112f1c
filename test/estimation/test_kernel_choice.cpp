// Both EKF kernels in one program: the Compact template parameter (default MARS_COMPACT) picks
// the size-optimised kernels per filter; fed the same data, the two give the same estimate and
// covariance to rounding, for both estimators (the resilient one in its 21-state default and the
// paper's 12-state form) and both scalar types. This is what lets test_estimation_compact run only
// the kernel-level suites: every estimator-level result follows from it.
#include <gtest/gtest.h>

#include <mars/mars.hpp>

#include "../scalar_types.hpp"
#include "../support/sim_flight.hpp"

namespace kernel_choice_test {  // named: test_estimation compiles as one unity translation unit
using namespace mars;

template <typename T> class KernelChoice : public ::testing::Test {};
TYPED_TEST_SUITE(KernelChoice, test::Scalars);

template <typename A, typename B, typename S> void expectClose(const A& a, const B& b, S tol, const char* what, int k) {
  const S scale = S(1) + b.cwiseAbs().maxCoeff();
  EXPECT_LE((a - b).cwiseAbs().maxCoeff(), tol * scale) << what << " at step " << k;
}

TYPED_TEST(KernelChoice, BothKernelsInOneProgramGiveTheSameEstimates) {
  using S = TypeParam;
  static_assert(!StandardEstimator<S, false>::Covariance::IsRowMajor, "column-major covariance");
  static_assert(Ekf<ImuNavState<S>, true>::kCompact && !Ekf<ImuNavState<S>, false>::kCompact, "two kernels");
  const S tol = test::tol<S>(1e-9, 2e-3);
  test::SimFlight flight(11);
  StandardEstimator<S, false> fast;
  StandardEstimator<S, true> compact;
  RseParams<S, 4> rp;
  rp.airframe = x500<S>();
  ResilientEstimator<S, 4, RseDisturbanceModel<S>, false> rseFast(rp);
  ResilientEstimator<S, 4, RseDisturbanceModel<S>, true> rseCompact(rp);
  ResilientEstimator<S, 4, RseProcessModel<S>, false> paperFast(rp);
  ResilientEstimator<S, 4, RseProcessModel<S>, true> paperCompact(rp);
  const auto x0 = flight.truth();
  Estimate<S> e;
  e.timeUs = flight.timeUs();
  e.p = x0.p.template cast<S>();
  e.v = x0.v.template cast<S>();
  e.q = x0.q.template cast<S>();
  ImuNavState<S> s0;
  s0.p = e.p;
  s0.v = e.v;
  s0.q = e.q;
  ASSERT_EQ(fast.initialize(e.timeUs, s0, fast.covarianceFrom(InitSigmas<S>{})), Status::Ok);
  ASSERT_EQ(compact.initialize(e.timeUs, s0, compact.covarianceFrom(InitSigmas<S>{})), Status::Ok);
  ASSERT_EQ(rseFast.initialize(e), Status::Ok);
  ASSERT_EQ(rseCompact.initialize(e), Status::Ok);
  ASSERT_EQ(paperFast.initialize(e), Status::Ok);
  ASSERT_EQ(paperCompact.initialize(e), Status::Ok);
  for (int k = 0; k < 1000; ++k) {
    const bool gps = flight.tick();
    const std::int64_t t = flight.timeUs();
    const ImuSample<double> imu = flight.imu();
    const ImuSample<S> u{imu.gyro.template cast<S>(), imu.accel.template cast<S>()};
    ASSERT_EQ(fast.predict(t, u), compact.predict(t, u));
    const RotorSpeeds<S, 4> w = flight.tachometers().template cast<S>();
    ASSERT_EQ(rseFast.predict(t, w), rseCompact.predict(t, w));
    ASSERT_EQ(paperFast.predict(t, w), paperCompact.predict(t, w));
    if (gps) {
      const Vector3<S> p = flight.gpsPosition().template cast<S>(), v = flight.gpsVelocity().template cast<S>();
      ASSERT_EQ(fast.updatePositionVelocity(t, p, v), compact.updatePositionVelocity(t, p, v));
      ASSERT_EQ(rseFast.updatePositionVelocity(t, p, v), rseCompact.updatePositionVelocity(t, p, v));
      ASSERT_EQ(paperFast.updatePositionVelocity(t, p, v), paperCompact.updatePositionVelocity(t, p, v));
    }
    if (k % 100 == 0 || k == 999) {
      expectClose(fast.covariance(), compact.covariance(), tol, "standard P", k);
      expectClose(fast.estimate().p, compact.estimate().p, tol, "standard p", k);
      expectClose(rseFast.covariance(), rseCompact.covariance(), tol, "resilient P", k);
      expectClose(rseFast.estimate().p, rseCompact.estimate().p, tol, "resilient p", k);
      expectClose(rseFast.estimate().q.coeffs(), rseCompact.estimate().q.coeffs(), tol, "resilient q", k);
      expectClose(paperFast.covariance(), paperCompact.covariance(), tol, "paper P", k);
      expectClose(paperFast.estimate().q.coeffs(), paperCompact.estimate().q.coeffs(), tol, "paper q", k);
    }
  }
}

}  // namespace kernel_choice_test
