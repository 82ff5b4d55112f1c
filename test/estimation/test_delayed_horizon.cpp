// The resilient estimator's delayed horizon (AidingParams::fixDelayS with a delay line): late fixes
// are fused at their own time, the estimate is carried to now, and every refused call leaves it
// as it was.
#include <gtest/gtest.h>

#include <deque>
#include <limits>

#include "../scalar_types.hpp"
#include "rse_harness.hpp"

namespace {
using namespace mars;
using mars::test::SimFlight;

template <typename S> using Delayed = ResilientEstimator<S, 4, RseDisturbanceModel<S>, kCompactDefault, 32>;

template <typename S> RseParams<S, 4> delayedParams(double delayS) {
  RseParams<S, 4> p = mars::test::x500RseParams<S>();
  p.aiding.fixDelayS = S(delayS);
  return p;
}

template <typename R> Status startAtTruth(R& rse, const SimFlight& flight) {
  typename R::State x;
  const auto& t = flight.truth();
  using S = typename R::State::Scalar;
  x.p = t.p.cast<S>();
  x.v = t.v.cast<S>();
  x.q = t.q.template cast<S>();
  x.Omega = t.Omega.cast<S>();
  InitSigmas<S> sig;
  sig.attitude = S(0.05);
  return rse.initialize(flight.timeUs(), x, rse.covarianceFrom(sig));
}

struct Fix {
  std::int64_t tUs;
  Vector3<double> p, v;
  double psi;
};

// The horizon is the undelayed filter fed the same samples late: one run fuses each fix and
// heading on time, the other gets them 60 ms late (stamped when measured) with a horizon 100 ms
// behind; at every step the delayed filter's own state and covariance equal the first's at the
// horizon's time.
TEST(DelayedHorizon, TheHorizonIsTheUndelayedFilterFedOnTime) {
  SimFlight flight(31, x500<double>(), 2.0);
  ResilientEstimator<double, 4> onTime(mars::test::x500RseParams<double>());
  Delayed<double> late(delayedParams<double>(0.1));
  ASSERT_EQ(startAtTruth(onTime, flight), Status::Ok);
  ASSERT_EQ(startAtTruth(late, flight), Status::Ok);
  std::deque<Fix> inFlight;
  std::deque<std::pair<std::int64_t, ResilientEstimator<double, 4>::State>> history;
  std::deque<std::pair<std::int64_t, Eigen::Matrix<double, 21, 21>>> covariances;
  int compared = 0, deferred = 0;
  double worst = 0, worstP = 0;
  for (int k = 0; k < 2500; ++k) {
    const bool gps = flight.tick();
    const std::int64_t t = flight.timeUs();
    const RotorSpeeds<double, 4> w = flight.tachometers();
    ASSERT_EQ(onTime.predict(t, w), Status::Ok);
    ASSERT_EQ(late.predict(t, w), Status::Ok);
    // the horizon fuses a fix stamped at a sample's time before its next prediction: compared
    // before the fixes of the same time
    history.emplace_back(t, onTime.state());
    covariances.emplace_back(t, onTime.covariance());
    if (gps) {
      const Fix f{t, flight.gpsPosition(), flight.gpsVelocity(), flight.compass()};
      ASSERT_TRUE(accepted(onTime.updatePositionVelocity(t, f.p, f.v)));
      ASSERT_TRUE(accepted(onTime.updateHeading(t, f.psi)));
      inFlight.push_back(f);
    }
    while (!inFlight.empty() && inFlight.front().tUs + 60000 <= t) {  // arrives before the horizon reaches it
      const Fix& f = inFlight.front();
      const Status a = late.updatePositionVelocity(f.tUs, f.p, f.v);
      const Status b = late.updateHeading(f.tUs, f.psi);
      deferred += a == Status::Deferred;
      ASSERT_TRUE(accepted(a)) << toString(a);
      ASSERT_TRUE(accepted(b)) << toString(b);
      inFlight.pop_front();
    }
    EXPECT_EQ(late.timeUs(), t);
    const std::int64_t h = late.timeUs() - late.horizonLagUs();
    while (!history.empty() && history.front().first < h) {
      history.pop_front();
      covariances.pop_front();
    }
    if (k > 50) {
      ASSERT_FALSE(history.empty());
      ASSERT_EQ(history.front().first, h);
      EXPECT_EQ(late.horizonLagUs(), 100000);
      worst = std::max(worst, late.horizonState().minus(history.front().second).cwiseAbs().maxCoeff());
      worstP = std::max(worstP, (late.covariance() - covariances.front().second).cwiseAbs().maxCoeff());
      ++compared;
    }
  }
  EXPECT_GT(compared, 2000);
  EXPECT_GT(deferred, 190);  // a fix 60 ms late arrives before the horizon reaches it
  EXPECT_LT(worst, 1e-9);
  EXPECT_LT(worstP, 1e-9);
  EXPECT_EQ(late.deferredStatus(), Status::Ok);
  EXPECT_EQ(late.horizonShortfalls(), 0u);
}

// The same for the standard (IMU-driven) estimator: its horizon is the undelayed filter with
// every fix on time, and its estimate now stays close to that filter's.
TEST(DelayedHorizon, TheStandardEstimatorsHorizonIsItsUndelayedFilter) {
  SimFlight flight(34, x500<double>(), 2.0);
  StandardParams<double> sp;
  StandardEstimator<double> onTime(sp);
  sp.aiding.fixDelayS = 0.1;
  StandardEstimator<double, kCompactDefault, 32> late(sp);
  ImuNavState<double> x0;
  x0.p = flight.truth().p;
  x0.v = flight.truth().v;
  x0.q = flight.truth().q;
  ASSERT_EQ(onTime.initialize(flight.timeUs(), x0, onTime.covarianceFrom(InitSigmas<double>{})), Status::Ok);
  ASSERT_EQ(late.initialize(flight.timeUs(), x0, late.covarianceFrom(InitSigmas<double>{})), Status::Ok);
  std::deque<Fix> inFlight;
  std::deque<std::pair<std::int64_t, ImuNavState<double>>> history;
  int compared = 0, deferred = 0;
  double worst = 0, tiltSq[2] = {0, 0};
  for (int k = 0; k < 2500; ++k) {
    const bool gps = flight.tick();
    const std::int64_t t = flight.timeUs();
    const ImuSample<double> imu = flight.imu();
    ASSERT_EQ(onTime.predict(t, imu), Status::Ok);
    ASSERT_EQ(late.predict(t, imu), Status::Ok);
    history.emplace_back(t, onTime.state());
    if (gps) {
      const Fix f{t, flight.gpsPosition(), flight.gpsVelocity(), flight.compass()};
      ASSERT_TRUE(accepted(onTime.updatePositionVelocity(t, f.p, f.v)));
      ASSERT_TRUE(accepted(onTime.updateHeading(t, f.psi)));
      inFlight.push_back(f);
    }
    while (!inFlight.empty() && inFlight.front().tUs + 60000 <= t) {
      const Fix& f = inFlight.front();
      const Status a = late.updatePositionVelocity(f.tUs, f.p, f.v);
      deferred += a == Status::Deferred;
      ASSERT_TRUE(accepted(a)) << toString(a);
      ASSERT_TRUE(accepted(late.updateHeading(f.tUs, f.psi)));
      inFlight.pop_front();
    }
    const std::int64_t h = late.timeUs() - late.horizonLagUs();
    while (!history.empty() && history.front().first < h) history.pop_front();
    if (k > 50) {
      ASSERT_EQ(history.front().first, h);
      worst = std::max(worst, late.horizonState().minus(history.front().second).cwiseAbs().maxCoeff());
      ++compared;
    }
    if (k > 500) {
      for (int i = 0; i < 2; ++i) {
        const auto& e = i == 0 ? onTime.state() : late.state();
        tiltSq[i] += quatLog(Quaternion<double>(e.q.conjugate() * flight.truth().q)).head<2>().squaredNorm();
      }
    }
  }
  EXPECT_GT(compared, 2000);
  EXPECT_GT(deferred, 190);
  EXPECT_LT(worst, 1e-9);
  EXPECT_EQ(late.deferredStatus(), Status::Ok);
  // carried 100 ms on the IMU alone, the attitude is as good as with every fix on time
  EXPECT_LT(std::sqrt(tiltSq[1]), 1.2 * std::sqrt(tiltSq[0]));
  EXPECT_EQ(late.health(), Health::Ok);
  // refused input leaves it as it was
  const auto before = late.state();
  const std::int64_t t = late.timeUs();
  EXPECT_EQ(late.updatePositionVelocity(t - 1000, Vector3<double>(NAN, 0, 0), Vector3<double>::Zero()),
            Status::NonFinite);
  EXPECT_EQ(late.updatePositionVelocity(t + 400000, Vector3<double>::Zero(), Vector3<double>::Zero()),
            Status::BadTimestamp);
  EXPECT_EQ(late.predict(t, ImuSample<double>{}), Status::BadTimeStep);
  EXPECT_EQ(late.predict(t - 4000, ImuSample<double>{}), Status::OutOfOrder);
  ImuSample<double> bad;
  bad.gyro.x() = NAN;
  EXPECT_EQ(late.predict(t + 4000, bad), Status::NonFinite);
  EXPECT_EQ(late.state().minus(before).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(late.timeUs(), t);
}

// A measurement of any model (here a 3-axis magnetometer, stamped when measured and delivered at
// once) is held until the horizon reaches its stamp, as a fix is: the delayed filters equal the
// undelayed ones fed everything on time. Fused on arrival, a reading of now entered the state of
// 100 ms ago (measured before the hold: 19 false alarms in 6 random way-point flights with yaw
// steps at 200 ms, RSE tilt error 6.0 against 2.0 deg RMS on time).
TEST(DelayedHorizon, MeasurementsOfAnyModelAreHeldForTheHorizon) {
  const Vector3<double> earth = earthMagneticField(66.9 * kPi / 180.0, 2.4 * kPi / 180.0);
  const Matrix3<double> R = Matrix3<double>::Identity() * (0.02 * 0.02);
  SimFlight flight(31, x500<double>(), 2.0);
  ResilientEstimator<double, 4> onTime(mars::test::x500RseParams<double>());
  Delayed<double> late(delayedParams<double>(0.1));
  StandardParams<double> sp;
  StandardEstimator<double> stdOnTime(sp);
  sp.aiding.fixDelayS = 0.1;
  StandardEstimator<double, kCompactDefault, 32> stdLate(sp);
  ASSERT_EQ(startAtTruth(onTime, flight), Status::Ok);
  ASSERT_EQ(startAtTruth(late, flight), Status::Ok);
  ImuNavState<double> x0;
  x0.p = flight.truth().p;
  x0.v = flight.truth().v;
  x0.q = flight.truth().q;
  ASSERT_EQ(stdOnTime.initialize(flight.timeUs(), x0, stdOnTime.covarianceFrom(InitSigmas<double>{})), Status::Ok);
  ASSERT_EQ(stdLate.initialize(flight.timeUs(), x0, stdLate.covarianceFrom(InitSigmas<double>{})), Status::Ok);
  MeasurementChannel<double> ch[4];  // one per estimator
  using RseMag = MagneticFieldMeasurement<ResilientEstimator<double, 4>::State>;
  using StdMag = MagneticFieldMeasurement<ImuNavState<double>>;
  std::deque<Fix> inFlight;
  std::deque<std::pair<std::int64_t, ResilientEstimator<double, 4>::State>> history;
  std::deque<std::pair<std::int64_t, ImuNavState<double>>> stdHistory;
  int compared = 0, deferred = 0;
  double worst = 0, worstStd = 0;
  for (int k = 0; k < 2500; ++k) {
    const bool gps = flight.tick();
    const std::int64_t t = flight.timeUs();
    const RotorSpeeds<double, 4> w = flight.tachometers();
    const ImuSample<double> imu = flight.imu();
    ASSERT_EQ(onTime.predict(t, w), Status::Ok);
    ASSERT_EQ(late.predict(t, w), Status::Ok);
    ASSERT_EQ(stdOnTime.predict(t, imu), Status::Ok);
    ASSERT_EQ(stdLate.predict(t, imu), Status::Ok);
    history.emplace_back(t, onTime.state());
    stdHistory.emplace_back(t, stdOnTime.state());
    if (k % 5 == 2) {  // 50 Hz, on time for everyone (before a fix of the same stamp: the
                       // horizon fuses a tie in the order held)
      const Vector3<double> z = flight.truth().q.conjugate() * earth;
      ASSERT_TRUE(accepted(onTime.update(t, RseMag{earth}, z, R, ch[0])));
      ASSERT_TRUE(accepted(stdOnTime.update(t, StdMag{earth}, z, R, ch[1])));
      const Status a = late.update(t, RseMag{earth}, z, R, ch[2]);
      const Status b = stdLate.update(t, StdMag{earth}, z, R, ch[3]);
      ASSERT_EQ(a, Status::Deferred) << toString(a);
      ASSERT_EQ(b, Status::Deferred) << toString(b);
      ++deferred;
    }
    if (gps) {
      const Fix f{t, flight.gpsPosition(), flight.gpsVelocity(), flight.compass()};
      ASSERT_TRUE(accepted(onTime.updatePositionVelocity(t, f.p, f.v)));
      ASSERT_TRUE(accepted(stdOnTime.updatePositionVelocity(t, f.p, f.v)));
      inFlight.push_back(f);
    }
    while (!inFlight.empty() && inFlight.front().tUs + 60000 <= t) {
      const Fix& f = inFlight.front();
      ASSERT_TRUE(accepted(late.updatePositionVelocity(f.tUs, f.p, f.v)));
      ASSERT_TRUE(accepted(stdLate.updatePositionVelocity(f.tUs, f.p, f.v)));
      inFlight.pop_front();
    }
    const std::int64_t h = late.timeUs() - late.horizonLagUs();
    while (!history.empty() && history.front().first < h) history.pop_front();
    while (!stdHistory.empty() && stdHistory.front().first < h) stdHistory.pop_front();
    if (k > 50) {
      ASSERT_EQ(history.front().first, h);
      ASSERT_EQ(stdLate.timeUs() - stdLate.horizonLagUs(), h);
      worst = std::max(worst, late.horizonState().minus(history.front().second).cwiseAbs().maxCoeff());
      worstStd = std::max(worstStd, stdLate.horizonState().minus(stdHistory.front().second).cwiseAbs().maxCoeff());
      ++compared;
    }
  }
  EXPECT_GT(compared, 2000);
  EXPECT_GT(deferred, 490);
  EXPECT_LT(worst, 1e-9);
  EXPECT_LT(worstStd, 1e-9);
  EXPECT_EQ(late.deferredStatus(), Status::Ok);
  EXPECT_EQ(stdLate.deferredStatus(), Status::Ok);
  EXPECT_EQ(late.unheldMeasurements(), 0u);
  EXPECT_EQ(stdLate.unheldMeasurements(), 0u);
  EXPECT_GT(ch[2].averageNis, 0.0);  // the held readings were fused, on the caller's channel
  // refused readings change nothing and are not held
  const auto before = late.state();
  const std::int64_t t = late.timeUs();
  EXPECT_EQ(late.update(t, RseMag{earth}, Vector3<double>(NAN, 0, 1), R, ch[2]), Status::NonFinite);
  EXPECT_EQ(late.update(t - 20000, RseMag{earth}, Vector3<double>(0, 0, 1), R, ch[2]), Status::OutOfOrder);
  EXPECT_EQ(late.update(t + 400000, RseMag{earth}, Vector3<double>(0, 0, 1), R, ch[2]), Status::BadTimestamp);
  EXPECT_EQ(late.state().minus(before).cwiseAbs().maxCoeff(), 0.0);
}

// A measurement too large for the horizon's payload slots (6 rows: z and R alone are 42 scalars)
// is fused on arrival, at the horizon's earlier time, and counted; a small one is held.
TEST(DelayedHorizon, AMeasurementTooLargeToHoldIsFusedOnArrivalAndCounted) {
  SimFlight flight(32, x500<double>(), 2.0);
  Delayed<double> late(delayedParams<double>(0.1));
  ASSERT_EQ(startAtTruth(late, flight), Status::Ok);
  MeasurementChannel<double> big, small;
  using Mag = MagneticFieldMeasurement<Delayed<double>::State>;
  using Pair = PositionVelocityMeasurement<Delayed<double>::State>;
  using Horizon = detail::DelayedHorizon<Delayed<double>::State, int, 1>;
  static_assert(!Horizon::fits<detail::HeldMeasurement<MeasurementChannel<double>, Pair, 6>>());
  static_assert(Horizon::fits<detail::HeldMeasurement<MeasurementChannel<double>, Mag, 3>>());
  for (int k = 0; k < 100; ++k) {
    flight.tick();
    ASSERT_EQ(late.predict(flight.timeUs(), flight.tachometers()), Status::Ok);
  }
  const std::int64_t t = late.timeUs();
  Eigen::Matrix<double, 6, 1> z;
  z << late.state().p, late.state().v;
  const Eigen::Matrix<double, 6, 6> R6 = Eigen::Matrix<double, 6, 6>::Identity();
  const Status a = late.update(t, Pair{}, z, R6, big);
  EXPECT_TRUE(accepted(a) && a != Status::Deferred) << toString(a);
  EXPECT_EQ(late.unheldMeasurements(), 1u);
  const Vector3<double> field = late.state().q.conjugate() * Mag{}.earthField;
  const Matrix3<double> R3 = Matrix3<double>::Identity() * 0.01;
  EXPECT_EQ(late.update(t, Mag{}, field, R3, small), Status::Deferred);
  EXPECT_EQ(late.unheldMeasurements(), 1u);
}

// The estimate now: fixes 100 ms late fused at the horizon and carried forward, against the
// same fixes on time and fused on arrival as if current (the undelayed filter), in hover with
// yaw steps. Carried 100 ms on the rotor model alone, the estimate stays close to the one that
// had every fix on time (measured: tilt 0.95 against 0.80 deg RMS, rate 0.033 against 0.030
// rad/s). In this gentle flight fusing on arrival costs little (0.81 deg); in dynamic flight it
// false-alarms and crashes the recovery (test_faults: LateFixes).
template <typename S> class DelayedHorizonT : public ::testing::Test {};
TYPED_TEST_SUITE(DelayedHorizonT, mars::test::Scalars);

TYPED_TEST(DelayedHorizonT, LateFixesCarriedToNowStayCloseToFixesOnTime) {
  using S = TypeParam;
  SimFlight flight(32, x500<double>(), 1.5);
  ResilientEstimator<S, 4> ideal(mars::test::x500RseParams<S>()), onArrival(mars::test::x500RseParams<S>());
  Delayed<S> late(delayedParams<S>(0.1));
  ASSERT_EQ(startAtTruth(ideal, flight), Status::Ok);
  ASSERT_EQ(startAtTruth(onArrival, flight), Status::Ok);
  ASSERT_EQ(startAtTruth(late, flight), Status::Ok);
  std::deque<Fix> inFlight;
  double sq[3][2] = {{0, 0}, {0, 0}, {0, 0}};
  long n = 0;
  for (int k = 0; k < 5000; ++k) {
    const bool gps = flight.tick();
    const std::int64_t t = flight.timeUs();
    const RotorSpeeds<S, 4> w = flight.tachometers().cast<S>();
    ASSERT_TRUE(accepted(ideal.predict(t, w)));
    ASSERT_TRUE(accepted(onArrival.predict(t, w)));
    ASSERT_TRUE(accepted(late.predict(t, w)));
    if (gps) {
      const Fix f{t, flight.gpsPosition(), flight.gpsVelocity(), flight.compass()};
      ideal.updatePositionVelocity(t, f.p.cast<S>(), f.v.cast<S>());
      ideal.updateHeading(t, S(f.psi));
      inFlight.push_back(f);
      late.updateHeading(t, S(f.psi));  // the compass is on time
      onArrival.updateHeading(t, S(f.psi));
    }
    while (!inFlight.empty() && inFlight.front().tUs + 100000 <= t) {
      const Fix& f = inFlight.front();
      EXPECT_TRUE(accepted(late.updatePositionVelocity(f.tUs, f.p.cast<S>(), f.v.cast<S>())));
      onArrival.updatePositionVelocity(f.tUs, f.p.cast<S>(), f.v.cast<S>());
      inFlight.pop_front();
    }
    if (k < 500) continue;
    const auto& x = flight.truth();
    auto acc = [&](int i, const auto& rse) {
      const Quaternion<double> q = rse.state().q.template cast<double>();
      const Vector3<double> a = quatLog(Quaternion<double>(q.conjugate() * x.q));
      sq[i][0] += a.template head<2>().squaredNorm();
      sq[i][1] += (x.Omega - rse.state().Omega.template cast<double>()).squaredNorm();
    };
    acc(0, ideal);
    acc(1, onArrival);
    acc(2, late);
    ++n;
  }
  double tilt[3], rate[3];
  for (int i = 0; i < 3; ++i) {
    tilt[i] = std::sqrt(sq[i][0] / (2.0 * n)) * 180.0 / kPi;
    rate[i] = std::sqrt(sq[i][1] / (3.0 * n));
  }
  std::printf("tilt RMS deg: on time %.2f, on arrival %.2f, delayed horizon %.2f; rate RMS rad/s: %.3f %.3f %.3f\n",
              tilt[0], tilt[1], tilt[2], rate[0], rate[1], rate[2]);
  EXPECT_LT(tilt[2], 1.3 * tilt[0]);
  EXPECT_LT(rate[2], 1.2 * rate[0]);
  EXPECT_EQ(late.health(), Health::Ok);
}

// Every refused call leaves the estimate, the horizon and what is held as they were.
TYPED_TEST(DelayedHorizonT, BadInputIsRefusedAndChangesNothing) {
  using S = TypeParam;
  Delayed<S> rse(delayedParams<S>(0.1));
  ASSERT_EQ(rse.initializeStationary(1000000, Vector3<S>(0, 0, -5), S(0)), Status::Ok);
  const RotorSpeeds<S, 4> hover = RotorSpeeds<S, 4>::Constant(x500<S>().hoverSpeed());
  std::int64_t t = 1000000;
  for (int k = 0; k < 100; ++k) ASSERT_EQ(rse.predict(t += 4000, hover), Status::Ok);
  ASSERT_EQ(rse.horizonLagUs(), 100000);
  const Vector3<S> p(0, 0, -5), v = Vector3<S>::Zero();
  ASSERT_EQ(rse.updatePositionVelocity(t - 50000, p, v), Status::Deferred);
  const auto x0 = rse.state();
  const auto h0 = rse.horizonState();
  const std::uint32_t r0 = rse.revision();
  auto unchanged = [&](const char* what) {
    EXPECT_EQ(rse.revision(), r0) << what;
    EXPECT_EQ(rse.state().minus(x0).cwiseAbs().maxCoeff(), S(0)) << what;
    EXPECT_EQ(rse.horizonState().minus(h0).cwiseAbs().maxCoeff(), S(0)) << what;
    EXPECT_EQ(rse.timeUs(), t) << what;
  };
  const S nan = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(rse.updatePositionVelocity(t - 40000, Vector3<S>(nan, 0, 0), v), Status::NonFinite);
  EXPECT_EQ(rse.updateHeading(t - 40000, nan), Status::NonFinite);
  EXPECT_EQ(rse.updatePositionVelocity(t - 60000, p, v), Status::OutOfOrder);  // older than the one held
  EXPECT_EQ(rse.updatePositionVelocity(t + 300000, p, v), Status::BadTimestamp);
  EXPECT_EQ(rse.updatePositionVelocity(-5, p, v), Status::BadTimestamp);
  EXPECT_EQ(rse.predict(t, hover), Status::BadTimeStep);
  EXPECT_EQ(rse.predict(t - 4000, hover), Status::OutOfOrder);
  RotorSpeeds<S, 4> bad = hover;
  bad(2) = nan;
  EXPECT_EQ(rse.predict(t + 4000, bad), Status::NonFinite);
  EXPECT_EQ(rse.predict(t + 4000, rse.inputFrom(hover)), Status::InvalidArgument);  // no wrench path
  unchanged("refused");
  // a jump waits for the next sample to confirm it, and is then bridged; the horizon follows
  EXPECT_EQ(rse.predict(t + 500000, hover), Status::BadTimeStep);
  unchanged("jump");
  EXPECT_EQ(rse.predict(t + 504000, hover), Status::Bridged);
  t += 504000;
  for (int k = 0; k < 40; ++k) ASSERT_EQ(rse.predict(t += 4000, hover), Status::Ok);
  EXPECT_EQ(rse.horizonLagUs(), 100000);
  EXPECT_LT(rse.state().v.norm(), S(0.5));
}

// The queue holds 16 measurements: the 17th makes the oldest be fused at once; none is lost
// without a status, and the filter goes on.
TYPED_TEST(DelayedHorizonT, AFullQueueFusesItsOldestAndNothingLocksUp) {
  using S = TypeParam;
  Delayed<S> rse(delayedParams<S>(0.12));
  ASSERT_EQ(rse.initializeStationary(0, Vector3<S>(0, 0, -5), S(0)), Status::Ok);
  const RotorSpeeds<S, 4> hover = RotorSpeeds<S, 4>::Constant(x500<S>().hoverSpeed());
  std::int64_t t = 0;
  for (int k = 0; k < 30; ++k) ASSERT_EQ(rse.predict(t += 4000, hover), Status::Ok);
  EXPECT_EQ(rse.horizonShortfalls(), 0u);
  // 30 headings stamped after the horizon (lag 120 ms): 16 held, the rest push the oldest in
  for (int k = 0; k < 30; ++k) EXPECT_EQ(rse.updateHeading(t - 100000 + 3000 * k, S(0)), Status::Deferred);
  EXPECT_TRUE(accepted(rse.deferredStatus()));
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(rse.predict(t += 4000, hover), Status::Ok);
    if (k % 5 == 0) {
      EXPECT_TRUE(accepted(rse.updatePositionVelocity(t - 110000, Vector3<S>(0, 0, -5), Vector3<S>::Zero())));
    }
  }
  EXPECT_TRUE(accepted(rse.deferredStatus())) << toString(rse.deferredStatus());
  EXPECT_EQ(rse.health(), Health::Ok);
  // a line too short for the delay says so: 32 samples of 4 ms hold 128 ms, not 200
  RseParams<S, 4> longer = rse.params();
  longer.aiding.fixDelayS = S(0.2);
  rse.setParams(longer);
  for (int k = 0; k < 60; ++k) ASSERT_EQ(rse.predict(t += 4000, hover), Status::Ok);
  EXPECT_GT(rse.horizonShortfalls(), 0u);
  EXPECT_EQ(rse.horizonLagUs(), 128000);
}

// Switching the delay off makes the horizon catch up with what it held; a GPS outage longer
// than the line does not lock the filter out.
TYPED_TEST(DelayedHorizonT, SwitchingOffAndOutagesLeaveAWorkingFilter) {
  using S = TypeParam;
  SimFlight flight(33);
  Delayed<S> rse(delayedParams<S>(0.08));
  ASSERT_EQ(startAtTruth(rse, flight), Status::Ok);
  std::deque<Fix> inFlight;
  int candidates = 0;
  for (int k = 0; k < 3000; ++k) {
    const bool gps = flight.tick();
    const std::int64_t t = flight.timeUs();
    ASSERT_TRUE(accepted(rse.predict(t, flight.tachometers().cast<S>())));
    const bool outage = k > 1000 && k < 1500;  // 2 s without fixes
    if (gps) {
      EXPECT_TRUE(accepted(rse.updateHeading(t, S(flight.compass()))));  // on time
    }
    if (gps && !outage) inFlight.push_back(Fix{t, flight.gpsPosition(), flight.gpsVelocity(), 0.0});
    while (!inFlight.empty() && inFlight.front().tUs + 80000 <= t) {
      const Status f =
          rse.updatePositionVelocity(inFlight.front().tUs, inFlight.front().p.cast<S>(), inFlight.front().v.cast<S>());
      // after the outage the first fix is held as the re-acquisition's candidate (Rejected)
      EXPECT_TRUE(accepted(f) || (f == Status::Rejected && ++candidates == 1)) << toString(f) << " at " << k;
      inFlight.pop_front();
    }
    if (k == 2000) {
      RseParams<S, 4> off = rse.params();
      off.aiding.fixDelayS = S(0);
      rse.setParams(off);
      EXPECT_EQ(rse.horizonLagUs(), 0);
      EXPECT_EQ(rse.state().minus(rse.horizonState()).cwiseAbs().maxCoeff(), S(0));
    }
  }
  EXPECT_EQ(rse.health(), Health::Ok);
  const Quaternion<double> q = rse.state().q.template cast<double>();
  EXPECT_LT(quatLog(Quaternion<double>(q.conjugate() * flight.truth().q)).template head<2>().norm(), 0.05);
  EXPECT_LT((rse.state().p.template cast<double>() - flight.truth().p).norm(), 0.2);
}

}  // namespace
