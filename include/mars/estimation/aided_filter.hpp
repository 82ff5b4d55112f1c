#pragma once
/// @file
/// What both estimators share: an EKF with a clock (prediction steps, gaps, out-of-order,
/// stale and future measurements), measurement noise and gates, the position/velocity and
/// compass updates, and a health verdict. Every call returns a Status; one that is not
/// accepted() leaves state, covariance and clock as they were.

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

#include "mars/core/cholesky.hpp"
#include "mars/core/compiler.hpp"
#include "mars/core/math.hpp"
#include "mars/core/status.hpp"
#include "mars/core/time.hpp"
#include "mars/estimation/ekf.hpp"
#include "mars/estimation/measurements.hpp"

namespace mars {

namespace detail {
/// The state carries a body rate (Omega): the resilient estimators' do, the standard one's not.
template <typename S, typename = void> struct HasBodyRate : std::false_type {};
template <typename S> struct HasBodyRate<S, std::void_t<decltype(std::declval<S&>().Omega)>> : std::true_type {};
template <typename S, typename = void> struct HasTorqueDisturbance : std::false_type {};
template <typename S>
struct HasTorqueDisturbance<S, std::void_t<decltype(std::declval<S&>().torque)>> : std::true_type {};
/// The state's variance ceilings (State::kMaxSigma, one standard deviation per 3-block) squared,
/// per tangent index; 1e6 for every block of a state that declares none (enough to keep a float
/// covariance finite).
template <typename State, typename = void> struct MaxSigmaOf {
  static constexpr double block(int) { return 1e6; }
};
template <typename State> struct MaxSigmaOf<State, std::void_t<decltype(State::kMaxSigma)>> {
  static constexpr double block(int b) { return State::kMaxSigma[b]; }
};
template <typename State> struct MaxVarianceOf {
  using Scalar = typename State::Scalar;
  static constexpr std::array<Scalar, State::DoF> make() {
    std::array<Scalar, State::DoF> a{};
    for (int i = 0; i < State::DoF; ++i) {
      const double s = MaxSigmaOf<State>::block(i / 3);
      a[std::size_t(i)] = Scalar(s * s);
    }
    return a;
  }
  static constexpr std::array<Scalar, State::DoF> value = make();
};
}  // namespace detail

/// Measurement noise, gates and timing limits shared by both estimators.
template <typename Scalar> struct AidingParams {
  Scalar positionSigma{Scalar(0.05)};  ///< m, per axis
  Scalar velocitySigma{Scalar(0.05)};  ///< m/s, per axis
  Scalar headingSigma{Scalar(0.02)};   ///< rad
  /// chi-square gate on the 6-dof position/velocity NIS (38.26: false rejection 1e-6), 0 = off
  Scalar positionVelocityGate{Scalar(38.26)};
  Scalar headingGate{Scalar(23.93)};  ///< gate on the 1-dof heading NIS (false rejection 1e-6), 0 = off
  /// The compass noise the heading gate judges a heading by (rad; 0 = headingSigma): a compass
  /// fused loosely (headingSigma wide, so that the fixes can correct a slowly drifting heading)
  /// is gated, and its jumps told (headingJumpHoldUs), as the sensor it is.
  Scalar headingGateSigma{Scalar(0)};
  /// A position/velocity fix whose update would turn the attitude by more than this (rad) is
  /// refused (Status::Nonlinear): the linearisation does not reach that far. It counts as gated
  /// for the gate's timeout, after which the fix is fused regardless (Ungated). 0 = off.
  Scalar maxAttitudeStep{Scalar(0)};
  /// a sensor rejected by its gate for this long opens its gate: fixes are fused past it
  /// (Status::Ungated) until one passes again; a filter that drifted away is pulled back,
  /// never locked out, and a single outlier is still rejected
  std::int64_t gateTimeoutUs{1000000};
  /// A compass that jumps (steel, a current; Status::Debiased): the heading is rejected by its
  /// gate right after one within it (in a run within the gate of at least 2 gateTimeoutUs), its
  /// innovation stepped by more than the gate's width, and the estimate's own turn since does not
  /// explain the step (an estimate that turns by t while the compass stays steps the innovation
  /// by -t). An estimate that drifts or started off leaves (or never enters) the gate gradually,
  /// and one that turns fast (a large fix update, a spinning unaided RSE) explains the step
  /// itself: those open the gate after gateTimeoutUs as before (Ungated). For this long after a
  /// jump the compass is fused with the jump taken off (Debiased, counted by headingJumps(),
  /// MarsHealth::compassDisturbed; the jump is the mean over its first 10 headings), and
  /// Rejected when neither fits; once the heading as read fits better the hold ends (Ok), and
  /// it ends when neither fits for gateTimeoutUs. The run goes on through a hold, so a compass
  /// that jumps back and forth, or again while held, is told at each jump. After the hold the
  /// heading as read is fused past the gate (Ungated): no estimate is held off its compass for
  /// good. Measured without it (x500, 3 m/s of wind, 12 seeds): a compass 90 deg off for 10 s
  /// crashed every flight in hover and in way-point flight. 0: off.
  std::int64_t headingJumpHoldUs{30000000};
  Scalar maxDt{Scalar(0.1)};  ///< s, largest prediction step
  /// a confirmed gap up to this long is bridged by sub-steps of at most maxDt with the held input
  /// (Status::Bridged); a longer one re-anchors the clock with the state held and the position
  /// and velocity variances grown (Reanchored): a held input extrapolated for longer diverges
  /// (measured: 76 deg of RSE tilt 10 s after a bridged 5 s tachometer gap, 0.1 deg re-anchored)
  Scalar maxBridgeS{Scalar(2.0)};
  Scalar gapVelocity{Scalar(1)};              ///< m/s: a re-anchor adds (gapVelocity x gap)^2 to each position variance
  Scalar gapAcceleration{Scalar(1)};          ///< m/s^2: and (gapAcceleration x gap)^2 to each velocity variance
  std::int64_t maxMeasurementAgeUs{250000};   ///< older measurements are Stale
  std::int64_t maxMeasurementLeadUs{250000};  ///< measurements further ahead are BadTimestamp
  /// health: the position/velocity NIS per degree of freedom, averaged over fixes (weight
  /// nisAverageWeight; each fix's capped at 2 divergedNis), above degradedNis is Degraded, above
  /// divergedNis Diverged. Capped at 1e6 before, one gross fix kept the average above 25 for
  /// 40 fixes (0.8 s at 50 Hz), and a Diverged resilient estimate pauses the detector.
  Scalar nisAverageWeight{Scalar(0.2)};
  Scalar degradedNis{Scalar(4)};
  Scalar divergedNis{Scalar(25)};
  Scalar maxSpeed{Scalar(100)};  ///< m/s: a faster velocity estimate is Diverged
  /// A fix whose position step from the previous fix departs from the two fixes' own
  /// velocities, |p - p0 - (v + v0) dt / 2| > fixJumpM + 6 sqrt(2 positionSigma^2 +
  /// (velocitySigma dt)^2 / 2) (m; fixes up to 1 s apart), is a jump of the aiding source (a
  /// motion-capture or GPS re-anchoring, an upstream estimator's reset), not evidence against
  /// the estimate: it is held and Rejected (its innovation reported, gated) with the filter and
  /// its health untouched. If the next fix continues it, position and velocity are reset to that
  /// fix with the rest kept (Reanchored, counted by fixJumps()); if the next continues the fixes
  /// before it, the held one was an outlier. Only a departure from an established track (3 fixes
  /// in a row that continued each other) is held: fixes noisier than their sigma are the gate's. Measured on two real 5-inch flights: the logged
  /// position stepped 1.0 and 2.1 m in one sample; the gated fixes drove the resilient
  /// estimate's health to Diverged and the detector paused 2.2-2.7 s. 0: off.
  Scalar fixJumpM{Scalar(0.3)};
  /// The fixes' own noise is learned, and positionSigma and velocitySigma widened to it (a GNSS
  /// noisier than configured, or one whose accuracy degrades in flight), from the fixes alone,
  /// independent of the estimate: each pair of consecutive fixes up to 1 s apart gives
  /// e = p - p0 - (v + v0) dt / 2, of mean square 3 (2 sigma_p^2 + (sigma_v dt)^2 / 2) for white
  /// noise, and each three the velocities' second difference d = (v - v0) / dt - (v0 - v-) / dt-,
  /// of mean square 3 sigma_v^2 (1/dt^2 + (1/dt + 1/dt-)^2 + 1/dt-^2) (plus the jerk's: a
  /// manoeuvre between sparse fixes widens it, the conservative side). The exponentially weighted
  /// mean of each over that value with the configured sigmas (weight fixNoiseWeight, at least
  /// 1/(n + 2) over the first n; each sample's ratio capped at 25 times the mean; a jump held or
  /// re-anchored by fixJumpM not counted), less 1 (3-4 times its spread for noise as configured), is the
  /// square of the scale applied to the sigma, clamped to [1, maxFixNoiseScale]: never tighter than
  /// configured. fixNoiseScale() and
  /// fixVelocityNoiseScale() report them (MarsHealth::fixNoiseScale). Measured without it (x500,
  /// 3 m/s of wind, sigmas 0.05 m and 0.05 m/s): fixes at 5 Hz with 0.7 m of noise turned the
  /// resilient estimate 68 deg within 1 s and kept it Diverged, the detector paused, and an AR-DoS
  /// went unalarmed and crashed 9 of 9 flights; at 10 Hz with 0.3 m/s of velocity noise 7 of 9
  /// clean flights crashed. 1 = off.
  Scalar maxFixNoiseScale{Scalar(20)};
  Scalar fixNoiseWeight{Scalar(0.1)};  ///< the learned fix noise's averaging weight per pair of fixes
  /// The position source's latency (s): its fixes are stamped when measured and arrive this much
  /// later (PX4's EKF2_GPS_DELAY, 110 ms by default; motion capture 5-20 ms). An estimator with a
  /// delay line (the Delay template argument) runs its filter at a horizon this far behind the
  /// newest input sample and fuses fixes and headings when the horizon reaches their stamps
  /// (Status::Deferred until then); an output predictor carries the estimate from the horizon to
  /// now (the inputs alone, corrected at each step by what the horizon learned, as PX4's EKF2
  /// does). Other measurements (update()) are fused at the horizon when they arrive. The horizon
  /// lags at most Delay input samples. 0, or no delay line: fixes are fused when they arrive, as
  /// if of the state's time (measured, x500: over 20 ms late false-alarms in dynamic flight, 100
  /// ms late crashes the recovery after an alarm). Set it in both estimators' aiding
  /// (MarsParams::resilient and MarsParams::standard).
  Scalar fixDelayS{Scalar(0)};
};

namespace detail {
/// A learned noise scale (AidingParams::maxFixNoiseScale): the exponentially weighted mean of
/// squared departures over their expectation with the configured sigma; the root of the mean
/// less 1, clamped to [1, maxFixNoiseScale].
template <typename Scalar> struct LearnedNoise {
  Scalar mean{1};
  int count{0};
  Scalar scale{1};
  void add(Scalar squared, Scalar expected, const AidingParams<Scalar>& a) {
    using std::max;
    using std::min;
    using std::sqrt;
    if (!(expected > Scalar(0))) return;
    const Scalar ratio = min(squared / expected, Scalar(25) * max(mean, Scalar(1)));
    if (!std::isfinite(ratio)) return;
    if (count < 1000) ++count;
    mean += max(a.fixNoiseWeight, Scalar(1) / Scalar(count + 2)) * (ratio - mean);
    // widened only by what the mean shows beyond its own spread about 1 (sd 0.2-0.3 for noise as
    // configured), so that a source as noisy as its sigmas keeps them
    scale = sqrt(min(max(mean - Scalar(1), Scalar(1)), a.maxFixNoiseScale * a.maxFixNoiseScale));
  }
};
}  // namespace detail

/// Initial standard deviations for (re-)initialisation.
template <typename Scalar> struct InitSigmas {
  Scalar position{Scalar(0.1)};  ///< m
  Scalar velocity{Scalar(0.1)};  ///< m/s
  Scalar attitude{Scalar(0.1)};  ///< rad, roll/pitch/yaw (tangent)
  Scalar rate{Scalar(0.1)};      ///< rad/s
};

/// How far an estimator can be trusted, from its own evidence.
enum class Health : unsigned char {
  Ok,        ///< consistent with its measurements
  Degraded,  ///< inconsistent (NIS above its band), gated out, or without a fix for a gate timeout
  Diverged   ///< grossly inconsistent or physically impossible: do not fly on it
};

constexpr const char* toString(Health h) {
  return h == Health::Ok ? "ok" : h == Health::Degraded ? "degraded" : "diverged";
}

/// One user-added sensor on one estimator: its gate, timing limits and clock, owned by the
/// caller (one per sensor and estimator; no registry, no heap). Fed to the estimators'
/// update(tUs, model, z, R, channel) and to Mars::onMeasurement. The clock fields are written by
/// the estimator; a channel used with a re-initialised estimator starts its clock afresh.
template <typename Scalar> struct MeasurementChannel {
  Scalar gate{Scalar(0)};                ///< chi-square gate on the NIS (e.g. 10.83 for 1 dof: 1e-3), 0 = off
  std::int64_t gateTimeoutUs{1000000};   ///< gated out this long: the gate opens (Ungated), see AidingParams
  std::int64_t maxAgeUs{250000};         ///< older than the state by more: Stale
  std::int64_t maxLeadUs{250000};        ///< ahead of the state by more: BadTimestamp
  Scalar nisAverageWeight{Scalar(0.2)};  ///< weight of averageNis
  // ---- written by the estimator
  std::int64_t lastUs{-1};  ///< last accepted (fused or gated) stamp; later ones must be newer
  std::int64_t fusedUs{0};  ///< last fused stamp (the gate timeout counts from it)
  Scalar averageNis{0};     ///< NIS per degree of freedom, averaged over this sensor's samples
  std::uint32_t epoch{0};   ///< the estimator initialisation this clock belongs to
  bool gateOpen{false};
};

/// Largest deviation of |q| from 1 that initialisation accepts.
template <typename Scalar> constexpr Scalar kQuaternionNormTolerance = Scalar(1e-3);

namespace detail {
/// Time bookkeeping of an estimator: state time, last accepted time per aiding sensor, a
/// pending time jump and the last fused (not gated) fix per sensor. Stamps are validTimeUs.
struct EstimatorClock {
  std::int64_t stateUs{0};
  std::int64_t pendingUs{-1};  ///< a jump beyond maxDt waiting for the next sample to confirm it
  std::int64_t lastPosVelUs{-1};
  std::int64_t lastHeadingUs{-1};
  std::int64_t fusedPosVelUs{0};
  std::int64_t fusedHeadingUs{0};

  /// Whether a measurement stamped tUs (last accepted: last) may be fused now.
  template <typename Scalar> Status admit(std::int64_t tUs, std::int64_t last, const AidingParams<Scalar>& a) const {
    return admit(tUs, last, a.maxMeasurementLeadUs, a.maxMeasurementAgeUs);
  }
  Status admit(std::int64_t tUs, std::int64_t last, std::int64_t maxLeadUs, std::int64_t maxAgeUs) const {
    if (!validTimeUs(tUs)) return Status::BadTimestamp;
    if (tUs <= last) return Status::OutOfOrder;
    if (tUs - stateUs > maxLeadUs) return Status::BadTimestamp;
    if (stateUs - tUs > maxAgeUs) return Status::Stale;
    return Status::Ok;
  }
};

/// The compass's jumps out of its gate (AidingParams::headingJumpHoldUs). Innovations are of
/// the heading as fused: as read, or with the offset held taken off; the run within the gate goes
/// on through a hold, so a compass that jumps back and forth, or jumps again while held, is told
/// at each jump.
template <typename Scalar> struct HeadingJump {
  std::int64_t lastUs{-1};       ///< the previous heading (-1: none since initialisation)
  std::int64_t runSinceUs{-1};   ///< first of the run of headings fused within the gate up to it (-1: none)
  std::int64_t outSinceUs{-1};   ///< first of the run of headings rejected by the gate up to it (-1: none)
  std::int64_t quietUs{-1};      ///< the first reading since lastUs refused before the gate (-1: none)
  Scalar lastNu{0};              ///< the previous heading's innovation (less the offset held)
  Scalar meanNu{0};              ///< the run's average innovation (weight kMeanWeight)
  std::int64_t holdUntilUs{-1};  ///< held as jumped until then (-1: no hold)
  Scalar offset{0};              ///< what the compass jumped by (the jumps since the hold began)
  std::uint32_t jumps{0};
  // the offset of the latest jump, refined over its first kOffsetSamples headings
  Scalar offsetBefore{0};  ///< the offset held before the jump (0: none)
  Scalar baseNu{0};        ///< meanNu before the jump
  Scalar pulled{0};        ///< the estimate's turn by the headings fused since the jump
  Scalar first{0}, sum{0};
  int samples{kOffsetSamples};
  static constexpr int kOffsetSamples = 10;
  static constexpr Scalar kMeanWeight = Scalar(0.125);
  bool holding(std::int64_t tUs) const { return holdUntilUs >= 0 && tUs < holdUntilUs; }
  /// Whether the headings held have been rejected by the gate for timeoutUs up to tUs: neither
  /// the heading as read nor the one with the offset taken off fits, so the hold ends.
  bool heldOut(std::int64_t tUs, std::int64_t timeoutUs) const {
    return outSinceUs >= 0 && tUs - outSinceUs > timeoutUs;
  }
  /// A heading at tUs with innovation nu, fused within the gate (inGate) or not.
  void fused(std::int64_t tUs, bool inGate, Scalar nu) {
    if (!inGate) runSinceUs = -1;
    if (inGate) outSinceUs = -1;
    if (!inGate && outSinceUs < 0) outSinceUs = tUs;
    quietUs = -1;
    if (inGate && runSinceUs < 0) {
      runSinceUs = tUs;
      meanNu = nu;
    } else if (inGate) {
      meanNu += kMeanWeight * wrapPi(Scalar(nu - meanNu));
    }
    lastUs = tUs;
    lastNu = nu;
  }
  /// One sample of the latest jump while it is refined: innovation nuHeld of a heading with the
  /// offset held taken off, against the estimate before the heading is fused. The jump is the mean
  /// of its samples (each the innovation against the offset before the jump, plus what the fused
  /// headings turned the estimate since) less the run's mean innovation before it: a single
  /// reading's noise (a magnetometer's: 2.5 deg of heading) is not held for the whole hold.
  /// Returns the change of the offset.
  Scalar refine(Scalar nuHeld) {
    if (samples >= kOffsetSamples) return Scalar(0);
    const Scalar sample = wrapPi(Scalar(nuHeld + wrapPi(Scalar(offset - offsetBefore)) + pulled));
    if (samples == 0) first = sample;
    sum += wrapPi(Scalar(sample - first));
    ++samples;
    const Scalar next = wrapPi(Scalar(offsetBefore + first + sum / Scalar(samples) - baseNu));
    const Scalar change = wrapPi(Scalar(next - offset));
    offset = next;
    return change;
  }
  /// The estimate turned by yawTurn by a heading fused in the hold.
  void pull(Scalar yawTurn) {
    if (samples < kOffsetSamples) pulled += yawTurn;
  }
  /// Whether innovation nu at tUs is a jump: the heading before it (within timeoutUs) in a run
  /// within the gate of at least 2 timeoutUs, no hold run out and awaiting the gate, and the
  /// innovation stepped by more than minStep (the gate's width), a step that what the estimate
  /// turned since that heading (turn, signed) does not explain: the compass moved, not the estimate.
  bool jumped(std::int64_t tUs, std::int64_t timeoutUs, Scalar nu, Scalar minStep, Scalar turn) const {
    using std::abs;
    const Scalar step = wrapPi(Scalar(nu - lastNu));
    return established(tUs, timeoutUs) && abs(step) > minStep && unexplained(step, abs(step), minStep, turn);
  }
  /// Whether an innovation step (size: its size, or for a 3-axis field the step of its direction)
  /// is not the estimate's own turn: an estimate that turns by turn while the sensor stays steps
  /// the innovation by -turn. Larger than twice the turn, or beyond minStep from -turn (the
  /// vehicle turned as the sensor jumped).
  static bool unexplained(Scalar step, Scalar size, Scalar minStep, Scalar turn) {
    using std::abs;
    return size > Scalar(2) * abs(turn) || abs(wrapPi(Scalar(step + turn))) > minStep;
  }
  /// The run judged by: readings refused before the gate (a magnetometer's implausible dip: the
  /// disturbance began there) extend the window from the previous heading, up to kQuietUs.
  bool established(std::int64_t tUs, std::int64_t timeoutUs) const {
    const std::int64_t upTo = quietUs >= 0 && tUs - quietUs <= kQuietUs ? quietUs : tUs;
    return (holdUntilUs < 0 || tUs < holdUntilUs) && lastUs >= 0 && upTo - lastUs <= timeoutUs && runSinceUs >= 0 &&
           lastUs - runSinceUs >= 2 * timeoutUs;
  }
  /// A reading at tUs refused before the gate.
  void refused(std::int64_t tUs) {
    if (quietUs < 0) quietUs = tUs;
  }
  static constexpr std::int64_t kQuietUs = 10000000;
  /// A hold from tUs for holdUs of a sensor that jumped: nu, the innovation of the heading that
  /// jumped (with the offset of a hold running taken off), is the jump's first sample. Returns the
  /// change of the offset.
  Scalar start(std::int64_t tUs, std::int64_t holdUs, Scalar nu) {
    offsetBefore = holding(tUs) ? offset : Scalar(0);
    offset = offsetBefore;
    baseNu = meanNu;
    pulled = sum = Scalar(0);
    samples = 0;
    outSinceUs = -1;
    const Scalar change = refine(nu);
    holdUntilUs = tUs + holdUs;
    lastUs = tUs;
    lastNu = meanNu = wrapPi(Scalar(nu - change));
    ++jumps;
    return change;
  }
  /// The disturbance is over: fused as read from now on.
  void end() {
    holdUntilUs = -1;
    offset = Scalar(0);
    samples = kOffsetSamples;
  }
};

template <typename State, int N>
Eigen::Matrix<typename State::Scalar, N, N> diagonalCovariance(const Eigen::Matrix<typename State::Scalar, N, 1>& sig) {
  return sig.cwiseProduct(sig).asDiagonal();
}
}  // namespace detail

/// An EKF over State (with members p, v, q) plus its clock, the shared aiding updates and a
/// health verdict.
template <typename State, bool Compact = kCompactDefault> class AidedFilter {
 public:
  using Scalar = typename State::Scalar;
  using Filter = Ekf<State, Compact>;
  using Covariance = typename Filter::Covariance;

  /// Rejects a time stamp out of range and a quaternion whose norm is not 1 (InvalidArgument).
  Status initialize(std::int64_t tUs, const State& x0, const Covariance& P0) {
    if (!validTimeUs(tUs)) return Status::BadTimestamp;
    using std::abs;
    if (!(abs(x0.q.norm() - Scalar(1)) <= kQuaternionNormTolerance<Scalar>)) return Status::InvalidArgument;
    State x = x0;
    x.q.normalize();
    const Status s = ekf_.reset(x, P0);
    if (s != Status::Ok) return s;
    clock_ = detail::EstimatorClock{};
    clock_.stateUs = clock_.fusedPosVelUs = clock_.fusedHeadingUs = tUs;
    ++epoch_;
    nisAverage_ = Scalar(0);
    rejectedInRow_ = 0;
    posVelGateOpen_ = headingGateOpen_ = false;
    const std::uint32_t jumps = headingJump_.jumps;
    headingJump_ = detail::HeadingJump<Scalar>{};
    headingJump_.jumps = jumps;
    headingMark_ = yawOf(x.q);
    trackUs_ = heldUs_ = noiseUs_ = noisePrevUs_ = -1;
    trackRun_ = 0;
    return Status::Ok;
  }

  /// Predicts to tUs with the process model and its input. A jump beyond maxDt is refused
  /// (BadTimeStep) until the next sample confirms it by continuing within maxDt: then the gap is
  /// bridged (Bridged) or, beyond maxBridgeS, the clock re-anchored (Reanchored). A single
  /// sample stamped far ahead is refused and leaves no trace; a real gap costs one sample.
  /// gapInput, when given, drives the bridge's sub-steps instead of u (an estimator that knows
  /// how uncertain its held input becomes over a gap passes it with that uncertainty).
  template <typename Process>
  Status predict(const Process& model, const typename Process::Input& u, std::int64_t tUs,
                 const AidingParams<Scalar>& a, const typename Process::Input* gapInput = nullptr) {
    if (!ekf_.initialized()) return Status::NotInitialized;
    if (!validTimeUs(tUs)) return Status::BadTimestamp;
    if (!model.inputFinite(u)) return Status::NonFinite;
    if (tUs < clock_.stateUs) return Status::OutOfOrder;
    if (tUs == clock_.stateUs) return Status::BadTimeStep;
    const Scalar dt = Scalar(double(tUs - clock_.stateUs) * 1e-6);
    int steps = 1;
    if (dt > a.maxDt) {
      const bool confirmed =
          clock_.pendingUs >= 0 && tUs > clock_.pendingUs && Scalar(double(tUs - clock_.pendingUs) * 1e-6) <= a.maxDt;
      if (!confirmed) {
        clock_.pendingUs = tUs;
        return Status::BadTimeStep;
      }
      if (dt <= a.maxBridgeS)
        steps = int(dt / a.maxDt) + 1;  // sub-steps strictly below maxDt
      else
        steps = 0;  // re-anchor below
    }
    clock_.pendingUs = -1;
    if (steps > 0) {
      // one call site of the filter's prediction for both paths (it is inlined: a second one
      // would double the image); a bridge is all or nothing
      const bool bridge = steps > 1;
      State x0{};
      Covariance P0;
      if (bridge) {  // from the covariance of every step so far, each sub-step propagated
        const Status c = ekf_.completePrediction();
        if (c != Status::Ok) return c;
        x0 = ekf_.state();
        P0 = ekf_.covariance();
      }
      for (int k = 0; k < steps; ++k) {
        Status s = ekf_.predict(model, bridge && gapInput ? *gapInput : u, dt / Scalar(steps), a.maxDt);
        if (s == Status::Ok && bridge) s = ekf_.completePrediction();
        if (s != Status::Ok) {
          if (k > 0) ekf_.reset(x0, P0);
          return s;
        }
      }
      // the variance ceilings, once without a fused fix for the gate timeout (health Degraded):
      // with fixes the covariance stays far below them, and the check costs a comparison per
      // variance (about 350 instructions per step of both filters on the Cortex-M7)
      if (tUs - clock_.fusedPosVelUs > a.gateTimeoutUs) ekf_.capVariances(detail::MaxVarianceOf<State>::value.data());
      clock_.stateUs = tUs;
      return bridge ? Status::Bridged : Status::Ok;
    }
    // the gap's unknown motion is in position and velocity, which the next fixes measure: their
    // variances grow (velocity by gapAcceleration x gap, position by gapVelocity x gap, capped),
    // nothing else does. (Inflating attitude and rate as well let the first fix throw the body
    // rate about and the RSE diverged: measured 10 rad/s of yaw rate after a 2 s gap.)
    using std::min;
    const Scalar g = min(dt, a.maxBridgeS * Scalar(10));
    const Scalar sv = a.gapAcceleration * g, sp = a.gapVelocity * g;
    ekf_.completePrediction();  // pending steps dropped if not finite: the covariance as it was
    Covariance P = ekf_.covariance();
    for (int i = 0; i < 3; ++i) {
      P(State::kPos + i, State::kPos + i) += sp * sp;
      P(State::kVel + i, State::kVel + i) += sv * sv;
    }
    const Status s = ekf_.reset(ekf_.state(), P);
    if (s != Status::Ok) return s;
    ekf_.capVariances(detail::MaxVarianceOf<State>::value.data());
    clock_.stateUs = tUs;
    return Status::Reanchored;
  }

  /// Fuses one position + velocity fix (earth frame) stamped tUs.
  Status updatePositionVelocity(std::int64_t tUs, const Vector3<Scalar>& p, const Vector3<Scalar>& v,
                                const AidingParams<Scalar>& a, Innovation<Scalar, 6>* info) {
    const Status adm = clock_.admit(tUs, clock_.lastPosVelUs, a);
    if (adm != Status::Ok) return adm;
    Eigen::Matrix<Scalar, 6, 1> z, sig;
    z.template head<3>() = p;
    z.template tail<3>() = v;
    if (!z.allFinite()) return Status::NonFinite;
    // the sigmas as learned from the fixes before this one
    const Scalar sp = a.positionSigma * posNoise_.scale, sv = a.velocitySigma * velNoise_.scale;
    sig.template head<3>().setConstant(sp);
    sig.template tail<3>().setConstant(sv);
    FixVerdict j = FixVerdict::Continues;
    if (a.fixJumpM > Scalar(0)) j = judgeFix(tUs, p, v, a, sp);
    if (j != FixVerdict::Held) learnFixNoise(tUs, p, v, a, j == FixVerdict::Continues);
    if (a.fixJumpM > Scalar(0)) {
      if (j == FixVerdict::Held) {
        clock_.lastPosVelUs = tUs;
        if (info) heldInnovation(z, sig, *info);
        return Status::Rejected;
      }
      if (j == FixVerdict::Jumped) {
        // a source that just re-anchored may still be settling (measured: the velocity stepped
        // again one or two fixes later): half the jump bounds how far its new track is trusted
        using std::max;
        Eigen::Matrix<Scalar, 6, 1> sj;
        sj.template head<3>().setConstant(max(sp, Scalar(0.5) * jumpP_));
        sj.template tail<3>().setConstant(max(sv, Scalar(0.5) * jumpV_));
        const Status s = resetPositionVelocity(tUs, z, sj);
        fixJumps_ += s == Status::Reanchored;
        return s;
      }
    }
    if (beyondUpdate(sig)) return resetPositionVelocity(tUs, z, sig);
    Innovation<Scalar, 6> local;
    Innovation<Scalar, 6>* inn = info ? info : &local;
    const Status s =
        fuse(PositionVelocityMeasurement<State>{}, z, detail::diagonalCovariance<State, 6>(sig), inn,
             a.positionVelocityGate, tUs, clock_.fusedPosVelUs, a.gateTimeoutUs, posVelGateOpen_, a.maxAttitudeStep);
    if (s == Status::Rejected || s == Status::Nonlinear || s == Status::Ok || s == Status::Ungated) {
      clock_.lastPosVelUs = tUs;
      // health evidence: the NIS per degree of freedom, gated fixes included, each capped at
      // twice divergedNis so that one gross outlier is not a divergence (four in a row are)
      using std::min;
      const Scalar nis = min(inn->nis / Scalar(6), Scalar(2) * a.divergedNis);
      nisAverage_ += a.nisAverageWeight * (nis - nisAverage_);
      rejectedInRow_ = s == Status::Rejected || s == Status::Nonlinear ? rejectedInRow_ + 1 : 0;
    }
    return s;
  }

  /// Fuses one compass heading (rad) stamped tUs. A heading that jumps out of its gate
  /// (AidingParams::headingJumpHoldUs) is from then on fused with the jump taken off (Debiased;
  /// the jump refined over its first headings) while that fits the estimate better than the
  /// heading as read, until the heading as read fits better again (Ok: the disturbance is over),
  /// neither fits for the gate's timeout, or the hold ends. A further jump while held adds to it.
  Status updateHeading(std::int64_t tUs, Scalar psi, const AidingParams<Scalar>& a, Innovation<Scalar, 1>* info) {
    if (!std::isfinite(psi)) return Status::NonFinite;  // before a held jump's offset can take it
    const Status adm = clock_.admit(tUs, clock_.lastHeadingUs, a);
    if (adm != Status::Ok) return adm;
    Innovation<Scalar, 1> local;
    Innovation<Scalar, 1>* inn = info ? info : &local;
    const Eigen::Matrix<Scalar, 1, 1> R(a.headingSigma * a.headingSigma);
    const Eigen::Matrix<Scalar, 1, 1> z(psi);
    const Scalar yaw = yawOf(ekf_.state().q);
    const Scalar turn = wrapPi(Scalar(yaw - headingMark_));  // the estimate's own, since the last heading
    const Scalar gate = headingGateNow(R(0, 0), a);
    if (a.headingJumpHoldUs > 0 && gate > Scalar(0) && headingJump_.holding(tUs)) {
      Status s = Status::Ok;
      if (updateHeld(tUs, psi, R, inn, a, gate, yaw, turn, &s)) {
        headingMark_ = yawOf(ekf_.state().q);
        return s;
      }
    }
    const Status s = fuse(HeadingMeasurement<State>{}, z, R, inn, gate, tUs, clock_.fusedHeadingUs, a.gateTimeoutUs,
                          headingGateOpen_, Scalar(0), &headingJump_, a.headingJumpHoldUs, turn);
    headingMark_ = yawOf(ekf_.state().q);
    if (s == Status::Rejected || s == Status::Ok || s == Status::Ungated) clock_.lastHeadingUs = tUs;
    return s;
  }

  /// Fuses one measurement of any model (mars/concepts.hpp) with noise covariance R, stamped
  /// tUs, on the caller's channel (its gate, timing limits and clock). Statuses as for the
  /// position/velocity fix; the channel's averageNis is this sensor's consistency evidence (it
  /// does not enter health(), which judges the position/velocity fixes).
  template <typename Meas, int M = Meas::Dim>
  Status update(const Meas& m, const typename Meas::Measurement& z, const Eigen::Matrix<Scalar, M, M>& R,
                std::int64_t tUs, MeasurementChannel<Scalar>& ch, Innovation<Scalar, M>* info = nullptr) {
    static_assert(isMeasurementModel<Meas, State>, "Meas must meet the measurement-model contract (mars/concepts.hpp)");
    if (!ekf_.initialized()) return Status::NotInitialized;
    if (ch.epoch != epoch_) {  // first use since this initialisation: a fresh clock
      ch.lastUs = -1;
      ch.fusedUs = clock_.stateUs;
      ch.averageNis = Scalar(0);
      ch.gateOpen = false;
      ch.epoch = epoch_;
    }
    if (ch.maxLeadUs < 0 || ch.maxAgeUs < 0 || ch.gateTimeoutUs < 0 || !(ch.gate >= Scalar(0)))
      return Status::InvalidArgument;
    const Status adm = clock_.admit(tUs, ch.lastUs, ch.maxLeadUs, ch.maxAgeUs);
    if (adm != Status::Ok) return adm;
    Innovation<Scalar, M> local;
    Innovation<Scalar, M>* inn = info ? info : &local;
    const Status s = fuse(m, z, R, inn, ch.gate, tUs, ch.fusedUs, ch.gateTimeoutUs, ch.gateOpen);
    if (s == Status::Rejected || s == Status::Ok || s == Status::Ungated) {
      ch.lastUs = tUs;
      using std::min;
      const Scalar nis = min(inn->nis / Scalar(M), Scalar(1e6));
      ch.averageNis += ch.nisAverageWeight * (nis - ch.averageNis);
    }
    return s;
  }

  /// Health from the filter's own evidence (see Health and AidingParams): a speed beyond
  /// maxSpeed or an average NIS above divergedNis is Diverged; above degradedNis, three gated
  /// fixes in a row, or no fused fix for a gate timeout is Degraded.
  Health health(const AidingParams<Scalar>& a) const {
    if (!ekf_.initialized()) return Health::Diverged;
    if (!(ekf_.state().v.norm() <= a.maxSpeed) || !(nisAverage_ <= a.divergedNis)) return Health::Diverged;
    if (nisAverage_ > a.degradedNis || rejectedInRow_ >= 3 || clock_.stateUs - clock_.fusedPosVelUs > a.gateTimeoutUs)
      return Health::Degraded;
    return Health::Ok;
  }
  /// The position/velocity NIS per degree of freedom, averaged over fixes (about 1 when consistent).
  Scalar averageNis() const { return nisAverage_; }
  /// Position/velocity resets at a jump of the fixes (AidingParams::fixJumpM) since construction.
  std::uint32_t fixJumps() const { return fixJumps_; }
  /// The scale positionSigma is fused with, learned from the fixes (AidingParams::maxFixNoiseScale):
  /// 1 while they are no noisier than configured.
  Scalar fixNoiseScale() const { return posNoise_.scale; }
  /// The same for velocitySigma.
  Scalar fixVelocityNoiseScale() const { return velNoise_.scale; }
  /// Headings that jumped out of their gate (AidingParams::headingJumpHoldUs).
  std::uint32_t headingJumps() const { return headingJump_.jumps; }
  /// Whether the compass is held as jumped now (fused with the jump taken off, or rejected).
  bool headingHeld() const { return headingJump_.holding(clock_.stateUs); }
  /// Turns the estimate about the vertical by dPsi (rad) and adds dYawRate (rad/s, about the
  /// earth's vertical) to its body rate, where the state has one (and sets its torque
  /// disturbance to *torque, where it has one and torque is given); the heading's error is
  /// decorrelated from the rest first (as for an update past the gate), so nothing else moves.
  /// Not finite: NonFinite, nothing changed. For an estimate a faulty compass turned
  /// (HeadingVote: the gyroscope track's heading and yaw rate put back).
  Status turnHeading(Scalar dPsi, Scalar dYawRate, const Vector3<Scalar>* torque = nullptr) {
    if (!ekf_.initialized()) return Status::NotInitialized;
    if (!std::isfinite(dPsi) || !std::isfinite(dYawRate)) return Status::NonFinite;
    decorrelateHeading();
    State x = ekf_.state();
    const Scalar h = Scalar(0.5) * dPsi;
    using std::cos;
    using std::sin;
    x.q = (Quaternion<Scalar>(cos(h), Scalar(0), Scalar(0), sin(h)) * x.q).normalized();
    if constexpr (detail::HasBodyRate<State>::value)
      x.Omega += x.q.conjugate() * Vector3<Scalar>(Scalar(0), Scalar(0), dYawRate);
    if constexpr (detail::HasTorqueDisturbance<State>::value) {
      if (torque) x.torque = *torque;
    } else {
      (void)torque;
    }
    if (!x.allFinite()) return Status::NonFinite;
    const Status s = ekf_.reset(x, ekf_.covariance());
    if (s == Status::Ok) headingMark_ = yawOf(ekf_.state().q);
    return s;
  }

  const State& state() const { return ekf_.state(); }
  /// As of the last covariance propagation (Ekf::setPropagationInterval).
  const Covariance& covariance() const { return ekf_.covariance(); }
  /// Covariance propagation once every k predictions: Ekf::setPropagationInterval.
  Status setPropagationInterval(int k) { return ekf_.setPropagationInterval(k); }
  int propagationInterval() const { return ekf_.propagationInterval(); }
  std::uint32_t covarianceRevision() const { return ekf_.covarianceRevision(); }
  /// Propagates the pending predictions' covariance now: Ekf::completePrediction.
  Status completePrediction() { return ekf_.completePrediction(); }
  std::int64_t timeUs() const { return clock_.stateUs; }
  /// Stamp of the last fused (not gated) position/velocity fix; initialisation counts as one.
  std::int64_t lastFixUs() const { return clock_.fusedPosVelUs; }
  bool initialized() const { return ekf_.initialized(); }

 private:
  /// A prior position or velocity variance above kResetVarianceRatio times the fix's (after a
  /// long loss of aiding): the update's P - U U^T would cancel catastrophically, in float first
  /// (measured after 150 s without fixes: every fix refused as Singular, for good).
  static constexpr double kResetVarianceRatio = 1e6;
  /// Tangent index of the i-th entry of a position/velocity fix [p; v].
  static constexpr int posVelIndex(int i) { return i < 3 ? State::kPos + i : State::kVel + i - 3; }
  enum class FixVerdict { Continues, Held, Jumped };
  static constexpr int kEstablishedTrack = 3;
  /// Whether the fix (tUs, p, v) continues the fix (t0, p0, v0) (AidingParams::fixJumpM); any fix
  /// does after none (t0 < 0) or more than 1 s later.
  /// e, if given, receives the position inconsistency (m).
  /// Whether the fix (tUs, p, v) continues (t0, p0, v0) within the jump bound, sp the position
  /// sigma in force; e, when given, receives |p - p0 - (v + v0) dt / 2|.
  static bool continuesFix(std::int64_t t0, const Vector3<Scalar>& p0, const Vector3<Scalar>& v0, std::int64_t tUs,
                           const Vector3<Scalar>& p, const Vector3<Scalar>& v, const AidingParams<Scalar>& a, Scalar sp,
                           Scalar* e = nullptr) {
    if (t0 < 0 || tUs <= t0 || tUs - t0 > 1000000) return true;
    using std::sqrt;
    const Scalar dt = Scalar(tUs - t0) * Scalar(1e-6);
    const Scalar sv = a.velocitySigma * dt;
    const Scalar bound = a.fixJumpM + Scalar(6) * sqrt(Scalar(2) * sp * sp + Scalar(0.5) * sv * sv);
    const Scalar e2 = (p - p0 - Scalar(0.5) * (v + v0) * dt).squaredNorm();
    if (e) *e = sqrt(e2);
    return e2 <= bound * bound;
  }
  /// Classifies a finite, admitted fix against the track of fixes and updates the track: a
  /// jump is held until the next fix confirms it (Jumped) or continues the old track instead.
  /// A jump is a departure from an established track (kEstablishedTrack fixes in a row that
  /// continued each other): fixes noisier than their sigma look like a jump at every fix, and
  /// held one after another only 15 of 200 were fused (1 m of noise, positionSigma 0.05 m).
  FixVerdict judgeFix(std::int64_t tUs, const Vector3<Scalar>& p, const Vector3<Scalar>& v,
                      const AidingParams<Scalar>& a, Scalar sp) {
    FixVerdict verdict = FixVerdict::Continues;
    Scalar e = Scalar(0);
    const bool continues = continuesFix(trackUs_, trackP_, trackV_, tUs, p, v, a, sp, &e);
    if (!continues && trackRun_ >= kEstablishedTrack) {
      if (heldUs_ < 0 || !continuesFix(heldUs_, heldP_, heldV_, tUs, p, v, a, sp)) {
        heldUs_ = tUs;
        heldP_ = p;
        heldV_ = v;
        jumpP_ = e;
        jumpV_ = (v - trackV_).norm();
        return FixVerdict::Held;
      }
      verdict = FixVerdict::Jumped;
      trackRun_ = 1;  // the held fix and this one
    } else {
      trackRun_ = continues ? (trackRun_ < kEstablishedTrack ? trackRun_ + 1 : trackRun_) : 0;
    }
    heldUs_ = -1;  // confirmed, or an outlier the track went on past
    trackUs_ = tUs;
    trackP_ = p;
    trackV_ = v;
    return verdict;
  }
  /// Learns the fixes' noise from this fix and the last ones counted (AidingParams::maxFixNoiseScale):
  /// position from the pair's position step against its velocities, velocity from the second
  /// difference of three velocities. A fix that re-anchored the track (counts false) starts the
  /// next pairs without counting.
  void learnFixNoise(std::int64_t tUs, const Vector3<Scalar>& p, const Vector3<Scalar>& v,
                     const AidingParams<Scalar>& a, bool counts) {
    const std::int64_t t0 = noiseUs_, tm = counts ? noisePrevUs_ : -1;
    const Vector3<Scalar> p0 = noiseP_, v0 = noiseV_, vm = noisePrevV_;
    noisePrevUs_ = counts ? t0 : -1;
    noisePrevV_ = v0;
    noiseUs_ = tUs;
    noiseP_ = p;
    noiseV_ = v;
    const auto within = [](std::int64_t from, std::int64_t to) {
      return from >= 0 && to > from && to - from <= 1000000;
    };
    if (!counts || !(a.maxFixNoiseScale > Scalar(1)) || !within(t0, tUs)) return;
    const Scalar dt = Scalar(tUs - t0) * Scalar(1e-6);
    const Scalar sp = a.positionSigma, sv = a.velocitySigma;
    // e = p - p0 - (v + v0) dt / 2: E|e|^2 = 3 (2 sp^2 + (sv dt)^2 / 2)
    posNoise_.add((p - p0 - Scalar(0.5) * (v + v0) * dt).squaredNorm(),
                  Scalar(3) * (Scalar(2) * sp * sp + Scalar(0.5) * sv * sv * dt * dt), a);
    if (!within(tm, t0)) return;
    // d = (v - v0) / dt - (v0 - vm) / dtm: E|d|^2 = 3 sv^2 (1/dt^2 + (1/dt + 1/dtm)^2 + 1/dtm^2),
    // plus the jerk's (a manoeuvre between sparse fixes widens it: conservative)
    const Scalar i1 = Scalar(1) / dt, i0 = Scalar(1e6) / Scalar(t0 - tm);
    velNoise_.add(((v - v0) * i1 - (v0 - vm) * i0).squaredNorm(),
                  Scalar(3) * sv * sv * (i1 * i1 + (i1 + i0) * (i1 + i0) + i0 * i0), a);
  }
  /// The innovation of a held fix, reported gated (not fused).
  void heldInnovation(const Eigen::Matrix<Scalar, 6, 1>& z, const Eigen::Matrix<Scalar, 6, 1>& sig,
                      Innovation<Scalar, 6>& inn) const {
    const State& x = ekf_.state();
    const Covariance& P = ekf_.covariance();
    inn.nu << z.template head<3>() - x.p, z.template tail<3>() - x.v;
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j)
        inn.S(i, j) = P(posVelIndex(i), posVelIndex(j)) + (i == j ? sig(i) * sig(i) : Scalar(0));
    SmallCholesky<Scalar, 6> chol;
    inn.nis = chol.compute(inn.S) ? chol.solveLower(inn.nu).squaredNorm() : std::numeric_limits<Scalar>::infinity();
    inn.gated = true;
  }
  bool beyondUpdate(const Eigen::Matrix<Scalar, 6, 1>& sig) const {
    const Covariance& P = ekf_.covariance();
    for (int i = 0; i < 6; ++i)
      if (P(posVelIndex(i), posVelIndex(i)) > Scalar(kResetVarianceRatio) * sig(i) * sig(i)) return true;
    return false;
  }
  /// A reset instead of the update for such a prior: position and velocity at the fix, their
  /// variances the fix's, their correlations with the other states zero (Reanchored; the gate is
  /// moot). For position and velocity this is the update's limit; what the fix would tell the
  /// other states through their correlations is given up, and their covariance kept (conservative).
  MARS_NOINLINE Status resetPositionVelocity(std::int64_t tUs, const Eigen::Matrix<Scalar, 6, 1>& z,
                                             const Eigen::Matrix<Scalar, 6, 1>& sig) {
    ekf_.completePrediction();  // the other states' covariance as of now
    State x = ekf_.state();
    x.p = z.template head<3>();
    x.v = z.template tail<3>();
    Covariance P = ekf_.covariance();
    for (int i = 0; i < 6; ++i) {
      const int k = posVelIndex(i);
      P.row(k).setZero();
      P.col(k).setZero();
      P(k, k) = sig(i) * sig(i);
    }
    const Status s = ekf_.reset(x, P);
    if (s != Status::Ok) return s;
    clock_.lastPosVelUs = clock_.fusedPosVelUs = tUs;
    posVelGateOpen_ = false;
    rejectedInRow_ = 0;
    nisAverage_ = Scalar(0);
    return Status::Reanchored;
  }

  /// Gated update (and, with maxStep > 0, refused beyond that attitude step: Nonlinear). After
  /// timeoutUs without a fused fix the gate opens: fixes are fused past it and past the step
  /// limit (Ungated) until one falls within the gate again. One call site of the (inlined) update.
  /// With jump (a heading, holdUs > 0) a rejected heading that jumped (HeadingJump::holds: the
  /// estimate turned by estimateTurn since the previous one) keeps the gate shut for holdUs.
  template <typename Meas, int M>
  Status fuse(const Meas& m, const typename Meas::Measurement& z, const Eigen::Matrix<Scalar, M, M>& R,
              Innovation<Scalar, M>* info, Scalar gate, std::int64_t tUs, std::int64_t& fusedUs, std::int64_t timeoutUs,
              bool& open, Scalar maxStep = Scalar(0), detail::HeadingJump<Scalar>* jump = nullptr,
              std::int64_t holdUs = 0, Scalar estimateTurn = Scalar(0)) {
    Innovation<Scalar, M> local;
    Innovation<Scalar, M>* inn = info ? info : &local;
    bool ungated = open && (gate > Scalar(0) || maxStep > Scalar(0));
    constexpr bool kHeading = std::is_same<Meas, HeadingMeasurement<State>>::value;
    Status s = Status::Ok;
    for (int pass = 0; pass < 2; ++pass) {  // a rejected fix after the timeout is tried again, ungated
      if constexpr (kHeading)
        if (ungated) decorrelateHeading();
      s = ekf_.update(m, z, R, inn, ungated ? Scalar(0) : gate, ungated ? Scalar(0) : maxStep);
      using std::sqrt;
      if (jump && holdUs > 0 && s == Status::Rejected && !ungated) {
        if (jump->jumped(tUs, timeoutUs, inn->nu(0), sqrt(gate * inn->S(0, 0)), estimateTurn)) {
          jump->start(tUs, holdUs, inn->nu(0));
          break;
        }
        jump->fused(tUs, false, inn->nu(0));
      }
      if ((s != Status::Rejected && s != Status::Nonlinear) || tUs - fusedUs <= timeoutUs) break;
      ungated = open = true;
    }
    if (ungated && s == Status::Ok) {
      open = gate > Scalar(0) && !(inn->nis <= gate);  // closes once a fix falls within the gate
      if (open) s = Status::Ungated;
    }
    if (s == Status::Ok || s == Status::Ungated) {
      fusedUs = tUs;
      if (jump) {
        if (!open) jump->end();  // within the gate: the disturbance is over
        jump->fused(tUs, s == Status::Ok, inn->nu(0));
      }
    }
    return s;
  }

  /// A heading psi while the compass is held as jumped: fused with the offset taken off (Debiased)
  /// unless the heading as read fits better (the hold ends). Rejected, it may be a further jump
  /// (the offset grows by it); rejected for the gate's timeout without one, the hold ends. Returns
  /// false when the heading is to be fused as read (*s untouched).
  bool updateHeld(std::int64_t tUs, Scalar psi, const Eigen::Matrix<Scalar, 1, 1>& R, Innovation<Scalar, 1>* inn,
                  const AidingParams<Scalar>& a, Scalar gate, Scalar yaw, Scalar turn, Status* s) {
    const Eigen::Matrix<Scalar, 1, 1> z(psi);
    Eigen::Matrix<Scalar, 1, 1> zd(wrapPi(Scalar(psi - headingJump_.offset)));
    const Scalar nisRead = headingNis(z, R(0, 0));
    if (nisRead <= gate && nisRead <= headingNis(zd, R(0, 0))) {
      headingJump_.end();  // the heading as read fits again
      return false;
    }
    headingJump_.refine(wrapPi(Scalar(zd(0) - yaw)));
    zd(0) = wrapPi(Scalar(psi - headingJump_.offset));
    const Status u = ekf_.update(HeadingMeasurement<State>{}, zd, R, inn, gate);
    const Scalar nu = inn->nu(0);
    if (u == Status::Ok) {
      clock_.fusedHeadingUs = tUs;
      headingJump_.pull(wrapPi(Scalar(yawOf(ekf_.state().q) - yaw)));
      headingJump_.fused(tUs, true, nu);
      *s = Status::Debiased;
    } else if (u == Status::Rejected) {
      using std::sqrt;
      if (headingJump_.jumped(tUs, a.gateTimeoutUs, nu, sqrt(gate * inn->S(0, 0)), turn)) {
        headingJump_.start(tUs, a.headingJumpHoldUs, nu);
      } else if (headingJump_.heldOut(tUs, a.gateTimeoutUs)) {
        headingJump_.end();  // neither fits: the gate's timeout, as for any heading
        return false;
      } else {
        headingJump_.fused(tUs, false, nu);
      }
      *s = Status::Rejected;
    } else {
      *s = u;
    }
    if (u == Status::Ok || u == Status::Rejected) clock_.lastHeadingUs = tUs;
    return true;
  }

  /// The NIS of heading z against the estimate (variance R), without fusing it.
  Scalar headingNis(const Eigen::Matrix<Scalar, 1, 1>& z, Scalar R) {
    Scalar S(0);
    const Scalar nu = headingInnovation(z, R, &S);
    return S > Scalar(0) ? nu * nu / S : std::numeric_limits<Scalar>::infinity();
  }
  /// The innovation of heading z against the estimate, and its variance *S (0: no estimate).
  Scalar headingInnovation(const Eigen::Matrix<Scalar, 1, 1>& z, Scalar R, Scalar* S) {
    *S = Scalar(0);
    if (ekf_.completePrediction() != Status::Ok) return Scalar(0);
    Eigen::Matrix<Scalar, 1, State::DoF> H;
    const HeadingMeasurement<State> m;
    const Scalar nu = m.residual(z, m.predict(ekf_.state(), &H))(0);
    *S = (H * ekf_.covariance() * H.transpose())(0, 0) + R;
    return nu;
  }
  /// The heading's NIS gate now for a reading fused with variance R: AidingParams::headingGate on
  /// the innovation variance with AidingParams::headingGateSigma in place of the reading's.
  Scalar headingGateNow(Scalar R, const AidingParams<Scalar>& a) {
    const Scalar g = a.headingGateSigma;
    if (!(g > Scalar(0)) || !(a.headingGate > Scalar(0))) return a.headingGate;
    Scalar S(0);
    headingInnovation(Eigen::Matrix<Scalar, 1, 1>(Scalar(0)), R, &S);
    using std::max;
    return S > Scalar(0) ? a.headingGate * (max(S - R, Scalar(0)) + g * g) / S : a.headingGate;
  }

  /// Before a heading is fused past its gate: the heading's error (the attitude error about the
  /// vertical, u = R^T e_z in the body frame) loses its correlation with every other state, its
  /// variance kept (P <- T P T^T + (u^T P_att u) u u^T, T = I - u u^T in the attitude block). The
  /// update then turns the attitude about the vertical and moves nothing else. Measured without
  /// it: a compass 30 deg off for 10 s in hover, fused past the gate, put 0.5 rad/s into the
  /// resilient yaw rate (a false alarm in 12 of 12 flights) and 20 deg into the standard tilt.
  void decorrelateHeading() {
    const Vector3<Scalar> u = ekf_.state().q.conjugate() * Vector3<Scalar>::UnitZ();
    constexpr int kA = State::kAtt;
    Covariance P = ekf_.covariance();
    const Scalar var = u.dot(P.template block<3, 3>(kA, kA) * u);
    const Matrix3<Scalar> T = Matrix3<Scalar>::Identity() - u * u.transpose();
    P.template middleRows<3>(kA) = T * P.template middleRows<3>(kA);
    P.template middleCols<3>(kA) = P.template middleCols<3>(kA) * T;
    P.template block<3, 3>(kA, kA) += var * u * u.transpose();
    if (std::isfinite(var) && var > Scalar(0)) ekf_.reset(ekf_.state(), P);  // refused (Singular): as it was
  }

  Filter ekf_{};
  detail::EstimatorClock clock_{};
  Scalar nisAverage_{0};
  int rejectedInRow_{0};
  bool posVelGateOpen_{false}, headingGateOpen_{false};
  detail::HeadingJump<Scalar> headingJump_{};
  Scalar headingMark_{0};     ///< the estimate's heading after the last compass heading
  std::int64_t trackUs_{-1};  ///< the last fix that continued the ones before it (-1: none)
  std::int64_t heldUs_{-1};   ///< a fix that jumped from the track, awaiting the next (-1: none)
  int trackRun_{0};           ///< fixes in a row that continued the track (up to kEstablishedTrack)
  Vector3<Scalar> trackP_{Vector3<Scalar>::Zero()}, trackV_{Vector3<Scalar>::Zero()};
  Vector3<Scalar> heldP_{Vector3<Scalar>::Zero()}, heldV_{Vector3<Scalar>::Zero()};
  Scalar jumpP_{0}, jumpV_{0};  ///< the held fix's position inconsistency and velocity step
  std::uint32_t fixJumps_{0};
  // the fixes' learned position noise (AidingParams::maxFixNoiseScale): a property of the sensor,
  // kept through initialisations
  std::int64_t noiseUs_{-1}, noisePrevUs_{-1};  ///< the last two fixes counted (-1: none)
  Vector3<Scalar> noiseP_{Vector3<Scalar>::Zero()}, noiseV_{Vector3<Scalar>::Zero()};
  Vector3<Scalar> noisePrevV_{Vector3<Scalar>::Zero()};
  detail::LearnedNoise<Scalar> posNoise_{}, velNoise_{};  ///< positionSigma's and velocitySigma's scales
  std::uint32_t epoch_{0};                                ///< initialisations so far (MeasurementChannel::epoch)
};

}  // namespace mars
