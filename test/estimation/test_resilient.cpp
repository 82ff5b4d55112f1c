// Accuracy, convergence and robustness of the resilient state estimator.
#include <gtest/gtest.h>

#include <limits>

#include <Eigen/Dense>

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

// The default propagation interval against every-step propagation (RseParams::
// propagationInterval 1) over a minute of noisy hover with fixes: the estimate and covariance
// stay close, and both meet the same accuracy; the covariance is current after every fix.
TYPED_TEST(Rse, DecimatedCovariancePropagationMatchesEveryStepPropagation) {
  using S = TypeParam;
  auto every = mars::test::x500RseParams<S>();
  every.propagationInterval = 1;
  const auto decimated = mars::test::x500RseParams<S>();
  ASSERT_GT(decimated.propagationInterval, 1);
  RseRun<S> a(7, every), b(7, decimated);
  ASSERT_EQ(a.start(), Status::Ok);
  ASSERT_EQ(b.start(), Status::Ok);
  double worstAtt = 0, worstP = 0;
  int worstIndex = -1;
  mars::test::RseRunStats sa, sb;
  for (int k = 0; k < 250 * 60; ++k) {
    const bool gps = a.step();
    ASSERT_EQ(b.step(), gps);
    const Vector3<double> ea = a.attitudeError(), eb = b.attitudeError();
    if (k >= 250 * 5) {
      sa.rollPitchSq += ea.x() * ea.x() + ea.y() * ea.y();
      sb.rollPitchSq += eb.x() * eb.x() + eb.y() * eb.y();
      ++sa.samples, ++sb.samples;
    }
    worstAtt = std::max(worstAtt, (ea - eb).norm());
    if (gps) {
      const auto Pa = a.rse.covariance().template cast<double>(), Pb = b.rse.covariance().template cast<double>();
      const auto d = (Pa.diagonal() - Pb.diagonal()).cwiseQuotient(Pa.diagonal()).cwiseAbs();
      int at = 0;
      if (d.maxCoeff(&at) > worstP) worstP = d(at), worstIndex = at;
    }
  }
  std::printf(
      "propagation interval %d vs 1: worst attitude difference %.5f rad, worst relative variance "
      "difference %.4f (tangent index %d); roll/pitch RMSE %.4f vs %.4f rad\n",
      decimated.propagationInterval, worstAtt, worstP, worstIndex, sb.rollPitchRmse(), sa.rollPitchRmse());
  EXPECT_LT(worstAtt, 0.005);
  EXPECT_LT(worstP, 0.1);  // the body-rate variance: 8% measured (its noise enters at the end of the interval)
  EXPECT_LE(sb.rollPitchRmse(), 0.02);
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
// RseParams::torqueModelError widens the body-rate band in proportion to the modelled torque:
// in hover (no torque) the gyro prediction's covariance is the same with and without it, with a
// roll torque it is larger, and only on the axes that carry torque.
TYPED_TEST(Rse, TorqueModelErrorWidensTheRateBandWithTheTorqueOnly) {
  using S = TypeParam;
  const auto gyroVariance = [](S e, S differential) {
    RseParams<S, 4> p;
    p.airframe = x500<S>();
    p.torqueModelError = e;
    ResilientEstimator<S, 4> rse(p);
    EXPECT_EQ(rse.initializeStationary(1000000, Vector3<S>(0, 0, -5), S(0)), Status::Ok);
    RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(p.airframe.hoverSpeed());
    for (int i = 0; i < 4; ++i) w(i) += p.airframe.rotors[i].position.y() > S(0) ? -differential : differential;
    for (int k = 1; k <= 25; ++k) {  // 0.1 s with fixes at 50 Hz (the aided band)
      EXPECT_EQ(rse.predict(1000000 + 4000 * k, w), Status::Ok);
      if (k % 5 == 0) {
        EXPECT_TRUE(accepted(rse.updatePositionVelocity(1000000 + 4000 * k, Vector3<S>(0, 0, -5), Vector3<S>::Zero())));
      }
    }
    const ImuPrediction<S> h = rse.imuPrediction();
    return Vector3<S>(h.covariance.template topLeftCorner<3, 3>().diagonal());
  };
  const Vector3<S> hover0 = gyroVariance(S(0), S(0)), hover1 = gyroVariance(S(0.1), S(0));
  EXPECT_LT((hover1 - hover0).cwiseAbs().maxCoeff(), S(1e-4) * hover0.maxCoeff());
  const Vector3<S> roll0 = gyroVariance(S(0), S(40)), roll1 = gyroVariance(S(0.1), S(40));
  EXPECT_GT(roll1.x(), S(1.02) * roll0.x());  // roll torque: the roll-rate band widens (5% here)
  EXPECT_LT(std::abs(roll1.z() - roll0.z()), S(0.05) * roll0.z());
}

// A vehicle whose rotors carry angular momentum (J_r = 6e-5 kg m^2, about an x500 propeller):
// yaw steps of 1.2 rad every 2 s make the rotors' spin-up reaction the largest yaw torque. The
// RSE that knows J_r (the rotor accelerations from its tachometers) follows the yaw rate; the
// one that does not (eqs. 1-2 only) lags it.
TYPED_TEST(Rse, RotorInertiaTorqueFromTachometersFollowsYawSteps) {
  using S = TypeParam;
  Airframe<double, 4> truth = x500<double>();
  truth.rotor.rotorInertia = 6e-5;
  const auto yawRateRmse = [&](double jr, double* nees) {
    auto p = mars::test::x500RseParams<S>();
    p.airframe.rotor.rotorInertia = S(jr);
    RseRun<S> run(11, truth, p, 2.0);
    run.strict = jr > 0;  // without J_r the heading gate may refuse fixes
    EXPECT_EQ(run.start(), Status::Ok);
    double sq = 0, nz = 0;
    long n = 0;
    for (int k = 0; k < 250 * 20; ++k) {
      run.step();
      if (k < 250 * 3) continue;
      const double e = run.rateError().z();
      sq += e * e;
      nz += e * e /
            double(run.rse.covariance()(ResilientEstimator<S, 4>::State::kRate + 2,
                                        ResilientEstimator<S, 4>::State::kRate + 2));
      ++n;
    }
    *nees = nz / double(n);
    if (jr == 0) std::printf("without J_r: %d fixes refused\n", run.refused);
    return std::sqrt(sq / double(n));
  };
  double neesWith = 0, neesWithout = 0;
  const double with = yawRateRmse(6e-5, &neesWith), without = yawRateRmse(0, &neesWithout);
  std::printf("yaw-rate RMSE with J_r %.4f rad/s (NEES %.2f), without %.4f rad/s (NEES %.2f)\n", with, neesWith,
              without, neesWithout);
  EXPECT_LT(with, 0.5 * without);
  EXPECT_LT(neesWith, 3.0);  // its band covers what is left
}

// The rotor accelerations behind the rotor-inertia torque: a steady ramp of the tachometers is
// read at its slope; a refused sample leaves them as they were; after a gap longer than
// rotorAccelerationMaxGapS the next accepted sample restarts them from its own difference
// quotient; and the spin-up shows in the yaw torque the RSE predicts with (rotor 1 is CCW:
// nose-right, +z).
TYPED_TEST(Rse, RotorAccelerationsFromTachometers) {
  using S = TypeParam;
  auto p = mars::test::x500RseParams<S>();
  p.airframe.rotor.rotorInertia = S(6e-5);
  ResilientEstimator<S, 4> rse(p);
  ASSERT_EQ(rse.initializeStationary(1000000, Vector3<S>(0, 0, -5), S(0)), Status::Ok);
  RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(p.airframe.hoverSpeed());
  std::int64_t t = 1000000;
  for (int k = 0; k < 50; ++k) {  // 0.2 s of rotor 1 spinning up at 500 rad/s^2
    t += 4000;
    w(0) += S(2);
    ASSERT_TRUE(accepted(rse.predict(t, w)));
  }
  EXPECT_NEAR(rse.rotorAccelerations()(0), S(500), S(1));
  EXPECT_NEAR(rse.rotorAccelerations()(1), S(0), S(1e-3));
  const S tauWith = rse.currentInput().u.torque.z();
  const RotorSpeeds<S, 4> before = rse.rotorAccelerations();
  RotorSpeeds<S, 4> bad = w;
  bad(2) = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(rse.predict(t + 4000, bad), Status::NonFinite);
  EXPECT_EQ(rse.rotorAccelerations(), before);
  // the same speeds and state without a rotor inertia: the yaw torque differs by J_r * 500 N m
  auto q = p;
  q.airframe.rotor.rotorInertia = S(0);
  ResilientEstimator<S, 4> plain(q);
  ASSERT_EQ(plain.initialize(t, rse.state(), rse.covariance()), Status::Ok);
  EXPECT_NEAR(tauWith - plain.inputFrom(w).u.torque.z(), S(6e-5 * 500), S(2e-4));
  // 0.2 s without a sample, then rotor 1 100 rad/s faster: the jump waits for confirmation
  // (BadTimeStep, nothing changed), the next sample bridges the gap and restarts the rotor
  // accelerations from its own difference quotient, 100 rad/s over 0.204 s
  const RotorSpeeds<S, 4> held = rse.rotorAccelerations();
  t += 200000;
  w(0) += S(100);
  EXPECT_EQ(rse.predict(t, w), Status::BadTimeStep);
  EXPECT_EQ(rse.rotorAccelerations(), held);
  t += 4000;
  ASSERT_TRUE(accepted(rse.predict(t, w)));
  EXPECT_NEAR(rse.rotorAccelerations()(0), S(100 / 0.204), S(1));
  t += 4000;
  ASSERT_TRUE(accepted(rse.predict(t, w)));  // steady again: the low-pass decays towards 0
  EXPECT_LT(rse.rotorAccelerations()(0), S(100 / 0.204) * S(0.5));
}

/// Two estimators from hover at the same state, one with a 20 ms tachometer delay.
template <typename S> struct DelayedAndNot {
  static RseParams<S, 4> withDelay(S d) {
    auto p = mars::test::x500RseParams<S>();
    p.tachometerDelayS = d;
    return p;
  }
  ResilientEstimator<S, 4> rse{withDelay(S(0.02))}, undelayed{withDelay(S(0))};
  DelayedAndNot() {
    EXPECT_EQ(rse.initializeStationary(1000000, Vector3<S>(0, 0, -5), S(0)), Status::Ok);
    EXPECT_EQ(undelayed.initializeStationary(1000000, Vector3<S>(0, 0, -5), S(0)), Status::Ok);
  }
};

// A tachometer delay (RseParams::tachometerDelayS): the wrench comes from the speeds extrapolated
// to now, omega + delay * domega/dt, with the same rotor model as for the speeds themselves; the
// extrapolation's noise widens the wrench covariance; no delay, no extrapolation.
TYPED_TEST(Rse, TachometerDelayExtrapolatesTheRotorSpeeds) {
  using S = TypeParam;
  DelayedAndNot<S> e;
  auto& [rse, undelayed] = e;
  RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(rse.params().airframe.hoverSpeed());
  std::int64_t t = 1000000;
  for (int k = 0; k < 50; ++k) {  // rotors 1 and 3 speed up at 500 rad/s^2
    t += 4000;
    w(0) += S(2);
    w(2) += S(2);
    ASSERT_TRUE(accepted(rse.predict(t, w)));
    ASSERT_TRUE(accepted(undelayed.predict(t, w)));
  }
  EXPECT_NEAR(rse.rotorAccelerations()(0), S(500), S(1));
  // the same sequence without the delay: the same hold and model-error terms, no extrapolation noise
  EXPECT_GT(rse.currentInput().covariance(2, 2), S(1.01) * undelayed.currentInput().covariance(2, 2));
  ResilientEstimator<S, 4> plain(undelayed.params());
  ASSERT_EQ(plain.initialize(t, rse.state(), rse.covariance()), Status::Ok);
  RotorSpeeds<S, 4> ahead = w;
  ahead(0) += S(0.02 * 500);
  ahead(2) += S(0.02 * 500);
  const RseInput<S> now = rse.currentInput(), expected = plain.inputFrom(ahead), late = plain.inputFrom(w);
  const S tol = mars::test::tol<S>(1e-9, 1e-4);
  EXPECT_LT((now.u.force - expected.u.force).norm(), tol * expected.u.force.norm());
  EXPECT_LT((now.u.torque - expected.u.torque).norm(), S(0.01) * (late.u.torque - expected.u.torque).norm());
  // without a delay nothing is extrapolated (and, without a rotor inertia, nothing differentiated)
  EXPECT_EQ(undelayed.rotorAccelerations(), (RotorSpeeds<S, 4>::Zero()));
}

// Lagged tachometers (ESC telemetry, a first-order lag of 15 ms) and a rotor inertia: with
// RseParams::tachometerDelayS the speeds are extrapolated to now, and so are the accelerations
// behind the rotor-inertia torque (their filtered rate of change times the delay). Before the
// accelerations were extrapolated the spin-up torque came as late as the readings: on the shared
// real 5-inch flight okt25 the RSE's yaw rate fell behind the gyro at a yaw onset by 1.6 rad/s
// in 22 ms, and the residual alarmed. Here: yaw steps of a vehicle whose yaw is mostly spin-up
// torque; the yaw-rate error with the delay compensated is near that with tachometers that do
// not lag at all.
TYPED_TEST(Rse, LaggedTachometersGiveTheRotorInertiaTorqueOfNow) {
  using S = TypeParam;
  Airframe<double, 4> truth = x500<double>();
  truth.rotor.rotorInertia = 6e-5;
  const auto yawRateRmse = [&](double lagS) {
    sim::SensorProfile sensors = sim::SensorProfile::sitl();
    sensors.tachLagS = lagS;
    auto p = mars::test::x500RseParams<S>();
    p.airframe.rotor.rotorInertia = S(6e-5);
    p.tachometerDelayS = S(lagS);
    RseRun<S> run(11, truth, p, 2.0, sensors);
    run.strict = false;
    EXPECT_EQ(run.start(), Status::Ok);
    double sq = 0;
    long n = 0;
    for (int k = 0; k < 250 * 20; ++k) {
      run.step();
      if (k < 250 * 3) continue;
      sq += run.rateError().z() * run.rateError().z();
      ++n;
    }
    return std::sqrt(sq / double(n));
  };
  const double unlagged = yawRateRmse(0), lagged = yawRateRmse(0.015);
  std::printf("yaw-rate RMSE: tachometers without lag %.4f rad/s, lagged 15 ms and compensated %.4f rad/s\n", unlagged,
              lagged);
  EXPECT_LT(lagged, 1.75 * unlagged);  // 0.087 against 0.057 rad/s (0.117 before the accelerations were extrapolated)
}

// An IMU off the centre of mass (Airframe::imuPosition r) senses Omega_dot x r + Omega x (Omega x r)
// besides the centre's specific force: the prediction adds it (Omega_dot from the held torque and
// the rigid body), and the torque's uncertainty widens the accelerometer band through the arm.
// Measured on the shared real 5-inch flights: the IMU 1.2 cm left of the centre of mass, 1.4 m/s^2
// at a yaw onset, 3-5 sigma of accelerometer residual and an alarm without it.
TYPED_TEST(Rse, AnImuOffTheCentreOfMassIsPredictedWithItsLeverArm) {
  using S = TypeParam;
  auto p = mars::test::x500RseParams<S>();
  auto q = p;
  const Vector3<S> r(S(0.05), S(-0.03), S(-0.04));
  q.airframe.imuPosition = r;
  ResilientEstimator<S, 4> centre(p), off(q);
  typename ResilientEstimator<S, 4>::State x;
  x.p = Vector3<S>(0, 0, -5);
  x.Omega = Vector3<S>(S(0.5), S(-0.3), S(4));
  const auto P = centre.covarianceFrom(InitSigmas<S>{});
  ASSERT_EQ(centre.initialize(1000000, x, P), Status::Ok);
  ASSERT_EQ(off.initialize(1000000, x, P), Status::Ok);
  RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(p.airframe.hoverSpeed());
  w(0) += S(60);  // a yaw and roll/pitch torque
  w(3) -= S(40);
  ASSERT_TRUE(accepted(centre.predict(1004000, w)));
  ASSERT_TRUE(accepted(off.predict(1004000, w)));
  const ImuPrediction<S> a = centre.imuPrediction(), b = off.imuPrediction();
  ASSERT_TRUE(a.valid && b.valid);
  const auto& y = off.state();
  const Vector3<S> tau = off.currentInput().u.torque + y.torque;
  const Matrix3<S> J = q.airframe.inertia;
  const Vector3<S> OmDot = J.inverse() * (tau - y.Omega.cross(J * y.Omega));
  const Vector3<S> expected = OmDot.cross(r) + y.Omega.cross(y.Omega.cross(r));
  const S tol = mars::test::tol<S>(1e-9, 2e-4);
  EXPECT_LT((b.accel - a.accel - expected).norm(), tol * (S(1) + expected.norm())) << expected.transpose();
  EXPECT_GT(expected.norm(), S(0.5));  // m/s^2: the arm matters at 4 rad/s
  EXPECT_EQ(b.gyro, a.gyro);
  // the band: the rate's and the torque's uncertainty through the arm widen every accelerometer axis
  for (int k = 3; k < 6; ++k) EXPECT_GT(b.covariance(k, k), a.covariance(k, k)) << k;
  EXPECT_LT((b.covariance - b.covariance.transpose()).norm(), tol * b.covariance.norm());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<S, 6, 6>> es(b.covariance);
  EXPECT_GT(es.eigenvalues().minCoeff(), S(0));
  // means alone (the normaliser reused): the same accelerometer prediction
  EXPECT_LT((off.imuPrediction(false).accel - b.accel).norm(), tol);
}

// Speeds that are the rotors' now (the motor model's while the tachometers are silent) are not
// extrapolated again: predictCurrent with the delay forms the wrench predict forms without it.
TYPED_TEST(Rse, PredictCurrentDoesNotExtrapolateOverTheDelay) {
  using S = TypeParam;
  DelayedAndNot<S> e;
  auto& [rse, undelayed] = e;
  RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(rse.params().airframe.hoverSpeed());
  const RotorSpeeds<S, 4> sigma = RotorSpeeds<S, 4>::Constant(S(2));
  std::int64_t t = 1000000;
  for (int k = 0; k < 50; ++k) {
    t += 4000;
    w(0) += S(2);
    w(2) += S(2);
    ASSERT_TRUE(accepted(rse.predictCurrent(t, w, sigma)));
    ASSERT_TRUE(accepted(undelayed.predict(t, w, sigma)));
  }
  const S tol = mars::test::tol<S>(1e-9, 1e-4);
  EXPECT_LT((rse.currentInput().u.force - undelayed.currentInput().u.force).norm(),
            tol * undelayed.currentInput().u.force.norm());
  EXPECT_LT((rse.state().Omega - undelayed.state().Omega).norm(), tol);
  EXPECT_EQ(rse.predictCurrent(t + 4000, w, RotorSpeeds<S, 4>::Constant(S(-1))), Status::InvalidArgument);
}
}  // namespace
