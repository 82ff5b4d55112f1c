// The IMU-driven standard estimator on the synthetic flight, and hand-over to the RSE.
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
  explicit StandardRun(unsigned seed) : flight(seed) {
    StationaryInitializer<S> init;
    for (int i = 0; i < 250; ++i) init.add(castImu(flight.imu()));  // hovering, nearly still
    EXPECT_EQ(est.initializeStationary(flight.timeUs(), init, flight.truth().p.template cast<S>(), S(flight.compass())),
              Status::Ok);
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
}  // namespace
