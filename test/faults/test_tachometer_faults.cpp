// A failed tachometer (issue 19): TachometerMonitor against the motor commands, the resilient
// estimator on the model's speed for that rotor, and MARS in closed loop with one tachometer
// zero, stuck, noisy or lost, with a healthy IMU and under attack.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <mars/pipeline.hpp>
#include <mars/sim.hpp>

#include "../scalar_types.hpp"

namespace {
using namespace mars;
using namespace mars::sim;

template <typename S> class TachometerMonitorTest : public ::testing::Test {};
TYPED_TEST_SUITE(TachometerMonitorTest, mars::test::Scalars);

/// A motor that is not the monitor's model: 1.5x slower, 3% less speed than commanded, and a
/// tachometer with 2 rad/s of noise; the command a hover-like wander plus steps.
template <typename S> struct MotorBench {
  MotorLimits<S> model = x500<S>().motor;
  MotorLimits<S> real = [] {
    MotorLimits<S> m = x500<S>().motor;
    m.timeConstantUp *= S(1.5);
    m.timeConstantDown *= S(1.5);
    return m;
  }();
  Rng rng{7};
  RotorSpeeds<S, 4> omega = RotorSpeeds<S, 4>::Constant(S(750));
  std::int64_t tUs = 0;

  RotorSpeeds<S, 4> command() const {
    const double t = double(tUs) * 1e-6;
    RotorSpeeds<S, 4> c;
    for (int i = 0; i < 4; ++i)
      c(i) = S(750 + 40 * std::sin(3.0 * t + i) + (std::fmod(t, 2.0) < 1.0 ? 60 : -60) * (i % 2 ? 1 : -1));
    return c;
  }
  /// Advances 4 ms; returns the tachometer readings.
  RotorSpeeds<S, 4> tick(TachometerMonitor<S, 4>& m) {
    const RotorSpeeds<S, 4> c = command();
    EXPECT_EQ(m.command(tUs, c), Status::Ok);
    tUs += 4000;
    RotorSpeeds<S, 4> r;
    for (int i = 0; i < 4; ++i) {
      omega(i) = real.step(omega(i), S(0.97) * c(i), S(0.004));
      r(i) = omega(i) + S(2 * rng.gauss());
    }
    return r;
  }
};

TYPED_TEST(TachometerMonitorTest, HealthyTachometersOnAnImperfectMotorAreNeverFlagged) {
  using S = TypeParam;
  MotorBench<S> b;
  TachometerMonitor<S, 4> m(b.model);
  int substituted = 0;
  for (int k = 0; k < 15000; ++k) {  // 60 s
    RotorSpeeds<S, 4> w = b.tick(m), sigma;
    const RotorSpeeds<S, 4> read = w;
    TachometerVerdict v;
    ASSERT_EQ(m.check(b.tUs, w, sigma, &v), Status::Ok);
    substituted += v == TachometerVerdict::Substituted;
    if (v == TachometerVerdict::Consistent) {
      EXPECT_EQ(w, read);
      EXPECT_EQ(sigma, (RotorSpeeds<S, 4>::Constant(S(2))));
    }
  }
  EXPECT_EQ(substituted, 0);
  EXPECT_EQ(m.faultMask(), 0u);
  EXPECT_EQ(m.health(), Health::Ok);
}

// ESC telemetry lags the rotors (10-15 ms on the shared real flights). Compared with the model
// itself, lagged readings left the gate at each step of the commands and were substituted;
// compared with the model through the same lag (readingLagS) they are used as read.
TYPED_TEST(TachometerMonitorTest, LaggedReadingsAreCheckedAgainstTheModelThroughTheSameLag) {
  using S = TypeParam;
  constexpr double kLag = 0.015;
  for (const bool modelled : {false, true}) {
    TachometerMonitorParams<S> p;
    if (modelled) p.readingLagS = S(kLag);
    const MotorLimits<S> motor = x500<S>().motor;
    TachometerMonitor<S, 4> m(motor, p);
    Rng rng{3};
    RotorSpeeds<S, 4> omega = RotorSpeeds<S, 4>::Constant(S(750)), lagged = omega;
    int substituted = 0;
    for (int k = 0; k < 2500; ++k) {  // 10 s at 250 Hz, a step of +-200 rad/s every 0.5 s
      const std::int64_t tUs = std::int64_t(k) * 4000;
      RotorSpeeds<S, 4> c;
      for (int i = 0; i < 4; ++i) c(i) = S(750 + ((k / 125) % 2 ? 200 : -200) * (i % 2 ? 1 : -1));
      ASSERT_EQ(m.command(tUs, c), Status::Ok);
      RotorSpeeds<S, 4> w, sigma;
      for (int i = 0; i < 4; ++i) {
        omega(i) = motor.step(omega(i), c(i), S(0.004));
        lagged(i) += S(1 - std::exp(-0.004 / kLag)) * (omega(i) - lagged(i));
        w(i) = lagged(i) + S(2 * rng.gauss());
      }
      TachometerVerdict v;
      ASSERT_EQ(m.check(tUs + 4000, w, sigma, &v), Status::Ok);
      substituted += v == TachometerVerdict::Substituted;
    }
    if (modelled) {
      EXPECT_EQ(substituted, 0);
      EXPECT_EQ(m.faultMask(), 0u);
    } else {
      EXPECT_GT(substituted, 0);  // the failure the lag model removes
    }
  }
}

TYPED_TEST(TachometerMonitorTest, EachFaultKindIsFlaggedAndTheRotorTakesTheModelSpeed) {
  using S = TypeParam;
  constexpr S nan = std::numeric_limits<S>::quiet_NaN();
  struct Case {
    const char* name;
    int kind;  // 0 zero, 1 stuck, 2 noisy, 3 lost
    double maxDetectS;
  };
  for (const Case c : {Case{"zero", 0, 0.02}, Case{"stuck", 1, 0.3}, Case{"noisy", 2, 0.5}, Case{"lost", 3, 0.02}}) {
    MotorBench<S> b;
    TachometerMonitor<S, 4> m(b.model);
    Rng noise(3);
    S stuckAt = 0;
    double firstModelS = -1, faultedS = -1;
    S worst = 0;
    for (int k = 0; k < 2500; ++k) {  // 10 s, the fault from 4 s
      RotorSpeeds<S, 4> w = b.tick(m), sigma;
      const double t = double(b.tUs) * 1e-6;
      const S truth = b.omega(2);
      if (t >= 4.0) {
        if (c.kind == 0) w(2) = 0;
        if (c.kind == 1) w(2) = stuckAt;
        if (c.kind == 2) w(2) = w(2) + S(150 * noise.gauss());
        if (c.kind == 3) w(2) = nan;
      } else {
        stuckAt = w(2);
      }
      ASSERT_EQ(m.check(b.tUs, w, sigma), Status::Ok) << c.name;
      ASSERT_TRUE(w.allFinite()) << c.name;
      if (t < 4.0) {
        ASSERT_EQ(m.modelMask(), 0u) << c.name << " at " << t;
        continue;
      }
      if ((m.modelMask() & 4u) && firstModelS < 0) firstModelS = t;
      if ((m.faultMask() & 4u) && faultedS < 0) faultedS = t;
      if (faultedS >= 0) {
        EXPECT_TRUE(m.modelMask() & 4u) << c.name << " at " << t;  // latched
        EXPECT_EQ(sigma(2), m.modelSigma(2));
        using std::abs;
        worst = abs(w(2) - truth) > worst ? abs(w(2) - truth) : worst;
      }
      EXPECT_EQ(m.modelMask() & ~4u, 0u) << c.name;  // the other rotors stay on their tachometers
    }
    std::printf("%-6s model from %.3f s, faulted from %.3f s, worst model error %.1f rad/s\n", c.name, firstModelS - 4,
                faultedS - 4, double(worst));
    EXPECT_GE(faultedS, 4.0) << c.name;
    EXPECT_LE(faultedS - 4.0, c.maxDetectS) << c.name;
    EXPECT_LT(worst, S(0.06) * b.model.maxSpeed) << c.name;  // the imperfect motor's model error
    EXPECT_EQ(m.health(), Health::Degraded);
  }
}

TYPED_TEST(TachometerMonitorTest, ARecoveredTachometerIsTrustedAgainAfterRecoverS) {
  using S = TypeParam;
  MotorBench<S> b;
  TachometerMonitor<S, 4> m(b.model);
  double clearedS = -1;
  for (int k = 0; k < 2500; ++k) {
    RotorSpeeds<S, 4> w = b.tick(m), sigma;
    const double t = double(b.tUs) * 1e-6;
    if (t >= 2.0 && t < 3.0) w(1) = 0;
    ASSERT_EQ(m.check(b.tUs, w, sigma), Status::Ok);
    if (t >= 2.0 && t < 3.0) {
      EXPECT_TRUE(m.modelMask() & 2u) << t;
    }
    if (t >= 2.02 && t < 3.0) {
      EXPECT_TRUE(m.faultMask() & 2u) << t;
    }
    if (t >= 3.0 && clearedS < 0 && m.faultMask() == 0) clearedS = t;
  }
  ASSERT_GT(clearedS, 0);
  EXPECT_NEAR(clearedS - 3.0, 1.3, 0.35);  // noise estimate decays (~0.3 s), then recoverS (1 s)
  EXPECT_EQ(m.health(), Health::Ok);
}

TYPED_TEST(TachometerMonitorTest, WithoutAFreshCommandTheReadingsPassUnchecked) {
  using S = TypeParam;
  TachometerMonitor<S, 4> m(x500<S>().motor);
  RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(S(700)), sigma;
  w(0) = 0;
  TachometerVerdict v;
  ASSERT_EQ(m.check(1000, w, sigma, &v), Status::Ok);
  EXPECT_EQ(v, TachometerVerdict::Unchecked);
  EXPECT_EQ(w(0), S(0));
  ASSERT_EQ(m.command(2000, RotorSpeeds<S, 4>::Constant(S(700))), Status::Ok);
  ASSERT_EQ(m.check(3000, w, sigma, &v), Status::Ok);  // the first reading starts the model
  EXPECT_EQ(v, TachometerVerdict::Consistent);
  w(0) = 0;
  ASSERT_EQ(m.command(50000, RotorSpeeds<S, 4>::Constant(S(700))), Status::Ok);
  ASSERT_EQ(m.check(50000, w, sigma, &v), Status::Ok);  // the model has spun up to the command
  EXPECT_EQ(v, TachometerVerdict::Substituted);
  EXPECT_GT(w(0), S(600));
  RotorSpeeds<S, 4> later = RotorSpeeds<S, 4>::Constant(S(700));
  later(0) = 0;
  ASSERT_EQ(m.check(350000, later, sigma, &v), Status::Ok);  // the command is 0.3 s old
  EXPECT_EQ(v, TachometerVerdict::Unchecked);
  EXPECT_EQ(later(0), S(0));
}

TYPED_TEST(TachometerMonitorTest, BadCommandsAreRefusedAndChangeNothing) {
  using S = TypeParam;
  TachometerMonitor<S, 4> m(x500<S>().motor);
  const RotorSpeeds<S, 4> hover = RotorSpeeds<S, 4>::Constant(S(700));
  ASSERT_EQ(m.command(10000, hover), Status::Ok);
  RotorSpeeds<S, 4> bad = hover;
  bad(1) = std::numeric_limits<S>::infinity();
  EXPECT_EQ(m.command(11000, bad), Status::NonFinite);
  EXPECT_EQ(m.command(9000, hover), Status::OutOfOrder);
  EXPECT_EQ(m.command(-1, hover), Status::BadTimestamp);
  EXPECT_EQ(m.command(std::numeric_limits<std::int64_t>::max(), hover), Status::BadTimestamp);
  RotorSpeeds<S, 4> w = hover, sigma;
  EXPECT_EQ(m.check(std::numeric_limits<std::int64_t>::min(), w, sigma), Status::BadTimestamp);
  EXPECT_EQ(m.modelSpeeds(), hover);
  EXPECT_EQ(m.modelTimeUs(), 10000);
  TachometerVerdict v;
  ASSERT_EQ(m.check(12000, w, sigma, &v), Status::Ok);
  EXPECT_EQ(v, TachometerVerdict::Consistent);
}

// --- the resilient estimator with a per-rotor standard deviation -------------------------------

TYPED_TEST(TachometerMonitorTest, PerRotorSigmaWidensTheWrenchCovarianceOfThatRotorOnly) {
  using S = TypeParam;
  RseParams<S, 4> p;
  p.airframe = x500<S>();
  ResilientEstimator<S, 4> a(p), b(p);
  ASSERT_EQ(a.initializeStationary(0, Vector3<S>(0, 0, -10), S(0)), Status::Ok);
  ASSERT_EQ(b.initializeStationary(0, Vector3<S>(0, 0, -10), S(0)), Status::Ok);
  const RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(p.airframe.hoverSpeed());
  RotorSpeeds<S, 4> sigma = RotorSpeeds<S, 4>::Constant(p.tachometerSigma);
  ASSERT_EQ(a.predict(4000, w), Status::Ok);
  ASSERT_EQ(b.predict(4000, w, sigma), Status::Ok);
  EXPECT_LT((a.currentInput().covariance - b.currentInput().covariance).norm(),
            S(1e-5) * a.currentInput().covariance.norm());
  sigma(3) = S(30);
  ASSERT_EQ(b.predict(8000, w, sigma), Status::Ok);
  ASSERT_EQ(a.predict(8000, w), Status::Ok);
  EXPECT_GT(b.currentInput().covariance(2, 2), S(50) * a.currentInput().covariance(2, 2));  // (3 * 4 + 900) / 16
  const Eigen::Matrix<S, 6, 6> C = b.currentInput().covariance;
  EXPECT_EQ(C, C.transpose());
  sigma(0) = -1;
  EXPECT_EQ(b.predict(12000, w, sigma), Status::InvalidArgument);
  sigma(0) = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(b.predict(12000, w, sigma), Status::InvalidArgument);
  EXPECT_EQ(b.timeUs(), 8000);
}

// --- MARS: commands in, a lost stream, health -------------------------------------------------

TYPED_TEST(TachometerMonitorTest, MarsFliesTheResilientEstimatorOnTheModelWhenTheStreamIsSilent) {
  using S = TypeParam;
  MarsParams<S, 4> p;
  p.resilient.airframe = x500<S>();
  Mars<S, 4> mars(p);
  Estimate<S> e;
  e.p = Vector3<S>(0, 0, -10);
  ASSERT_EQ(mars.initialize(e), Status::Ok);
  const RotorSpeeds<S, 4> hover = RotorSpeeds<S, 4>::Constant(p.resilient.airframe.hoverSpeed());
  for (std::int64_t t = 4000; t <= 400000; t += 4000) {
    ASSERT_EQ(mars.onMotorCommands(t, hover), Status::Ok);
    if (t <= 100000) {
      ASSERT_EQ(mars.onTachometers(t, hover), Status::Ok);
      EXPECT_EQ(mars.step(t).health.tachometers, Health::Ok);
    } else {
      const MarsOutput<S> o = mars.step(t);
      if (t > 100000 + 50000) {
        EXPECT_EQ(mars.resilient().timeUs(), t);  // driven by the commands
        EXPECT_EQ(o.health.tachometers, Health::Degraded);
        EXPECT_EQ(o.health.tachometerFaults, 0xFu);
      }
    }
  }
  EXPECT_LT(mars.resilient().estimate().v.norm(), S(0.05));  // hover on the model stays hover
  // the stream comes back
  ASSERT_EQ(mars.onTachometers(404000, hover), Status::Ok);
  EXPECT_EQ(mars.step(404000).health.tachometers, Health::Ok);
  // one rotor's reading missing: substituted, not refused
  RotorSpeeds<S, 4> lost = hover;
  lost(2) = std::numeric_limits<S>::quiet_NaN();
  ASSERT_EQ(mars.onMotorCommands(408000, hover), Status::Ok);
  EXPECT_EQ(mars.onTachometers(408000, lost), Status::Substituted);
  // without commands a missing reading is refused as before
  Mars<S, 4> plain(p);
  ASSERT_EQ(plain.initialize(e), Status::Ok);
  EXPECT_EQ(plain.onTachometers(4000, lost), Status::NonFinite);
  EXPECT_EQ(plain.onTachometers(4000, hover), Status::Ok);
  EXPECT_EQ(plain.onTachometers(4000, hover), Status::BadTimeStep);
  EXPECT_EQ(plain.onTachometers(3000, hover), Status::OutOfOrder);
}

// --- closed loop -----------------------------------------------------------------------------

template <int N> struct FaultRun {
  TrialResult result;
  double firstAlarmS{-1};
  double worstTiltErr{0};  ///< RSE tilt error after the fault, rad
  bool flagged{false};     ///< the faulted rotor was reported
  double flaggedS{-1};
};

template <int N> class FaultMars : public MarsComputer<N> {
 public:
  FaultMars(const MarsParams<double, N>& p, FaultRun<N>* out, double faultS)
      : MarsComputer<N>(p), out_(out), faultS_(faultS) {}
  void onTruth(const RigidBodyState<double>& x, const RotorSpeeds<double, N>&) override { truth_ = x; }
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, N>& w) override {
    MarsComputer<N>::onTachometers(tUs, w);
    const MarsOutput<double>& o = this->lastOutput();
    const double t = double(tUs) * 1e-6;
    if (o.alarm && out_->firstAlarmS < 0) out_->firstAlarmS = t;
    if (t < faultS_) return;
    out_->flagged = out_->flagged || o.health.tachometerFaults != 0;
    if (out_->flagged && out_->flaggedS < 0) out_->flaggedS = t;
    const Vector3<double> zr = this->pipeline().resilient().estimate().q * Vector3<double>::UnitZ();
    const Vector3<double> zt = truth_.q * Vector3<double>::UnitZ();
    const double err = std::acos(std::clamp(zr.dot(zt), -1.0, 1.0));
    if (!(err <= out_->worstTiltErr)) out_->worstTiltErr = err;
  }

 private:
  FaultRun<N>* out_;
  double faultS_;
  RigidBodyState<double> truth_{};
};

template <int N>
FaultRun<N> flyWithFault(const Airframe<double, N>& af, TrialConfig cfg, Mission m, bool commands = true) {
  MarsParams<double, N> p;
  p.resilient.airframe = af;
  FaultRun<N> run;
  FaultMars<N> fc(p, &run, cfg.tachometerFault.startS);
  fc.useMotorCommands(commands);
  run.result = runTrial(af, cfg, m, fc);
  return run;
}

TrialConfig faultConfig(std::uint64_t seed, TachometerFaultKind kind, int rotor) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = 20;
  cfg.tachometerFault = TachometerFault::at(kind, rotor, 6.0);
  return cfg;
}

// The measurement (4e36add): rotor 1's tachometer reading 0 with a healthy IMU, MARS
// alarms, hands the controller the resilient estimate and the vehicle crashes. Without the
// commands (the monitor has no model) that is still so; with them, no alarm and no crash.
TEST(TachometerFaultsClosedLoop, AZeroTachometerWithoutCommandsStillCrashesTheVehicle) {
  TrialConfig cfg = faultConfig(1, TachometerFaultKind::Zero, 0);
  const FaultRun<4> without = flyWithFault(x500<double>(), cfg, Mission::hover(cfg.start, 1.0), false);
  EXPECT_GE(without.firstAlarmS, 6.0);
  EXPECT_TRUE(without.result.crashed);
}

TEST(TachometerFaultsClosedLoop, OneFailedTachometerWithAHealthyImuRaisesNoAlarmInHoverAndTracking) {
  struct Kind {
    TachometerFaultKind kind;
    const char* name;
  };
  // the clean flights' worst RSE tilt error, per mission and seed: the bound for the faulted ones
  double clean[2][11] = {};
  for (const bool tracking : {false, true})
    for (int seed = 1; seed <= 10; ++seed) {
      TrialConfig cfg = faultConfig(std::uint64_t(seed), TachometerFaultKind::None, 0);
      Mission m = tracking ? Mission::trackingX(cfg.start, 10.0) : Mission::hover(cfg.start, 1.0);
      clean[tracking][seed] = flyWithFault(x500<double>(), cfg, m).worstTiltErr;
    }
  for (const Kind k : {Kind{TachometerFaultKind::Stuck, "stuck"}, Kind{TachometerFaultKind::Zero, "zero"},
                       Kind{TachometerFaultKind::Lost, "lost"}, Kind{TachometerFaultKind::Stuck, "stuck"},
                       Kind{TachometerFaultKind::Noisy, "noisy"}}) {
    for (const bool tracking : {false, true}) {
      if (k.kind == TachometerFaultKind::None) continue;
      int survived = 0, quiet = 0, flagged = 0;
      double worst = 0, excess = 0;
      for (int seed = 1; seed <= 10; ++seed) {
        TrialConfig cfg = faultConfig(std::uint64_t(seed), k.kind, (seed - 1) % 4);
        Mission m = tracking ? Mission::trackingX(cfg.start, 10.0) : Mission::hover(cfg.start, 1.0);
        const FaultRun<4> r = flyWithFault(x500<double>(), cfg, m);
        survived += !r.result.crashed && (!tracking || r.result.missionComplete);
        quiet += r.firstAlarmS < 0;
        flagged += r.flagged;
        worst = std::max(worst, r.worstTiltErr);
        excess = std::max(excess, r.worstTiltErr - clean[tracking][seed]);
        if (std::getenv("MARS_DEBUG"))
          std::printf("  seed %d rotor %d: flagged %.3f alarm %.3f tilt err %.2f deg crashed %d\n", seed,
                      (seed - 1) % 4, r.flaggedS, r.firstAlarmS, r.worstTiltErr * 180 / kPi, int(r.result.crashed));
      }
      std::printf(
          "%-5s %-8s survived %d/10, no alarm %d/10, flagged %d/10, worst RSE tilt error %.2f deg (%+.2f deg "
          "on the clean flight's)\n",
          k.name, tracking ? "tracking" : "hover", survived, quiet, flagged, worst * 180 / kPi, excess * 180 / kPi);
      EXPECT_EQ(survived, 10) << k.name << (tracking ? " tracking" : " hover");
      EXPECT_EQ(quiet, 10) << k.name << (tracking ? " tracking" : " hover");
      if (k.kind != TachometerFaultKind::Stuck) {  // stuck in hover may stay harmless
        EXPECT_EQ(flagged, 10) << k.name;
      }
      // the model speed's wider sigma costs 2-3 deg: 3.16 deg at most (noisy, tracking) since the
      // body-z force density was lowered to 0.001 W/sqrt(s) (2.76 deg with 0.01), which took the
      // resilient tilt error in 6 m/s of turbulent wind from 3.8 to 3.0 deg RMS
      EXPECT_LT(excess, 3.5 * kPi / 180) << k.name;
    }
  }
}

TEST(TachometerFaultsClosedLoop, AZeroOrLostTachometerDuringAnAttackIsFlownThroughOnTheModel) {
  for (const TachometerFaultKind kind : {TachometerFaultKind::Zero, TachometerFaultKind::Lost}) {
    int survived = 0;
    for (int seed = 1; seed <= 10; ++seed) {
      TrialConfig cfg = faultConfig(std::uint64_t(seed), kind, (seed - 1) % 4);
      cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, 5.0, 10.0);  // IMU attacked from 5 s to 15 s
      const FaultRun<4> r = flyWithFault(x500<double>(), cfg, Mission::hover(cfg.start, 1.0));
      TrialConfig attackOnly = cfg;
      attackOnly.tachometerFault.kind = TachometerFaultKind::None;
      const FaultRun<4> base = flyWithFault(x500<double>(), attackOnly, Mission::hover(cfg.start, 1.0));
      survived += !r.result.crashed;
      EXPECT_GE(r.firstAlarmS, 5.0);
      EXPECT_LT(r.worstTiltErr, base.worstTiltErr + 3.0 * kPi / 180) << "seed " << seed;
    }
    std::printf("AR-DoS + %s tachometer: survived %d/10\n", kind == TachometerFaultKind::Zero ? "zero" : "lost",
                survived);
    EXPECT_EQ(survived, 10);
  }
}

TEST(TachometerFaultsClosedLoop, HexarotorWithAZeroTachometerHoversWithoutAlarm) {
  const auto hexa = hexaX<double>();
  int survived = 0, quiet = 0;
  for (int seed = 1; seed <= 6; ++seed) {
    TrialConfig cfg = faultConfig(std::uint64_t(seed), TachometerFaultKind::Zero, seed - 1);
    const FaultRun<6> r = flyWithFault(hexa, cfg, Mission::hover(cfg.start, 1.0));
    survived += !r.result.crashed;
    quiet += r.firstAlarmS < 0;
  }
  std::printf("hexarotor, one tachometer zero (each rotor): survived %d/6, no alarm %d/6\n", survived, quiet);
  EXPECT_EQ(survived, 6);
  EXPECT_EQ(quiet, 6);
}

}  // namespace

// --- the shared real flights (skipped when ../shared is absent) -------------------------------

namespace real {

/// t, motor commands (0..1) and rotor speeds (rad/s) of a shared Indiflight log.
struct Log {
  std::vector<double> t;
  std::vector<Eigen::Vector4d> u, w;
};

bool read(const std::string& path, Log& log) {
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line)) return false;
  std::vector<std::string> names;
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) names.push_back(c);
  auto col = [&names](const std::string& n) {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == n) return int(i);
    return -1;
  };
  int ct = col("t_s"), cu[4], cw[4];
  for (int i = 0; i < 4; ++i) {
    cu[i] = col("motor_cmd" + std::to_string(i + 1) + "_norm");
    cw[i] = col("omega" + std::to_string(i + 1) + "_rad_s");
    if (cu[i] < 0 || cw[i] < 0) return false;
  }
  if (ct < 0) return false;
  std::vector<double> v;
  while (std::getline(in, line)) {
    v.clear();
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) v.push_back(std::strtod(c.c_str(), nullptr));
    if (v.size() < names.size()) continue;
    log.t.push_back(v[ct]);
    Eigen::Vector4d u, w;
    for (int i = 0; i < 4; ++i) u(i) = v[cu[i]], w(i) = v[cw[i]];
    log.u.push_back(u);
    log.w.push_back(w);
  }
  return log.t.size() > 1000;
}

constexpr double kTau = 0.03, kDelay = 0.016;  // the 5-inch's motors (fitted on both flights alike)

/// Steady-state map omega = c0 + c1 u + c2 u^2 fitted by least squares on the airborne samples
/// (mean rotor speed above 600 rad/s) against the command through the same lag and delay as
/// the monitor's model.
Eigen::Vector3d fitMap(const Log& log) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  Eigen::Vector4d lag = log.u[0];
  std::size_t k0 = 0;
  for (std::size_t k = 1; k < log.t.size(); ++k) {
    while (k0 + 1 < k && log.t[k0 + 1] <= log.t[k] - kDelay) ++k0;
    const double a = std::exp(-(log.t[k] - log.t[k - 1]) / kTau);
    lag = a * lag + (1 - a) * log.u[k0];
    if (log.w[k].mean() <= 600) continue;
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector3d x(1, lag(i), lag(i) * lag(i));
      A += x * x.transpose();
      b += x * log.w[k](i);
    }
  }
  return A.ldlt().solve(b);
}

struct Score {
  int airborne{0}, flagged{0};
  double firstFlagS{-1};
};

/// Runs the monitor over a log with commands mapped by c; a rotor-2 fault from 8 s if kind >= 0
/// (0 zero, 1 stuck, 2 lost).
Score run(const Log& log, const Eigen::Vector3d& c, int kind) {
  MotorLimits<double> motor;
  motor.maxSpeed = 2900;  // SOURCE.md: idle ~270, hover ~1100, max ~2900
  motor.timeConstantUp = motor.timeConstantDown = kTau;
  TachometerMonitorParams<double> p;
  p.commandDelayS = kDelay;
  TachometerMonitor<double, 4> m(motor, p);
  Score s;
  double held = -1;
  for (std::size_t k = 0; k < log.t.size(); ++k) {
    const std::int64_t us = std::int64_t(std::llround(log.t[k] * 1e6));
    Eigen::Vector4d cmd;
    for (int i = 0; i < 4; ++i) cmd(i) = c(0) + c(1) * log.u[k](i) + c(2) * log.u[k](i) * log.u[k](i);
    EXPECT_EQ(m.command(us, cmd), Status::Ok);
    Eigen::Vector4d w = log.w[k], sigma;
    if (kind >= 0 && log.t[k] >= 8.0) {
      if (held < 0) held = w(2);
      w(2) = kind == 0 ? 0.0 : kind == 1 ? held : std::numeric_limits<double>::quiet_NaN();
    }
    EXPECT_EQ(m.check(us + 1, w, sigma), Status::Ok);
    if (log.w[k].mean() <= 600) continue;
    ++s.airborne;
    if (m.faultMask()) {
      ++s.flagged;
      if (s.firstFlagS < 0) s.firstFlagS = log.t[k];
    }
  }
  return s;
}

}  // namespace real

TEST(TachometerFaultsRealFlights, HealthyTachometersAreNeverFlaggedAndInjectedFaultsAreCaught) {
  real::Log a, b;
  if (!real::read(MARS_SHARED_DIR "/data/indiflight-okt24/flight.csv", a) ||
      !real::read(MARS_SHARED_DIR "/data/indiflight-okt25/flight.csv", b))
    GTEST_SKIP() << "the shared real flights are not present";
  const real::Log* logs[2] = {&a, &b};
  for (int f = 0; f < 2; ++f) {
    const Eigen::Vector3d c = real::fitMap(*logs[1 - f]);  // the command map of the other flight
    const real::Score healthy = real::run(*logs[f], c, -1);
    std::printf("flight %d: %d airborne samples, %d flagged\n", f, healthy.airborne, healthy.flagged);
    EXPECT_GT(healthy.airborne, 3000);
    EXPECT_EQ(healthy.flagged, 0) << "flight " << f << " first at " << healthy.firstFlagS;
    for (int kind = 0; kind < 3; ++kind) {
      const real::Score s = real::run(*logs[f], c, kind);
      std::printf("  fault %d from 8 s: flagged from %.3f s\n", kind, s.firstFlagS);
      EXPECT_GE(s.firstFlagS, 8.0);
      EXPECT_LE(s.firstFlagS, kind == 1 ? 8.3 : 8.02) << "flight " << f << " fault " << kind;
    }
  }
}
