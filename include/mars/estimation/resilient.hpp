#pragma once
/// @file
/// The resilient state estimator (RSE): an EKF driven by the rotor-model wrench
/// u = [f^B, tau^B] instead of the IMU (paper Sec. III-A, appendix eqs. 8-13), fusing
/// position/velocity (GPS or motion capture) and compass heading. By default over
/// [p, v, q, Omega, wind, d_f, d_tau] (RseDisturbanceModel); the paper's [p, v, q, Omega] with
/// RseProcessModel as the third template argument. With a delay line (the Delay template
/// argument) fixes that arrive late are fused at a delayed horizon (AidingParams::fixDelayS).

#include <cmath>
#include <cstdint>
#include <type_traits>

#include "mars/core/cholesky.hpp"
#include "mars/core/math.hpp"
#include "mars/core/status.hpp"
#include "mars/estimation/aided_filter.hpp"
#include "mars/estimation/detail/delay_line.hpp"
#include "mars/estimation/rse_process.hpp"
#include "mars/estimation/state.hpp"
#include "mars/model/airframe.hpp"
#include "mars/model/dynamics.hpp"
#include "mars/model/near_hover_map.hpp"
#include "mars/model/wrench.hpp"

namespace mars {

/// The RSE's aiding defaults: as AidingParams, but its gates reject gross outliers only
/// (position/velocity NIS 1000: a jump of metres on a consistent filter; heading NIS 100). Under model mismatch
/// (wind acting on air-relative velocity, which the RSE does not yet model) its NIS runs far
/// above chi-square, and the chi-square gate then rejects good fixes and starves the filter:
/// measured in 3 m/s wind (x500, seeds 1-8), 8 of 8 hovers raised a false alarm with the 1e-6
/// chi-square gate, 2 of 8 with this one: the same 2 as with no gate. An update that would turn
/// the attitude by more than 0.5 rad is refused (Nonlinear; see reacquireAfterRejectedS): on a
/// real flight one fix turned it by 2.65 rad, in a simulated x500 one by 0.54 rad that a 33 m/s
/// wind estimate then held for good.
template <typename Scalar> AidingParams<Scalar> rseAiding() {
  AidingParams<Scalar> a;
  a.positionVelocityGate = Scalar(1000);
  a.headingGate = Scalar(100);
  a.maxAttitudeStep = Scalar(0.5);
  return a;
}

/// Parameters of the resilient estimator.
template <typename Scalar, int N> struct RseParams {
  Airframe<Scalar, N> airframe{};
  TorqueCompensation<Scalar> compensation{};  ///< eq. 4, zero by default
  Scalar tachometerSigma{Scalar(2)};          ///< rad/s per rotor, propagated into the wrench covariance
  /// With a rotor inertia (airframe.rotor.rotorInertia > 0) the wrench carries the rotors'
  /// angular-momentum torque (rotorMomentTorque) from the rotor accelerations: the tachometers'
  /// difference quotient through a causal first-order low-pass of this cutoff (Hz); the noise that
  /// leaves (tachometer sigma, differentiated and filtered) enters the wrench covariance. After more
  /// than rotorAccelerationMaxGapS without a sample the filter restarts from the next quotient.
  Scalar rotorAccelerationCutoffHz{Scalar(40)};
  Scalar rotorAccelerationMaxGapS{Scalar(0.05)};
  /// The tachometers lag the rotors by this much (s; telemetry and filtering): the wrench is
  /// formed from the speeds extrapolated to now, omega + delay * domega/dt (the filtered rotor
  /// accelerations above), and the rotor-inertia torque from the accelerations extrapolated the
  /// same way, domega/dt + delay * d2omega/dt2 (the filtered difference of the filtered
  /// accelerations), each sigma widened by its extrapolation's noise: the inverse of a
  /// first-order lag, so speeds and accelerations both stand for now, as mars-identify aligned
  /// them. mars-identify records the delay it fitted with (`--rotor-delay`) in the coefficient
  /// file. 0: none.
  Scalar tachometerDelayS{Scalar(0)};
  /// A rotor speed beyond this multiple of airframe.motor.maxSpeed (or below minus the same
  /// margin), or changing faster than the motor can (motor limits and time constants, plus 6
  /// tachometerSigma), is replaced by the rotor's last plausible speed (Status::Substituted).
  /// A slew beyond the bound for more than maxSubstitutions samples in a row is accepted (a
  /// real change the bound did not foresee); the speed bound is not. 0 disables both checks.
  Scalar plausibleSpeedFactor{Scalar(1.5)};
  int maxSubstitutions{25};
  Scalar maxBodyRate{Scalar(35)};  ///< rad/s: a faster body-rate estimate is Diverged
  /// m/s: a horizontal wind estimate beyond this is a lost attitude (disturbance-aware model; 0:
  /// no bound). In hover a tilt error and a wind are one null space: a simulated x500 hover
  /// started 0.6 rad off with a confident attitude held it 10 s later with 24 m/s of wind (1 rad:
  /// 32 m/s), health Ok. Beyond the bound the attitude is re-acquired with the disturbances reset.
  Scalar maxWindSpeed{Scalar(15)};
  /// Fraction of the weight: a horizontal (body x, y) force disturbance beyond this is a lost
  /// attitude too (0: no bound). A body force and a tilt are one null space of the fixes; where
  /// the wind is pinned (still air) a confident 0.3 rad tilt error moved into 0.24 W of force.
  /// 0.15 W is a thrust misalignment of 8.5 deg; two real 5-inch flights peaked at 0.046 W.
  Scalar maxForceDisturbance{Scalar(0.15)};
  /// Over a gap in the tachometer stream the wrench is unknown: the bridge's sub-steps use the
  /// held wrench with these standard deviations added (force N, per axis; torque N m, per axis).
  /// 0: from the airframe, a quarter of its weight and a tenth of that times its arm length.
  Scalar gapForceSigma{Scalar(0)};
  Scalar gapTorqueSigma{Scalar(0)};
  RseProcessNoise<Scalar> processNoise{};
  RseDisturbanceNoise<Scalar> disturbance{};  ///< unknown inputs (disturbance-aware model only)
  /// Covariance propagation once every this many predictions (Ekf::setPropagationInterval; the
  /// state is predicted on every one), clamped to [1, Ekf::kMaxPropagationInterval]. 1: the
  /// paper's filter, every prediction.
  int propagationInterval{4};
  /// Disturbance-aware model: the wrench from the full rotor model (eq. 1) at the RSE's own
  /// attitude and body rate (body-frame air velocity; hub velocities Omega x CA_i, the yaw
  /// damping of the rotor drag), instead of eq. (2) at the heading-frame velocity. The paper's
  /// model is near-hover (eq. 2) always.
  bool fullRotorModel{true};
  /// Disturbance-aware model: scale of the hold uncertainty of the wrench (see holdUncertainty;
  /// 0 = off).
  Scalar holdUncertainty{Scalar(1)};
  /// Relative error of the modelled torque (1 sigma): adds (e tau_k)^2 to the torque variance of
  /// each axis (disturbance-aware model). The rotor model's torque is its least certain output
  /// (coefficient and geometry errors scale with it); near hover tau ~ 0 and the band is
  /// unchanged, in aggressive flight it widens with the torque. 0: off.
  Scalar torqueModelError{Scalar(0.1)};
  /// Re-acquisition: while the tilt's standard deviation exceeds reacquireTiltSigma (rad; it
  /// grows without aiding) or the body rate maxBodyRate, the attitude counts as lost, and the next accepted position fix
  /// restarts the filter level at the fused position and velocity, body rate zero, heading and
  /// disturbance estimates kept (after a spin, the disturbances restart from their priors), with
  /// the `reacquire` sigmas (Status::Reanchored). A linearised
  /// update cannot follow a tilt error of tens of degrees: with the disturbance states it
  /// settles on a wrong tilt that a wind and a force disturbance explain. 0: never.
  Scalar reacquireTiltSigma{Scalar(0.7)};
  /// A fix after longer than this without a fused one (a GPS outage) re-acquires as a lost
  /// attitude does (two consistent fixes, Reanchored), instead of a linearised update from a
  /// dead-reckoned state, and the disturbances restart from their priors: measured in an x500
  /// hover with the compass kept, 5 s of GPS outage left the estimate far enough off that,
  /// updated from there, its residual raised a false alarm 2 s after the fixes returned; with
  /// the dead-reckoned disturbances kept, 10 s left it settled on a 0.42 rad tilt error with a
  /// 0.03 rad sigma. 0: never.
  Scalar reacquireAfterS{Scalar(1.0)};
  /// The same when the fixes kept arriving but the gate rejected every one since the last fused
  /// fix, the last for its velocity (its velocity part alone beyond half the gate) or as
  /// Nonlinear (AidingParams::maxAttitudeStep): after this long (s) the dead-reckoned motion
  /// disagrees with every fix, and the next two consistent ones re-acquire it. A jump of the
  /// fixes themselves is AidingParams::fixJumpM's. Measured on a real 5-inch flight:
  /// 0.42 s of rejected fixes, then one accepted that turned the attitude by 2.65 rad (152 deg)
  /// in a linearised update, and the estimate stayed 50-90 deg off for 2.5 s. 0: as reacquireAfterS.
  Scalar reacquireAfterRejectedS{Scalar(0.3)};
  InitSigmas<Scalar> reacquire{Scalar(0.5), Scalar(0.5), Scalar(0.3), Scalar(0.5)};
  AidingParams<Scalar> aiding{rseAiding<Scalar>()};
};

/// The MARS resilient state estimator for an N-rotor airframe; Model is RseDisturbanceModel
/// (default) or the paper's RseProcessModel. All calls return a Status; anything but Ok leaves
/// state, covariance and clock untouched. Time stamps in microseconds.
/// Compact: the Ekf's size-optimised kernels (see Ekf). Delay: capacity of the delay line in
/// tachometer samples (AidingParams::fixDelayS; 0: none, no memory spent): at least the position
/// source's latency over the tachometer period (32 at 250 Hz hold 128 ms).
template <typename Scalar, int N, typename Model = RseDisturbanceModel<Scalar>, bool Compact = kCompactDefault,
          int Delay = 0>
class ResilientEstimator {
  static_assert(Delay >= 0, "the delay line's capacity is a number of samples");

 public:
  using ProcessModel = Model;
  using State = typename Model::State;
  using Covariance = typename AidedFilter<State, Compact>::Covariance;
  static constexpr bool kCompact = Compact;
  static constexpr int kDelay = Delay;
  using Params = RseParams<Scalar, N>;
  static constexpr bool kDisturbance = Model::kDisturbance;

  explicit ResilientEstimator(const Params& params = Params{}) { setParams(params); }

  /// Replaces the parameters (keeps the state).
  void setParams(const Params& params) {
    params_ = params;
    model_.body = RigidBodyParams<Scalar>::fromAirframe(params.airframe);
    model_.noise = params.processNoise;
    using Filter = typename AidedFilter<State, Compact>::Filter;
    const int k = params.propagationInterval;
    filter_.setPropagationInterval(k < 1                                 ? 1
                                   : k > Filter::kMaxPropagationInterval ? Filter::kMaxPropagationInterval
                                                                         : k);
    wrench_.set(params.airframe);
    Scalar arm(0);
    for (const auto& r : params.airframe.rotors) arm = r.position.norm() > arm ? r.position.norm() : arm;
    disturbance_ = params.disturbance.withDefaults(params.airframe.mass, arm);
    if constexpr (kDisturbance) model_.disturbance = disturbance_;
    const Scalar weight = params.airframe.mass * kGravity<Scalar>;
    const Scalar sf = params.gapForceSigma > Scalar(0) ? params.gapForceSigma : Scalar(0.25) * weight;
    const Scalar st = params.gapTorqueSigma > Scalar(0) ? params.gapTorqueSigma : Scalar(0.0025) * weight * arm;
    gapWrenchVariance_ << Vector3<Scalar>::Constant(sf * sf), Vector3<Scalar>::Constant(st * st);
    if constexpr (kDelay > 0) {
      const bool on = params.aiding.fixDelayS > Scalar(0);
      if (out_.active && !on) flushHorizon();  // the horizon catches up with what is held
      if (!out_.active && on && filter_.initialized()) syncOutput();
      out_.active = on;
    }
  }
  const Params& params() const { return params_; }

  /// Starts the filter at time tUs from a state and covariance.
  /// Rejects a time stamp out of range and a quaternion whose norm is not 1.
  Status initialize(std::int64_t tUs, const State& x0, const Covariance& P0) {
    const Status s = restart(tUs, x0, P0, true);
    if constexpr (kDelay > 0)
      if (s == Status::Ok && out_.active) syncOutput();
    return s;
  }

  /// Starts from an estimate (hand-over from the standard estimator, or any Estimate source).
  Status initialize(const Estimate<Scalar>& e, const InitSigmas<Scalar>& s = InitSigmas<Scalar>{}) {
    State x;
    x.p = e.p;
    x.v = e.v;
    x.q = e.q;  // |q| is checked, then normalised, by the filter
    x.Omega = e.Omega;
    return initialize(e.timeUs, x, covarianceFrom(s));
  }

  /// Starts level and at rest on the ground (stationary initialisation) at position p, heading psi.
  Status initializeStationary(std::int64_t tUs, const Vector3<Scalar>& p, Scalar psi,
                              const InitSigmas<Scalar>& s = InitSigmas<Scalar>{}) {
    Estimate<Scalar> e;
    e.timeUs = tUs;
    e.p = p;
    e.q = quatFromEuler(Scalar(0), Scalar(0), psi);
    return initialize(e, s);
  }

  /// Tachometer step at tUs with the rotor speeds measured then. Zero-order hold, as the
  /// rotors really are driven: predicts to tUs with the wrench of the previous sample, then
  /// forms the wrench for the next interval from omega: the near-hover model (eqs. 2-3) at the
  /// heading-frame velocity estimate, the torque compensation (eq. 4), and the tachometer noise
  /// propagated into its covariance. The first call after initialisation uses omega for both.
  /// An implausible rotor speed is replaced by the rotor's last plausible one (see
  /// RseParams::plausibleSpeedFactor); the call then returns Substituted.
  Status predict(std::int64_t tUs, const RotorSpeeds<Scalar, N>& omega) { return predictFrom(tUs, omega, nullptr); }
  /// The same with a standard deviation per rotor (rad/s) in place of RseParams::tachometerSigma,
  /// e.g. a rotor whose speed comes from the motor model (TachometerMonitor).
  Status predict(std::int64_t tUs, const RotorSpeeds<Scalar, N>& omega, const RotorSpeeds<Scalar, N>& sigma) {
    if (!(sigma.allFinite() && sigma.minCoeff() >= Scalar(0))) return Status::InvalidArgument;
    return predictFrom(tUs, omega, &sigma);
  }
  /// The same with speeds that are the rotors' now, not lagged readings (e.g. the motor model's
  /// while the tachometers are silent): no tachometerDelayS extrapolation.
  Status predictCurrent(std::int64_t tUs, const RotorSpeeds<Scalar, N>& omega, const RotorSpeeds<Scalar, N>& sigma) {
    if (!(sigma.allFinite() && sigma.minCoeff() >= Scalar(0))) return Status::InvalidArgument;
    return predictFrom(tUs, omega, &sigma, true);
  }
  /// The name before API v1 (predict is the estimators' time update; propagate is the process model's).
  [[deprecated("use predict(tUs, omega)")]] Status propagate(std::int64_t tUs, const RotorSpeeds<Scalar, N>& omega) {
    return predict(tUs, omega);
  }
  [[deprecated("use predict(tUs, omega, sigma)")]] Status propagate(std::int64_t tUs,
                                                                    const RotorSpeeds<Scalar, N>& omega,
                                                                    const RotorSpeeds<Scalar, N>& sigma) {
    return predict(tUs, omega, sigma);
  }

 private:
  /// A tachometer sample as the wrench is formed from it: the plausible speeds of the rotors at
  /// tUs (the reading extrapolated by tachometerDelayS), their sigmas (hasSigma; else
  /// RseParams::tachometerSigma), the filtered rotor accelerations and their rates of change
  /// (the front end's state, with variances) and the accelerations at tUs (extrapolated by
  /// tachometerDelayS as the speeds are) that the rotor-inertia torque takes.
  struct RotorSample {
    std::int64_t tUs{0};
    RotorSpeeds<Scalar, N> w{RotorSpeeds<Scalar, N>::Zero()}, sigma{RotorSpeeds<Scalar, N>::Zero()};
    RotorSpeeds<Scalar, N> omegaDot{RotorSpeeds<Scalar, N>::Zero()}, omegaDotVar{RotorSpeeds<Scalar, N>::Zero()};
    RotorSpeeds<Scalar, N> jerk{RotorSpeeds<Scalar, N>::Zero()}, jerkVar{RotorSpeeds<Scalar, N>::Zero()};
    RotorSpeeds<Scalar, N> accel{RotorSpeeds<Scalar, N>::Zero()}, accelVar{RotorSpeeds<Scalar, N>::Zero()};
    bool hasSigma{false};
  };

  Status predictFrom(std::int64_t tUs, const RotorSpeeds<Scalar, N>& omega, const RotorSpeeds<Scalar, N>* sigma,
                     bool current = false) {
    if (!filter_.initialized()) return Status::NotInitialized;
    if (!omega.allFinite()) return Status::NonFinite;
    RotorSpeeds<Scalar, N> w = omega;
    int substitutions[N];
    const bool replaced = plausible(tUs, w, substitutions);
    const RotorSample smp = sampleFrom(tUs, w, sigma, current);
    Status s;
    if constexpr (kDelay > 0)
      s = out_.active ? outputStep(smp) : filterStep(smp);
    else
      s = filterStep(smp);
    if (!accepted(s)) return s;
    omegaDot_ = smp.omegaDot;
    omegaDotVar_ = smp.omegaDotVar;
    jerk_ = smp.jerk;
    jerkVar_ = smp.jerkVar;
    lastOmega_ = w;
    lastOmegaUs_ = tUs;
    for (int i = 0; i < N; ++i) substitutions_[i] = substitutions[i];
    return replaced && s == Status::Ok ? Status::Substituted : s;
  }

  /// The sample the plausible speeds w read at tUs give (current: they are the rotors' now).
  RotorSample sampleFrom(std::int64_t tUs, const RotorSpeeds<Scalar, N>& w, const RotorSpeeds<Scalar, N>* sigma,
                         bool current) const {
    RotorSample smp;
    smp.tUs = tUs;
    smp.omegaDot = omegaDot_;
    smp.omegaDotVar = omegaDotVar_;
    smp.jerk = jerk_;
    smp.jerkVar = jerkVar_;
    const Scalar d = current ? Scalar(0) : params_.tachometerDelayS;
    if (params_.airframe.rotor.rotorInertia > Scalar(0) || d > Scalar(0)) rotorAcceleration(tUs, w, sigma, smp);
    smp.accel = smp.omegaDot;
    smp.accelVar = smp.omegaDotVar;
    if (d > Scalar(0)) {  // the speeds now: the delayed reading extrapolated by its filtered rate
      for (int i = 0; i < N; ++i) {
        const Scalar e = w(i) + d * smp.omegaDot(i);
        smp.w(i) = e > Scalar(0) ? e : Scalar(0);
        const Scalar si = sigma ? (*sigma)(i) : params_.tachometerSigma;
        smp.sigma(i) = std::sqrt(si * si + d * d * smp.omegaDotVar(i));
        smp.accel(i) += d * smp.jerk(i);  // and the accelerations now, the same way
        smp.accelVar(i) += d * d * smp.jerkVar(i);
      }
      smp.hasSigma = true;
    } else {
      smp.w = w;
      if (sigma) smp.sigma = *sigma;
      smp.hasSigma = sigma != nullptr;
    }
    return smp;
  }

  /// Zero-order hold, as the rotors really are driven: predicts the filter to the sample's time
  /// with the wrench of the previous sample, then forms the wrench of the next interval from it.
  Status filterStep(const RotorSample& smp) {
    if (!hasHeld_) formInput(filter_.state(), smp, inputs_[held_]);
    RseInput<Scalar> gap = inputs_[held_];  // used only if a gap is bridged
    gap.covariance.diagonal() += gapWrenchVariance_;
    const Status s = filter_.predict(model_, inputs_[held_], smp.tUs, params_.aiding, &gap);
    if (!accepted(s)) return s;
    ++revision_;
    last_ = held_;  // the slots swap roles: no copy of the inputs
    held_ ^= 1;
    formInput(filter_.state(), smp, inputs_[held_]);
    if constexpr (kDisturbance) holdUncertainty(inputs_[last_], inputs_[held_]);
    hasHeld_ = true;
    return s;
  }

 public:
  /// Filtered rotor accelerations (rad/s^2) the rotor-inertia torque and the delay extrapolation
  /// use (zero without either; RseParams::rotorAccelerationCutoffHz).
  const RotorSpeeds<Scalar, N>& rotorAccelerations() const { return omegaDot_; }

  /// The wrench input the rotor speeds omega give at the current estimate.
  RseInput<Scalar> inputFrom(const RotorSpeeds<Scalar, N>& omega) const {
    RotorSample smp;
    smp.w = omega;
    smp.accel = omegaDot_ + params_.tachometerDelayS * jerk_;
    smp.accelVar = omegaDotVar_ + params_.tachometerDelayS * params_.tachometerDelayS * jerkVar_;
    RseInput<Scalar> in;
    formInput(state(), smp, in);
    return in;
  }

  /// Predicts to tUs with a wrench the caller computed (and its covariance). Not with a delayed
  /// horizon (InvalidArgument): the delay line holds rotor speeds.
  Status predict(std::int64_t tUs, const RseInput<Scalar>& in) {
    if (lined()) return Status::InvalidArgument;
    const Status s = filter_.predict(model_, in, tUs, params_.aiding);
    if (accepted(s)) {
      ++revision_;
      last_ = held_ ^ 1;
      inputs_[last_] = in;
    }
    return s;
  }

  /// Fuses one position + velocity fix (earth frame) stamped tUs (when it was measured); re-acquires
  /// a lost attitude (RseParams::reacquireTiltSigma) from an accepted fix, returning Reanchored.
  /// With a delayed horizon (AidingParams::fixDelayS) a fix stamped after the horizon is held until
  /// the horizon reaches it (Deferred; info is not written, the outcome is deferredStatus()).
  Status updatePositionVelocity(std::int64_t tUs, const Vector3<Scalar>& p, const Vector3<Scalar>& v,
                                Innovation<Scalar, 6>* info = nullptr) {
    if constexpr (kDelay > 0) {
      if (out_.active && filter_.initialized() && validTimeUs(tUs) && tUs > filter_.timeUs()) {
        if (!(p.allFinite() && v.allFinite())) return Status::NonFinite;
        return out_.defer(tUs, &p, &v, Scalar(0), params_.aiding.maxMeasurementLeadUs, fuseHeld());
      }
    }
    return fusePositionVelocity(tUs, p, v, info);
  }

  /// The outcome of the last held fix or heading the horizon fused (Ok before any).
  Status deferredStatus() const { return out_.deferred(); }
  /// Samples the delayed horizon had to take early because its line was full (the Delay
  /// capacity holds less than fixDelayS of samples): late fixes were then fused stale. 0 when
  /// the line is long enough.
  std::uint32_t horizonShortfalls() const { return out_.shortfallCount(); }
  /// How far the filter's horizon is behind the estimate (us; 0 without a delayed horizon).
  std::int64_t horizonLagUs() const { return out_.lagUs(filter_.timeUs()); }
  /// The filter's own state, at its horizon (state() without a delayed horizon).
  const State& horizonState() const { return filter_.state(); }
  /// Re-acquisitions of a lost attitude (Reanchored by a fix, now or when the horizon reached
  /// it) since construction.
  std::uint32_t reacquisitions() const { return reacquisitions_; }

 private:
  Status fusePositionVelocity(std::int64_t tUs, const Vector3<Scalar>& p, const Vector3<Scalar>& v,
                              Innovation<Scalar, 6>* info) {
    if (!attitudeLost() && !outageEnded(tUs)) {
      Innovation<Scalar, 6> local;
      Innovation<Scalar, 6>& inn = info ? *info : local;
      const std::uint32_t jumps = filter_.fixJumps();
      const Status s = filter_.updatePositionVelocity(tUs, p, v, params_.aiding, &inn);
      if (accepted(s)) ++revision_;
      // a reset to the fix that is not a jump of the fixes (a covariance grown beyond the
      // update's reach) restarts the estimate as a re-acquisition does
      if (s == Status::Reanchored && filter_.fixJumps() == jumps) ++reacquisitions_;
      // a rejected fix whose velocity alone is beyond half the gate, or one the update could only
      // fuse by a step beyond its linearisation: the dead-reckoned motion is off (a jump of the
      // fixes themselves is the filter's to hold or re-anchor, AidingParams::fixJumpM)
      if ((s == Status::Rejected && velocityNis(inn) > Scalar(0.5) * params_.aiding.positionVelocityGate) ||
          s == Status::Nonlinear)
        rejectedFixUs_ = tUs;
      return s;
    }
    // Lost: the covariance no longer bounds anything (a fix kilometres off passes its gate), so
    // a fix restarts the filter only when the next one confirms it (consistent position and
    // velocity); until then each is held as the candidate and Rejected.
    if (!confirmsCandidate(tUs, p, v)) {
      candidateUs_ = tUs;
      candidateP_ = p;
      candidateV_ = v;
      return Status::Rejected;
    }
    candidateUs_ = -1;
    // the restart keeps the disturbances as they were before this update (a linearised update
    // with tens of degrees of tilt error drives them far off)
    filter_.completePrediction();
    const State before = filter_.state();
    const Covariance P0 = filter_.covariance();
    // a spin is a divergence, and the disturbances fed it (measured on a real flight: 5 m/s of
    // wind indoors, a torque disturbance of 17 rad/s^2 that spun the restarted filter again)
    const bool spun = !(before.Omega.norm() <= params_.maxBodyRate) || implausibleDisturbance(before);
    // after an outage the disturbances were dead-reckoned with the rest: they restart too
    const bool outage = outageEnded(tUs);
    // The update only books the fix: the restart below replaces its state and covariance. It may
    // be refused by a covariance the fix no longer fits (gated) or that the loss of aiding left
    // too ill-conditioned to update (Singular: measured in float after 150 s without fixes); the
    // confirmed fix restarts the filter all the same. A fix the filter cannot take at all (not
    // finite, stale, out of order) restarts nothing.
    // an outage with a tilt-observing sensor fused until its end (within reacquireAfterS) left the
    // attitude known: only position, velocity and the disturbances restart (measured, x500 under
    // AR-DoS with a magnetometer: a level restart after the outage put the controller's tilt
    // 6-14 deg off while it flew back to its set-point)
    const bool attitudeKept = outage && !spun && !attitudeLost() && tiltAidedUs_ >= 0 &&
                              filter_.timeUs() - tiltAidedUs_ <= durationUs(params_.reacquireAfterS);
    const Status s = filter_.updatePositionVelocity(tUs, p, v, params_.aiding, info);
    if (!accepted(s) && s != Status::Rejected && s != Status::Nonlinear && s != Status::Singular) return s;
    ++revision_;
    return reacquire(before, P0, !spun && !outage, attitudeKept, p, v);
  }

 public:
  /// Position/velocity resets at a jump of the fixes (AidingParams::fixJumpM) since construction.
  std::uint32_t fixJumps() const { return filter_.fixJumps(); }
  /// The scale its fixes' position sigma is fused with, learned from them (AidingParams::maxFixNoiseScale).
  Scalar fixNoiseScale() const { return filter_.fixNoiseScale(); }
  /// The same for the velocity sigma.
  Scalar fixVelocityNoiseScale() const { return filter_.fixVelocityNoiseScale(); }
  /// Compass headings that jumped out of their gate (AidingParams::headingJumpHoldUs) since construction.
  std::uint32_t headingJumps() const { return filter_.headingJumps(); }
  /// Whether the compass is held as jumped now (Debiased or rejected; AidingParams::headingJumpHoldUs).
  bool headingHeld() const { return filter_.headingHeld(); }
  /// Turns the estimate about the vertical by dPsi and its earth yaw rate by dYawRate
  /// (AidedFilter::turnHeading): a compass found drifting (HeadingVote) turned it. A delayed
  /// horizon (Delay > 0) is not turned: InvalidArgument. torque: the torque disturbance to put
  /// back as well (disturbance-aware model; the compass moves it too).
  Status turnHeading(Scalar dPsi, Scalar dYawRate, const Vector3<Scalar>* torque = nullptr) {
    if constexpr (kDelay > 0) {
      (void)dPsi, (void)dYawRate, (void)torque;
      return Status::InvalidArgument;
    } else {
      const Status s = filter_.turnHeading(dPsi, dYawRate, torque);
      if (s == Status::Ok) ++revision_;
      return s;
    }
  }

  /// The wind estimate beyond RseParams::maxWindSpeed, or the horizontal force disturbance
  /// beyond maxForceDisturbance (disturbance-aware model).
  bool implausibleDisturbance(const State& x) const {
    if constexpr (kDisturbance) {
      const Scalar w = params_.maxWindSpeed;
      const Scalar f = params_.maxForceDisturbance * params_.airframe.mass * kGravity<Scalar>;
      return (w > Scalar(0) && !(x.wind.template head<2>().squaredNorm() <= w * w)) ||
             (f > Scalar(0) && !(x.force.template head<2>().squaredNorm() <= f * f));
    } else {
      (void)x;
      return false;
    }
  }

  /// The velocity part of a position/velocity innovation, nu_v^T S_vv^-1 nu_v (0 if S_vv is not
  /// positive definite).
  static Scalar velocityNis(const Innovation<Scalar, 6>& inn) {
    SmallCholesky<Scalar, 3> chol;
    if (!chol.compute(inn.S.template block<3, 3>(3, 3))) return Scalar(0);
    return chol.solveLower(Eigen::Matrix<Scalar, 3, 1>(inn.nu.template tail<3>())).squaredNorm();
  }

  /// A fix stamped tUs ends an outage longer than RseParams::reacquireAfterS, or a run of fixes
  /// whose velocity the gate rejected longer than reacquireAfterRejectedS.
  bool outageEnded(std::int64_t tUs) const {
    if (!filter_.initialized() || !validTimeUs(tUs)) return false;
    const std::int64_t last = filter_.lastFixUs();
    Scalar after = params_.reacquireAfterS;
    const Scalar rejected = params_.reacquireAfterRejectedS;
    if (rejectedFixUs_ > last && rejected > Scalar(0) && !(rejected >= after && after > Scalar(0))) after = rejected;
    if (!(after > Scalar(0))) return false;
    return tUs > last && tUs - last > durationUs(after);
  }

  /// The attitude counts as lost: the tilt's standard deviation beyond
  /// RseParams::reacquireTiltSigma, or the body-rate estimate beyond maxBodyRate (a torque-model
  /// error integrated into a spin that no fix pulls back: measured on real 5-inch flights,
  /// 60-150 rad/s for seconds), or a disturbance beyond maxWindSpeed or maxForceDisturbance. The next confirmed fix
  /// re-acquires it; 0 reacquireTiltSigma: never.
  bool attitudeLost() const {
    if (!filter_.initialized() || !(params_.reacquireTiltSigma > Scalar(0))) return false;
    if (!(filter_.state().Omega.norm() <= params_.maxBodyRate) || implausibleDisturbance(filter_.state())) return true;
    const Covariance& P = filter_.covariance();
    constexpr int a = State::kAtt;
    const Scalar tilt = P(a, a) + P(a + 1, a + 1);
    return !(tilt <= params_.reacquireTiltSigma * params_.reacquireTiltSigma);
  }

  /// Fuses one compass heading (rad) stamped tUs; held for a delayed horizon as a fix is.
  Status updateHeading(std::int64_t tUs, Scalar psi, Innovation<Scalar, 1>* info = nullptr) {
    if constexpr (kDelay > 0) {
      if (out_.active && filter_.initialized() && validTimeUs(tUs) && tUs > filter_.timeUs()) {
        if (!std::isfinite(psi)) return Status::NonFinite;
        return out_.defer(tUs, nullptr, nullptr, psi, params_.aiding.maxMeasurementLeadUs, fuseHeld());
      }
    }
    return fuseHeading(tUs, psi, info);
  }

 private:
  Status fuseHeading(std::int64_t tUs, Scalar psi, Innovation<Scalar, 1>* info) {
    const Status s = filter_.updateHeading(tUs, psi, params_.aiding, info);
    if (accepted(s)) ++revision_;
    return s;
  }

 public:
  /// Fuses one measurement of any model (a barometer, a range finder, ...; mars/concepts.hpp) on
  /// the caller's channel: see AidedFilter::update.
  /// A measurement that observes the tilt (a 3-axis magnetometer; see observesTilt) keeps the
  /// attitude through a GPS outage: the re-acquisition after it keeps the attitude and body rate.
  /// With a delayed horizon one stamped after the horizon is held until the horizon reaches it
  /// (Deferred; info not written; the channel must outlive it), as a fix is; one too large for
  /// the horizon's payload slots is fused on arrival and counted (unheldMeasurements()).
  template <typename Meas, int M = Meas::Dim>
  Status update(std::int64_t tUs, const Meas& model, const typename Meas::Measurement& z,
                const Eigen::Matrix<Scalar, M, M>& R, MeasurementChannel<Scalar>& channel,
                Innovation<Scalar, M>* info = nullptr) {
    if constexpr (kDelay > 0) {
      Status s = Status::Ok;
      if (out_.active && filter_.initialized() && validTimeUs(tUs) && tUs > filter_.timeUs() &&
          out_.holdMeasurement(tUs, model, z, R, channel, &fuseHeldMeasurement<Meas, M>, fuseHeld(), s))
        return s;
    }
    return fuseMeasurement(tUs, model, z, R, channel, info);
  }
  /// Measurements of any model fused on arrival by a delayed horizon because they were too large
  /// to hold (detail::DelayedHorizon::kPayloadBytes); 0 without a delayed horizon.
  std::uint32_t unheldMeasurements() const { return out_.unheldCount(); }

 private:
  template <typename Meas, int M>
  Status fuseMeasurement(std::int64_t tUs, const Meas& model, const typename Meas::Measurement& z,
                         const Eigen::Matrix<Scalar, M, M>& R, MeasurementChannel<Scalar>& channel,
                         Innovation<Scalar, M>* info) {
    const bool tilt = filter_.initialized() && observesTilt(model, R);
    const Status s = filter_.update(model, z, R, tUs, channel, info);
    if (accepted(s)) {
      ++revision_;
      if (tilt && (s == Status::Ok || s == Status::Ungated)) tiltAidedUs_ = tUs;
    }
    return s;
  }
  /// The horizon's fusion of a held measurement of any model (DelayedHorizon::deferMeasurement).
  template <typename Meas, int M> static Status fuseHeldMeasurement(void* self, const void* payload) {
    const auto& h = *static_cast<const detail::HeldMeasurement<MeasurementChannel<Scalar>, Meas, M>*>(payload);
    return static_cast<ResilientEstimator*>(self)->fuseMeasurement(h.tUs, h.model, h.z, h.R, *h.channel,
                                                                   static_cast<Innovation<Scalar, M>*>(nullptr));
  }

 public:
  /// Whether one sample of model with noise R pins the tilt at the current estimate tighter than
  /// the re-acquisition's attitude sigma: the information of its Jacobian's attitude columns
  /// about rotations normal to the vertical, trace(Ht^T R^-1 Ht) >= 1 / reacquire.attitude^2.
  /// A heading (it observes rotation about the vertical only) and a barometer do not; a
  /// magnetometer's field direction does wherever the field is not vertical.
  template <typename Meas, int M = Meas::Dim>
  bool observesTilt(const Meas& model, const Eigen::Matrix<Scalar, M, M>& R) const {
    Eigen::Matrix<Scalar, M, State::DoF> H;
    model.predict(filter_.state(), &H);
    SmallCholesky<Scalar, M> chol;
    if (!H.allFinite() || !chol.compute(R)) return false;
    const Vector3<Scalar> down = filter_.state().q.conjugate() * Vector3<Scalar>::UnitZ();  // body frame
    Eigen::Matrix<Scalar, M, 3> Ht = H.template middleCols<3>(State::kAtt);
    Ht -= (Ht * down) * down.transpose();  // without the part about the vertical (heading)
    const Scalar information = chol.solveLower(Ht).squaredNorm();
    const Scalar s = params_.reacquire.attitude;
    return information >= Scalar(1) / (s * s);
  }

  /// The current estimate (q, Omega, p, v) at the state time.
  Estimate<Scalar> estimate() const {
    Estimate<Scalar> e;
    const State& x = state();
    e.timeUs = timeUs();
    e.p = x.p;
    e.v = x.v;
    e.q = x.q;
    e.Omega = x.Omega;
    e.valid = filter_.initialized();
    return e;
  }

  /// The estimate at timeUs(): with a delayed horizon the output predictor's (horizonState() is
  /// the filter's).
  const State& state() const {
    if constexpr (kDelay > 0)
      if (out_.active) return out_.x;
    return filter_.state();
  }
  /// The filter's covariance (with a delayed horizon, as of the horizon).
  const Covariance& covariance() const { return filter_.covariance(); }
  /// The wrench (and covariance) used by the last accepted prediction (of the estimate).
  const RseInput<Scalar>& lastInput() const {
    if constexpr (kDelay > 0)
      if (out_.active) return outIn_.in[outIn_.last];
    return inputs_[last_];
  }
  /// The wrench acting now: formed from the latest tachometer sample, held until the next.
  const RseInput<Scalar>& currentInput() const {
    if constexpr (kDelay > 0)
      if (out_.active) return outIn_.in[outIn_.held];
    return inputs_[held_];
  }
  /// Whether a tachometer sample has arrived since initialisation (currentInput() is valid).
  bool hasInput() const {
    if constexpr (kDelay > 0)
      if (out_.active) return outIn_.hasHeld;
    return hasHeld_;
  }
  /// Time of the estimate (of the newest tachometer sample with a delayed horizon).
  std::int64_t timeUs() const {
    if constexpr (kDelay > 0)
      if (out_.active) return out_.tUs;
    return filter_.timeUs();
  }
  /// Stamp of the last fused position/velocity fix (initialisation and re-acquisition count).
  std::int64_t lastFixUs() const { return filter_.lastFixUs(); }
  bool initialized() const { return filter_.initialized(); }
  /// Health: the filter's own (AidedFilter::health); Diverged beyond maxBodyRate and while the
  /// attitude is lost (attitudeLost()).
  Health health() const {
    const Health h = filter_.health(params_.aiding);
    if (filter_.initialized() && !(filter_.state().Omega.norm() <= params_.maxBodyRate)) return Health::Diverged;
    if (attitudeLost()) return Health::Diverged;  // without fixes the attitude is unknown: do not fly on it
    return h;
  }
  /// The position/velocity NIS per degree of freedom, averaged over fixes.
  Scalar averageNis() const { return filter_.averageNis(); }

  /// Initial covariance: the sigmas for p, v, attitude and Omega; the disturbance states
  /// start at their initial standard deviations (RseDisturbanceNoise).
  Covariance covarianceFrom(const InitSigmas<Scalar>& s) const {
    Eigen::Matrix<Scalar, State::DoF, 1> sig;
    sig.template head<12>() << Vector3<Scalar>::Constant(s.position), Vector3<Scalar>::Constant(s.velocity),
        Vector3<Scalar>::Constant(s.attitude), Vector3<Scalar>::Constant(s.rate);
    if constexpr (kDisturbance) sig.template tail<9>() = disturbance_.initialSigma();
    return detail::diagonalCovariance<State, State::DoF>(sig);
  }

  /// Counts accepted changes of the estimate (initialisation, predictions, updates): what
  /// depends on the estimate alone (ImuPrediction) need be formed again only when it changes.
  std::uint32_t revision() const { return revision_; }
  /// Counts changes of covariance() (Ekf::covarianceRevision): with a propagation interval k the
  /// covariance, and what is formed from it (imuPrediction's covariance), changes every k-th
  /// prediction and at each update.
  std::uint32_t covarianceRevision() const { return filter_.covarianceRevision(); }

  /// Estimated wind (earth frame, m/s), force (body, N) and torque (body, N m) disturbances;
  /// zero for the paper's model.
  Vector3<Scalar> wind() const {
    if constexpr (kDisturbance)
      return state().wind;
    else
      return Vector3<Scalar>::Zero();
  }
  Vector3<Scalar> forceDisturbance() const {
    if constexpr (kDisturbance)
      return state().force;
    else
      return Vector3<Scalar>::Zero();
  }
  Vector3<Scalar> torqueDisturbance() const {
    if constexpr (kDisturbance)
      return state().torque;
    else
      return Vector3<Scalar>::Zero();
  }

  /// h_r (Sec. III-B) from the current estimate and the wrench acting now, and its covariance
  /// H P H^T plus the wrench's force covariance / m^2. h_gyro = Omega; h_acc = (f + d_f +
  /// R^T f_a(a)) / m with f the held wrench at the current air velocity a (disturbance model), or
  /// (f + R^T f_a(v)) / m (paper); with the IMU off the centre of mass (Airframe::imuPosition r)
  /// plus Omega_dot x r + Omega x (Omega x r), Omega_dot the rigid body's from the held torque
  /// (and d_tau), its sensitivities to Omega and d_tau and the torque's covariance entering the
  /// band (not its small velocity sensitivity). Invalid before the first tachometer sample.
  /// Without withCovariance only the means (gyro, accel, q) are formed, the covariances left zero.
  ImuPrediction<Scalar> imuPrediction(bool withCovariance = true) const {
    ImuPrediction<Scalar> out;
    if (!filter_.initialized() || !hasInput()) return out;
    const State& x = state();
    const RseInput<Scalar>& in = currentInput();
    const Scalar m = params_.airframe.mass;
    const Matrix3<Scalar> Rt = x.q.toRotationMatrix().transpose();
    Vector3<Scalar> a = x.v, f = in.u.force;
    Matrix3<Scalar> Hv = Matrix3<Scalar>::Zero();  // d h_acc / d v
    if constexpr (kDisturbance) {
      a = Model::airVelocity(x);
      f += in.velocityJacobian.template topRows<3>() * (a - in.airVelocity) + x.force;
      Hv = in.velocityJacobian.template topRows<3>() / m;
    }
    const Vector3<Scalar> drag = Rt * params_.airframe.drag.force(a);
    out.gyro = x.Omega;
    out.accel = (f + drag) / m;
    // the lever arm of an IMU off the centre of mass
    const Vector3<Scalar>& rI = params_.airframe.imuPosition;
    const bool lever = (rI.array() != Scalar(0)).any();
    Matrix3<Scalar> Kt = Matrix3<Scalar>::Zero();
    if (lever) {
      Vector3<Scalar> tau = in.u.torque;
      if constexpr (kDisturbance) {
        Kt = in.rateJacobian.template bottomRows<3>();
        tau +=
            in.velocityJacobian.template bottomRows<3>() * (a - in.airVelocity) + Kt * (x.Omega - in.rate) + x.torque;
      }
      const Vector3<Scalar> OmDot = model_.body.inertiaInv * (tau - x.Omega.cross(model_.body.inertia * x.Omega));
      out.accel += OmDot.cross(rI) + x.Omega.cross(x.Omega.cross(rI));
    }
    Hv += Rt * params_.airframe.drag.jacobian(a) / m;
    out.q = x.q;
    if (!withCovariance) {
      out.valid = out.gyro.allFinite() && out.accel.allFinite();
      return out;
    }
    const Matrix3<Scalar> Ha = skew(Vector3<Scalar>(drag / m));  // d(R^T f_a)/d theta = [R^T f_a]x
    // accelerometer rows: blocks (attitude Ha, velocity Hv, wind -Hv P, force I/m)
    constexpr int kB = State::DoF / 3;
    Matrix3<Scalar> H[kB];
    bool nz[kB];
    for (int b = 0; b < kB; ++b) nz[b] = false;
    H[State::kAtt / 3] = Ha, nz[State::kAtt / 3] = true;
    H[State::kVel / 3] = Hv, nz[State::kVel / 3] = true;
    if constexpr (kDisturbance) {
      Matrix3<Scalar> Hw = -Hv;
      Hw.col(2).setZero();
      H[State::kWind / 3] = Hw, nz[State::kWind / 3] = true;
      H[State::kForce / 3] = Matrix3<Scalar>::Identity() / m, nz[State::kForce / 3] = true;
    }
    Matrix3<Scalar> A = Matrix3<Scalar>::Zero();  // d lever / d torque = -[r]x J^-1
    if (lever) {
      const Matrix3<Scalar>& J = model_.body.inertia;
      A = -skew(rI) * model_.body.inertiaInv;
      // d lever / d Omega: A (K_t + [J Omega]x - [Omega]x J) + (Omega . r) I + Omega r^T - 2 r Omega^T
      Matrix3<Scalar> Hr = A * (Kt + skew(Vector3<Scalar>(J * x.Omega)) - skew(x.Omega) * J);
      Hr += x.Omega.dot(rI) * Matrix3<Scalar>::Identity() + x.Omega * rI.transpose() -
            Scalar(2) * rI * x.Omega.transpose();
      H[State::kRate / 3] = Hr, nz[State::kRate / 3] = true;
      if constexpr (kDisturbance) H[State::kTorque / 3] = A, nz[State::kTorque / 3] = true;
    }
    const Covariance& P = filter_.covariance();
    constexpr int r = State::kRate;
    Matrix3<Scalar> Saa = Matrix3<Scalar>::Zero(), Sga = Matrix3<Scalar>::Zero();
    for (int i = 0; i < kB; ++i) {
      if (!nz[i]) continue;
      Matrix3<Scalar> HP = Matrix3<Scalar>::Zero();  // sum_j H_j P_ji, then (.) H_i^T
      for (int j = 0; j < kB; ++j)
        if (nz[j]) HP += H[j] * P.template block<3, 3>(3 * j, 3 * i);
      Saa += HP * H[i].transpose();
      Sga += P.template block<3, 3>(r, 3 * i) * H[i].transpose();
      if (i == State::kAtt / 3) out.attitudeCross.template bottomRows<3>() = HP;
    }
    out.attitudeCross.template topRows<3>() = P.template block<3, 3>(r, State::kAtt);
    out.covariance.template block<3, 3>(0, 0) = P.template block<3, 3>(r, r);
    out.covariance.template block<3, 3>(0, 3) = Sga;
    out.covariance.template block<3, 3>(3, 0) = Sga.transpose();
    out.covariance.template block<3, 3>(3, 3) = Saa + in.covariance.template block<3, 3>(0, 0) / (m * m);
    if (lever) {  // the wrench's torque through the lever arm, and its correlation with the force
      const Matrix3<Scalar> Cft = in.covariance.template block<3, 3>(0, 3) * A.transpose() / m;
      out.covariance.template block<3, 3>(3, 3) +=
          A * in.covariance.template block<3, 3>(3, 3) * A.transpose() + Cft + Cft.transpose();
    }
    out.attitudeCovariance = P.template block<3, 3>(State::kAtt, State::kAtt);
    if (lined()) {
      // a delayed horizon's covariance is as of the horizon: over the lag L the output predictor
      // integrates the torque's uncertainty into the rate, and the rate's into the attitude. The
      // modelled torque's relative error (RseParams::torqueModelError) and the torque
      // disturbance's uncertainty are biases over tenths of a second: L^2; the rest of the
      // wrench's (tachometer noise, the hold) is white per sample: L dt. (All as a bias widened
      // the band to 0.11 rad/s at 200 ms of lag in hover, where the rate error was 0.04.)
      const Scalar lag = Scalar(double(horizonLagUs()) * 1e-6);
      const Scalar dt = lag / Scalar(out_.size() > 0 ? out_.size() : 1);  // the sample period
      Matrix3<Scalar> bias = Matrix3<Scalar>::Zero();
      Matrix3<Scalar> white = in.covariance.template block<3, 3>(3, 3);
      if constexpr (kDisturbance) {
        const Scalar e = params_.torqueModelError;
        for (int k = 0; k < 3; ++k) bias(k, k) = e * e * in.u.torque(k) * in.u.torque(k);
        white -= bias;
        bias += P.template block<3, 3>(State::kTorque, State::kTorque);
      }
      const Matrix3<Scalar>& Ji = model_.body.inertiaInv;
      const Matrix3<Scalar> St = (lag * lag) * bias + (lag * dt) * white;
      const Matrix3<Scalar> Srate = Ji * St * Ji.transpose();
      out.covariance.template block<3, 3>(0, 0) += Srate;
      out.attitudeCovariance += (lag * lag) * (P.template block<3, 3>(r, r) + Scalar(0.25) * Srate);
    }
    out.valid = out.gyro.allFinite() && out.accel.allFinite() && out.covariance.allFinite() &&
                out.attitudeCovariance.allFinite();
    return out;
  }

 private:
  /// The fix (tUs, p, v) continues the held candidate: at most 1 s later, position within
  /// 1 m + 1 m/s * dt of the candidate's extrapolation, velocity within 1 m/s + 10 m/s^2 * dt.
  bool confirmsCandidate(std::int64_t tUs, const Vector3<Scalar>& p, const Vector3<Scalar>& v) const {
    if (candidateUs_ < 0 || tUs <= candidateUs_ || tUs - candidateUs_ > 1000000) return false;
    const Scalar dt = Scalar(tUs - candidateUs_) * Scalar(1e-6);
    const Vector3<Scalar> dp = p - (candidateP_ + Scalar(0.5) * (candidateV_ + v) * dt);
    return dp.norm() <= Scalar(1) + dt && (v - candidateV_).norm() <= Scalar(1) + Scalar(10) * dt;
  }

  /// Restarts level at the fix (p, v), with the heading and its variance of
  /// `before` / P0 and, with keepDisturbances, its disturbances (else their priors; see
  /// RseParams::reacquireTiltSigma).
  Status reacquire(const State& before, const Covariance& P0, bool keepDisturbances, bool keepAttitude,
                   const Vector3<Scalar>& p, const Vector3<Scalar>& v) {
    State x = before;
    // the fix itself: one linearised update from a state far off corrects it only in part
    // (measured after a 10 s GPS outage: 61 m/s of vertical velocity error became 8 m/s)
    x.p = p;
    x.v = v;
    Covariance P = covarianceFrom(params_.reacquire);
    constexpr int a = State::kAtt;
    static_assert(State::kRate == a + 3, "attitude and rate are adjacent");
    if (keepAttitude) {  // attitude and rate as they were, uncorrelated with the rest
      P.template block<6, 6>(a, a) = P0.template block<6, 6>(a, a);
    } else {
      x.q = quatFromEuler(Scalar(0), Scalar(0), yawOf(before.q));
      x.Omega.setZero();
      if (P0(a + 2, a + 2) > P(a + 2, a + 2)) P(a + 2, a + 2) = P0(a + 2, a + 2);  // the heading fix follows
    }
    if constexpr (kDisturbance) {
      constexpr int d = State::kWind, n = State::DoF - State::kWind;
      if (keepDisturbances) {
        P.template block<n, n>(d, d) = P0.template block<n, n>(d, d);
      } else {
        x.wind.setZero();
        x.force.setZero();
        if (keepAttitude) {  // the torque disturbance acts on the attitude, which stayed observed
          constexpr int t = State::kTorque;
          P.template block<3, 3>(t, t) = P0.template block<3, 3>(t, t);
          P.template block<6, 3>(a, t) = P0.template block<6, 3>(a, t);
          P.template block<3, 6>(t, a) = P0.template block<3, 6>(t, a);
        } else {
          x.torque.setZero();
        }
      }
    }
    // a delayed horizon restarts the filter alone: the tachometer stream and the line go on
    const Status s = restart(filter_.timeUs(), x, P, !lined());
    if (s != Status::Ok) return s;
    ++reacquisitions_;
    return Status::Reanchored;
  }

  /// (Re-)starts the filter; frontEnd: the tachometer stream's state too (rotor accelerations,
  /// plausibility).
  Status restart(std::int64_t tUs, const State& x0, const Covariance& P0, bool frontEnd) {
    const Status s = filter_.initialize(tUs, x0, P0);
    if (s == Status::Ok) {
      hasHeld_ = false;
      if (frontEnd) {
        lastOmegaUs_ = -1;
        omegaDot_.setZero();
        omegaDotVar_.setZero();
        jerk_.setZero();
        jerkVar_.setZero();
        for (int& k : substitutions_) k = 0;
      }
      tiltAidedUs_ = -1;
      candidateUs_ = -1;
      rejectedFixUs_ = -1;
      ++revision_;
    }
    return s;
  }

  bool lined() const {
    if constexpr (kDelay > 0)
      return out_.active;
    else
      return false;
  }

  // ---- the delayed horizon (Delay > 0 and AidingParams::fixDelayS > 0)
  // The filter (state, covariance, health) runs fixDelayS behind the newest tachometer sample;
  // each sample waits in the line until the horizon reaches it. The output predictor carries
  // the estimate to now with the rotor model alone (state only) and is corrected after each
  // horizon step (detail::DelayedHorizon).

  // a member template: an explicit instantiation of the class without a line leaves it out
  template <int D = Delay> void syncOutput() {
    out_.reset(filter_.state(), filter_.timeUs());
    outIn_.in[0] = inputs_[0];
    outIn_.in[1] = inputs_[1];
    outIn_.held = held_;
    outIn_.last = last_;
    outIn_.hasHeld = hasHeld_;
  }

  /// The output predictor's step to the sample's time (the clock rules of AidedFilter::predict),
  /// then the line takes the sample and the horizon follows.
  template <int D = Delay> Status outputStep(const RotorSample& smp) {
    const AidingParams<Scalar>& a = params_.aiding;
    int steps = 1;
    const Status c = out_.admit(smp.tUs, a.maxDt, a.maxBridgeS, steps);
    if (c != Status::Ok) return c;
    out_.makeRoom(horizon());  // a full line passes its oldest sample to the horizon early
    OutputInputs& o = outIn_;
    if (!o.hasHeld) formInput(out_.x, smp, o.in[o.held]);
    const Scalar dt = Scalar(double(smp.tUs - out_.tUs) * 1e-6) / Scalar(steps > 0 ? steps : 1);
    State x = out_.x;
    for (int k = 0; k < steps; ++k) x = model_.propagate(x, o.in[o.held], dt, nullptr, nullptr);
    if (!x.allFinite()) return Status::NonFinite;
    out_.push(x, smp.tUs, smp);
    ++revision_;
    o.last = o.held;
    o.held ^= 1;
    formInput(out_.x, smp, o.in[o.held]);
    if constexpr (kDisturbance) holdUncertainty(o.in[o.last], o.in[o.held]);
    o.hasHeld = true;
    out_.advance(durationUs(a.fixDelayS), horizon());
    return steps > 1 ? Status::Bridged : steps == 0 ? Status::Reanchored : Status::Ok;
  }

  /// The horizon's step to a line entry: the held measurements due before it, the filter's
  /// prediction, the output's correction.
  template <int D = Delay> auto horizon() {
    return [this](const auto& e) {
      out_.fuseDue(e.tUs - 1, fuseHeld());
      const Status s = filterStep(e.sample);
      if (accepted(s) && filter_.timeUs() == e.tUs && out_.correct(filter_.state(), e)) ++revision_;
    };
  }
  /// The horizon's fusion of a held fix or heading.
  template <int D = Delay> auto fuseHeld() {
    return [this](const detail::HeldAiding<Scalar>& m) {
      if (m.fuse) return m.fuse(this, out_.payload(m.slot));
      return m.heading ? fuseHeading(m.tUs, m.psi, nullptr) : fusePositionVelocity(m.tUs, m.p, m.v, nullptr);
    };
  }
  template <int D = Delay> void flushHorizon() { out_.flush(horizon(), fuseHeld()); }

  /// Writes the wrench of the sample smp at the estimate x into in (formed in place: no copy of
  /// the 6x6 covariance).
  void formInput(const State& x, const RotorSample& smp, RseInput<Scalar>& in) const {
    const RotorSpeeds<Scalar, N>& omega = smp.w;
    const RotorSpeeds<Scalar, N>* sigma = smp.hasSigma ? &smp.sigma : nullptr;
    Scalar c, s;
    headingCosSin(x.q, c, s);
    Vector3<Scalar> air = x.v;
    if constexpr (kDisturbance) air = Model::airVelocity(x);
    const Vector3<Scalar> vH = earthToHeading(air, c, s);
    Eigen::Matrix<Scalar, 6, N> G;
    if constexpr (kDisturbance) {
      if (params_.fullRotorModel) {
        // eq. (1) at the RSE's own attitude and rate: body-frame air velocity R^T a
        const Matrix3<Scalar> Rt = x.q.toRotationMatrix().transpose();
        in.u = wrench_(omega, Vector3<Scalar>(Rt * air), x.Omega, G);
        in.velocityJacobian = wrench_.velocityJacobian(omega) * Rt;  // d[f; tau]/d a
        in.rateJacobian = wrench_.rateJacobian(omega);
      } else {
        // eq. (2) at the heading-frame air velocity, R_z^T = d vH / d a
        in.u = wrench_(omega, vH, G);
        const Eigen::Matrix<Scalar, 6, 3> JH = wrench_.velocityJacobian(omega);
        in.velocityJacobian.col(0) = c * JH.col(0) - s * JH.col(1);
        in.velocityJacobian.col(1) = s * JH.col(0) + c * JH.col(1);
        in.velocityJacobian.col(2) = JH.col(2);
        in.rateJacobian.setZero();
      }
      // eq. (4) acts on the heading-frame velocity: d(K_cp vH)/d a = K_cp R_z^T
      const Matrix3<Scalar>& K = params_.compensation.Kcp;
      in.velocityJacobian.template block<3, 1>(3, 0) += c * K.col(0) - s * K.col(1);
      in.velocityJacobian.template block<3, 1>(3, 1) += s * K.col(0) + c * K.col(1);
      in.velocityJacobian.template block<3, 1>(3, 2) += K.col(2);
      in.airVelocity = air;
      in.rate = x.Omega;
    } else {
      in.u = wrench_(omega, vH, G);
    }
    in.u.torque = params_.compensation.apply(in.u.torque, vH);
    const Scalar Jr = params_.airframe.rotor.rotorInertia;
    if (Jr > Scalar(0)) {
      // the rotors' angular momentum, -(dh/dt + Omega x h): its sensitivities to the body rate
      // (J_r [h]x) and to each rotor speed (-J_r Omega x n_i); the filtered acceleration's noise
      // is added below
      const auto& rotors = params_.airframe.rotors;
      in.u.torque += rotorMomentTorque(params_.airframe.rotor, rotors, omega, smp.accel, x.Omega);
      Vector3<Scalar> h = Vector3<Scalar>::Zero();
      for (int i = 0; i < N; ++i) {
        const Vector3<Scalar> n = rotors[std::size_t(i)].epsilon * rotors[std::size_t(i)].normal;
        h += omega(i) * n;
        G.template block<3, 1>(3, i) -= Jr * x.Omega.cross(n);
      }
      if constexpr (kDisturbance)
        if (params_.fullRotorModel) in.rateJacobian.template bottomRows<3>() += Jr * skew(h);
    }
    // covariance sigma^2 G G^T column by column (sum_i G(j, i) G.col(i)): exactly symmetric,
    // as both triangles sum the same products in the same order
    if (sigma) {  // the same with G's columns scaled by the rotors' sigmas
      for (int i = 0; i < N; ++i) G.col(i) *= (*sigma)(i);
      for (int j = 0; j < 6; ++j) {
        Eigen::Matrix<Scalar, 6, 1> cj = G(j, 0) * G.col(0);
        for (int i = 1; i < N; ++i) cj += G(j, i) * G.col(i);
        in.covariance.col(j) = cj;
      }
    } else {
      const Scalar var = params_.tachometerSigma * params_.tachometerSigma;
      for (int j = 0; j < 6; ++j) {
        Eigen::Matrix<Scalar, 6, 1> cj = G(j, 0) * G.col(0);
        for (int i = 1; i < N; ++i) cj += G(j, i) * G.col(i);
        in.covariance.col(j) = var * cj;
      }
    }
    if (Jr > Scalar(0))
      for (int i = 0; i < N; ++i) {
        const auto& g = params_.airframe.rotors[std::size_t(i)];
        const Vector3<Scalar> n = (Jr * g.epsilon) * g.normal;
        in.covariance.template bottomRightCorner<3, 3>() += smp.accelVar(i) * n * n.transpose();
      }
  }

  /// The filtered rotor accelerations for the sample w at tUs (RseParams::rotorAccelerationCutoffHz)
  /// and their rates of change (the same low-pass of their difference quotient), with variances:
  /// of white speed noise sigma, the low-pass y += alpha (dw/dt - y) leaves 2 alpha^2 sigma^2 /
  /// ((2 - alpha) dt^2), the same low-pass of dy/dt 2 alpha^4 (4 - alpha) sigma^2 / ((2 - alpha)^3
  /// dt^4). A restart (the first sample, a gap) takes the raw quotient and no rate of change.
  void rotorAcceleration(std::int64_t tUs, const RotorSpeeds<Scalar, N>& w, const RotorSpeeds<Scalar, N>* sigma,
                         RotorSample& smp) const {
    using std::exp;
    const Scalar dt = lastOmegaUs_ >= 0 && tUs > lastOmegaUs_ ? Scalar(double(tUs - lastOmegaUs_) * 1e-6) : Scalar(0);
    if (!(dt > Scalar(0))) {  // the first sample: nothing to differentiate
      smp.omegaDot.setZero();
      smp.omegaDotVar.setZero();
      smp.jerk.setZero();
      smp.jerkVar.setZero();
      return;
    }
    const Scalar fc = params_.rotorAccelerationCutoffHz;
    const bool restart = dt > params_.rotorAccelerationMaxGapS;
    const Scalar alpha = restart || !(fc > Scalar(0)) ? Scalar(1) : Scalar(1) - exp(-Scalar(2 * EIGEN_PI) * fc * dt);
    const Scalar a2 = alpha * alpha, c = Scalar(2) - alpha;
    const Scalar quotientVar = Scalar(2) / (dt * dt);  // per sigma^2, unfiltered
    const Scalar rateVar = quotientVar * a2 / c;
    const Scalar jerkVar = rateVar * a2 * (Scalar(4) - alpha) / (c * c * dt * dt);
    for (int i = 0; i < N; ++i) {
      const Scalar raw = (w(i) - lastOmega_(i)) / dt;
      const Scalar s2 = sigma ? (*sigma)(i) * (*sigma)(i) : params_.tachometerSigma * params_.tachometerSigma;
      if (restart) {
        smp.omegaDot(i) = raw;
        smp.omegaDotVar(i) = quotientVar * s2;
        smp.jerk(i) = Scalar(0);
        smp.jerkVar(i) = Scalar(0);
        continue;
      }
      const Scalar step = alpha * (raw - smp.omegaDot(i));
      smp.omegaDot(i) += step;
      smp.omegaDotVar(i) = rateVar * s2;
      smp.jerk(i) += alpha * (step / dt - smp.jerk(i));
      smp.jerkVar(i) = jerkVar * s2;
    }
  }

  /// Model-error terms of the next interval's wrench covariance. The wrench is held between
  /// tachometer samples while the rotors keep changing: the held value is off by up to the change
  /// the next sample will show, taken as the last change du, uniformly distributed over the
  /// interval: covariance += du du^T / 3 (widens the residual's band and the rate uncertainty in
  /// aggressive flight, nothing in hover). The modelled torque has a relative error
  /// (RseParams::torqueModelError): covariance += diag(e tau)^2 on the torque axes.
  void holdUncertainty(const RseInput<Scalar>& previous, RseInput<Scalar>& next) const {
    const Scalar e = params_.torqueModelError;
    if (e > Scalar(0))
      for (int k = 0; k < 3; ++k) next.covariance(3 + k, 3 + k) += e * e * next.u.torque(k) * next.u.torque(k);
    if (!(params_.holdUncertainty > Scalar(0))) return;
    Eigen::Matrix<Scalar, 6, 1> du;
    du << next.u.force - previous.u.force, next.u.torque - previous.u.torque;
    du *= params_.holdUncertainty;
    for (int j = 0; j < 6; ++j) next.covariance.col(j) += (du(j) / Scalar(3)) * du;
  }

  /// Replaces implausible speeds in w by the last plausible ones; counts slew substitutions.
  bool plausible(std::int64_t tUs, RotorSpeeds<Scalar, N>& w, int* substitutions) const {
    for (int i = 0; i < N; ++i) substitutions[i] = substitutions_[i];
    const Scalar k = params_.plausibleSpeedFactor;
    if (!(k > Scalar(0))) return false;
    const MotorLimits<Scalar>& m = params_.airframe.motor;
    const Scalar bound = k * m.maxSpeed;
    using std::abs;
    using std::min;
    const Scalar dt = lastOmegaUs_ >= 0 && tUs > lastOmegaUs_ ? Scalar(double(tUs - lastOmegaUs_) * 1e-6) : Scalar(0);
    const Scalar slew = (m.maxSpeed - m.minSpeed) / min(m.timeConstantUp, m.timeConstantDown) * dt +
                        Scalar(6) * params_.tachometerSigma;
    bool replaced = false;
    for (int i = 0; i < N; ++i) {
      const Scalar fallback = lastOmegaUs_ >= 0 ? lastOmega_(i) : params_.airframe.hoverSpeed();
      if (!(abs(w(i)) <= bound)) {
        w(i) = fallback;
        replaced = true;
      } else if (lastOmegaUs_ >= 0 && !(abs(w(i) - lastOmega_(i)) <= slew)) {
        if (++substitutions[i] <= params_.maxSubstitutions) {
          w(i) = lastOmega_(i);
          replaced = true;
        } else {
          substitutions[i] = 0;
        }
      } else {
        substitutions[i] = 0;
      }
    }
    return replaced;
  }

  Params params_{};
  Model model_{};
  RseDisturbanceNoise<Scalar> disturbance_{};  ///< params_.disturbance with the airframe defaults
  NearHoverWrenchMap<Scalar, N> wrench_{};     ///< eqs. 2-3 precomputed from params_.airframe
  AidedFilter<State, Compact> filter_{};
  RseInput<Scalar> inputs_[2]{};  ///< the held input and the one last used, by index
  int held_{0};                   ///< index of currentInput()
  int last_{1};                   ///< index of lastInput()
  bool hasHeld_{false};
  RotorSpeeds<Scalar, N> lastOmega_{RotorSpeeds<Scalar, N>::Zero()};    ///< last plausible rotor speeds
  RotorSpeeds<Scalar, N> omegaDot_{RotorSpeeds<Scalar, N>::Zero()};     ///< filtered rotor accelerations, rad/s^2
  RotorSpeeds<Scalar, N> omegaDotVar_{RotorSpeeds<Scalar, N>::Zero()};  ///< their variances
  RotorSpeeds<Scalar, N> jerk_{RotorSpeeds<Scalar, N>::Zero()};         ///< their filtered rates of change, rad/s^3
  RotorSpeeds<Scalar, N> jerkVar_{RotorSpeeds<Scalar, N>::Zero()};      ///< and the variances of those
  std::int64_t lastOmegaUs_{-1};
  int substitutions_[N]{};  ///< slew substitutions in a row, per rotor
  Eigen::Matrix<Scalar, 6, 1> gapWrenchVariance_{Eigen::Matrix<Scalar, 6, 1>::Zero()};
  std::int64_t candidateUs_{-1};    ///< re-acquisition: the fix awaiting confirmation (-1: none)
  std::int64_t tiltAidedUs_{-1};    ///< last fused measurement that observes tilt (-1: none)
  std::int64_t rejectedFixUs_{-1};  ///< last position/velocity fix the gate rejected (-1: none)
  Vector3<Scalar> candidateP_{Vector3<Scalar>::Zero()};
  Vector3<Scalar> candidateV_{Vector3<Scalar>::Zero()};
  std::uint32_t revision_{0};
  std::uint32_t reacquisitions_{0};

  /// The output predictor's wrench, as inputs_ is the filter's: held and last, by index.
  struct OutputInputs {
    RseInput<Scalar> in[2]{};
    int held{0}, last{1};
    bool hasHeld{false};
  };
  struct NoOutputInputs {};
  detail::DelayedHorizonOf<State, RotorSample, Delay> out_{};  ///< the delayed horizon (nothing without a line)
  std::conditional_t<(Delay > 0), OutputInputs, NoOutputInputs> outIn_{};
};

/// The paper's 12-state RSE ([p, v, q, Omega]: no wind or disturbance states).
template <typename Scalar, int N>
using PaperResilientEstimator = ResilientEstimator<Scalar, N, RseProcessModel<Scalar>>;

/// The default RSE with a delay line of Delay tachometer samples, for a position source whose
/// fixes arrive late (set AidingParams::fixDelayS to its latency).
template <typename Scalar, int N, int Delay = 32>
using DelayedResilientEstimator = ResilientEstimator<Scalar, N, RseDisturbanceModel<Scalar>, kCompactDefault, Delay>;

template <int N = 4> using ResilientEstimatord = ResilientEstimator<double, N>;
template <int N = 4> using ResilientEstimatorf = ResilientEstimator<float, N>;

}  // namespace mars
