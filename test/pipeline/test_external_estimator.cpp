// Mars with the autopilot's own estimator in the standard estimator's place (ExternalEstimator).
#include <gtest/gtest.h>

#include <mars/sim.hpp>

namespace {
using namespace mars;
using namespace mars::sim;

TEST(ExternalEstimator, SetRejectsBadEstimatesAndKeepsTheLastGoodOne) {
  ExternalEstimatord ext;
  EXPECT_FALSE(ext.initialized());
  Estimate<double> e;
  e.timeUs = 1000;
  e.p = Vector3<double>(1, 2, -3);
  e.q = Quaternion<double>(2, 0, 0, 0);  // normalised on the way in
  ASSERT_EQ(ext.set(e), Status::Ok);
  EXPECT_TRUE(ext.initialized());
  EXPECT_DOUBLE_EQ(ext.estimate().q.w(), 1.0);
  Estimate<double> bad = e;
  bad.timeUs = 2000;
  bad.v.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ext.set(bad), Status::NonFinite);
  bad = e;
  bad.timeUs = 999;
  bad.p.x() = 7;
  EXPECT_EQ(ext.set(bad), Status::OutOfOrder);
  EXPECT_EQ(ext.estimate().timeUs, 1000);
  EXPECT_EQ(ext.estimate().p, e.p);
  // what Mars calls for a hand-back becomes a reset request
  ImuNavState<double> x;
  x.p = Vector3<double>(4, 5, 6);
  EXPECT_FALSE(ext.resetRequested());
  ASSERT_EQ(ext.initialize(3000, x, ext.covarianceFrom(InitSigmas<double>{})), Status::Ok);
  EXPECT_TRUE(ext.resetRequested());
  EXPECT_EQ(ext.resetState().p, x.p);
  EXPECT_EQ(ext.estimate().p, x.p);
  ext.clearResetRequest();
  EXPECT_FALSE(ext.resetRequested());
  x.v.x() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ext.initialize(4000, x, InitSigmas<double>{}), Status::NonFinite);
  EXPECT_FALSE(ext.resetRequested());
}

/// A flight computer as an autopilot would integrate MARS: its own IMU-driven EKF (here the
/// bundled StandardEstimator, run outside Mars) feeds Mars every tick and is reset on request.
class AutopilotWithExternalMars : public FlightComputer<4> {
 public:
  using Pipeline = Mars<double, 4, Cusum<double>, 250, ExternalEstimatord>;
  explicit AutopilotWithExternalMars(const MarsParams<double, 4>& p)
      : mars_(p), ekf_(p.standard), handOver_(p.handOver) {}

  void start(std::int64_t tUs, const RigidBodyState<double>& x0) override {
    const Estimate<double> e = estimateOf(tUs, x0);
    ImuNavState<double> s;
    s.p = e.p;
    s.v = e.v;
    s.q = e.q;
    ekf_.initialize(tUs, s, ekf_.covarianceFrom(handOver_));
    mars_.initialize(e);
    out_ = mars_.step(tUs);
  }
  void onImu(const ImuReading& r, bool delivered) override {
    if (!delivered) return;
    mars_.onImu(r.timeUs, r.gyro, r.accel);
    ekf_.predict(r.timeUs, ImuSample<double>{r.gyro, r.accel});
  }
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    mars_.onTachometers(tUs, w);
    mars_.standard().set(ekf_.estimate());
    out_ = mars_.step(tUs);
    if (mars_.standard().resetRequested()) {  // hand-back: restart the autopilot's EKF
      const Estimate<double>& r = mars_.standard().resetState();
      ImuNavState<double> s;
      s.p = r.p;
      s.v = r.v;
      s.q = r.q;
      ekf_.initialize(r.timeUs, s, ekf_.covarianceFrom(mars_.standard().resetSigmas()));
      mars_.standard().clearResetRequest();
      ++resets_;
    }
    visited_[int(out_.policy.mode)] = true;
    if (out_.alarm && firstAlarmS_ < 0) firstAlarmS_ = double(tUs) * 1e-6;
  }
  void onGps(const GpsFix& f) override {
    mars_.onPositionVelocity(f.timeUs, f.p, f.v);
    ekf_.updatePositionVelocity(f.timeUs, f.p, f.v);
  }
  void onCompass(std::int64_t tUs, double psi) override {
    mars_.onHeading(tUs, psi);
    ekf_.updateHeading(tUs, psi);
  }
  Estimate<double> estimate() const override { return out_.estimate; }
  int rateLoopHz() const override { return out_.policy.rateLoopHz; }
  MissionOverride missionOverride() const override { return out_.policy.mission; }
  double detectorScore() const override { return out_.score; }
  bool alarm() const override { return out_.alarm; }
  int mode() const override { return int(out_.policy.mode); }
  Estimate<double> resilientEstimate() const override { return mars_.resilient().estimate(); }

  Pipeline mars_;
  StandardEstimatord ekf_;
  InitSigmas<double> handOver_;
  MarsOutput<double> out_{};
  int resets_{0};
  bool visited_[4]{};
  double firstAlarmS_{-1};
};

TEST(ExternalEstimator, AutopilotEkfInTheLoopDetectsRecoversAndHandsBack) {
  MarsParams<double, 4> p;
  p.resilient.airframe = x500<double>();
  TrialConfig cfg;
  cfg.durationS = 30;
  cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, 5.0, 5.0);
  AutopilotWithExternalMars fc(p);
  Mission m = Mission::hover(cfg.start, 1.0);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  EXPECT_FALSE(r.crashed);
  EXPECT_GT(fc.firstAlarmS_, 5.0);
  EXPECT_LT(fc.firstAlarmS_, 5.1);
  EXPECT_TRUE(fc.visited_[int(RecoveryMode::RecoveredFlight)]);
  EXPECT_GE(fc.resets_, 1);  // the autopilot's EKF was restarted from the resilient estimate
  EXPECT_EQ(fc.out_.policy.mode, RecoveryMode::Nominal);
  EXPECT_FALSE(fc.out_.alarm);
}

}  // namespace
