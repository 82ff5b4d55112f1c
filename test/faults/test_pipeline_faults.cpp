// Fault tolerance of the composed pipeline (issue 19): IMU silence is evidence (the alarm rises
// within 0.05 s of a dropout and the vehicle flies on the resilient estimate), every stream
// resumes after a gap, and the output says when an estimate cannot be trusted.
#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include <mars/sim.hpp>

#include "../support/sim_flight.hpp"

namespace {
using namespace mars;
using namespace mars::sim;

MarsParams<double, 4> x500Mars() {
  MarsParams<double, 4> p;
  p.resilient.airframe = x500<double>();
  return p;
}

struct LossRun {
  TrialResult result;
  double firstAlarmS{-1};
  bool backToNominal{false};
};

class Recording : public MarsComputer<4> {
 public:
  Recording(LossRun* out, double attackS, const MarsParams<double, 4>& p = x500Mars())
      : MarsComputer<4>(p), out_(out), attackS_(attackS) {}
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    MarsComputer<4>::onTachometers(tUs, w);
    const MarsOutput<double>& o = lastOutput();
    if (o.alarm && out_->firstAlarmS < 0) out_->firstAlarmS = double(tUs) * 1e-6;
    if (out_->firstAlarmS > 0 && double(tUs) * 1e-6 > attackS_ && o.policy.mode == RecoveryMode::Nominal)
      out_->backToNominal = true;
  }

 private:
  LossRun* out_;
  double attackS_;
};

LossRun fly(TrialConfig cfg, Mission m, double attackS, const MarsParams<double, 4>& p = x500Mars()) {
  LossRun run;
  Recording fc(&run, attackS, p);
  run.result = runTrial(x500<double>(), cfg, m, fc);
  return run;
}

// 4e36add: one 0.11 s IMU gap in hover, 3 of 8 flights survived (the alarm came after the
// crash); 0.3 s of loss every 1 s, 1 of 8.
TEST(PipelineFaults, ImuDropoutsRaiseTheAlarmWithin50msAndTheVehicleFliesThrough) {
  struct Case {
    double gapS, periodS, onS;
  };
  for (const Case c : {Case{0.06, 0, 0}, Case{0.11, 0, 0}, Case{0.3, 0, 0}, Case{1.0, 0, 0}, Case{5.0, 0, 0},
                       Case{8.0, 1.0, 0.3}, Case{8.0, 1.0, 0.5}}) {
    for (int mission = 0; mission < 2; ++mission) {
      int survived = 0, alarmedInTime = 0, completed = 0;
      for (int seed = 1; seed <= 10; ++seed) {
        TrialConfig cfg;
        cfg.seed = std::uint64_t(seed);
        cfg.durationS = mission == 0 ? 30 : 45;
        const double startS = mission == 0 ? 8.0 : 6.0;
        cfg.attacks[0] = AttackConfig::imuLoss(startS, c.gapS, c.periodS, c.onS);
        const LossRun r =
            fly(cfg, mission == 0 ? Mission::hover(cfg.start, 1.0) : Mission::trackingX(cfg.start), startS);
        survived += !r.result.crashed;
        completed += r.result.missionComplete;
        alarmedInTime += r.firstAlarmS >= startS && r.firstAlarmS <= startS + 0.05;
      }
      const char* name = mission == 0 ? "hover" : "tracking";
      std::printf(
          "IMU loss %.2f s (period %.1f, on %.1f), %s: survived %d/10, alarm within 0.05 s %d/10, complete %d/10\n",
          c.gapS, c.periodS, c.onS, name, survived, alarmedInTime, completed);
      EXPECT_EQ(survived, 10) << name << " gap " << c.gapS << " period " << c.periodS;
      EXPECT_EQ(alarmedInTime, 10) << name << " gap " << c.gapS << " period " << c.periodS;
      if (mission == 1) {
        EXPECT_EQ(completed, 10) << "gap " << c.gapS << " period " << c.periodS;
      }
    }
  }
}

// 4e36add: after a 150 ms gap on all sensors 1,499 of 1,500 IMU and tachometer calls were
// rejected, the output estimate was 6 s old and the mode stayed nominal. Every sensor includes
// the compass (without one the hover's heading is unobservable: the resilient yaw wandered
// 100-180 deg here and the return to Nominal depended on the rate error that left).
TEST(PipelineFaults, AGapOnEverySensorRaisesTheAlarmAndEveryStreamResumes) {
  for (double gap : {0.15, 2.0}) {
    test::SimFlight sim(3);
    Mars<double, 4> mars(x500Mars());
    ASSERT_EQ(mars.initialize(estimateOf(sim.timeUs(), sim.truth())), Status::Ok);
    int refused = 0, ticks = 0;
    bool alarmed = false, nominalAgain = false;
    std::int64_t oldest = 0;
    const std::int64_t gapFrom = 5000000, gapTo = gapFrom + std::int64_t(gap * 1e6);
    while (sim.timeUs() < 15000000) {
      const bool gps = sim.tick();
      const std::int64_t t = sim.timeUs();
      const bool inGap = t >= gapFrom && t < gapTo;
      const bool justAfter = t >= gapTo && t < gapTo + 4000;  // the sample that confirms the jump
      if (!inGap) {
        const ImuSample<double> imu = sim.imu();
        const Status a = mars.onImu(t, imu.gyro, imu.accel);
        const Status b = mars.onTachometers(t, sim.tachometers());
        if (!justAfter) refused += !accepted(a) + !accepted(b);
        if (gps) {
          const Status c = mars.onPositionVelocity(t, sim.gpsPosition(), sim.gpsVelocity());
          const Status h = mars.onHeading(t, sim.compass());
          if (!justAfter) refused += (!accepted(c) && c != Status::Rejected) + (!accepted(h) && h != Status::Rejected);
        }
      }
      const MarsOutput<double> o = mars.step(t);
      if (t > gapTo + 100000) oldest = std::max(oldest, t - o.estimate.timeUs);
      if (t >= gapFrom && t < gapFrom + 50000 && o.alarm) alarmed = true;
      if (t > gapTo + 6000000 && o.policy.mode == RecoveryMode::Nominal) nominalAgain = true;
      ++ticks;
    }
    EXPECT_EQ(refused, 0) << "gap " << gap;
    EXPECT_TRUE(alarmed) << "gap " << gap << ": the silent IMU must raise the alarm within 0.05 s";
    EXPECT_LE(oldest, 8000) << "gap " << gap << ": the output estimate is " << oldest * 1e-6 << " s old";
    EXPECT_TRUE(nominalAgain) << "gap " << gap;
  }
}

// An IMU that never delivers before arming raises nothing; silence is counted only once armed
// and only from the last delivered sample.
TEST(PipelineFaults, SilenceIsCountedOnlyWhenArmedAndAfterASample) {
  Mars<double, 4> mars(x500Mars());
  Estimate<double> e;
  e.timeUs = 1000000;
  e.p = Vector3<double>(0, 0, -10);
  ASSERT_EQ(mars.initialize(e), Status::Ok);
  const RotorSpeeds<double, 4> hover = RotorSpeeds<double, 4>::Constant(x500<double>().hoverSpeed());
  for (std::int64_t t = 1004000; t < 6000000; t += 4000) {
    ASSERT_TRUE(accepted(mars.onTachometers(t, hover)));
    EXPECT_FALSE(mars.step(t).alarm) << t;  // no IMU sample yet: nothing to be silent after
  }
}

}  // namespace

// c70d1ad: GPS and compass lost for 20 s in normal flight (healthy IMU, hover): the resilient
// attitude is lost after about 5 s, its residual then alarms and the policy hands the controller
// the lost estimate: 5 of 5 crashed 0.3 s after the alarm. A lost attitude is Diverged and
// suspends detection until a re-acquisition plus armDelayS.
// f0f253c: the same with the compass kept (GPS alone lost), 20 s in hover: the unaided resilient
// estimate drifted 0.6 rad in tilt within 3.7 s while its tilt sigma stayed under the lost
// threshold; its residual alarmed and the x500 crashed 4.3 s later on it. Detection now pauses
// while the resilient estimate is unaided (MarsParams::maxUnaidedS).
TEST(PipelineFaults, AGpsOutageInNormalFlightRaisesNoAlarmAndTheVehicleFliesOn) {
  for (const bool compass : {false, true})
    for (int mission = 0; mission < 2; ++mission)
      for (const double outageS : {1.0, 5.0, 20.0}) {
        for (int seed = 1; seed <= 3; ++seed) {
          TrialConfig cfg;
          cfg.seed = std::uint64_t(990 + seed);
          const double startS = mission == 0 ? 12.0 : 6.0;
          cfg.durationS = startS + outageS + 8.0;
          if (mission == 1) cfg.durationS = std::max(cfg.durationS, 45.0);
          cfg.outage.startS = startS;
          cfg.outage.durationS = outageS;
          cfg.outage.compass = !compass;  // the outage takes the compass too, or not
          const LossRun r =
              fly(cfg, mission == 0 ? Mission::hover(cfg.start, 1.0) : Mission::trackingX(cfg.start), startS);
          const char* name = mission == 0 ? "hover" : "tracking";
          EXPECT_FALSE(r.result.crashed) << name << ", " << outageS << " s, compass " << compass << ", seed " << seed;
          EXPECT_LT(r.firstAlarmS, 0) << name << ", " << outageS << " s, compass " << compass << ", seed " << seed
                                      << ": alarm at " << r.firstAlarmS;
          if (mission == 1) {
            EXPECT_TRUE(r.result.missionComplete) << outageS << " s, compass " << compass << ", seed " << seed;
          }
        }
      }
}

// MARS with the truth beside it, for a heading sensor that is wrong from 20 s to 30 s: alarms,
// the standard estimator's worst tilt error and its heading error at the end.
class WrongHeadingSensor : public MarsComputer<4> {
 public:
  explicit WrongHeadingSensor(const MarsParams<double, 4>& p) : MarsComputer<4>(p) {}
  static bool wrong(std::int64_t tUs) { return tUs >= 20000000 && tUs < 30000000; }
  void onTruth(const RigidBodyState<double>& x, const RotorSpeeds<double, 4>&) override { truth_ = x.q; }
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    MarsComputer<4>::onTachometers(tUs, w);
    alarms += lastOutput().policy.events.has(RecoveryEvent::AlarmRaised);
    const Quaternion<double> q = pipeline().standard().estimate().q;
    const Vector3<double> down = truth_ * Vector3<double>::UnitZ();
    worstTiltDeg = std::max(worstTiltDeg, std::acos(std::min(1.0, down.dot(q * Vector3<double>::UnitZ()))) * 180 / kPi);
    yawErrorDeg = wrapPi(yawOf(q) - yawOf(truth_)) * 180.0 / kPi;
  }
  int alarms{0}, rejected{0};
  double worstTiltDeg{0}, yawErrorDeg{0};

 protected:
  Quaternion<double> truth_{Quaternion<double>::Identity()};
};

/// Hover in 3 m/s of wind (seed 700 + i), 40 s.
TrialConfig windyHover(int i) {
  TrialConfig cfg;
  cfg.seed = std::uint64_t(700 + i);
  cfg.durationS = 40;
  const double a = 0.7 * i;
  cfg.wind.mean = Vector3<double>(3.0 * std::cos(a), 3.0 * std::sin(a), 0.0);
  cfg.wind.windAt6m = 3.0;
  return cfg;
}

// A compass wrong for a while (magnetic interference): 30 deg off from 20 s to 30 s. Gated out for
// gateTimeoutUs, the heading is then fused past its gate. Before the heading's error was
// decorrelated first, that update of 30 deg moved the resilient yaw rate by 0.5 rad/s and the
// standard estimator's tilt by up to 20 deg: a false alarm in every flight (12 of 12 in an
// exploratory run, 3 of 3 here).
class OffCompass : public WrongHeadingSensor {
 public:
  using WrongHeadingSensor::WrongHeadingSensor;
  void onCompass(std::int64_t tUs, double psi) override {
    MarsComputer<4>::onCompass(tUs, wrong(tUs) ? wrapPi(psi + 30.0 * kPi / 180.0) : psi);
  }
};

TEST(PipelineFaults, ACompassOff30DegRaisesNoAlarmAndLeavesTheTilt) {
  for (int seed = 1; seed <= 3; ++seed) {
    TrialConfig cfg = windyHover(seed);
    OffCompass fc(x500Mars());
    Mission m = Mission::hover(cfg.start, 1.0);
    const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
    std::printf("seed %d: alarms %d, worst standard tilt error %.1f deg, yaw error at the end %.1f deg\n", seed,
                fc.alarms, fc.worstTiltDeg, fc.yawErrorDeg);
    EXPECT_FALSE(r.crashed) << seed;
    EXPECT_EQ(fc.alarms, 0) << seed;
    EXPECT_LT(fc.worstTiltDeg, 8.0) << seed;
    EXPECT_LT(std::abs(fc.yawErrorDeg), 3.0) << seed;  // the compass right again, the heading back
  }
}

// A compass that jumps 90 or 180 deg for 10 s (interference), in hover and in random way-point
// flight with yaw steps, the IMU healthy. Measured before a jump was told from a drifted estimate
// (exploratory, seeds 700-711): every flight crashed, the compass fused past its gate after the
// gate timeout (the position loop turned with it, and the fixes pulled the tilt); 30 deg alarmed
// every way-point flight. Now the compass is fused with its jump taken off until it fits as read.
class JumpingCompass : public WrongHeadingSensor {
 public:
  JumpingCompass(const MarsParams<double, 4>& p, double jumpRad) : WrongHeadingSensor(p), jump_(jumpRad) {}
  void onCompass(std::int64_t tUs, double psi) override {
    MarsComputer<4>::onCompass(tUs, wrong(tUs) ? wrapPi(psi + jump_) : psi);
  }
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    WrongHeadingSensor::onTachometers(tUs, w);
    const auto yawError = [this](const Quaternion<double>& q) {
      return std::abs(wrapPi(yawOf(q) - yawOf(truth_))) * 180.0 / kPi;
    };
    worstYawDeg = std::max(
        {worstYawDeg, yawError(pipeline().standard().estimate().q), yawError(pipeline().resilient().estimate().q)});
    disturbedTicks += lastOutput().health.compassDisturbed;
  }
  double worstYawDeg{0};
  int disturbedTicks{0};

 private:
  double jump_;
};

TEST(PipelineFaults, ACompassThatJumpsIsFusedWithTheJumpTakenOffAndTheFlightGoesOn) {
  for (const double jumpDeg : {90.0, 180.0})
    for (int i = 0; i < 4; ++i) {
      TrialConfig cfg = windyHover(i);
      const bool waypoints = i >= 2;
      if (waypoints) cfg.durationS = 60;
      JumpingCompass fc(x500Mars(), jumpDeg * kPi / 180.0);
      Mission m = waypoints ? Mission::randomWaypoints(cfg.start, cfg.seed, 12, 10.0, 3.0, true)
                            : Mission::hover(cfg.start, 1.0);
      const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
      std::printf("%.0f deg, %s %d: crashed %d, alarms %d, worst heading error %.1f deg, disturbed for %.1f s\n",
                  jumpDeg, waypoints ? "way-points" : "hover", i, int(r.crashed), fc.alarms, fc.worstYawDeg,
                  fc.disturbedTicks / 250.0);
      EXPECT_FALSE(r.crashed) << jumpDeg << " " << i;
      EXPECT_EQ(fc.alarms, 0) << jumpDeg << " " << i;
      EXPECT_LT(fc.worstYawDeg, 8.0) << jumpDeg << " " << i;
      EXPECT_LT(fc.worstTiltDeg, 10.0) << jumpDeg << " " << i;
      EXPECT_GT(fc.disturbedTicks, 250 * 9) << jumpDeg << " " << i;   // the 10 s of the jump
      EXPECT_LT(fc.disturbedTicks, 250 * 11) << jumpDeg << " " << i;  // and not after it
    }
}

// A compass whose error grows from 0 to 90 deg over 10 s (a magnetic disturbance that builds
// up), the IMU healthy, in hover and tracking. Measured before the heading vote (main at dd334a3, campaign rows
// "compass drift", 12 flights): the resilient heading followed the compass (9 deg off 1 s in),
// its yaw rate against the healthy gyro raised the alarm 1.0-1.3 s into the drift, the policy
// flew on that heading and every flight crashed; the standard estimator alone survived all 12.
// Now the compass is found drifting off the gyroscope and the rotor model (HeadingVote) before
// the alarm, held out of both estimators, and the resilient estimate is turned back.
class DriftingCompass : public WrongHeadingSensor {
 public:
  using WrongHeadingSensor::WrongHeadingSensor;
  void onCompass(std::int64_t tUs, double psi) override {
    const double s = wrong(tUs) ? double(tUs - 20000000) * 1e-6 : 0.0;
    MarsComputer<4>::onCompass(tUs, wrapPi(psi + 0.5 * kPi * s / 10.0));
  }
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    WrongHeadingSensor::onTachometers(tUs, w);
    const auto yawError = [this](const Quaternion<double>& q) {
      return std::abs(wrapPi(yawOf(q) - yawOf(truth_))) * 180.0 / kPi;
    };
    worstYawDeg = std::max(worstYawDeg, yawError(pipeline().standard().estimate().q));
    worstRseYawDeg = std::max(worstRseYawDeg, yawError(pipeline().resilient().estimate().q));
    if (lastOutput().health.compassDisturbed && heldAtS < 0) heldAtS = double(tUs) * 1e-6;
  }
  double worstYawDeg{0}, worstRseYawDeg{0}, heldAtS{-1};
};

TEST(PipelineFaults, ACompassThatDriftsOffIsHeldOutBeforeItRaisesAnAlarm) {
  for (int i = 0; i < 3; ++i) {
    TrialConfig cfg = windyHover(i);
    const bool tracking = i == 2;  // 10 m along x (way-points with yaw steps: docs/fault-tolerance.md)
    if (tracking) cfg.durationS = 45;
    const auto mission = [&] { return tracking ? Mission::trackingX(cfg.start) : Mission::hover(cfg.start, 1.0); };
    DriftingCompass fc(x500Mars());
    Mission m = mission();
    const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
    std::printf(
        "%s %d: crashed %d, alarms %d, held from %.2f s, worst heading error %.1f deg (resilient %.1f), "
        "tilt %.1f deg\n",
        tracking ? "tracking" : "hover", i, int(r.crashed), fc.alarms, fc.heldAtS, fc.worstYawDeg, fc.worstRseYawDeg,
        fc.worstTiltDeg);
    EXPECT_FALSE(r.crashed) << i;
    EXPECT_EQ(fc.alarms, 0) << i;
    EXPECT_GT(fc.heldAtS, 20.0) << i;  // not before the drift
    EXPECT_LT(fc.heldAtS, 21.5) << i;
    EXPECT_LT(fc.worstYawDeg, 10.0) << i;
    // held out, the resilient heading is unobserved and swings with the fixes' corrections (up to
    // 24 deg measured in these flights; it was 9 deg off 1 s into the drift and on to 90 deg before)
    EXPECT_LT(fc.worstRseYawDeg, 35.0) << i;
    EXPECT_LT(fc.worstTiltDeg, 10.0) << i;
    EXPECT_EQ(fc.pipeline().headingVote().verdicts(), 1u) << i;
    if (i == 0) {  // the failure this fixes, without the vote
      MarsParams<double, 4> p = x500Mars();
      p.headingVote.enabled = false;
      DriftingCompass off(p);
      Mission m2 = mission();
      const TrialResult r2 = runTrial(x500<double>(), cfg, m2, off);
      std::printf("without the vote: crashed %d, alarms %d\n", int(r2.crashed), off.alarms);
      EXPECT_GT(off.alarms, 0);
      EXPECT_TRUE(r2.crashed);
    }
  }
}

// A compass that switches between right and 90 deg off every periodS from 20 s to 30 s, or that
// jumps 90 deg at 20 s and on to 180 deg at 25 s (a second disturbance on the first), the IMU
// healthy. Measured before the run of headings within the gate was carried through the hold
// (main at 9e51e56): with 3 s on and off the second jump was not told (the heading before it not
// well inside the gate), the gate opened after its timeout and the standard heading followed the
// wrong compass; with 1.5 s the run since the first hold ended was too short to judge a jump.
/// The heading error of a sensor wrong from 20 s to 30 s: 90 deg on and off every periodS, or
/// (periodS 0) 90 deg, then 180 deg from 25 s.
double switchingOffset(std::int64_t tUs, double periodS) {
  if (!WrongHeadingSensor::wrong(tUs)) return 0.0;
  const double s = double(tUs - 20000000) * 1e-6;
  if (periodS <= 0) return s < 5.0 ? kPi / 2 : kPi;
  return int(s / periodS) % 2 == 0 ? kPi / 2 : 0.0;
}

class SwitchingCompass : public JumpingCompass {
 public:
  SwitchingCompass(const MarsParams<double, 4>& p, double periodS) : JumpingCompass(p, 0.0), periodS_(periodS) {}
  void onCompass(std::int64_t tUs, double psi) override {
    MarsComputer<4>::onCompass(tUs, wrapPi(psi + switchingOffset(tUs, periodS_)));
  }

 private:
  double periodS_;
};

TEST(PipelineFaults, ACompassThatSwitchesOnAndOffOrJumpsAgainIsFusedWithEachJumpTakenOff) {
  for (const double periodS : {3.0, 1.5, 0.0})
    for (int i = 0; i < 4; ++i) {
      TrialConfig cfg = windyHover(i);
      const bool waypoints = i >= 2;
      if (waypoints) cfg.durationS = 60;
      SwitchingCompass fc(x500Mars(), periodS);
      Mission m = waypoints ? Mission::randomWaypoints(cfg.start, cfg.seed, 12, 10.0, 3.0, true)
                            : Mission::hover(cfg.start, 1.0);
      const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
      std::printf(
          "period %.1f s, %s %d: crashed %d, alarms %d, worst heading error %.1f deg, worst tilt error %.1f deg\n",
          periodS, waypoints ? "way-points" : "hover", i, int(r.crashed), fc.alarms, fc.worstYawDeg, fc.worstTiltDeg);
      EXPECT_FALSE(r.crashed) << periodS << " " << i;
      EXPECT_EQ(fc.alarms, 0) << periodS << " " << i;
      EXPECT_LT(fc.worstYawDeg, 8.0) << periodS << " " << i;
      EXPECT_LT(fc.worstTiltDeg, 10.0) << periodS << " " << i;
    }
}

// A 3-axis magnetometer near steel: the field it reads turned 45 deg about east from 20 s to
// 30 s, the IMU healthy. Measured before the dip check (exploratory, seeds 700-703): every hover
// alarmed and 2 of 4 crashed, the disturbed field fused past its gate into the standard
// estimator's tilt. The dip below the horizontal does not depend on the heading, so the
// estimators' own tilt tells the disturbed readings (MagnetometerParams::maxDipError).
class DisturbedField : public WrongHeadingSensor {
 public:
  using WrongHeadingSensor::WrongHeadingSensor;
  void onMagnetometer(std::int64_t tUs, const Vector3<double>& b) override {
    Vector3<double> z = b;
    if (wrong(tUs))  // the local field turned about east, read in the body frame
      z = truth_.conjugate() * (quatExp(Vector3<double>(0, 45.0 * kPi / 180.0, 0)) * (truth_ * b));
    rejected += pipeline().onMagneticField(tUs, z).standard == Status::Rejected;
  }
};

TEST(PipelineFaults, AMagneticallyDisturbedFieldIsToldByItsDipAndNotFused) {
  for (int seed = 0; seed < 3; ++seed) {
    TrialConfig cfg = windyHover(seed);
    cfg.sensors.magnetometer = true;
    MarsParams<double, 4> p = x500Mars();
    p.magnetometer.earthField =
        earthMagneticField(cfg.sensors.magInclinationDeg * kPi / 180.0, cfg.sensors.magDeclinationDeg * kPi / 180.0);
    DisturbedField fc(p);
    Mission m = Mission::hover(cfg.start, 1.0);
    const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
    std::printf("seed %d: alarms %d, readings rejected %d, worst standard tilt error %.1f deg\n", seed, fc.alarms,
                fc.rejected, fc.worstTiltDeg);
    EXPECT_FALSE(r.crashed) << seed;
    EXPECT_EQ(fc.alarms, 0) << seed;
    EXPECT_LT(fc.worstTiltDeg, 5.0) << seed;
    EXPECT_GT(fc.rejected, 150) << seed;  // 10 s at 20 Hz: the disturbed readings
    EXPECT_LT(fc.rejected, 230) << seed;  // and not the good ones around them
  }
}

// A magnetometer whose field jumps while its dip barely moves, the IMU healthy: turned 90 deg
// about the vertical, or a horizontal disturbance of half the field added (a current switched on
// near it), from 20 s to 30 s. Measured before the jump check (exploratory, seeds 700-711): every
// flight alarmed (the disturbed readings fused within the magnetometer's wide gate, then past it),
// and the 90 deg turn crashed every hover. Now a step of the reading's direction is a jump of the
// field, fused turned back by it (MagnetometerParams::headingJump).
class JumpingField : public WrongHeadingSensor {
 public:
  JumpingField(const MarsParams<double, 4>& p, bool additive) : WrongHeadingSensor(p), additive_(additive) {}
  void onMagnetometer(std::int64_t tUs, const Vector3<double>& b) override {
    Vector3<double> z = b;
    if (wrong(tUs))
      z = additive_ ? Vector3<double>(b + truth_.conjugate() * Vector3<double>(0, 0.5 * b.norm(), 0))
                    : Vector3<double>(truth_.conjugate() * (quatExp(Vector3<double>(0, 0, kPi / 2)) * (truth_ * b)));
    debiased += pipeline().onMagneticField(tUs, z).standard == Status::Debiased;
  }
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    WrongHeadingSensor::onTachometers(tUs, w);
    disturbedTicks += lastOutput().health.compassDisturbed;
  }
  int debiased{0}, disturbedTicks{0};

 private:
  bool additive_;
};

TEST(PipelineFaults, AMagnetometerWhoseFieldJumpsIsFusedTurnedBackByTheJump) {
  for (int i = 0; i < 4; ++i) {
    TrialConfig cfg = windyHover(i);
    cfg.sensors.magnetometer = true;
    const bool waypoints = i == 3, additive = i == 2;
    if (waypoints) cfg.durationS = 60;
    MarsParams<double, 4> p = x500Mars();
    p.magnetometer.earthField =
        earthMagneticField(cfg.sensors.magInclinationDeg * kPi / 180.0, cfg.sensors.magDeclinationDeg * kPi / 180.0);
    JumpingField fc(p, additive);
    Mission m =
        waypoints ? Mission::randomWaypoints(cfg.start, cfg.seed, 12, 10.0, 3.0, true) : Mission::hover(cfg.start, 1.0);
    const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
    std::printf(
        "%s, %s: crashed %d, alarms %d, worst standard tilt error %.1f deg, %d readings debiased, "
        "disturbed for %.1f s\n",
        additive ? "half the field added" : "turned 90 deg", waypoints ? "way-points" : "hover", int(r.crashed),
        fc.alarms, fc.worstTiltDeg, fc.debiased, fc.disturbedTicks / 250.0);
    EXPECT_FALSE(r.crashed) << i;
    EXPECT_EQ(fc.alarms, 0) << i;
    EXPECT_LT(fc.worstTiltDeg, 6.0) << i;
    EXPECT_GT(fc.disturbedTicks, 250 * 9) << i;   // the 10 s of the jump
    EXPECT_LT(fc.disturbedTicks, 250 * 11) << i;  // and not after it
  }
}

// Half the field added (as above) under a steeper field (dip 66.9 deg: a smaller horizontal share),
// the wind from a direction per seed, hover and way-points. Measured before (main at 9e51e56,
// seeds 5991-5996, the campaign's): 2 of 12 alarmed. In the hover the first 1.4 s of disturbed
// readings failed the dip check, so the one that passed came more than a gate timeout after the
// last calm reading and was not judged a jump (now readings refused before the gate extend that
// window); in the way-point flight the vehicle turned 34 deg between the two readings and the
// step (52 deg) was under twice the turn (now a step the estimate's own turn does not explain is
// a jump: an estimate that turns while the sensor stays steps the innovation by minus its turn).
TEST(PipelineFaults, AFieldAddedIsToldAsAJumpAfterDipRejectionsAndWhileTheVehicleTurns) {
  for (int i = 0; i < 12; ++i) {
    TrialConfig cfg;
    cfg.seed = std::uint64_t(5991 + i % 6);
    const bool waypoints = i >= 6;
    cfg.durationS = waypoints ? 60 : 45;
    const double dir = 2.0 * kPi * std::fmod(double(cfg.seed) * 0.6180339887498949, 1.0);
    cfg.wind.mean = Vector3<double>(3.0 * std::cos(dir), 3.0 * std::sin(dir), 0.0);
    cfg.wind.windAt6m = 3.0;
    cfg.sensors.magnetometer = true;
    cfg.sensors.magInclinationDeg = 66.9;
    cfg.sensors.magDeclinationDeg = 2.4;
    MarsParams<double, 4> p = x500Mars();
    p.magnetometer.earthField = earthMagneticField(66.9 * kPi / 180.0, 2.4 * kPi / 180.0);
    JumpingField fc(p, true);
    Mission m =
        waypoints ? Mission::randomWaypoints(cfg.start, cfg.seed, 12, 10.0, 3.0, true) : Mission::hover(cfg.start, 1.0);
    const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
    std::printf("seed %d, %s: crashed %d, alarms %d, worst standard tilt error %.1f deg, %d readings debiased\n",
                int(cfg.seed), waypoints ? "way-points" : "hover", int(r.crashed), fc.alarms, fc.worstTiltDeg,
                fc.debiased);
    EXPECT_FALSE(r.crashed) << i;
    EXPECT_EQ(fc.alarms, 0) << i;
    EXPECT_LT(fc.worstTiltDeg, 6.0) << i;
  }
}

// A magnetometer reading the estimators' clocks refuse (out of order, stale, ahead of the state)
// leaves the jump record as it was, even when it reads a field turned 90 deg: before, the jump
// test ran before the clock's check, and one such reading held the field as jumped until the next
// (12 ticks of compassDisturbed in a clean hover).
class RefusedFieldReadings : public WrongHeadingSensor {
 public:
  using WrongHeadingSensor::WrongHeadingSensor;
  void onMagnetometer(std::int64_t tUs, const Vector3<double>& b) override {
    if (tUs >= 20000000 && injected < 3) {
      const Vector3<double> turned = truth_.conjugate() * (quatExp(Vector3<double>(0, 0, kPi / 2)) * (truth_ * b));
      const std::int64_t stamps[] = {tUs - 500000, tUs - 5000000, tUs + 5000000};
      const FusionStatus s = pipeline().onMagneticField(stamps[injected], turned);
      refused += !accepted(s.standard) && s.standard != Status::Rejected;
      refused += !accepted(s.resilient) && s.resilient != Status::Rejected;
      ++injected;
    }
    pipeline().onMagneticField(tUs, b);
  }
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    WrongHeadingSensor::onTachometers(tUs, w);
    disturbedTicks += lastOutput().health.compassDisturbed;
  }
  int injected{0}, refused{0}, disturbedTicks{0};
};

TEST(PipelineFaults, AFieldReadingTheClockRefusesLeavesTheJumpRecordAsItWas) {
  TrialConfig cfg = windyHover(0);
  cfg.durationS = 25;
  cfg.sensors.magnetometer = true;
  MarsParams<double, 4> p = x500Mars();
  p.magnetometer.earthField =
      earthMagneticField(cfg.sensors.magInclinationDeg * kPi / 180.0, cfg.sensors.magDeclinationDeg * kPi / 180.0);
  RefusedFieldReadings fc(p);
  Mission m = Mission::hover(cfg.start, 1.0);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  EXPECT_FALSE(r.crashed);
  EXPECT_EQ(fc.injected, 3);
  EXPECT_EQ(fc.refused, 6);  // both estimators, each reading
  EXPECT_EQ(fc.disturbedTicks, 0);
  EXPECT_EQ(fc.alarms, 0);
}

// The same for a magnetometer: its field turned 90 deg about the vertical and back every 1.5 s,
// or turned 90 deg at 20 s and on to 180 deg at 25 s. Measured before the second jump was judged
// on the reading as fused (main at 9e51e56): the double jump crashed 2 of the 4 flights and
// alarmed all 4. Now none crashes, the tilt stays bounded and the switching field raises no
// alarm; the double jump's hovers may still alarm (1 of 2 with GCC, 2 of 2 with Clang's
// arithmetic, hover seed 701: the resilient estimate's tilt error in the wind, about the east
// axis, turns into a heading error of about 2 tan(dip) times it once the field points east; its
// heading swung by 7 deg and the residual score rose to the band's edge 3.5 s after the second
// jump). Not fixed: docs/fault-tolerance.md.
class SwitchingField : public WrongHeadingSensor {
 public:
  SwitchingField(const MarsParams<double, 4>& p, double periodS) : WrongHeadingSensor(p), periodS_(periodS) {}
  void onMagnetometer(std::int64_t tUs, const Vector3<double>& b) override {
    const double turn = switchingOffset(tUs, periodS_);
    const Vector3<double> z = truth_.conjugate() * (quatExp(Vector3<double>(0, 0, turn)) * (truth_ * b));
    pipeline().onMagneticField(tUs, z);
  }

 private:
  double periodS_;
};

TEST(PipelineFaults, AMagnetometerWhoseFieldSwitchesOrJumpsAgainIsFusedTurnedBackByEachJump) {
  for (const double periodS : {1.5, 0.0})
    for (int i = 0; i < 4; ++i) {
      TrialConfig cfg = windyHover(i);
      cfg.sensors.magnetometer = true;
      const bool waypoints = i >= 2;
      if (waypoints) cfg.durationS = 60;
      MarsParams<double, 4> p = x500Mars();
      p.magnetometer.earthField =
          earthMagneticField(cfg.sensors.magInclinationDeg * kPi / 180.0, cfg.sensors.magDeclinationDeg * kPi / 180.0);
      SwitchingField fc(p, periodS);
      Mission m = waypoints ? Mission::randomWaypoints(cfg.start, cfg.seed, 12, 10.0, 3.0, true)
                            : Mission::hover(cfg.start, 1.0);
      const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
      std::printf("field, period %.1f s, %s %d: crashed %d, alarms %d, worst standard tilt error %.1f deg\n", periodS,
                  waypoints ? "way-points" : "hover", i, int(r.crashed), fc.alarms, fc.worstTiltDeg);
      EXPECT_FALSE(r.crashed) << periodS << " " << i;
      if (periodS > 0) {  // the double jump's hovers may alarm: see above
        EXPECT_EQ(fc.alarms, 0) << periodS << " " << i;
      }
      EXPECT_LT(fc.worstTiltDeg, 8.0) << periodS << " " << i;
    }
}

/// Detection pauses in an outage and resumes after it: an AR-DoS armDelayS after the fixes
/// return is alarmed as fast as in steady flight, and the vehicle survives it.
TEST(PipelineFaults, DetectionResumesAfterAGpsOutage) {
  for (int seed = 1; seed <= 3; ++seed) {
    TrialConfig cfg;
    cfg.seed = std::uint64_t(970 + seed);
    cfg.durationS = 45;
    cfg.outage.startS = 8;
    cfg.outage.durationS = 10;
    cfg.outage.compass = false;
    const double attackS = 18.0 + 2.5;
    cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, attackS, 15.0);
    const LossRun r = fly(cfg, Mission::hover(cfg.start, 1.0), attackS);
    EXPECT_FALSE(r.result.crashed) << "seed " << seed;
    EXPECT_GE(r.firstAlarmS, attackS) << "seed " << seed;
    EXPECT_LE(r.firstAlarmS, attackS + 0.05) << "seed " << seed;
    EXPECT_TRUE(r.backToNominal) << "seed " << seed;
  }
}

// The GPS jammed first and the IMU attacked 0.5 s later, 3 s before the fixes return. While
// detection paused in every outage (the growths 0 below, the default until this test), the
// attack was alarmed 2.5 s late or not at all, and in a simulated campaign 6 of 6 hovers and
// 5 of 6 random way-point flights crashed. Unaided the residual now runs with its band widened
// (MarsParams::maxUnaidedS): the attack is alarmed at once and the vehicle flies on the
// resilient estimate until the fixes return.
TEST(PipelineFaults, AnAttackWhileTheGpsIsJammedIsStillAlarmed) {
  int survivedAll = 0, flights = 0;
  for (const AttackKind kind : {AttackKind::AcousticDoS, AttackKind::EmiSaturation})
    for (int mission = 0; mission < 2; ++mission) {
      int survived = 0, inTime = 0, pausedInTime = 0, n = 0;
      for (int seed = 1; seed <= 4; ++seed, ++n) {
        TrialConfig cfg;
        cfg.seed = std::uint64_t(940 + seed);
        cfg.durationS = 45;
        const double attackS = mission == 0 ? 10.0 : 6.0;
        cfg.outage.startS = attackS - 0.5;
        cfg.outage.durationS = 3.0;
        cfg.outage.compass = false;
        cfg.attacks[0] = AttackConfig::paper(kind, attackS, 15.0);
        const Mission m = mission == 0 ? Mission::hover(cfg.start, 1.0) : Mission::trackingX(cfg.start);
        const LossRun r = fly(cfg, m, attackS);
        survived += !r.result.crashed;
        inTime += r.firstAlarmS >= attackS && r.firstAlarmS <= attackS + 0.05;
        MarsParams<double, 4> paused = x500Mars();
        paused.unaidedGyroGrowth = paused.unaidedAccelGrowth = 0;
        const LossRun q = fly(cfg, m, attackS, paused);
        pausedInTime += q.firstAlarmS >= attackS && q.firstAlarmS <= attackS + 0.05;
      }
      const char* name = mission == 0 ? "hover" : "tracking";
      EXPECT_EQ(inTime, n) << toString(kind) << ", " << name;
      EXPECT_EQ(pausedInTime, 0) << toString(kind) << ", " << name << ": the paused detector is the failure reproduced";
      survivedAll += survived;
      flights += n;
      std::printf("%s, %s: alarmed in time %d of %d (paused: %d), survived %d\n", toString(kind), name, inTime, n,
                  pausedInTime, survived);
    }
  // 2.5 s on the unaided resilient estimate (its tilt drifts about 10 deg/s) is survived by most
  // flights, not all: measured 15 of 16
  EXPECT_GE(survivedAll, flights - 2);
}

// First version of the widening: under an AR-DoS that outlasts a 20 s GPS outage (hover on the
// resilient estimate, a 3-axis magnetometer keeping its tilt), the widened band passed the
// attack after about 10 s, the alarm cleared, the policy handed the controller back to the
// attacked IMU and 5 of 5 crashed (0 of 5 before the widening). A widened band may raise the
// alarm but never clears it.
TEST(PipelineFaults, AWidenedBandNeverClearsTheAlarm) {
  for (int seed = 1; seed <= 3; ++seed) {
    TrialConfig cfg;
    cfg.seed = std::uint64_t(990 + seed);
    cfg.durationS = 36;
    cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, 10.0, 40.0);
    cfg.outage.startS = 12.0;
    cfg.outage.durationS = 20.0;
    cfg.outage.compass = false;
    cfg.sensors.magnetometer = true;
    cfg.sensors.magInclinationDeg = 66.9;
    cfg.sensors.magDeclinationDeg = 2.4;
    MarsParams<double, 4> p = x500Mars();
    p.magnetometer.earthField = earthMagneticField(66.9 * kPi / 180.0, 2.4 * kPi / 180.0);
    const LossRun r = fly(cfg, Mission::hover(cfg.start, 1.0), 10.0, p);
    EXPECT_GE(r.firstAlarmS, 10.0) << "seed " << seed;
    EXPECT_LE(r.firstAlarmS, 10.05) << "seed " << seed;
    EXPECT_FALSE(r.backToNominal) << "seed " << seed << ": the alarm cleared under the attack";
    EXPECT_FALSE(r.result.crashed) << "seed " << seed;
  }
}

/// While unaided the residual runs with its band widened (health.detecting stays true, the
/// widening grows) and raises no alarm on a healthy IMU; with both growths 0 it pauses instead
/// (health.detecting false). Either way the IMU's silence still raises the alarm: it needs no
/// residual.
TEST(PipelineFaults, AnUnaidedPipelineReportsThePauseAndStillSeesASilentImu) {
  for (const bool widen : {true, false}) {
    test::SimFlight sim(5);
    MarsParams<double, 4> p = x500Mars();
    if (!widen) p.unaidedGyroGrowth = p.unaidedAccelGrowth = 0;
    Mars<double, 4> mars(p);
    ASSERT_EQ(mars.initialize(estimateOf(sim.timeUs(), sim.truth())), Status::Ok);
    bool pausedInOutage = true, detectingBefore = false, alarmed = false, widened = true;
    while (sim.timeUs() < 9000000) {
      const bool gps = sim.tick();
      const std::int64_t t = sim.timeUs();
      const bool outage = t >= 5000000;
      const bool imuSilent = t >= 7000000;
      if (!imuSilent) {
        const ImuSample<double> imu = sim.imu();
        mars.onImu(t, imu.gyro, imu.accel);
      }
      mars.onTachometers(t, sim.tachometers());
      if (gps && !outage) mars.onPositionVelocity(t, sim.gpsPosition(), sim.gpsVelocity());
      if (gps) mars.onHeading(t, sim.compass());
      const MarsOutput<double> o = mars.step(t);
      if (t > 4000000 && t < 5000000) detectingBefore = detectingBefore || o.health.detecting;
      if (t > 5600000 && t < 7000000) {
        pausedInOutage = pausedInOutage && !o.health.detecting;
        widened = widened && (mars.unaidedWidening() > 0) == widen;
        EXPECT_FALSE(o.alarm) << t * 1e-6 << " s, detection rate " << o.detectionRate;
      }
      if (t >= 7000000 && t <= 7050000) alarmed = alarmed || o.alarm;
    }
    EXPECT_TRUE(detectingBefore);
    EXPECT_EQ(pausedInOutage, !widen);
    EXPECT_TRUE(widened);
    EXPECT_TRUE(alarmed) << "a silent IMU must raise the alarm within 0.05 s, aided or not";
  }
}
