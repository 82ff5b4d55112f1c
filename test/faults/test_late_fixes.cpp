// A position source whose fixes arrive late (a GPS: 100-200 ms): the resilient estimator's
// delayed horizon (AidingParams::fixDelayS with a delay line) against fixes fused on arrival as if
// current, in closed loop.
#include <cstdio>

#include <gtest/gtest.h>

#include <mars/sim.hpp>

namespace {
using namespace mars;
using namespace mars::sim;

using Undelayed = MarsConfig<double, 4>;
using Delayed = DelayedMarsConfig<double, 4, 64, 64>;  // 256 ms at 250 Hz

struct LateRun {
  TrialResult result;
  double firstAlarmS{-1};
  int alarms{0};
  bool backToNominal{false};
};

template <typename Config> class Counting : public MarsComputer<4, Cusum<double>, 250, Config> {
  using Base = MarsComputer<4, Cusum<double>, 250, Config>;

 public:
  Counting(LateRun* out, double attackS, const MarsParams<double, 4>& p) : Base(p), out_(out), attackS_(attackS) {}
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    Base::onTachometers(tUs, w);
    const MarsOutput<double>& o = this->lastOutput();
    out_->alarms += o.policy.events.has(RecoveryEvent::AlarmRaised);
    if (o.alarm && out_->firstAlarmS < 0) out_->firstAlarmS = double(tUs) * 1e-6;
    if (out_->firstAlarmS > 0 && double(tUs) * 1e-6 > attackS_ && o.policy.mode == RecoveryMode::Nominal)
      out_->backToNominal = true;
  }

 private:
  LateRun* out_;
  double attackS_;
};

template <typename Config> LateRun fly(const TrialConfig& cfg, Mission m, double attackS, double delayS) {
  MarsParams<double, 4> p;  // the same latency on both estimators' horizons
  p.resilient.airframe = x500<double>();
  p.resilient.aiding.fixDelayS = p.standard.aiding.fixDelayS = delayS;
  LateRun run;
  Counting<Config> fc(&run, attackS, p);
  run.result = runTrial(x500<double>(), cfg, m, fc);
  return run;
}

// Measured before the delayed horizon (fixes fused on arrival): random way-points at 3 m/s with
// yaw steps, 18 flights of 90 s, 25 false alarms with fixes 50 ms late, 18 alarms and 18 crashes
// at 100 ms.
// With the resilient estimator's horizon alone delayed, 200 ms late still false-alarmed (5 of 6
// flights): the tilt channel against the standard estimator that fused them on arrival.
TEST(LateFixes, LateFixesRaiseNoAlarmInDynamicFlight) {
  for (const int latencyMs : {50, 200}) {
    int undelayedAlarms = 0, delayedAlarms = 0, crashes = 0;
    for (int seed = 1; seed <= 4; ++seed) {
      TrialConfig cfg;
      cfg.seed = std::uint64_t(1200 + seed);
      cfg.durationS = 90;
      const double a = 0.7 * seed;
      cfg.wind.mean = Vector3<double>(3.0 * std::cos(a), 3.0 * std::sin(a), 0.0);
      cfg.wind.windAt6m = 3.0;
      cfg.sensors.gpsLatencyUs = latencyMs * 1000;
      const Mission m = Mission::randomWaypoints(cfg.start, std::uint64_t(7 + seed), 12, 10.0, 3.0, true);
      const LateRun before = fly<Undelayed>(cfg, m, 1e9, 0.0);
      const LateRun now = fly<Delayed>(cfg, m, 1e9, latencyMs * 1e-3);
      undelayedAlarms += before.alarms;
      delayedAlarms += now.alarms;
      crashes += now.result.crashed + !now.result.missionComplete;
      std::printf("%d ms, seed %d: alarms on arrival %d, at the horizon %d\n", latencyMs, seed, before.alarms,
                  now.alarms);
    }
    EXPECT_GT(undelayedAlarms, 0) << latencyMs << " ms, fused on arrival: the failure reproduced";
    EXPECT_EQ(delayedAlarms, 0) << latencyMs << " ms";
    EXPECT_EQ(crashes, 0) << latencyMs << " ms";
  }
}

// Measured before: every hover and tracking flight under an AR-DoS with fixes 100 ms late
// crashed on the resilient estimate after the alarm.
// A 3-axis magnetometer beside fixes 200 ms late: its readings are of now, so the horizon holds
// them as it holds the fixes. Measured before, the readings fused on arrival into the state of
// 200 ms ago, in these 3 flights: 7 false alarms, tilt error RMS 2.7-3.0 deg (resilient) and
// 0.6-0.8 deg (standard). With the hold: 0 alarms, 1.6-1.8 and 0.2-0.3 deg.
class MagWatch : public MarsComputer<4, Cusum<double>, 250, Delayed> {
  using Base = MarsComputer<4, Cusum<double>, 250, Delayed>;

 public:
  explicit MagWatch(const MarsParams<double, 4>& p) : Base(p) {}
  void onTruth(const RigidBodyState<double>& x, const RotorSpeeds<double, 4>&) override { truth_ = x.q; }
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    Base::onTachometers(tUs, w);
    const MarsOutput<double>& o = lastOutput();
    alarms += o.policy.events.has(RecoveryEvent::AlarmRaised);
    shortfalls = o.health.horizonShortfalls;
    if (tUs < 5000000) return;
    for (int i = 0; i < 2; ++i) {
      const Quaternion<double> q = i ? pipeline().standard().estimate().q : pipeline().resilient().estimate().q;
      tiltSq[i] += quatLog(Quaternion<double>(q.conjugate() * truth_)).head<2>().squaredNorm();
    }
    ++n;
  }
  int alarms{0};
  std::uint32_t shortfalls{0};
  double tiltSq[2]{0, 0};
  long n{0};

 private:
  Quaternion<double> truth_{Quaternion<double>::Identity()};
};

TEST(LateFixes, AMagnetometerBesideLateFixesIsHeldForTheHorizon) {
  int alarms = 0;
  double worstTilt[2] = {0, 0};
  for (int seed = 1; seed <= 3; ++seed) {
    TrialConfig cfg;
    cfg.seed = std::uint64_t(3990 + seed);
    cfg.durationS = 90;
    const double a = 0.7 * seed;
    cfg.wind.mean = Vector3<double>(3.0 * std::cos(a), 3.0 * std::sin(a), 0.0);
    cfg.wind.windAt6m = 3.0;
    cfg.sensors.gpsLatencyUs = 200000;
    cfg.sensors.magnetometer = true;
    MarsParams<double, 4> p;
    p.resilient.airframe = x500<double>();
    p.resilient.aiding.fixDelayS = p.standard.aiding.fixDelayS = 0.2;
    p.magnetometer.earthField =
        earthMagneticField(cfg.sensors.magInclinationDeg * kPi / 180.0, cfg.sensors.magDeclinationDeg * kPi / 180.0);
    MagWatch fc(p);
    Mission m = Mission::randomWaypoints(cfg.start, cfg.seed, 12, 10.0, 3.0, true);
    const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
    EXPECT_FALSE(r.crashed) << seed;
    EXPECT_EQ(fc.shortfalls, 0u) << seed;
    alarms += fc.alarms;
    for (int i = 0; i < 2; ++i)
      worstTilt[i] = std::max(worstTilt[i], std::sqrt(fc.tiltSq[i] / double(fc.n)) * 180 / kPi);
    std::printf("seed %d: alarms %d, tilt error RMS: resilient %.2f, standard %.2f deg\n", seed, fc.alarms,
                std::sqrt(fc.tiltSq[0] / double(fc.n)) * 180 / kPi, std::sqrt(fc.tiltSq[1] / double(fc.n)) * 180 / kPi);
  }
  EXPECT_EQ(alarms, 0);
  EXPECT_LT(worstTilt[0], 2.2);
  EXPECT_LT(worstTilt[1], 0.5);
}

// The line is too short for the delay: Mars's health counts each sample the horizon took early.
TEST(LateFixes, ALineTooShortForTheDelayIsReportedInMarsHealth) {
  TrialConfig cfg;
  cfg.seed = 3995;
  cfg.durationS = 12;
  cfg.sensors.gpsLatencyUs = 100000;
  MarsParams<double, 4> p;
  p.resilient.airframe = x500<double>();
  p.resilient.aiding.fixDelayS = p.standard.aiding.fixDelayS = 0.4;  // 100 samples, the lines hold 64
  MagWatch fc(p);
  Mission m = Mission::hover(cfg.start, 1.0);
  runTrial(x500<double>(), cfg, m, fc);
  EXPECT_GT(fc.shortfalls, 1000u);
}

TEST(LateFixes, TheRecoveryFliesOnFixes100MsLate) {
  int undelayedSurvived = 0, survived = 0, inTime = 0, nominal = 0, hovers = 0, n = 0;
  for (int mission = 0; mission < 2; ++mission)
    for (int seed = 1; seed <= 3; ++seed, ++n) {
      TrialConfig cfg;
      cfg.seed = std::uint64_t(1300 + seed);
      cfg.durationS = mission == 0 ? 40 : 45;
      const double attackS = mission == 0 ? 10.0 : 6.0;
      cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, attackS, 15.0);
      cfg.sensors.gpsLatencyUs = 100000;
      const Mission m = mission == 0 ? Mission::hover(cfg.start, 1.0) : Mission::trackingX(cfg.start);
      const LateRun before = fly<Undelayed>(cfg, m, attackS, 0.0);
      const LateRun now = fly<Delayed>(cfg, m, attackS, 0.1);
      undelayedSurvived += !before.result.crashed;
      survived += !now.result.crashed;
      inTime += now.firstAlarmS >= attackS && now.firstAlarmS <= attackS + 0.05;
      if (mission == 0) {
        ++hovers;
        nominal += now.backToNominal;
      }
      std::printf("%s seed %d: on arrival %s, at the horizon %s (alarm %.3f s after the onset)\n",
                  mission ? "tracking" : "hover", seed, before.result.crashed ? "crashed" : "survived",
                  now.result.crashed ? "crashed" : "survived", now.firstAlarmS - attackS);
    }
  EXPECT_LE(undelayedSurvived, 1) << "fixes fused on arrival: the failure reproduced";
  EXPECT_EQ(survived, n);
  EXPECT_EQ(inTime, n);
  EXPECT_EQ(nominal, hovers);  // back on the IMU once the attack ends
}

}  // namespace

namespace {
using namespace mars;
using namespace mars::sim;
using Delayed = DelayedMarsConfig<double, 4, 64, 64>;

/// The first alarm after fromS and the true deviation from the position at fromS then.
class RampWatch : public MarsComputer<4, Cusum<double>, 250, Delayed> {
  using Base = MarsComputer<4, Cusum<double>, 250, Delayed>;

 public:
  RampWatch(const MarsParams<double, 4>& p, double fromS) : Base(p), fromS_(fromS) {}
  void onTruth(const RigidBodyState<double>& x, const RotorSpeeds<double, 4>&) override { x_ = x; }
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    Base::onTachometers(tUs, w);
    const double ts = double(tUs) * 1e-6;
    if (ts < fromS_) {
      start_ = x_.p;
      return;
    }
    deviation_ = std::max(deviation_, (x_.p - start_).norm());
    if (lastOutput().alarm && firstAlarmS < 0) {
      firstAlarmS = ts;
      deviationAtAlarm = deviation_;
    }
  }
  double firstAlarmS{-1}, deviationAtAlarm{-1};

 private:
  double fromS_, deviation_{0};
  RigidBodyState<double> x_{};
  Vector3<double> start_{Vector3<double>::Zero()};
};

// The residual's band over the lag (ResilientEstimator::imuPrediction): at a47d1ef every part
// of the wrench's torque covariance was held as a bias over the lag, the band in hover widened
// to 0.11 rad/s at 200 ms (the rate error was 0.04), and of the campaign's 72 bias ramps these
// gyro ramps were caught only after 1.0-1.5 m of deviation and 12-17 deg of tilt (0 of 72
// without latency). The tachometer noise is white per sample: it integrates as L dt, not L^2.
TEST(LateFixes, GyroRampsAreCaughtBefore1mWithFixes200MsLate) {
  struct Ramp {
    int axis;
    double slope;
    int seed;
  };
  for (const Ramp r : {Ramp{0, 0.01, 2}, Ramp{0, 0.01, 3}, Ramp{1, 0.01, 3}, Ramp{1, 0.1, 1}}) {
    double alarmS[2], deviation[2];
    for (int late = 0; late < 2; ++late) {  // fixes on time (no horizon), then 200 ms late
      TrialConfig cfg;
      cfg.seed = std::uint64_t(600 + r.seed);
      cfg.durationS = 100;
      cfg.attacks[0] = AttackConfig::biasRamp(r.axis, r.slope, 10.0);
      cfg.sensors.gpsLatencyUs = late ? 200000 : 0;
      Mission m = Mission::hover(cfg.start, 1.0);
      MarsParams<double, 4> p;
      p.resilient.airframe = x500<double>();
      p.resilient.aiding.fixDelayS = p.standard.aiding.fixDelayS = late ? 0.2 : 0.0;
      RampWatch fc(p, 10.0);
      runTrial(x500<double>(), cfg, m, fc);
      alarmS[late] = fc.firstAlarmS - 10.0;
      deviation[late] = fc.deviationAtAlarm;
    }
    std::printf("gyro %d ramp %.2f rad/s/s, seed %d: alarm %.1f s in (on time %.1f), deviation then %.2f m (%.2f)\n",
                r.axis, r.slope, r.seed, alarmS[1], alarmS[0], deviation[1], deviation[0]);
    EXPECT_GE(alarmS[1], 0.0);
    // as sensitive as with fixes on time (measured 2.4-17 s either way), and caught in time
    EXPECT_LE(alarmS[1], 1.15 * alarmS[0]) << "axis " << r.axis << " slope " << r.slope << " seed " << r.seed;
    EXPECT_LE(deviation[1], 1.0) << "axis " << r.axis << " slope " << r.slope << " seed " << r.seed;
  }
}
}  // namespace
