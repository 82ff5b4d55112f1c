// Fault tolerance of the estimators (issue 19): gaps in every stream, time stamps at the
// extremes and in the future, degenerate quaternions, single finite outliers, and health.
// Each test reproduces a failure measured on 4e36add, in float and double.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <utility>

#include <mars/mars.hpp>

#include "../scalar_types.hpp"
#include "../support/sim_flight.hpp"

namespace {
using namespace mars;

template <typename S> class Faults : public ::testing::Test {};
TYPED_TEST_SUITE(Faults, mars::test::Scalars);

template <typename S> RseParams<S, 4> x500Rse() {
  RseParams<S, 4> p;
  p.airframe = x500<S>();
  return p;
}

/// The RSE and the standard estimator flown on the simulated x500 for `seconds`; hooks may
/// corrupt or drop each sensor sample. Returns the final position and tilt error of the RSE.
template <typename S> struct Flight {
  ResilientEstimator<S, 4> rse{x500Rse<S>()};
  StandardEstimator<S> std{};
  test::SimFlight sim{7};
  int refused{0};  ///< calls not accepted after the first good sample following a fault

  Flight() {
    Estimate<S> e;
    e.timeUs = sim.timeUs();
    e.p = sim.truth().p.template cast<S>();
    e.v = sim.truth().v.template cast<S>();
    e.q = sim.truth().q.template cast<S>();
    e.Omega = sim.truth().Omega.template cast<S>();
    EXPECT_EQ(rse.initialize(e), Status::Ok);
    ImuNavState<S> x;
    x.p = e.p;
    x.v = e.v;
    x.q = e.q;
    EXPECT_EQ(std.initialize(e.timeUs, x, std.covarianceFrom(InitSigmas<S>{})), Status::Ok);
  }
  /// One tick; tach/imu/gps are called unless the predicates drop them; returns the statuses.
  template <typename Drop> void run(double seconds, Drop drop) {
    const std::int64_t end = sim.timeUs() + std::int64_t(seconds * 1e6);
    while (sim.timeUs() < end) {
      const bool gpsDue = sim.tick();
      const std::int64_t t = sim.timeUs();
      RotorSpeeds<S, 4> w = sim.tachometers().template cast<S>();
      Vector3<S> p = sim.gpsPosition().template cast<S>();
      const Vector3<S> v = sim.gpsVelocity().template cast<S>();
      const ImuSample<double> imu = sim.imu();
      std::int64_t tt = t, tg = t;
      const int what = drop(t, w, p, tt, tg);  // bit 0 drop tach, 1 drop imu, 2 drop gps, 8: expect refusal ok
      if (!(what & 1)) count(rse.predict(tt, w), what);
      if (!(what & 2))
        count(std.predict(t, ImuSample<S>{imu.gyro.template cast<S>(), imu.accel.template cast<S>()}), what);
      if (gpsDue && !(what & 4)) {
        count(rse.updatePositionVelocity(tg, p, v), what | 16);
        count(std.updatePositionVelocity(tg, p, v), what | 16);
        count(rse.updateHeading(tg, S(sim.compass())), what | 16);
        count(std.updateHeading(tg, S(sim.compass())), what | 16);
      }
    }
  }
  /// One tick, both estimators predicted (each must accept); returns whether a fix is due.
  bool predictBoth() {
    const bool gpsDue = sim.tick();
    const std::int64_t t = sim.timeUs();
    const ImuSample<double> imu = sim.imu();
    EXPECT_TRUE(accepted(rse.predict(t, sim.tachometers().template cast<S>())));
    EXPECT_TRUE(accepted(std.predict(t, ImuSample<S>{imu.gyro.template cast<S>(), imu.accel.template cast<S>()})));
    return gpsDue;
  }
  void count(Status s, int what) {
    if (what & 8) return;                              // the faulty sample itself
    if ((what & 16) && s == Status::Rejected) return;  // a gated fix is not a lock-out
    if (!accepted(s)) ++refused;
  }
  double positionError() const { return (rse.state().p.template cast<double>() - sim.truth().p).norm(); }
  double tiltError() const {
    const Vector3<double> zt = sim.truth().q * Vector3<double>::UnitZ();
    const Vector3<double> ze = rse.state().q.template cast<double>() * Vector3<double>::UnitZ();
    return std::acos(std::clamp(zt.dot(ze), -1.0, 1.0));
  }
};

constexpr int kNone = 0;

// 4e36add: a tachometer gap > maxDt made every later prediction BadTimeStep until initialize().
TYPED_TEST(Faults, EveryStreamResumesAfterAGapOfAnyLength) {
  using S = TypeParam;
  for (double gap : {0.104, 0.5, 2.0, 3.0, 5.0, 8.0}) {
    for (int stream : {1, 2, 4, 7}) {  // tachometers, IMU, GPS/compass, all
      // 9964884 (the 21-state RSE): 5 s without GPS and compass, tachometers running, left 36 deg
      // of tilt error 10 s later, explained by a 22 m/s wind and a 4.5 N force disturbance; the
      // attitude is now re-acquired level once its tilt sigma passes 0.7 rad (after about 3 s here).
      Flight<S> f;
      f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
      const std::int64_t from = f.sim.timeUs(), to = from + std::int64_t(gap * 1e6);
      bool first = true;
      f.run(gap + 10.0, [&](std::int64_t t, auto&, auto&, auto&, auto&) {
        if (t < to) return stream | 8;  // during the gap the other streams may run ahead of a frozen clock
        if (first) {                    // the first sample after the gap may be refused (it confirms the jump)
          first = false;
          return 8;
        }
        return kNone;
      });
      EXPECT_EQ(f.refused, 0) << "gap " << gap << " s, stream " << stream;
      EXPECT_GT(f.rse.timeUs(), to + 4000000) << "gap " << gap << " s, stream " << stream;
      EXPECT_GT(f.std.timeUs(), to + 4000000) << "gap " << gap << " s, stream " << stream;
      // back on track 10 s after the gap (measured worst: 0.23 m and 0.6 deg after 5 s without
      // GPS; bridging a 5 s tachometer gap on the held wrench instead of re-anchoring left 76 deg).
      // The tilt bound is 3 deg since the wind density of turbulence (0.4 m/s/sqrt(s), for 6 m/s
      // of wind): in this calm hover the wandering wind estimate costs tilt, worst 2.4 deg after
      // a 0.5 s gap (under 2 deg with the calm-air density 0.1)
      std::printf("gap %.3f s, stream %d: RSE position error %.3f m, tilt error %.2f deg 10 s later\n", gap, stream,
                  f.positionError(), f.tiltError() * 180 / kPi);
      EXPECT_LT(f.positionError(), 0.5) << "gap " << gap << " s, stream " << stream;
      EXPECT_LT(f.tiltError(), 3.0 * kPi / 180) << "gap " << gap << " s, stream " << stream;
    }
  }
}

// 5628dc2: without aiding the RSE's covariance grew without bound (exponentially, through the
// linearised rotor and drag terms) until it overflowed: after 46 s of hover without fixes (float;
// 383 s in double) every prediction was refused as NonFinite, and when the fixes came back they
// were gated and the predictions Singular, for good (10 s of good fixes did not bring it back).
// Every variance is now held under its state's ceiling (kMaxSigma), so the filter stays finite
// and its lost attitude is seen; a fix whose prior variance dwarfs its own resets position and
// velocity to it (the update would cancel catastrophically, in float first), and the RSE's
// confirmed fix restarts it even when the lost covariance refuses the update (float: Singular).
TYPED_TEST(Faults, ALongLossOfAidingNeverLocksAnEstimatorOut) {
  using S = TypeParam;
  Flight<S> f;
  f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
  const std::int64_t to = f.sim.timeUs() + 150000000;  // 150 s without GPS and compass
  bool finite = true;
  f.run(150.0, [&](std::int64_t t, auto&, auto&, auto&, auto&) {
    finite = finite && f.rse.covariance().allFinite() && f.std.covariance().allFinite();
    return t < to ? 4 : kNone;
  });
  EXPECT_TRUE(finite);
  EXPECT_EQ(f.refused, 0) << "predictions refused during the outage";
  EXPECT_TRUE(f.rse.attitudeLost());
  f.refused = 0;
  f.run(10.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
  EXPECT_EQ(f.refused, 0) << "calls refused after the outage";
  EXPECT_FALSE(f.rse.attitudeLost());
  std::printf("150 s without aiding, 10 s of fixes: RSE position error %.3f m, tilt error %.2f deg\n",
              f.positionError(), f.tiltError() * 180 / kPi);
  EXPECT_LT(f.positionError(), 0.5);
  EXPECT_LT(f.tiltError(), 2.0 * kPi / 180);
}

// After a long loss of aiding the attitude is lost (tilt sigma beyond reacquireTiltSigma) and the
// covariance bounds nothing: a fix 10 km off passes the gate of the lost filter. A fix restarts
// the filter only when the next one confirms it: the outlier restarts nothing, two good ones
// re-acquire (Reanchored, once).
TYPED_TEST(Faults, ALostAttitudeIsReacquiredByAGoodFixNotByAnOutlier) {
  using S = TypeParam;
  Flight<S> f;
  f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
  EXPECT_FALSE(f.rse.attitudeLost());
  f.run(6.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return 4; });  // no GPS, no compass
  ASSERT_TRUE(f.rse.attitudeLost());
  const std::int64_t t = f.rse.timeUs();
  const Vector3<S> far = f.sim.gpsPosition().template cast<S>() + Vector3<S>(S(10000), S(0), S(0));
  EXPECT_EQ(f.rse.updatePositionVelocity(t, far, Vector3<S>::Zero()), Status::Rejected);
  EXPECT_TRUE(f.rse.attitudeLost());
  f.run(10.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
  EXPECT_FALSE(f.rse.attitudeLost());
  EXPECT_EQ(f.refused, 0);
  EXPECT_LT(f.positionError(), 0.5);
  EXPECT_LT(f.tiltError(), 3.0 * kPi / 180);  // measured 2.1 deg (the wind density, above)
  // the first good fix after the loss says so
  Flight<S> g;
  g.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
  g.run(6.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return 4; });
  const Status first = g.rse.updatePositionVelocity(g.rse.timeUs(), g.sim.gpsPosition().template cast<S>(),
                                                    g.sim.gpsVelocity().template cast<S>());
  EXPECT_EQ(first, Status::Rejected);  // held, awaiting confirmation
  g.run(0.2, [](std::int64_t, auto&, auto&, auto&, auto&) { return 4; });
  const Status second = g.rse.updatePositionVelocity(g.rse.timeUs(), g.sim.gpsPosition().template cast<S>(),
                                                     g.sim.gpsVelocity().template cast<S>());
  EXPECT_EQ(second, Status::Reanchored);
  EXPECT_FALSE(g.rse.attitudeLost());
  // the heading of a lost filter is as lost as its tilt; it keeps its variance, so the compass
  // fix that follows corrects it in one step
  EXPECT_TRUE(accepted(g.rse.updateHeading(g.rse.timeUs(), S(g.sim.compass()))));
  EXPECT_NEAR(yawOf(g.rse.state().q), S(yawOf(g.sim.truth().q)), S(0.1));
}

// Real 5-inch flights (issue 20): a torque-model error spun the RSE to 60-150 rad/s for seconds,
// Diverged but never recovered; the disturbance states it had driven (5 m/s of wind indoors, 17
// rad/s^2 of torque) spun a restart again. A spin beyond maxBodyRate is a lost attitude: detection
// pauses, two consistent fixes re-acquire it level, and the disturbances restart from their priors.
TYPED_TEST(Faults, ASpinningEstimateIsReacquiredWithItsDisturbancesReset) {
  using S = TypeParam;
  using Rse = ResilientEstimator<S, 4>;
  Rse rse(x500Rse<S>());
  typename Rse::State x;
  x.p = Vector3<S>(0, 0, -5);
  x.q = quatFromEuler(S(0.4), S(-0.3), S(1.0));
  x.Omega = Vector3<S>(S(40), S(-20), S(5));  // beyond maxBodyRate (35 rad/s)
  x.wind = Vector3<S>(S(5), S(-3), S(0));
  x.torque = Vector3<S>(S(0.3), S(0.2), S(0));
  ASSERT_EQ(rse.initialize(1000000, x, rse.covarianceFrom(InitSigmas<S>{})), Status::Ok);
  EXPECT_TRUE(rse.attitudeLost());
  EXPECT_EQ(rse.health(), Health::Diverged);
  const Vector3<S> p(0, 0, -5), v = Vector3<S>::Zero();
  EXPECT_EQ(rse.updatePositionVelocity(1000000, p, v), Status::Rejected);  // held until the next confirms it
  EXPECT_EQ(rse.updatePositionVelocity(1020000, p, v), Status::Reanchored);
  EXPECT_FALSE(rse.attitudeLost());
  EXPECT_EQ(rse.state().Omega, Vector3<S>::Zero());
  EXPECT_GT((rse.state().q * Vector3<S>::UnitZ()).z(), S(1) - S(1e-6));  // level
  EXPECT_NEAR(yawOf(rse.state().q), S(1.0), S(1e-4));                    // the heading is kept
  EXPECT_EQ(rse.wind(), Vector3<S>::Zero());
  EXPECT_EQ(rse.torqueDisturbance(), Vector3<S>::Zero());
  EXPECT_NE(rse.health(), Health::Diverged);
  // a lost tilt (no spin) keeps the disturbances: they were estimated before the fixes stopped
  x.Omega.setZero();
  Rse kept(x500Rse<S>());
  InitSigmas<S> wide{};
  wide.attitude = S(1.0);
  ASSERT_EQ(kept.initialize(1000000, x, kept.covarianceFrom(wide)), Status::Ok);
  ASSERT_TRUE(kept.attitudeLost());
  EXPECT_EQ(kept.updatePositionVelocity(1000000, p, v), Status::Rejected);
  EXPECT_EQ(kept.updatePositionVelocity(1020000, p, v), Status::Reanchored);
  EXPECT_NEAR(kept.wind().x(), S(5), S(0.5));
}

/// Flies `f` for `seconds`, position/velocity fixes offset by `offset`; returns the largest
/// attitude step one fix made and the time (s from the start) of the first Reanchored (-1: none).
template <typename S> std::pair<double, double> flyFixes(Flight<S>& f, double seconds, const Vector3<S>& offset) {
  const std::int64_t start = f.sim.timeUs(), end = start + std::int64_t(seconds * 1e6);
  double worstStep = 0, reanchoredS = -1;
  while (f.sim.timeUs() < end) {
    const bool gpsDue = f.sim.tick();
    const std::int64_t t = f.sim.timeUs();
    EXPECT_TRUE(accepted(f.rse.predict(t, f.sim.tachometers().template cast<S>())));
    if (!gpsDue) continue;
    const Quaternion<S> before = f.rse.state().q;
    const Status s = f.rse.updatePositionVelocity(t, f.sim.gpsPosition().template cast<S>() + offset,
                                                  f.sim.gpsVelocity().template cast<S>());
    if (s == Status::Reanchored && reanchoredS < 0) reanchoredS = double(t - start) * 1e-6;
    if (s != Status::Reanchored) worstStep = std::max(worstStep, double(before.angularDistance(f.rse.state().q)));
    (void)f.rse.updateHeading(t, S(f.sim.compass()));
  }
  return {worstStep, reanchoredS};
}

// Real 5-inch flight (issue 20, okt25 with okt24's coefficients): the gate rejected the fixes
// for 0.42 s while the dead-reckoned velocity drifted, then took one that turned the attitude by
// 2.65 rad in a single linearised update; the estimate stayed 50-90 deg off for 2.5 s. An update
// beyond 0.35 rad is refused (Nonlinear), and a run of fixes refused for their velocity
// re-acquires the attitude after reacquireAfterRejectedS; a position jump with a consistent
// velocity does not (reacquireAfterS takes it).
TYPED_TEST(Faults, FixesRejectedForTheirVelocityReacquireTheAttitudeInsteadOfAHugeStep) {
  using S = TypeParam;
  // an overconfident dead-reckoned velocity 3 m/s off (as a tilt error integrated for 0.4 s leaves
  // it), with the disturbances pinned (the fixes are rejected: 1.04 rad in one update before
  // reacquireAfterRejectedS) or free (the first fix is accepted: it turned the attitude by 0.54 rad
  // and a 33 m/s wind and a 4.7 N force held the 35 deg tilt error for good, health Ok, before
  // AidingParams::maxAttitudeStep)
  for (const bool pinned : {true, false}) {
    Flight<S> f;
    f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
    auto x = f.rse.state();
    x.v += Vector3<S>(S(3), S(0), S(0));
    InitSigmas<S> tight{};
    tight.velocity = S(0.01);
    tight.attitude = S(0.01);
    auto P = f.rse.covarianceFrom(tight);
    using State = typename ResilientEstimator<S, 4>::State;
    if (pinned)
      for (int i = State::kWind; i < State::DoF; ++i) P(i, i) = S(1e-8);
    ASSERT_EQ(f.rse.initialize(f.sim.timeUs(), x, P), Status::Ok);
    const auto [step, reanchored] = flyFixes(f, 6.0, Vector3<S>(Vector3<S>::Zero()));
    EXPECT_GT(reanchored, 0.0) << "pinned " << pinned;
    EXPECT_LT(reanchored, 0.6) << "pinned " << pinned;  // reacquireAfterRejectedS (0.3 s) and the confirming fix
    EXPECT_LT(step, 0.51) << "pinned " << pinned << ": a linearised update turned the attitude by " << step << " rad";
    EXPECT_LT(f.tiltError(), 3.0 * kPi / 180) << "pinned " << pinned;
    EXPECT_LT(f.rse.wind().norm(), S(2)) << "pinned " << pinned;
  }
}

// A jump of the fixes themselves (AidingParams::fixJumpM). Measured on a real 5-inch flight (okt24):
// the logged position stepped 1.0 m and the velocity 0.9 m/s in one sample (the on-board
// estimator re-anchored to motion capture); the gated fixes drove the resilient estimate's NIS
// average to 54, health Diverged with a 5 deg tilt error, and detection paused for 2.2 s. Before,
// a 30 m GPS jump was re-acquired after reacquireAfterS (1 s) as a lost attitude would be.
TYPED_TEST(Faults, AJumpOfTheFixesMovesPositionAndVelocityOnlyAndAnOutlierLeavesNoTrace) {
  using S = TypeParam;
  for (const Vector3<S>& jump : {Vector3<S>(S(30), S(0), S(0)), Vector3<S>(S(0.7), S(-0.3), S(0.7))}) {
    Flight<S> f;
    f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
    const auto [step, reanchored] = flyFixes(f, 3.0, jump);
    EXPECT_GT(reanchored, 0.0) << jump.transpose();
    EXPECT_LT(reanchored, 0.25) << jump.transpose();  // the jumped fix held, the next one confirms it
    EXPECT_LT(step, 0.05) << jump.transpose();        // no update turned the attitude
    EXPECT_EQ(f.rse.fixJumps(), 1u) << jump.transpose();
    EXPECT_LT(f.tiltError(), 3.0 * kPi / 180) << jump.transpose();
    EXPECT_LT((f.rse.state().p.template cast<double>() - f.sim.truth().p - jump.template cast<double>()).norm(), 0.3);
    EXPECT_EQ(f.rse.health(), Health::Ok) << jump.transpose();
  }
  // the standard estimator takes the same jump as a reset of its position and velocity
  for (const Vector3<S>& jump : {Vector3<S>(S(30), S(0), S(0)), Vector3<S>(S(0.7), S(-0.3), S(0.7))}) {
    Flight<S> f;
    f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
    f.run(3.0, [&](std::int64_t, auto&, Vector3<S>& p, auto&, auto&) {
      p += jump;
      return kNone;
    });
    EXPECT_EQ(f.std.fixJumps(), 1u) << jump.transpose();
    EXPECT_EQ(f.std.health(), Health::Ok) << jump.transpose();
    EXPECT_LT((f.std.state().p.template cast<double>() - f.sim.truth().p - jump.template cast<double>()).norm(), 0.3);
    EXPECT_EQ(f.refused, 0) << jump.transpose();
  }
  // one fix 5 m off among good ones: Rejected, and neither the estimate nor its health notices
  Flight<S> g;
  g.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
  int fixes = 0, rejected = 0, notOk = 0;
  for (const std::int64_t end = g.sim.timeUs() + 3000000; g.sim.timeUs() < end;) {
    const bool gpsDue = g.sim.tick();
    const std::int64_t t = g.sim.timeUs();
    EXPECT_TRUE(accepted(g.rse.predict(t, g.sim.tachometers().template cast<S>())));
    if (gpsDue) {
      const Vector3<S> off = ++fixes == 5 ? Vector3<S>(S(5), S(0), S(0)) : Vector3<S>(Vector3<S>::Zero());
      const Status s = g.rse.updatePositionVelocity(t, g.sim.gpsPosition().template cast<S>() + off,
                                                    g.sim.gpsVelocity().template cast<S>());
      rejected += s == Status::Rejected;
      (void)g.rse.updateHeading(t, S(g.sim.compass()));
    }
    notOk += g.rse.health() != Health::Ok;
  }
  EXPECT_EQ(rejected, 1);
  EXPECT_EQ(notOk, 0);
  EXPECT_EQ(g.rse.fixJumps(), 0u);
  EXPECT_LT(g.positionError(), 0.3);
  EXPECT_LT(g.tiltError(), 3.0 * kPi / 180);
}

// Health's NIS average takes each fix's share capped at 2 divergedNis. Capped at 1e6 before, one
// gross fix (the jump test off, so the gate alone judges it) held the average above divergedNis
// for 40 fixes: a Diverged estimate pauses the detector. Four gross fixes in a row still are.
TYPED_TEST(Faults, OneGrossFixIsNotADivergenceButARunOfThemIs) {
  using S = TypeParam;
  StandardParams<S> sp;
  sp.aiding.fixJumpM = S(0);
  for (const int run : {1, 4}) {
    Flight<S> f;
    f.std.setParams(sp);
    f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
    ASSERT_EQ(f.std.health(), Health::Ok);
    int fixes = 0, diverged = 0, rejected = 0;
    Health last = Health::Ok;
    for (const std::int64_t end = f.sim.timeUs() + 3000000; f.sim.timeUs() < end;) {
      const bool gpsDue = f.sim.tick();
      const std::int64_t t = f.sim.timeUs();
      const ImuSample<double> imu = f.sim.imu();
      EXPECT_TRUE(accepted(f.std.predict(t, ImuSample<S>{imu.gyro.template cast<S>(), imu.accel.template cast<S>()})));
      if (!gpsDue) continue;
      ++fixes;
      const bool gross = fixes >= 5 && fixes < 5 + run;
      const Vector3<S> off = gross ? Vector3<S>(S(5), S(0), S(0)) : Vector3<S>(Vector3<S>::Zero());
      const Status s = f.std.updatePositionVelocity(t, f.sim.gpsPosition().template cast<S>() + off,
                                                    f.sim.gpsVelocity().template cast<S>());
      rejected += gross && s == Status::Rejected;
      (void)f.std.updateHeading(t, S(f.sim.compass()));
      diverged += f.std.health() == Health::Diverged;
      last = f.std.health();
    }
    EXPECT_EQ(rejected, run);
    if (run == 1)
      EXPECT_EQ(diverged, 0);
    else
      EXPECT_GT(diverged, 0);
    EXPECT_EQ(last, Health::Ok) << run << " gross fixes: health never recovered";
    EXPECT_LT((f.std.state().p.template cast<double>() - f.sim.truth().p).norm(), 0.3);
  }
}

// In hover a tilt error and a wind are one null space: a confident attitude 0.6 rad off (1 rad)
// was held 10 s later with 24 m/s (32 m/s) of estimated wind, health Ok. A wind beyond
// maxWindSpeed (15 m/s) is a lost attitude: re-acquired with the disturbances reset. A smaller
// error stays where the wind bound cannot see it (0.3 rad: 0.26 rad and 13 m/s after 10 s).
TYPED_TEST(Faults, AWindBeyondTheBoundIsALostAttitudeNotAnExplanation) {
  using S = TypeParam;
  for (const double err : {0.6, 1.0}) {
    Flight<S> f;
    f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
    auto x = f.rse.state();
    x.q = (x.q * Quaternion<S>(Eigen::AngleAxis<S>(S(err), Vector3<S>::UnitX()))).normalized();
    InitSigmas<S> tight{};
    tight.attitude = S(0.005);
    tight.rate = S(0.005);
    ASSERT_EQ(f.rse.initialize(f.sim.timeUs(), x, f.rse.covarianceFrom(tight)), Status::Ok);
    const auto r = flyFixes(f, 10.0, Vector3<S>(Vector3<S>::Zero()));
    EXPECT_GT(r.second, 0.0) << "error " << err << " rad: never re-acquired";
    EXPECT_LT(f.tiltError(), 3.0 * kPi / 180) << "error " << err << " rad";
    EXPECT_LT(f.rse.wind().norm(), S(3)) << "error " << err << " rad";
    EXPECT_EQ(f.rse.health(), Health::Ok) << "error " << err << " rad";
  }
}

// Fixes noisier than the aiding's sigma (1 m of GPS noise against positionSigma 0.05 m) look
// like a jump at every fix. Held one after another, none was fused again: both estimators were
// locked out. Holding stops once no fix has been fused for the gate's timeout.
TYPED_TEST(Faults, FixesNoisierThanTheirSigmaAreNotHeldForever) {
  using S = TypeParam;
  Flight<S> f;
  f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
  std::uint32_t seed = 12345;
  const auto noise = [&seed] {  // uniform in +-1.7 m: a standard deviation of 1 m
    seed = seed * 1664525u + 1013904223u;
    return S(3.4) * (S(seed >> 8) / S(1 << 24) - S(0.5));
  };
  int stdFused = 0, rseFused = 0, fixes = 0;
  for (const std::int64_t end = f.sim.timeUs() + 10000000; f.sim.timeUs() < end;) {
    if (!f.predictBoth()) continue;
    const std::int64_t t = f.sim.timeUs();
    ++fixes;
    const Vector3<S> p = f.sim.gpsPosition().template cast<S>() + Vector3<S>(noise(), noise(), noise());
    const Vector3<S> v = f.sim.gpsVelocity().template cast<S>();
    stdFused += accepted(f.std.updatePositionVelocity(t, p, v));
    rseFused += accepted(f.rse.updatePositionVelocity(t, p, v));
  }
  EXPECT_GT(stdFused, fixes / 4) << stdFused << " of " << fixes;
  EXPECT_GT(rseFused, fixes / 4) << rseFused << " of " << fixes;
  EXPECT_LT((f.std.state().p.template cast<double>() - f.sim.truth().p).norm(), 3.0);
}

// Fixes 14 times noisier than positionSigma (a GNSS configured as motion capture, or one whose
// accuracy degrades in flight): fused at the configured sigma they turned the resilient attitude
// tens of degrees within a second and kept both estimators Diverged (the detector paused: in
// closed loop an AR-DoS then went unalarmed). The fixes' own noise is learned from consecutive
// fixes (AidingParams::maxFixNoiseScale) and the sigma widened to it; clean fixes leave it at 1,
// and a refused fix leaves it as it was.
TYPED_TEST(Faults, FixesNoisierThanConfiguredAreLearnedNotADivergence) {
  using S = TypeParam;
  enum Case { kPosition, kVelocity, kPositionUnlearned };
  for (const Case c : {kPosition, kVelocity, kPositionUnlearned}) {
    SCOPED_TRACE(c == kPosition   ? "0.7 m of position noise"
                 : c == kVelocity ? "0.3 m/s of velocity noise"
                                  : "not learned");
    Flight<S> f;
    if (c == kPositionUnlearned) {
      RseParams<S, 4> rp = x500Rse<S>();
      rp.aiding.maxFixNoiseScale = S(1);
      f.rse.setParams(rp);
      StandardParams<S> sp;
      sp.aiding.maxFixNoiseScale = S(1);
      f.std.setParams(sp);
    }
    f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
    EXPECT_LT(f.rse.fixNoiseScale(), S(1.5)) << "clean fixes";
    EXPECT_LT(f.std.fixNoiseScale(), S(1.5)) << "clean fixes";
    EXPECT_LT(f.rse.fixVelocityNoiseScale(), S(1.5)) << "clean fixes";
    std::uint32_t seed = 777;
    const auto noise = [&seed](S sd) {  // uniform, of standard deviation sd
      seed = seed * 1664525u + 1013904223u;
      return S(3.4641) * sd * (S(seed >> 8) / S(1 << 24) - S(0.5));
    };
    const S pn = c == kVelocity ? S(0) : S(0.7), vn = c == kVelocity ? S(0.3) : S(0);
    int rseDiverged = 0, stdDiverged = 0, late = 0;
    double worstTilt = 0;
    for (const std::int64_t end = f.sim.timeUs() + 10000000; f.sim.timeUs() < end;) {
      if (!f.predictBoth()) continue;
      const std::int64_t t = f.sim.timeUs();
      const Vector3<S> p = f.sim.gpsPosition().template cast<S>() + Vector3<S>(noise(pn), noise(pn), noise(pn));
      const Vector3<S> v = f.sim.gpsVelocity().template cast<S>() + Vector3<S>(noise(vn), noise(vn), noise(vn));
      (void)f.rse.updatePositionVelocity(t, p, v);
      (void)f.std.updatePositionVelocity(t, p, v);
      (void)f.rse.updateHeading(t, S(f.sim.compass()));
      (void)f.std.updateHeading(t, S(f.sim.compass()));
      if (end - t > 7000000) continue;  // judged after the first 3 s of noisy fixes
      ++late;
      rseDiverged += f.rse.health() == Health::Diverged;
      stdDiverged += f.std.health() == Health::Diverged;
      worstTilt = std::max(worstTilt, f.tiltError());
    }
    if (c == kPositionUnlearned) {
      EXPECT_EQ(f.rse.fixNoiseScale(), S(1));
      EXPECT_GT(rseDiverged + stdDiverged, 0) << "without learning the noisy fixes should show as a divergence";
      continue;
    }
    if (c == kPosition) {
      EXPECT_GT(f.rse.fixNoiseScale(), S(9));
      EXPECT_LE(f.rse.fixNoiseScale(), S(20));
      EXPECT_GT(f.std.fixNoiseScale(), S(9));
    } else {
      EXPECT_GT(f.rse.fixVelocityNoiseScale(), S(3.5));
      EXPECT_GT(f.std.fixVelocityNoiseScale(), S(3.5));
      EXPECT_LT(f.rse.fixNoiseScale(), S(2)) << "velocity noise is not position noise";
    }
    EXPECT_EQ(rseDiverged, 0) << "of " << late << " fixes";
    EXPECT_EQ(stdDiverged, 0) << "of " << late << " fixes";
    EXPECT_LT(worstTilt, 5 * kPi / 180);
    // refused fixes do not count
    const S before = f.rse.fixNoiseScale(), beforeV = f.rse.fixVelocityNoiseScale();
    const std::int64_t t = f.sim.timeUs();
    const Vector3<S> p = f.sim.gpsPosition().template cast<S>();
    const S nan = std::numeric_limits<S>::quiet_NaN();
    EXPECT_EQ(f.rse.updatePositionVelocity(t + 1000, Vector3<S>(nan, p.y(), p.z()), Vector3<S>(Vector3<S>::Zero())),
              Status::NonFinite);
    EXPECT_EQ(
        f.rse.updatePositionVelocity(t - 2000000, p + Vector3<S>(S(50), S(0), S(0)), Vector3<S>(S(9), S(0), S(0))),
        Status::OutOfOrder);
    EXPECT_EQ(f.rse.fixNoiseScale(), before);
    EXPECT_EQ(f.rse.fixVelocityNoiseScale(), beforeV);
  }
}

// The same null space in calm air, below the wind bound: a confident attitude 0.3 rad off was
// held with 0.26 rad of error, 13 m/s of wind and 0.11 W of body force 10 s later. Where the air
// is known to be still (indoors: RseDisturbanceNoise::stillAir) the wind is pinned at zero; the
// error then moved into the body force (0.24 W after 2 s, health Ok), which is beyond
// RseParams::maxForceDisturbance (0.15 W): a lost attitude, re-acquired. On two real indoor
// 5-inch flights the pin took the near-hover tilt error from 7.9 to 6.3 deg and from 2.6 to
// 2.2 deg (mars-replay --air still).
TYPED_TEST(Faults, InStillAirATiltErrorCannotHideInTheWind) {
  using S = TypeParam;
  for (const bool still : {false, true}) {
    Flight<S> f;
    auto p = x500Rse<S>();
    p.disturbance.stillAir = still;
    f.rse.setParams(p);
    f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
    auto x = f.rse.state();
    x.q = (x.q * Quaternion<S>(Eigen::AngleAxis<S>(S(0.3), Vector3<S>::UnitX()))).normalized();
    InitSigmas<S> tight{};
    tight.attitude = S(0.005);
    tight.rate = S(0.005);
    ASSERT_EQ(f.rse.initialize(f.sim.timeUs(), x, f.rse.covarianceFrom(tight)), Status::Ok);
    const auto r = flyFixes(f, 10.0, Vector3<S>(Vector3<S>::Zero()));
    if (still) {
      EXPECT_GT(r.second, 0.0) << "never re-acquired";
      EXPECT_LT(f.tiltError(), 3.0 * kPi / 180);
      EXPECT_LT(f.rse.wind().norm(), S(0.05));
      EXPECT_EQ(f.rse.health(), Health::Ok);
    } else {  // the scenario is the null space: moving air keeps most of the error, within both bounds
      EXPECT_LT(r.second, 0.0);
      EXPECT_GT(f.tiltError(), 0.15);
      EXPECT_GT(f.rse.wind().norm(), S(5));
    }
  }
}

// 4e36add: a fix stamped 10 s ahead was accepted and the next 100 good fixes were OutOfOrder;
// INT64_MAX locked a sensor out for good; extreme stamps overflowed (UBSan).
TYPED_TEST(Faults, FutureAndExtremeTimeStampsAreRefusedOnceAndLeaveNoTrace) {
  using S = TypeParam;
  for (std::int64_t bad : {std::int64_t(10000000), std::numeric_limits<std::int64_t>::max(),
                           std::numeric_limits<std::int64_t>::min(), std::int64_t(-1), kMaxTimeUs + 1}) {
    Flight<S> f;
    f.run(2.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
    int refusedBad = 0, n = 0;
    f.run(3.0, [&](std::int64_t t, auto&, auto&, std::int64_t& tt, std::int64_t& tg) {
      if (n++ == 50) {  // one tachometer sample and one fix with the bad stamp
        tt = bad == 10000000 ? t + bad : bad;
        tg = tt;
        const RotorSpeeds<S, 4> w = f.sim.tachometers().template cast<S>();
        refusedBad += !accepted(f.rse.predict(tt, w));
        refusedBad += !accepted(f.rse.updatePositionVelocity(tg, Vector3<S>::Zero(), Vector3<S>::Zero()));
        refusedBad += !accepted(f.rse.updateHeading(tg, S(0)));
        refusedBad += !accepted(f.std.updatePositionVelocity(tg, Vector3<S>::Zero(), Vector3<S>::Zero()));
        tt = tg = t;
      }
      return kNone;
    });
    EXPECT_EQ(refusedBad, 4) << bad;
    EXPECT_EQ(f.refused, 0) << bad;
    EXPECT_LT(f.positionError(), 0.5) << bad;
  }
  // initialisation at the extremes
  ResilientEstimator<S, 4> rse(x500Rse<S>());
  EXPECT_EQ(rse.initializeStationary(std::numeric_limits<std::int64_t>::max(), Vector3<S>::Zero(), S(0)),
            Status::BadTimestamp);
  EXPECT_EQ(rse.initializeStationary(-5, Vector3<S>::Zero(), S(0)), Status::BadTimestamp);
  Mars<S, 4> mars;
  Estimate<S> e;
  e.timeUs = kMaxTimeUs - 1000;  // the arm time would pass the limit
  EXPECT_EQ(mars.initialize(e), Status::BadTimestamp);
  EXPECT_FALSE(mars.armed(kMaxTimeUs));
}

// 4e36add: (0,0,0,0), and in float (1e-23,0,0,0), were accepted; |q| stayed 0.
TYPED_TEST(Faults, DegenerateQuaternionsAreRejectedAtInitialisation) {
  using S = TypeParam;
  for (const Quaternion<S>& q : {Quaternion<S>(0, 0, 0, 0), Quaternion<S>(S(1e-23), 0, 0, 0), Quaternion<S>(2, 0, 0, 0),
                                 Quaternion<S>(S(0.99), 0, 0, 0)}) {
    Estimate<S> e;
    e.timeUs = 1000;
    e.q = q;
    ResilientEstimator<S, 4> rse(x500Rse<S>());
    EXPECT_EQ(rse.initialize(e), Status::InvalidArgument) << q.coeffs().transpose();
    EXPECT_FALSE(rse.initialized());
    Mars<S, 4> mars;
    EXPECT_EQ(mars.initialize(e), Status::InvalidArgument);
    StandardEstimator<S> std;
    ImuNavState<S> x;
    x.q = q;
    EXPECT_EQ(std.initialize(1000, x, std.covarianceFrom(InitSigmas<S>{})), Status::InvalidArgument);
  }
  Estimate<S> e;
  e.timeUs = 1000;
  e.q = Quaternion<S>(S(1.0004), 0, 0, 0);  // rounding of a float quaternion: accepted, normalised
  ResilientEstimator<S, 4> rse(x500Rse<S>());
  ASSERT_EQ(rse.initialize(e), Status::Ok);
  EXPECT_NEAR(double(rse.state().q.norm()), 1.0, 1e-6);
}

// 4e36add: one rotor-speed sample of 1e4 rad/s left 46 m and 2.1 rad of error 10 s later,
// 1e6 an indefinite covariance, 1e15 (float) NonFinite for good; one GPS fix at 1e30 m or
// 10 km away (the gate was off) tilted the RSE by 1.2-2.1 rad.
TYPED_TEST(Faults, NoSingleFiniteOutlierLeavesTheEstimateOff) {
  using S = TypeParam;
  for (double value : {1e4, 1e6, 1e15, 1e30}) {
    for (int input : {0, 1, 2}) {  // rotor speed, GPS north, GPS altitude
      Flight<S> f;
      f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
      bool done = false;
      int n = 0;
      f.run(5.0, [&](std::int64_t, RotorSpeeds<S, 4>& w, Vector3<S>& p, auto&, auto&) {
        if (done || ++n < 10) return kNone;
        if (input == 0)
          w(1) = S(value);
        else if (input == 1)
          p.x() = S(value);
        else
          p.z() -= S(value);
        done = true;
        return 8;  // the outlier's own call may return anything
      });
      EXPECT_LT(f.positionError(), 0.5) << value << " on input " << input;
      EXPECT_LT(f.tiltError(), 2.0 * kPi / 180) << value << " on input " << input;
      EXPECT_EQ(f.refused, 0) << value << " on input " << input;
    }
  }
  // a 10 km GPS jump: gated (the gate is on by default)
  Flight<S> f;
  f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
  Innovation<S, 6> info;
  EXPECT_EQ(f.rse.updatePositionVelocity(f.sim.timeUs() + 1000, Vector3<S>(10000, 0, -10), Vector3<S>::Zero(), &info),
            Status::Rejected);
  EXPECT_TRUE(info.gated);
}

// A rotor speed beyond the motor's physics is replaced by its prediction, and says so.
TYPED_TEST(Faults, ImplausibleRotorSpeedsAreSubstitutedAndFlagged) {
  using S = TypeParam;
  ResilientEstimator<S, 4> rse(x500Rse<S>());
  ASSERT_EQ(rse.initializeStationary(1000000, Vector3<S>(0, 0, -5), S(0)), Status::Ok);
  RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(x500<S>().hoverSpeed());
  ASSERT_EQ(rse.predict(1004000, w), Status::Ok);
  RotorSpeeds<S, 4> bad = w;
  bad(2) = S(1e6);
  EXPECT_EQ(rse.predict(1008000, bad), Status::Substituted);
  EXPECT_EQ(rse.currentInput().u.force, rse.inputFrom(w).u.force);
  bad(2) = w(2) + S(900);  // within the speed bound, beyond what the motor can do in 4 ms
  EXPECT_EQ(rse.predict(1012000, bad), Status::Substituted);
  EXPECT_EQ(rse.predict(1016000, w), Status::Ok);
  // a slew the bound did not foresee, held for longer than maxSubstitutions, is accepted
  RotorSpeeds<S, 4> step = w;
  step(0) += S(600);
  Status last = Status::Ok;
  int substituted = 0;
  for (int k = 0; k < 40; ++k) {
    last = rse.predict(1020000 + 4000 * k, step);
    substituted += last == Status::Substituted;
  }
  EXPECT_EQ(last, Status::Ok);
  EXPECT_EQ(substituted, rse.params().maxSubstitutions);
}

// 4e36add: over a real flight the RSE reached 1e101 rad/s with every call Ok: divergence must
// show in health(), within a few fixes.
TYPED_TEST(Faults, DivergenceShowsInHealth) {
  using S = TypeParam;
  Flight<S> f;
  f.run(3.0, [](std::int64_t, auto&, auto&, auto&, auto&) { return kNone; });
  EXPECT_EQ(f.rse.health(), Health::Ok) << f.rse.averageNis();
  EXPECT_EQ(f.std.health(), Health::Ok);
  // a wrong rotor model (a 40% thrust error on one rotor): the RSE tilts away from the truth
  int fixes = 0;
  std::int64_t flaggedUs = -1, beyondUs = -1;
  f.run(4.0, [&](std::int64_t t, RotorSpeeds<S, 4>& w, auto&, auto&, auto&) {
    w(0) *= S(1.4);
    if (beyondUs < 0 && f.tiltError() > 30 * kPi / 180) beyondUs = t;
    if (flaggedUs < 0 && f.rse.health() == Health::Diverged) flaggedUs = t;
    ++fixes;
    return kNone;
  });
  ASSERT_GT(beyondUs, 0) << "the fault should tilt the RSE past 30 deg";
  ASSERT_GT(flaggedUs, 0);
  EXPECT_LT(flaggedUs - beyondUs, 500000) << "flagged " << (flaggedUs - beyondUs) * 1e-6 << " s after 30 deg";
}

}  // namespace
