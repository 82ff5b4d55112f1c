#pragma once
/// @file
/// The composed MARS pipeline (paper Fig. 2, Alg. 1): the resilient estimator (rotor
/// wrench, no IMU) and the IMU-driven standard estimator run side by side; the IMU residual
/// against the resilient estimate feeds a point detector and a sliding window; the recovery
/// policy turns the system alarm into the estimate source, a mission override and the rate-loop
/// frequency. One entry point per sensor plus step() per control tick. No heap, no exceptions.

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "mars/concepts.hpp"
#include "mars/core/time.hpp"
#include "mars/detection/chi_square.hpp"
#include "mars/detection/cusum.hpp"
#include "mars/detection/residual.hpp"
#include "mars/detection/window.hpp"
#include "mars/estimation/external.hpp"
#include "mars/estimation/heading_vote.hpp"
#include "mars/estimation/resilient.hpp"
#include "mars/estimation/standard.hpp"
#include "mars/estimation/tachometer_monitor.hpp"
#include "mars/recovery/policy.hpp"

namespace mars {

/// A 3-axis magnetometer (Mars::onMagneticField): the earth field where the vehicle flies and
/// the reading's noise. Its calibration residual (hard and soft iron, misalignment) is a bias
/// of the attitude it gives; sigma should cover it.
template <typename Scalar> struct MagnetometerParams {
  /// unit vector, NED: earthMagneticField(inclination, declination) from a world magnetic model
  /// at the flight's location (the default, 63 deg dip and no declination, is mid-latitude Europe)
  Vector3<Scalar> earthField{earthMagneticField(Scalar(1.1), Scalar(0))};
  /// of the normalised reading, per axis. Larger than the noise alone: measured (x500 hover under
  /// AR-DoS, GPS lost for 10 s, 10 seeds), 0.03 let the RSE tilt error pass 5 deg after 3.1 s in
  /// one hover with 1 deg of misalignment and 0.015 after 1.3 s; 0.08-0.12 held it under 5 deg
  /// for the whole outage with 0-1 deg, 0.12 the longest with 3 deg (7 s in the worst seed)
  Scalar sigma{Scalar(0.1)};
  Scalar gate{Scalar(30.66)};  ///< chi-square gate on the 3-dof NIS (false rejection 1e-6), 0 = off
  /// A reading whose dip below the estimate's horizontal departs from earthField's by more than
  /// this (rad) is magnetically disturbed (steel, currents) and not fused (Rejected): the dip is
  /// independent of the heading, so the check needs the tilt only. Checked against an estimator's
  /// own tilt while its standard deviation is under a third of this (the standard estimator's,
  /// from gravity, in normal flight), not otherwise. Measured without it: a field turned 45 deg
  /// about east for 10 s crashed 2 of 4 hovers with a healthy IMU. 0 = off.
  Scalar maxDipError{Scalar(0.2)};
  /// A reading whose direction in the earth frame, or whose heading, steps by more than this
  /// (rad) from the one before, a step the estimate's own turn meanwhile does not explain
  /// (AidingParams::headingJumpHoldUs), after at least 2 gate timeouts of readings that fitted,
  /// is a jump of the field (a current switched on, steel). Readings refused by the dip check in
  /// between do not break that run. For AidingParams::headingJumpHoldUs it is then fused turned
  /// back by the jump (about the vertical, then by a dip step beyond the readings' noise; the turn
  /// refined over the first 10 readings; Status::Debiased) until the reading as read fits better,
  /// or neither fits for a gate timeout; a further jump while held is judged on the reading as
  /// turned back, and adds to the turn. Its sigma is wide, so a jumped field is fused within the
  /// gate: measured without this (x500, 3 m/s of wind, 6 seeds), a field turned 90 deg about the
  /// vertical for 10 s crashed every hover. Judged on arrival against the estimate of now, so not
  /// with a delayed horizon (its readings held: DelayedMarsConfig). 0 = off.
  Scalar headingJump{Scalar(0.3)};
};

template <typename Scalar, int N> struct MarsParams {
  RseParams<Scalar, N> resilient{};
  StandardParams<Scalar> standard{};
  ResidualScale<Scalar> residualScale{};
  typename Cusum<Scalar>::Params cusum{};
  Scalar windowRate{Scalar(0.005)};  ///< p of the sliding window
  PolicyParams<Scalar> policy{};
  InitSigmas<Scalar> handOver{};  ///< covariance when one estimator is re-initialised from the other
  Scalar armDelayS{Scalar(2.0)};  ///< detection starts this long after initialize(): the
                                  ///< resilient estimate must converge before it is trusted
  /// Detection restarts this long after a re-acquisition of the resilient attitude (Reanchored) or
  /// after a Diverged resilient estimate recovers. Shorter runs the detector longer on aggressive
  /// flights but trusts an estimate still settling: on the shared okt25 flight (okt24's file) it
  /// ran 2.4, 3.4 and 3.9 of 7.1 s at 2, 1 and 0.5 s, with 0, 1 and 2 alarms under 30 deg of tilt.
  Scalar rearmDelayS{Scalar(2.0)};
  /// With no fused position fix for longer than this (a GPS outage) the resilient estimate is
  /// unaided: the rotor model alone drifts (measured in a clean x500 hover, 0.6 rad of RSE tilt
  /// 3.7 s into an outage), faster than its covariance says: the body-rate error it had when
  /// the fixes stopped integrates into tilt, and the tilt into velocity and drag. The residual
  /// then drops its tilt channel and widens its gyro and accelerometer floors by
  /// unaidedGyroGrowth u^2 and unaidedAccelGrowth u^2, u the unaided time beyond maxUnaidedS
  /// (held until armDelayS after the fixes return), so the drift raises no alarm while a gross
  /// attack (AR-DoS, saturation) still does: an attacker who jams the GPS first is not handed
  /// the IMU. With both growths 0, detection pauses instead and restarts armDelayS after the
  /// fixes return. A widened band may raise the alarm but never clears it; the alarm state is
  /// held while paused, and IMU silence still counts either way.
  /// 0: never unaided.
  Scalar maxUnaidedS{Scalar(0.5)};
  /// rad/s per s^2 unaided: the gyro floor's growth (at 1, 3, 10 s: 0.1, 0.9, 10 rad/s; the
  /// RSE's rate error reached 0.3 rad/s 5 s into an outage of a 3 m/s-wind x500 hover)
  Scalar unaidedGyroGrowth{Scalar(0.1)};
  /// m/s^2 per s^2 unaided: the accelerometer floor's growth (the drag of the drifting velocity:
  /// 1.5 m/s^2 5 s into the same outage)
  Scalar unaidedAccelGrowth{Scalar(0.5)};
  /// IMU silence is evidence: once armed, every expected IMU period (imuPeriodS) without a
  /// delivered sample beyond the first imuSilencePeriods counts as a point anomaly, so a
  /// dropout raises the alarm. Set imuPeriodS to the IMU's real period (or longer).
  Scalar imuPeriodS{Scalar(0.004)};
  int imuSilencePeriods{3};
  /// Tachometer checks against the motor commands (onMotorCommands); its tachometerSigma is
  /// taken from resilient.tachometerSigma. Without commands the tachometers are used as read.
  TachometerMonitorParams<Scalar> tachometers{};
  /// With commands flowing and no tachometer sample for this long, the resilient estimator is
  /// driven by the motor model's speeds at each command (a lost tachometer stream).
  Scalar tachometerTimeoutS{Scalar(0.05)};
  MagnetometerParams<Scalar> magnetometer{};  ///< for onMagneticField
  /// The compass against the gyroscope and the rotor model (HeadingVote, level flight): a
  /// compass that drifts off both is held out of both estimators, and the resilient estimate
  /// it turned is turned back to the gyroscope track's heading and yaw rate (which the model
  /// track has just confirmed) and to its torque disturbance from before the drift.
  HeadingVoteParams<Scalar> headingVote{};
};

/// Both estimators' health after a control tick, and what the pipeline did about it.
struct MarsHealth {
  /// The residual detector ran this tick (armed, the resilient attitude not lost, and aided or
  /// with its band widened for the unaided time: MarsParams::maxUnaidedS); while false the alarm
  /// state is held as it was.
  bool detecting{false};
  Health resilient{Health::Ok};
  Health standard{Health::Ok};
  /// The policy's estimate was Diverged and the other one Ok: the controller got the other.
  bool switchedEstimate{false};
  /// The estimate handed to the controller is Diverged and the other is not Ok: the autopilot
  /// must act (land, or its own failsafe); MARS cannot give it a trustworthy state.
  bool failsafe{false};
  /// Degraded while a tachometer is faulted or the stream is silent: those rotors' speeds come
  /// from the motor model (TachometerMonitor); bit i of tachometerFaults is rotor i.
  Health tachometers{Health::Ok};
  std::uint32_t tachometerFaults{0};
  /// With delayed horizons (AidingParams::fixDelayS): samples either estimator's line took early
  /// because it was too short for the delay (late fixes then fused stale), plus measurements too
  /// large to hold that were fused on arrival; counts since construction, 0 when all is held.
  std::uint32_t horizonShortfalls{0};
  /// The compass or the magnetometer's field jumped (a magnetic disturbance) on either estimator
  /// and is fused with the jump taken off, or held out, until it fits as read again
  /// (AidingParams::headingJumpHoldUs, MagnetometerParams::headingJump), or drifts off the
  /// gyroscope and the rotor model and is held out (MarsParams::headingVote).
  bool compassDisturbed{false};
  /// The largest of the two estimators' learned fix-noise scales (AidingParams::maxFixNoiseScale,
  /// position and velocity): above 1 the fixes are noisier than their configured sigmas and are
  /// fused at that multiple of them.
  float fixNoiseScale{1.0f};
};

/// Everything the controller and the logs need after one control tick.
template <typename Scalar> struct MarsOutput {
  Estimate<Scalar> estimate{};  ///< what the controller must use now
  PolicyOutput policy{};
  bool alarm{false};         ///< system alarm alpha_s
  bool pointAnomaly{false};  ///< last alpha_k
  Scalar detectionRate{0};   ///< DR_k
  Scalar score{0};           ///< last residual score r_k
  MarsHealth health{};
  /// This step restarted the standard estimator from the resilient estimate (the alarm cleared
  /// in a resilient mode), with the restart's status in handBackStatus (Ok when none ran).
  bool handBack{false};
  Status handBackStatus{Status::Ok};
};

/// The parts Mars is composed of (mars/concepts.hpp has each contract). Point: a point detector
/// that consumes the IMU residual's score or chi-square (Cusum, ChiSquareDetector, or yours), fed
/// the statistic its kInput names; kWindow: the sliding-window length in IMU samples; Standard:
/// the IMU-driven estimator of normal flight (StandardEstimator, or ExternalEstimator when the
/// autopilot's own EKF plays that part, fed with standard().set()); Resilient: ResilientEstimator
/// with the process model of your choice; Residual and Policy. Derive to replace a part, e.g. the
/// paper's 12-state resilient estimator:
///   struct PaperRse : MarsConfig<double, 4> {
///     using Resilient = ResilientEstimator<double, 4, RseProcessModel<double>>;
///   };
///   MarsPipeline<double, 4, PaperRse> mars;
template <typename Scalar, int N, typename PointT = Cusum<Scalar>, int L = 250,
          typename StandardT = StandardEstimator<Scalar>, bool Compact = kCompactDefault, int Delay = 0>
struct MarsConfig {
  using Point = PointT;
  static constexpr int kWindow = L;
  using Standard = StandardT;
  using Resilient = ResilientEstimator<Scalar, N, RseDisturbanceModel<Scalar>, Compact, Delay>;
  using Residual = ResidualGenerator<Scalar>;
  using Policy = RecoveryPolicy<Scalar>;
};

/// MARS for a position source whose fixes arrive late: both estimators with a delay line (RSE:
/// RseDelay tachometer samples; standard: StdDelay IMU samples; 64 hold 256 ms at 250 Hz). Set
/// AidingParams::fixDelayS to the latency in both estimators' aiding (MarsParams::resilient and
/// MarsParams::standard).
template <typename Scalar, int N, int RseDelay = 64, int StdDelay = 64>
using DelayedMarsConfig = MarsConfig<Scalar, N, Cusum<Scalar>, 250,
                                     StandardEstimator<Scalar, kCompactDefault, StdDelay>, kCompactDefault, RseDelay>;

/// Both estimators' statuses of one fusion call (a fix, a heading, a generic measurement).
/// Converts to the combined Status: the resilient estimator's unless it is Ok, else the
/// standard one's.
struct FusionStatus {
  Status resilient{Status::Ok};
  Status standard{Status::Ok};
  constexpr Status combined() const { return resilient != Status::Ok ? resilient : standard; }
  constexpr operator Status() const { return combined(); }  // NOLINT: implicit by design
  /// Both estimators took the measurement (accepted()).
  constexpr bool bothAccepted() const { return accepted(resilient) && accepted(standard); }
};

/// One user-added sensor's channels on both estimators (see MeasurementChannel): same gate and
/// timing limits on each by default, clocks kept apart.
template <typename Scalar> struct SensorChannels {
  MeasurementChannel<Scalar> resilient{};
  MeasurementChannel<Scalar> standard{};
  SensorChannels() = default;
  explicit SensorChannels(const MeasurementChannel<Scalar>& both) : resilient(both), standard(both) {}
};

namespace detail {
template <typename E, typename = void> struct HasClearResetRequest : std::false_type {};
template <typename E>
struct HasClearResetRequest<E, std::void_t<decltype(std::declval<E&>().clearResetRequest())>> : std::true_type {};
template <typename E, typename = void> struct HasCovariance : std::false_type {};
template <typename E>
struct HasCovariance<
    E, std::void_t<decltype(std::declval<const E&>().covariance()(0, 0)), decltype(std::declval<const E&>().state().q)>>
    : std::true_type {};
/// What an estimator's delayed horizon missed (horizonShortfalls + unheldMeasurements; 0 without).
template <typename E, typename = void> struct HorizonMisses {
  static std::uint32_t of(const E&) { return 0; }
};
template <typename E>
struct HorizonMisses<E, std::void_t<decltype(std::declval<const E&>().horizonShortfalls() +
                                             std::declval<const E&>().unheldMeasurements())>> {
  static std::uint32_t of(const E& e) { return e.horizonShortfalls() + e.unheldMeasurements(); }
};
/// The magnetometer's heading jumps on one estimator (AidingParams::headingJumpHoldUs).
template <typename Scalar> struct FieldJump {
  HeadingJump<Scalar> jump{};
  Scalar mark{0};                                           ///< the estimate's heading after the previous reading
  Vector3<Scalar> last{Vector3<Scalar>::Zero()};            ///< that reading in the earth frame (unit)
  Quaternion<Scalar> back{Quaternion<Scalar>::Identity()};  ///< turns the field back by its jump
};
/// Whether an estimator holds its compass as jumped (false for one that cannot tell).
template <typename E, typename = void> struct HeadingHeld {
  static bool of(const E&) { return false; }
};
template <typename E> struct HeadingHeld<E, std::void_t<decltype(std::declval<const E&>().headingHeld())>> {
  static bool of(const E& e) { return e.headingHeld(); }
};
/// The larger scale an estimator fuses its fixes' sigmas with (1 for one that does not learn them).
template <typename E, typename = void> struct FixNoiseScale {
  static float of(const E&) { return 1.0f; }
};
template <typename E>
struct FixNoiseScale<E, std::void_t<decltype(std::declval<const E&>().fixNoiseScale()),
                                    decltype(std::declval<const E&>().fixVelocityNoiseScale())>> {
  static float of(const E& e) {
    const auto p = e.fixNoiseScale(), v = e.fixVelocityNoiseScale();
    return float(p > v ? p : v);
  }
};
template <typename R, typename Scalar, int N, typename = void> struct IsResilientEstimator : std::false_type {};
template <typename R, typename Scalar, int N>
struct IsResilientEstimator<R, Scalar, N, std::void_t<typename R::ProcessModel>>
    : std::is_same<R, ResilientEstimator<Scalar, N, typename R::ProcessModel, R::kCompact, R::kDelay>> {};
}  // namespace detail

/// MARS for an N-rotor vehicle composed of the parts Config names (MarsConfig). Mars<Scalar, N,
/// Point, L, Standard> is the usual spelling.
template <typename Scalar, int N, typename Config = MarsConfig<Scalar, N>> class MarsPipeline {
 public:
  using Point = typename Config::Point;
  static constexpr int L = Config::kWindow;
  using Standard = typename Config::Standard;
  using Resilient = typename Config::Resilient;
  using Residual = typename Config::Residual;
  using Policy = typename Config::Policy;

 private:
  static_assert(isPointDetector<Point, Scalar>, "Point must meet the point-detector contract (mars/concepts.hpp)");
  static_assert(isImuResidualDetector<Point, Scalar>,
                "Point must consume DetectorInput::Score or ChiSquare: the IMU residual has no signed statistic");
  static_assert(L > 0, "the sliding window needs at least one sample");
  static_assert(isStandardEstimator<Standard, Scalar>,
                "Standard must meet the standard-estimator contract (mars/concepts.hpp)");
  static_assert(detail::IsResilientEstimator<Resilient, Scalar, N>::value,
                "Resilient must be ResilientEstimator<Scalar, N, Model> (the process model is the plug-in point)");
  static_assert(isResidualGenerator<Residual, Scalar>, "Residual must meet the residual contract (mars/concepts.hpp)");
  static_assert(isRecoveryPolicy<Policy, Scalar>, "Policy must meet the recovery-policy contract (mars/concepts.hpp)");

 public:
  using Params = MarsParams<Scalar, N>;

  /// With the paper's CUSUM the point detector takes p.cusum; other detectors their defaults.
  explicit MarsPipeline(const Params& p = Params{}) : MarsPipeline(p, defaultPoint(p)) {}
  MarsPipeline(const Params& p, const Point& point)
      : p_(p),
        rse_(p.resilient),
        std_(p.standard),
        residual_(p.residualScale),
        detector_(point, p.windowRate),
        policy_(p.policy),
        vote_(p.headingVote),
        yawInertiaInv_(p.resilient.airframe.inertia.inverse().row(2).transpose()) {
    TachometerMonitorParams<Scalar> tp = p.tachometers;
    tp.tachometerSigma = p.resilient.tachometerSigma;
    if (!(tp.readingLagS > Scalar(0))) tp.readingLagS = p.resilient.tachometerDelayS;
    tach_.configure(p.resilient.airframe.motor, tp);
  }

  /// Starts both estimators from a known state (e.g. after take-off, or from an external EKF).
  /// Rejects a time stamp out of range (BadTimestamp) and a quaternion whose norm is not 1.
  Status initialize(const Estimate<Scalar>& e) {
    if (!validTimeUs(e.timeUs) || e.timeUs > kMaxTimeUs - durationUs(p_.armDelayS)) return Status::BadTimestamp;
    const Status a = rse_.initialize(e, p_.handOver);
    if (a != Status::Ok) return a;
    ImuNavState<Scalar> s;
    s.p = e.p;
    s.v = e.v;
    s.q = e.q.normalized();
    const Status b = std_.initialize(e.timeUs, s, std_.covarianceFrom(p_.handOver));
    if (b != Status::Ok) return b;
    if constexpr (detail::HasClearResetRequest<Standard>::value) std_.clearResetRequest();  // not a hand-back
    detector_.reset();
    policy_.reset();
    preparedRevision_ = rse_.revision() - 1;
    lastImuUs_ = -1;
    silenceCounted_ = 0;
    lastTachUs_ = -1;
    residualResumeUs_ = 0;
    widenS_ = preparedWidenS_ = Scalar(0);
    widenUntilUs_ = 0;
    wasDetecting_ = false;
    seenReacquisitions_ = rse_.reacquisitions();
    vote_.reset();
    voteImuUs_ = voteTachUs_ = -1;
    torqueLagHead_ = torqueLagFill_ = 0;
    torqueLagAtUs_ = 0;
    initUs_ = e.timeUs;
    armAtUs_ = e.timeUs + durationUs(p_.armDelayS);
    return Status::Ok;
  }

  /// Whether the detector is running (initialize() plus armDelayS).
  bool armed(std::int64_t tUs) const { return rse_.initialized() && tUs >= armAtUs_; }
  /// Armed, the resilient attitude not lost (ResilientEstimator::attitudeLost(): without fixes
  /// its tilt is unknown, and a residual against it says nothing about the IMU), and, unless the
  /// unaided band widens (MarsParams::maxUnaidedS), the resilient estimate aided now and for
  /// armDelayS.
  bool detecting(std::int64_t tUs) const {
    return armed(tUs) && !rse_.attitudeLost() && (widens() || !unaided(tUs)) && tUs >= residualResumeUs_;
  }
  /// Seconds of unaided flight the residual's band is widened for now (0: aided and settled).
  Scalar unaidedWidening() const { return widenS_; }
  /// No fused position fix in the resilient estimator for longer than MarsParams::maxUnaidedS.
  bool unaided(std::int64_t tUs) const {
    if (!rse_.initialized() || !(p_.maxUnaidedS > Scalar(0)) || !validTimeUs(tUs)) return false;
    // a delayed horizon's fixes are as old as its lag
    const std::int64_t last = rse_.lastFixUs() + rse_.horizonLagUs();
    return tUs > last && tUs - last > durationUs(p_.maxUnaidedS);
  }
  /// Whether an unaided residual widens its band (else it pauses).
  bool widens() const { return p_.unaidedGyroGrowth > Scalar(0) || p_.unaidedAccelGrowth > Scalar(0); }

  /// IMU sample: standard-estimator prediction, then residual and detection (Alg. 1).
  Status onImu(std::int64_t tUs, const Vector3<Scalar>& gyro, const Vector3<Scalar>& accel) {
    if (!rse_.initialized()) return Status::NotInitialized;
    if (!validTimeUs(tUs)) return Status::BadTimestamp;
    if (rse_.revision() != preparedRevision_) {  // h_r and its normaliser follow the estimate
      // the normaliser is formed again when the RSE covariance changed (every propagation
      // interval and at each fix), the means on every change of the estimate
      const bool covariance =
          !residual_.ready() || rse_.covarianceRevision() != preparedCovarianceRevision_ || widenS_ != preparedWidenS_;
      bool ok;
      if (covariance) {
        Eigen::Matrix<Scalar, 6, 1> widen;  // the unaided floors (MarsParams::maxUnaidedS)
        const Scalar u2 = widenS_ * widenS_;
        widen << Vector3<Scalar>::Constant(p_.unaidedGyroGrowth * u2),
            Vector3<Scalar>::Constant(p_.unaidedAccelGrowth * u2);
        ok = residual_.prepare(rse_.imuPrediction(), widenS_ > Scalar(0) ? &widen : nullptr);
      } else {
        ok = residual_.prepareMean(rse_.imuPrediction(false));
      }
      if (!ok) {
        residual_.prepare(ImuPrediction<Scalar>{});  // invalid: no residual until a valid one
      } else if (covariance) {
        preparedCovarianceRevision_ = rse_.covarianceRevision();
        preparedWidenS_ = widenS_;
      }
      preparedRevision_ = rse_.revision();
    }
    if (residual_.ready()) {  // h_r needs the wrench acting now
      // The attitude channel compares the standard estimate (before this sample's prediction)
      // with the resilient one while the standard estimate is trusted, i.e. in Nominal. During
      // recovery it is known to be corrupt until the hand-back re-initialises it, and only the
      // IMU's own residual can tell when the attack has stopped.
      const Quaternion<Scalar> qs = std_.estimate().q;
      // Unaided (and until the widening ends) the resilient tilt drifts: no attitude channel.
      const bool attitude = std_.initialized() && policy_.mode() == RecoveryMode::Nominal && !(widenS_ > Scalar(0));
      const ImuResidual<Scalar> r = residual_.compute(gyro, accel, attitude ? &qs : nullptr);
      lastScore_ = r.score;
      // A NaN/Inf sample is itself evidence of corruption: the detector sees an anomaly.
      const bool on = detecting(tUs);
      // detection resuming after a pause (an outage, a lost or diverged resilient estimate)
      // without an alarm starts from an empty window: what it held came from an estimate that
      // was going unaided or astray (an alarm raised is held, and is cleared only by evidence)
      if (on && !wasDetecting_ && !detector_.alarm()) detector_.reset();
      wasDetecting_ = on;
      // a widened band can raise the alarm but not clear it: a band wide enough to pass the
      // drift passes a weakened attack too, and is no evidence that the IMU is clean
      const bool hold = widenS_ > Scalar(0) && detector_.alarm();
      if (on && !hold) feed(gyro.allFinite() && accel.allFinite() ? &r : nullptr);
    }
    if (tUs > lastImuUs_) {
      lastImuUs_ = tUs;
      silenceCounted_ = 0;
    }
    voteGyro(tUs, gyro);
    return std_.predict(tUs, ImuSample<Scalar>{gyro, accel});
  }
  /// Tachometer sample (rad/s; NaN for a rotor whose reading is missing): checked against the
  /// motor model when commands flow (a faulted rotor takes the model speed: Substituted), then
  /// the resilient-estimator prediction.
  Status onTachometers(std::int64_t tUs, const RotorSpeeds<Scalar, N>& omega) {
    if (!rse_.initialized()) return Status::NotInitialized;
    if (!validTimeUs(tUs)) return Status::BadTimestamp;
    // refused here, before the monitor counts the sample, as the estimator would refuse it
    if (tUs < rse_.timeUs()) return Status::OutOfOrder;
    if (tUs == rse_.timeUs()) return Status::BadTimeStep;
    RotorSpeeds<Scalar, N> w = omega, sigma;
    TachometerVerdict verdict = TachometerVerdict::Unchecked;
    const Status c = tach_.check(tUs, w, sigma, &verdict);
    if (c != Status::Ok) return c;
    const bool model = verdict == TachometerVerdict::Substituted;
    const Status s = model ? rse_.predict(tUs, w, sigma) : rse_.predict(tUs, w);
    if (accepted(s)) {
      lastTachUs_ = tUs;
      voteModel(tUs);
    }
    noteReacquisition(tUs);  // a delayed horizon fuses held fixes here
    return s == Status::Ok && model ? Status::Substituted : s;
  }
  /// Rotor-speed commands (rad/s, what the mixer sent the ESCs): the motor model behind the
  /// tachometer checks. While the tachometer stream is silent (tachometerTimeoutS), the
  /// resilient estimator is predicted with the model's speeds; that prediction's status is
  /// returned if it was refused.
  Status onMotorCommands(std::int64_t tUs, const RotorSpeeds<Scalar, N>& cmd) {
    const Status c = tach_.command(tUs, cmd);
    if (c != Status::Ok || !tachometersSilent(tUs)) return c;
    RotorSpeeds<Scalar, N> w, sigma;
    if (!tach_.predict(tUs, w, sigma)) return c;
    const Status s = rse_.predictCurrent(tUs, w, sigma);  // the model's speeds are the rotors' now
    noteReacquisition(tUs);
    return accepted(s) ? c : s;
  }
  /// Position/velocity fix: both estimators. When it re-acquires the resilient estimator's lost
  /// attitude (Reanchored), detection restarts rearmDelayS later, as after initialize(); so it does
  /// after a control tick (step) that finds the resilient estimate Diverged. A jump of the fixes
  /// (AidingParams::fixJumpM) resets only position and velocity: detection goes on.
  FusionStatus onPositionVelocity(std::int64_t tUs, const Vector3<Scalar>& p, const Vector3<Scalar>& v) {
    FusionStatus s;
    s.standard = std_.updatePositionVelocity(tUs, p, v, &stdInnovation_);
    s.resilient = rse_.updatePositionVelocity(tUs, p, v);
    noteReacquisition(tUs);
    return s;
  }
  /// Compass heading: both estimators.
  FusionStatus onHeading(std::int64_t tUs, Scalar psi) {
    FusionStatus s;
    if (voteHeading(tUs, psi)) {  // drifting off the gyroscope and the rotor model: held out
      s.resilient = s.standard = Status::Rejected;
      return s;
    }
    s.resilient = rse_.updateHeading(tUs, psi);
    noteReacquisition(tUs);
    s.standard = std_.updateHeading(tUs, psi);
    return s;
  }
  /// A 3-axis magnetometer reading (body frame FRD, calibrated, any unit): its direction
  /// (MagneticFieldMeasurement against MarsParams::magnetometer), both estimators. Use it instead
  /// of onHeading from the same sensor, not with it. Unlike a heading it gives the resilient
  /// estimator tilt as well: through a GPS outage under attack it holds the attitude that the
  /// rotor model alone lets drift. A reading that is not finite is NonFinite, a zero one
  /// InvalidArgument. Delayed horizons hold it until they reach tUs (Deferred), as a fix.
  FusionStatus onMagneticField(std::int64_t tUs, const Vector3<Scalar>& field) {
    FusionStatus s;
    const Scalar n = field.norm();
    if (!field.allFinite() || !std::isfinite(n)) {
      s.resilient = s.standard = Status::NonFinite;
      return s;
    }
    if (!(n > Scalar(0))) {
      s.resilient = s.standard = Status::InvalidArgument;
      return s;
    }
    const Vector3<Scalar> z = field / n;
    const MagnetometerParams<Scalar>& mp = p_.magnetometer;
    const Matrix3<Scalar> R = Matrix3<Scalar>::Identity() * (mp.sigma * mp.sigma);
    magChannels_.resilient.gate = magChannels_.standard.gate = mp.gate;
    s.resilient = fuseField(tUs, z, R, rse_, magChannels_.resilient, magJumps_[0], p_.resilient.aiding);
    s.standard = fuseField(tUs, z, R, std_, magChannels_.standard, magJumps_[1], p_.standard.aiding);
    return s;
  }
  /// One estimator's magnetometer update. A reading whose heading jumps as a compass's can
  /// (AidingParams::headingJumpHoldUs: a current switched on, steel under the take-off point) is
  /// fused turned back by the jump about the vertical (Debiased) until the reading as read fits
  /// better again or the hold ends. Its dip is checked first (plausibleDip).
  template <typename E>
  Status fuseField(std::int64_t tUs, const Vector3<Scalar>& z, const Matrix3<Scalar>& R, E& e,
                   MeasurementChannel<Scalar>& ch, detail::FieldJump<Scalar>& fj, const AidingParams<Scalar>& a) {
    const MagneticFieldMeasurement<typename E::State> model{p_.magnetometer.earthField};
    if constexpr (detail::HasCovariance<E>::value) {  // a reading its clock refuses: the record untouched
      const std::int64_t now = e.timeUs();
      if (!validTimeUs(tUs) || tUs <= ch.lastUs || now - tUs > ch.maxAgeUs || tUs - now > ch.maxLeadUs)
        return e.update(tUs, model, z, R, ch);
    }
    if (!plausibleDip(z, e)) {
      fj.jump.refused(tUs);
      return Status::Rejected;
    }
    if constexpr (!detail::HasCovariance<E>::value) {
      return e.update(tUs, model, z, R, ch);
    } else {
      using std::abs;
      using std::sqrt;
      const std::uint32_t epoch = ch.epoch;
      const Quaternion<Scalar> q = e.state().q;
      const Vector3<Scalar> up = q.conjugate() * Vector3<Scalar>::UnitZ();  // earth down, in the body frame
      const Vector3<Scalar> eh(p_.magnetometer.earthField.x(), p_.magnetometer.earthField.y(), Scalar(0));
      const Scalar h = eh.norm() / p_.magnetometer.earthField.norm();  // horizontal share of the field
      const auto& P = e.covariance();
      const int k = E::State::kAtt;
      const Scalar var = up.dot(P.template block<3, 3>(k, k) * up) +
                         p_.magnetometer.sigma * p_.magnetometer.sigma / (h * h + Scalar(1e-12));
      const Scalar width = sqrt(a.headingGate * var);  // the heading gate's width for this reading
      const Scalar nu = fieldHeadingInnovation(z, q);
      if (!std::isfinite(nu) || !(a.headingGate > Scalar(0)) || !(h > Scalar(0.05)))
        return e.update(tUs, model, z, R, ch);
      using std::acos;
      using std::max;
      using std::min;
      const auto angle = [](const Vector3<Scalar>& u, const Vector3<Scalar>& v) {
        return acos(max(Scalar(-1), min(Scalar(1), u.dot(v))));
      };
      const Scalar turn = wrapPi(Scalar(yawOf(q) - fj.mark));  // the estimate's own, since the last reading
      const Vector3<Scalar> m = q * z;                         // the reading in the earth frame
      const Vector3<Scalar> f = p_.magnetometer.earthField.normalized();
      detail::HeadingJump<Scalar>& hj = fj.jump;
      const bool holds = a.headingJumpHoldUs > 0;
      if (holds && hj.holding(tUs) && angle(m, f) <= angle(fj.back * m, f) && abs(nu) <= width)
        hj.end();  // the reading as read fits again
      if (holds && hj.holding(tUs) && hj.heldOut(tUs, ch.gateTimeoutUs))
        hj.end();  // neither fits for the gate's timeout: as read, past the gate
      if (!hj.holding(tUs)) fj.back = Quaternion<Scalar>::Identity();
      // the reading's sigma is wide (misalignment, calibration), so a jump shows as a step of its
      // direction in the earth frame beyond MagnetometerParams::headingJump, gated or not; judged
      // on the reading as it would be fused (turned back by a hold running), so a field that
      // jumps back and forth, or again while held, is told at each jump
      const Vector3<Scalar> md = fj.back * m;
      const Scalar nud = fieldHeadingInnovation(q.conjugate() * md, q);
      const Scalar jump = p_.magnetometer.headingJump;
      const auto aboutVertical = [](Scalar c) {
        return Quaternion<Scalar>(Eigen::AngleAxis<Scalar>(c, Vector3<Scalar>::UnitZ()));
      };
      const Scalar step = angle(md, fj.last), headingStep = wrapPi(Scalar(nud - hj.lastNu));
      if (holds && jump > Scalar(0) && hj.established(tUs, ch.gateTimeoutUs) &&
          (step > jump || abs(headingStep) > jump) &&
          detail::HeadingJump<Scalar>::unexplained(headingStep, step, jump, turn)) {
        // the jump's turn about the vertical, then a dip step beyond the readings' noise (under
        // maxDipError): turned back in that order, a later heading error is not made a tilt one
        const Quaternion<Scalar> about = aboutVertical(hj.start(tUs, a.headingJumpHoldUs, nud));
        const Vector3<Scalar> level = about * md;
        fj.back =
            (abs(level.z() - fj.last.z()) > Scalar(0.05) ? Quaternion<Scalar>::FromTwoVectors(level, fj.last) * about
                                                         : about) *
            fj.back;
      } else if (holds && hj.holding(tUs)) {
        fj.back = aboutVertical(hj.refine(nud)) * fj.back;
      }
      const bool held = hj.holding(tUs);
      const Vector3<Scalar> zf = held ? Vector3<Scalar>(q.conjugate() * (fj.back * m)) : z;  // as fused
      Innovation<Scalar, 3> inn;
      const Status s = e.update(tUs, model, zf, R, ch, &inn);
      if (ch.epoch != epoch) {  // the estimator was initialised again: a fresh record
        const std::uint32_t jumps = hj.jumps;
        hj = detail::HeadingJump<Scalar>{};
        hj.jumps = jumps;
      } else if (s == Status::Rejected || s == Status::Ok || s == Status::Ungated) {
        if (s == Status::Ok && !held) hj.end();  // within the gate as read: the disturbance is over
        if (held && s != Status::Rejected) hj.pull(wrapPi(Scalar(yawOf(e.state().q) - yawOf(q))));
        hj.fused(tUs, s == Status::Ok, held ? fieldHeadingInnovation(zf, q) : nu);
      }
      fj.mark = yawOf(e.state().q);
      fj.last = e.state().q * zf;
      return held && s == Status::Ok ? Status::Debiased : s;
    }
  }
  /// The heading innovation (rad; the true heading less the estimate's) that unit reading z
  /// implies against attitude q: the turn about the vertical from the reading's horizontal
  /// direction in the earth frame to the earth field's.
  Scalar fieldHeadingInnovation(const Vector3<Scalar>& z, const Quaternion<Scalar>& q) const {
    using std::atan2;
    const Vector3<Scalar> m = q * z;
    const Vector3<Scalar>& f = p_.magnetometer.earthField;
    return wrapPi(Scalar(atan2(f.y(), f.x()) - atan2(m.y(), m.x())));
  }
  /// Whether the unit field reading z dips below the horizontal of attitude q as the earth field
  /// does (MagnetometerParams::maxDipError), judged only when q's tilt is certain enough.
  template <typename E> bool plausibleDip(const Vector3<Scalar>& z, const E& e) const {
    if constexpr (detail::HasCovariance<E>::value)
      return plausibleDip(z, e.state().q, e.covariance(), E::State::kAtt);
    else
      return true;  // an estimator of the autopilot's: it fuses nothing here
  }
  template <typename Covariance>
  bool plausibleDip(const Vector3<Scalar>& z, const Quaternion<Scalar>& q, const Covariance& P, int att) const {
    const Scalar gate = p_.magnetometer.maxDipError;
    if (!(gate > Scalar(0)) || !q.coeffs().allFinite()) return true;
    const Scalar tiltVar = P(att, att) + P(att + 1, att + 1);
    if (!(tiltVar * Scalar(9) < gate * gate)) return true;  // the tilt too uncertain to judge by
    using std::abs;
    using std::asin;
    using std::max;
    using std::min;
    auto dip = [](Scalar c) { return asin(max(Scalar(-1), min(Scalar(1), c))); };
    const Vector3<Scalar> down = q.conjugate() * Vector3<Scalar>::UnitZ();
    return abs(dip(z.dot(down)) - dip(p_.magnetometer.earthField.normalized().z())) <= gate;
  }
  /// Any other sensor (a barometer, a range finder, optical flow, ...): one measurement z of
  /// model (mars/concepts.hpp; its predict a template over the state, so that it serves both
  /// estimators) with noise covariance R, stamped tUs, on the sensor's channels (gate, timing
  /// limits and clock per estimator). examples/custom_measurement.cpp adds a barometer. Delayed
  /// horizons hold it until they reach tUs (Deferred): channels must outlive what is held.
  template <typename Meas, int M = Meas::Dim>
  FusionStatus onMeasurement(std::int64_t tUs, const Meas& model, const typename Meas::Measurement& z,
                             const Eigen::Matrix<Scalar, M, M>& R, SensorChannels<Scalar>& channels) {
    static_assert(isMeasurementModel<Meas, typename Resilient::State>,
                  "Meas must be a measurement model of the resilient state (mars/concepts.hpp)");
    static_assert(isMeasurementModel<Meas, typename Standard::State>,
                  "Meas must be a measurement model of the standard state (mars/concepts.hpp)");
    FusionStatus s;
    s.resilient = rse_.update(tUs, model, z, R, channels.resilient);
    s.standard = std_.update(tUs, model, z, R, channels.standard);
    return s;
  }

  /// Control tick: the policy decides; returns the estimate for the controller.
  MarsOutput<Scalar> step(std::int64_t tUs) {
    countImuSilence(tUs);
    const Estimate<Scalar> resilient = rse_.estimate();
    const bool alarm = detector_.alarm();
    const PolicyOutput po = policy_.update(tUs, alarm, resilient);
    // Hand-over back: while the alarm is clear in a resilient mode, the standard estimator is
    // restarted from the resilient estimate (it integrated corrupted IMU data), so it has
    // converged on clean data by the time the policy returns to Nominal.
    MarsOutput<Scalar> out;
    if (po.events.has(RecoveryEvent::AlarmCleared) && po.mode != RecoveryMode::Nominal) {
      out.handBack = true;
      out.handBackStatus = std_.initialize(resilient.timeUs, imuStateFrom(resilient), std_.covarianceFrom(p_.handOver));
    }
    out.policy = po;
    out.alarm = alarm;
    out.pointAnomaly = detector_.lastPointAnomaly();
    out.detectionRate = detector_.rate();
    out.score = lastScore_;
    // health: never hand over a diverged estimate without saying so
    out.health.resilient = rse_.health();
    // a Diverged resilient estimate says nothing about the IMU (measured on real 5-inch flights: the
    // false alarms came with it): detection pauses and restarts rearmDelayS after it recovers
    if (out.health.resilient == Health::Diverged) rearm(tUs);
    // unaided (a GPS outage): the residual's band widens with the unaided time, held until
    // armDelayS after the fixes return; or (no growth set) the residual pauses as long
    if (unaided(tUs) && tUs <= kMaxTimeUs - durationUs(p_.armDelayS)) {
      if (widens()) {
        // in steps of 1/16 s: the normaliser is formed again at each step, not at every tick
        const Scalar u = Scalar(double(tUs - rse_.lastFixUs() - rse_.horizonLagUs()) * 1e-6) - p_.maxUnaidedS;
        using std::ceil;
        const Scalar q = ceil(u * Scalar(16)) / Scalar(16);
        // capped at 100 s (a band of 1000 rad/s): beyond it nothing is learned, and it stays finite
        if (q > widenS_) widenS_ = q < Scalar(100) ? q : Scalar(100);
        widenUntilUs_ = tUs + durationUs(p_.armDelayS);
      } else {
        residualResumeUs_ = tUs + durationUs(p_.armDelayS);
      }
    } else if (widenS_ > Scalar(0) && tUs >= widenUntilUs_) {
      widenS_ = Scalar(0);
    }
    out.health.detecting = detecting(tUs);
    out.health.standard = std_.health();
    const bool onResilient = po.source == EstimateSource::Resilient;
    const Health chosen = onResilient ? out.health.resilient : out.health.standard;
    const Health other = onResilient ? out.health.standard : out.health.resilient;
    const bool useResilient = chosen == Health::Diverged && other == Health::Ok ? !onResilient : onResilient;
    out.health.switchedEstimate = useResilient != onResilient;
    out.health.failsafe = chosen == Health::Diverged && other != Health::Ok;
    out.estimate = useResilient ? resilient : std_.estimate();
    out.health.tachometerFaults = tach_.faultMask();
    if (tachometersSilent(tUs) && tach_.fresh(tUs)) out.health.tachometerFaults = ~std::uint32_t(0) >> (32 - N);
    out.health.tachometers = out.health.tachometerFaults ? Health::Degraded : Health::Ok;
    out.health.horizonShortfalls =
        detail::HorizonMisses<Resilient>::of(rse_) + detail::HorizonMisses<Standard>::of(std_);
    out.health.compassDisturbed =
        vote_.held() || detail::HeadingHeld<Resilient>::of(rse_) || detail::HeadingHeld<Standard>::of(std_);
    for (const detail::FieldJump<Scalar>& f : magJumps_)
      out.health.compassDisturbed |= f.jump.holdUntilUs >= 0 && tUs < f.jump.holdUntilUs;
    out.health.fixNoiseScale =
        std::max(detail::FixNoiseScale<Resilient>::of(rse_), detail::FixNoiseScale<Standard>::of(std_));
    return out;
  }

  /// The heading vote (MarsParams::headingVote).
  const HeadingVote<Scalar>& headingVote() const { return vote_; }

  /// No tachometer sample for tachometerTimeoutS (since initialize() or the last sample).
  bool tachometersSilent(std::int64_t tUs) const {
    if (!rse_.initialized() || !validTimeUs(tUs)) return false;
    const std::int64_t since = lastTachUs_ >= 0 ? lastTachUs_ : initUs_;
    return tUs > since && tUs - since > durationUs(p_.tachometerTimeoutS);
  }
  const TachometerMonitor<Scalar, N>& tachometers() const { return tach_; }

  const Resilient& resilient() const { return rse_; }
  const Standard& standard() const { return std_; }
  /// Non-const access, e.g. ExternalEstimator::set() with the autopilot's estimate every tick.
  Standard& standard() { return std_; }
  const WindowedDetector<Point, Scalar, L>& detector() const { return detector_; }
  const Policy& policy() const { return policy_; }
  /// Innovation of the standard estimator's last position/velocity update (baseline detectors;
  /// stays zero with ExternalEstimator).
  const Innovation<Scalar, 6>& standardInnovation() const { return stdInnovation_; }
  /// h_r and the normaliser of the residual now.
  const Residual& residual() const { return residual_; }

 private:
  static Point defaultPoint(const Params& p) {
    if constexpr (std::is_constructible_v<Point, const typename Cusum<Scalar>::Params&>)
      return Point(p.cusum);
    else
      return Point{};
  }
  /// Detection restarts no earlier than rearmDelayS after tUs.
  /// A re-acquisition of the resilient attitude (now, or by a fix the delayed horizon reached)
  /// restarts detection rearmDelayS later, as initialize() does.
  void noteReacquisition(std::int64_t tUs) {
    if (rse_.reacquisitions() == seenReacquisitions_) return;
    seenReacquisitions_ = rse_.reacquisitions();
    rearm(tUs);
  }
  void rearm(std::int64_t tUs) {
    if (!validTimeUs(tUs) || tUs > kMaxTimeUs - durationUs(p_.rearmDelayS)) return;
    const std::int64_t at = tUs + durationUs(p_.rearmDelayS);
    armAtUs_ = at > armAtUs_ ? at : armAtUs_;
  }
  /// The Euler yaw rate at attitude q is c q_b + d r_b (body pitch and yaw rates): c = sin(roll) /
  /// cos(pitch), d = cos(roll) / cos(pitch), from the rotation's third row without trigonometry;
  /// level: tilt under 45 deg.
  static void yawRateFactors(const Quaternion<Scalar>& q, Scalar& c, Scalar& d, bool& level) {
    const Scalar r21 = Scalar(2) * (q.y() * q.z() + q.w() * q.x());              // sin(roll) cos(pitch)
    const Scalar r22 = Scalar(1) - Scalar(2) * (q.x() * q.x() + q.y() * q.y());  // cos(roll) cos(pitch)
    Scalar c2 = r21 * r21 + r22 * r22;                                           // cos(pitch)^2
    if (c2 < Scalar(0.01)) c2 = Scalar(0.01);
    c = r21 / c2;
    d = r22 / c2;
    level = r22 > Scalar(0.7071);
  }
  void voteGyro(std::int64_t tUs, const Vector3<Scalar>& gyro) {
    if (!p_.headingVote.enabled || !std_.initialized() || !gyro.allFinite()) return;
    if (voteImuUs_ >= 0 && tUs > voteImuUs_) {
      Scalar c, d;
      bool level;
      yawRateFactors(std_.estimate().q, c, d, level);
      vote_.gyro(Scalar(tUs - voteImuUs_) * Scalar(1e-6), c * gyro.y() + d * gyro.z());
    }
    if (tUs > voteImuUs_) voteImuUs_ = tUs;
  }
  /// The rotor model's yaw acceleration, I^-1 (tau + d - Omega x I Omega), from the input of the
  /// last resilient prediction, d its torque disturbance as of kTorqueLagUs ago (a drifting
  /// compass moves it within a second).
  void voteModel(std::int64_t tUs) {
    if (!p_.headingVote.enabled || !rse_.hasInput()) return;
    if (tUs >= torqueLagAtUs_) {  // the disturbance's record, one entry per kTorqueLagUs / kTorqueLag
      torqueLag_[torqueLagHead_] = rse_.torqueDisturbance();
      torqueLagHead_ = (torqueLagHead_ + 1) % kTorqueLag;
      torqueLagFill_ += torqueLagFill_ < kTorqueLag;
      torqueLagAtUs_ = tUs + kTorqueLagUs / kTorqueLag;
    }
    if (voteTachUs_ >= 0 && tUs > voteTachUs_) {
      const Matrix3<Scalar>& I = p_.resilient.airframe.inertia;
      const auto& x = rse_.state();
      const Scalar wz = yawInertiaInv_.dot(rse_.lastInput().u.torque + laggedTorque() - x.Omega.cross(I * x.Omega));
      Scalar c, d;
      bool level;
      yawRateFactors(x.q, c, d, level);
      vote_.model(Scalar(tUs - voteTachUs_) * Scalar(1e-6), wz, c * x.Omega.y(), d);
    }
    if (tUs > voteTachUs_) voteTachUs_ = tUs;
  }
  /// The heading vote on one compass heading; true: held out. At the verdict the resilient
  /// estimate is turned back to the gyroscope track's heading and yaw rate and to the recorded
  /// torque disturbance.
  bool voteHeading(std::int64_t tUs, Scalar psi) {
    if (!p_.headingVote.enabled || !rse_.initialized() || !std_.initialized() || !validTimeUs(tUs)) return false;
    Scalar c, d;
    bool level, stdLevel;
    yawRateFactors(rse_.state().q, c, d, level);
    const Scalar rate = c * rse_.state().Omega.y() + d * rse_.state().Omega.z();
    yawRateFactors(std_.estimate().q, c, d, stdLevel);
    const bool was = vote_.held();
    const bool trusted = !detector_.alarm() && policy_.mode() == RecoveryMode::Nominal;
    const bool held = vote_.compass(tUs, psi, rse_.state().Omega.z(), level && stdLevel, trusted);
    if (held && !was) {  // the gyroscope agrees with the model: its track and rate, the record's disturbance
      const Vector3<Scalar> d = laggedTorque();
      rse_.turnHeading(wrapPi(Scalar(vote_.gyroHeading() - yawOf(rse_.state().q))), vote_.gyroYawRate() - rate, &d);
    }
    return held;
  }
  /// The resilient torque disturbance about kTorqueLagUs ago (the oldest record).
  Vector3<Scalar> laggedTorque() const {
    if (torqueLagFill_ == 0) return rse_.torqueDisturbance();
    return torqueLag_[torqueLagFill_ < kTorqueLag ? 0 : torqueLagHead_];
  }
  /// Point anomalies for IMU silence (see MarsParams::imuPeriodS), counted once per period: it
  /// needs no residual, so it counts while the resilient estimate is unaided too.
  void countImuSilence(std::int64_t tUs) {
    if (lastImuUs_ < 0 || !armed(tUs) || rse_.attitudeLost() || !validTimeUs(tUs) || tUs <= lastImuUs_) return;
    const std::int64_t periodUs = durationUs(p_.imuPeriodS);
    if (periodUs <= 0) return;
    const std::int64_t missed = (tUs - lastImuUs_) / periodUs - std::int64_t(p_.imuSilencePeriods);
    // at most one window's worth per tick: the window cannot hold more
    for (int k = 0; silenceCounted_ < missed && k < L; ++k, ++silenceCounted_) feed(nullptr);
  }
  /// The point detector's statistic of r (Point::kInput); nullptr: a NaN (an anomaly).
  void feed(const ImuResidual<Scalar>* r) {
    constexpr Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
    if constexpr (Point::kInput == DetectorInput::ChiSquare)
      detector_.update(r ? r->chiSquare : nan, r ? r->dof : 6);
    else
      detector_.update(r ? r->score : nan);
  }
  static ImuNavState<Scalar> imuStateFrom(const Estimate<Scalar>& e) {
    ImuNavState<Scalar> s;
    s.p = e.p;
    s.v = e.v;
    s.q = e.q;
    return s;
  }

  Params p_;
  Resilient rse_;
  Standard std_;
  Residual residual_;
  WindowedDetector<Point, Scalar, L> detector_;
  Policy policy_;
  TachometerMonitor<Scalar, N> tach_{};
  Innovation<Scalar, 6> stdInnovation_{};
  SensorChannels<Scalar> magChannels_{};     ///< onMagneticField's gates and clocks
  detail::FieldJump<Scalar> magJumps_[2]{};  ///< its jumps, resilient and standard
  HeadingVote<Scalar> vote_;
  std::int64_t voteImuUs_{-1}, voteTachUs_{-1};  ///< the vote's last gyroscope and model samples
  Vector3<Scalar> yawInertiaInv_;                ///< row z of the airframe's inverse inertia
  static constexpr int kTorqueLag = 16;
  static constexpr std::int64_t kTorqueLagUs = 3200000;
  Vector3<Scalar> torqueLag_[kTorqueLag]{};  ///< the resilient torque disturbance, every 0.2 s
  int torqueLagHead_{0}, torqueLagFill_{0};
  std::int64_t torqueLagAtUs_{0};
  std::uint32_t preparedRevision_{0};            ///< rse_.revision() the residual was prepared for
  std::uint32_t preparedCovarianceRevision_{0};  ///< rse_.covarianceRevision() of its normaliser
  Scalar lastScore_{0};
  std::int64_t armAtUs_{0};
  std::int64_t lastImuUs_{-1};
  std::int64_t silenceCounted_{0};  ///< silent IMU periods already fed to the detector
  std::int64_t lastTachUs_{-1};     ///< last accepted tachometer sample (-1: none since initialize)
  std::int64_t initUs_{0};
  std::int64_t residualResumeUs_{0};     ///< unaided: the residual detector resumes no earlier
  Scalar widenS_{0};                     ///< unaided seconds the residual's floors are widened for
  Scalar preparedWidenS_{0};             ///< widenS_ of the prepared normaliser
  std::int64_t widenUntilUs_{0};         ///< the widening is held until then
  bool wasDetecting_{false};             ///< detecting() at the last IMU sample
  std::uint32_t seenReacquisitions_{0};  ///< rse_.reacquisitions() when last seen
};

/// MARS with the usual parts (MarsConfig): Point detector, window length L, Standard estimator.
template <typename Scalar, int N, typename Point = Cusum<Scalar>, int L = 250,
          typename Standard = StandardEstimator<Scalar>>
using Mars = MarsPipeline<Scalar, N, MarsConfig<Scalar, N, Point, L, Standard>>;

template <int N = 4> using Marsd = Mars<double, N>;
template <int N = 4> using Marsf = Mars<float, N>;

}  // namespace mars
