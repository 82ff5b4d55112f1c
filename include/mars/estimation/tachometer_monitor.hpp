#pragma once
/// @file
/// Tachometer plausibility against the motor commands: a first-order motor model driven by
/// the commanded rotor speeds predicts each rotor's speed; a tachometer that reads zero, sticks,
/// turns noisy, drops out (NaN) or disagrees with the model is flagged, and that rotor's speed is
/// taken from the model (with the model's larger standard deviation) until the tachometer agrees
/// again for a while. Without fresh commands the monitor has no opinion and passes the
/// tachometers through. The model cannot tell a failed tachometer from a failed motor: with a
/// motor that really stops, the model speed is wrong (docs/fault-tolerance.md).

#include <cmath>
#include <cstdint>
#include <limits>

#include "mars/core/status.hpp"
#include "mars/core/time.hpp"
#include "mars/estimation/aided_filter.hpp"
#include "mars/estimation/state.hpp"
#include "mars/model/airframe.hpp"
#include "mars/model/wrench.hpp"

namespace mars {

/// Parameters of TachometerMonitor. Speeds in rad/s, times in s; a 0 default is derived from
/// the airframe's motor limits (motorModelSigma(), tolerance()).
template <typename Scalar> struct TachometerMonitorParams {
  Scalar tachometerSigma{Scalar(2)};  ///< noise of a healthy tachometer (as RseParams)
  /// Largest standard deviation of the motor model's speed (command map, lag, battery sag); 0:
  /// 10% of the motor's maxSpeed. Measured on the two shared real flights of a 5-inch
  /// quadrotor, a first-order model from the logged commands (map fitted on the other flight)
  /// had 1.5-3% of maxSpeed RMS error per rotor with the delay, 2.6-4.7% without.
  Scalar modelSigma{Scalar(0)};
  /// Smallest model standard deviation; 0: 0.5% of maxSpeed. Between the two, each rotor's
  /// sigma is learned: the RMS of (reading - model) of its consistent samples over learnTauS,
  /// starting from modelSigma. The gates below scale with it: a vehicle whose motors follow the
  /// model closely gets tight gates; no fault can widen them beyond modelSigma.
  Scalar minModelSigma{Scalar(0)};
  Scalar learnTauS{Scalar(2)};
  /// A reading off the model by more than gate * sigma (sigma: the rotor's learned one, with the
  /// tachometer noise) is inconsistent: that sample is replaced by the model speed.
  Scalar gate{Scalar(5)};
  int faultSamples{3};  ///< inconsistent samples in a row that declare the tachometer faulted
  /// Noise: the RMS over noiseTauS of the sample-to-sample change of (reading - model) beyond
  /// noiseGate times its learned RMS is noisy, faulted. A model error is smooth and leaves this
  /// statistic alone; tachometer noise is white. Its RMS is learned as the sigma above, but
  /// rises with noiseLearnUpTauS (100 times slower than the test), so a tachometer turning
  /// noisy cannot widen its own gate first.
  Scalar noiseGate{Scalar(2.5)};
  Scalar noiseTauS{Scalar(0.2)};
  Scalar noiseLearnUpTauS{Scalar(20)};
  /// A reading that does not change for stuckS while the model moves by more than
  /// stuckRange * tachometerSigma is stuck (real DShot telemetry repeats values for up to 94 ms:
  /// 47 samples at 500 Hz on the shared flights). The model's change over a short span is far
  /// more accurate than its level, hence the tachometer's sigma, not the model's.
  Scalar stuckS{Scalar(0.15)};
  Scalar stuckRange{Scalar(3)};
  Scalar recoverS{Scalar(1)};  ///< consistent this long: a faulted tachometer is trusted again
  /// Fraction of each consistent reading's disagreement the model takes over (0: open loop):
  /// corrects slow command-map errors; a fault larger than the gate is caught first.
  Scalar correction{Scalar(0.05)};
  /// Dead time from a command to the motor's response (ESC protocol, filtering), s. On the
  /// shared 5-inch flights 16 ms: with it, readings beyond 5 sigma of the model fell from 0.7%
  /// to 0.2-0.3% of the airborne samples. Up to kQueue commands are held meanwhile.
  Scalar commandDelayS{Scalar(0)};
  /// The readings lag the rotors by a first-order lag of this (s; ESC telemetry is filtered):
  /// each is checked against the model through that lag. Mars sets it to
  /// RseParams::tachometerDelayS. Measured on the simulated x500 with 15 ms lagged tachometers,
  /// compared with the model itself: in manoeuvres the readings fell outside the gate, the model
  /// speeds were substituted (and then extrapolated again by the estimator), and dynamic flight
  /// raised 1-3 false alarms a minute. 0: the readings are the rotors' now.
  Scalar readingLagS{Scalar(0)};
  Scalar commandTimeoutS{Scalar(0.1)};  ///< a command older than this: the model is stale, no checks
  Scalar maxStepS{Scalar(0.5)};         ///< a longer step of the model restarts it from the command
};

/// What the monitor found in one tachometer sample.
enum class TachometerVerdict : unsigned char {
  Unchecked,    ///< no fresh command: passed through
  Consistent,   ///< every reading used
  Substituted,  ///< some rotors took the model speed (see TachometerMonitor::modelMask())
};

/// Per-rotor tachometer fault detection and model substitution (see the file comment). No heap,
/// no exceptions; bad calls return a Status and change nothing.
template <typename Scalar, int N> class TachometerMonitor {
 public:
  using Params = TachometerMonitorParams<Scalar>;
  static_assert(N <= 32, "fault masks are 32 bits");
  static constexpr int kQueue = 16;  ///< commands held for commandDelayS

  explicit TachometerMonitor(const MotorLimits<Scalar>& motor = MotorLimits<Scalar>{}, const Params& p = Params{}) {
    configure(motor, p);
  }
  void configure(const MotorLimits<Scalar>& motor, const Params& p) {
    motor_ = motor;
    p_ = p;
    const Scalar hi = p.modelSigma > Scalar(0) ? p.modelSigma : Scalar(0.1) * motor.maxSpeed;
    const Scalar lo = p.minModelSigma > Scalar(0) ? p.minModelSigma : Scalar(0.005) * motor.maxSpeed;
    const Scalar t2 = p.tachometerSigma * p.tachometerSigma;
    maxVar_ = t2 + hi * hi;
    minVar_ = t2 + (lo < hi ? lo * lo : hi * hi);
    minNoiseVar_ = Scalar(2) * t2;  // the change of white noise of sigma t
    reset();
  }
  void reset() {
    cmdUs_ = modelUs_ = lastCheckUs_ = -1;
    modelMask_ = 0;
    head_ = count_ = 0;
    for (int i = 0; i < N; ++i) {
      rotor_[i] = Rotor{};
      rotor_[i].var = rotor_[i].noiseVar = maxVar_;
    }
  }

  /// Commanded rotor speeds (rad/s, what the mixer sent the ESCs) at tUs. The model advances to
  /// tUs on the previous command, then follows this one (clamped to the motor limits).
  Status command(std::int64_t tUs, const RotorSpeeds<Scalar, N>& cmd) {
    if (!validTimeUs(tUs)) return Status::BadTimestamp;
    if (!cmd.allFinite()) return Status::NonFinite;
    if (tUs < cmdUs_) return Status::OutOfOrder;
    advance(tUs);  // (a tachometer sample stamped later may have advanced it further already)
    Pending next;
    next.tUs = tUs;
    for (int i = 0; i < N; ++i) next.cmd(i) = motor_.clamp(cmd(i));
    if (modelUs_ < 0) {  // first command: the model starts there, in steady state
      model_ = lagged_ = cmd_ = next.cmd;
      modelUs_ = tUs;
    } else {
      if (count_ == kQueue) {  // commands faster than the delay can hold: the oldest acts now
        cmd_ = queue_[head_].cmd;
        pop();
      }
      queue_[(head_ + count_) % kQueue] = next;
      ++count_;
      advance(tUs);  // without a delay the command acts at once
    }
    cmdUs_ = tUs;
    return Status::Ok;
  }

  /// Checks one tachometer sample at tUs and writes the speeds to use (omega: readings or model
  /// speeds) and their standard deviations. Returns BadTimestamp (nothing changed, omega and
  /// sigma untouched) or Ok with the verdict. Streams need not interleave in time: a sample
  /// stamped before the model's time is compared with the model as it is.
  Status check(std::int64_t tUs, RotorSpeeds<Scalar, N>& omega, RotorSpeeds<Scalar, N>& sigma,
               TachometerVerdict* verdict = nullptr) {
    if (!validTimeUs(tUs)) return Status::BadTimestamp;
    TachometerVerdict v = TachometerVerdict::Unchecked;
    modelMask_ = 0;
    if (!fresh(tUs)) {
      sigma.setConstant(p_.tachometerSigma);
      if (verdict) *verdict = v;
      return Status::Ok;
    }
    advance(tUs);
    if (lastCheckUs_ < 0)  // the first reading starts the model (the rotor may not be where the command is)
      for (int i = 0; i < N; ++i)
        if (std::isfinite(double(omega(i)))) model_(i) = lagged_(i) = omega(i);
    const bool lag = p_.readingLagS > Scalar(0);
    v = TachometerVerdict::Consistent;
    using std::abs;
    const Scalar a = alpha(tUs, p_.noiseTauS);
    const Scalar learn = lastCheckUs_ < 0 ? Scalar(0) : alpha(tUs, p_.learnTauS);
    const Scalar up = lastCheckUs_ < 0 ? Scalar(0) : alpha(tUs, p_.noiseLearnUpTauS);
    for (int i = 0; i < N; ++i) {
      Rotor& r = rotor_[i];
      const Scalar m = lag ? lagged_(i) : model_(i);  // what the reading should show
      const Scalar d = omega(i) - m;
      const bool finite = std::isfinite(double(omega(i)));
      const Scalar g2 = p_.gate * p_.gate * r.var;
      const bool inconsistent = !finite || !(d * d <= g2);
      const Scalar d2 = finite && d * d < g2 ? d * d : g2;  // clipped at the gate
      // noise: EWMA of the squared change of d, each clipped at the gate of its learned RMS
      const Scalar e = finite && std::isfinite(double(r.lastD)) ? d - r.lastD : Scalar(0);
      const Scalar eg2 = p_.gate * p_.gate * r.noiseVar;
      const Scalar e2 = finite ? (e * e < eg2 ? e * e : eg2) : eg2;
      r.lastD = finite ? d : std::numeric_limits<Scalar>::quiet_NaN();
      r.noise2 += a * (e2 - r.noise2);
      const bool noisy = !(r.noise2 <= p_.noiseGate * p_.noiseGate * r.noiseVar);
      // stuck: the reading unchanged while the model moves
      if (!finite || omega(i) != r.reading || r.readingUs < 0) {
        r.reading = omega(i);
        r.readingUs = tUs;
        r.lo = r.hi = m;
      } else {
        r.lo = m < r.lo ? m : r.lo;
        r.hi = m > r.hi ? m : r.hi;
      }
      using std::sqrt;
      const bool stuck = r.readingUs >= 0 && tUs - r.readingUs >= durationUs(p_.stuckS) &&
                         r.hi - r.lo > p_.stuckRange * p_.tachometerSigma;
      r.inconsistentRun = inconsistent ? r.inconsistentRun + 1 : 0;
      const bool bad = inconsistent || noisy || stuck;
      if (bad)
        r.goodSinceUs = -1;
      else if (r.goodSinceUs < 0)
        r.goodSinceUs = tUs;
      if (r.inconsistentRun >= p_.faultSamples || noisy || stuck)
        r.faulted = true;
      else if (r.faulted && r.goodSinceUs >= 0 && tUs - r.goodSinceUs >= durationUs(p_.recoverS))
        r.faulted = false;
      if (r.faulted || inconsistent) {
        omega(i) = m;
        sigma(i) = sqrt(r.var);
        modelMask_ |= std::uint32_t(1) << i;
        v = TachometerVerdict::Substituted;
      } else {
        sigma(i) = p_.tachometerSigma;
        model_(i) += p_.correction * d;
        lagged_(i) += p_.correction * d;
        if (!bad) {  // learn the model's accuracy from consistent samples, within its bounds
          r.var += learn * (d2 - r.var);
          r.var = r.var < minVar_ ? minVar_ : r.var > maxVar_ ? maxVar_ : r.var;
          r.noiseVar += (e2 < r.noiseVar ? learn : up) * (e2 - r.noiseVar);
          r.noiseVar = r.noiseVar < minNoiseVar_ ? minNoiseVar_ : r.noiseVar > maxVar_ ? maxVar_ : r.noiseVar;
        }
      }
    }
    if (tUs > lastCheckUs_) lastCheckUs_ = tUs;
    if (verdict) *verdict = v;
    return Status::Ok;
  }

  /// The model's speeds at its time (modelTimeUs()).
  const RotorSpeeds<Scalar, N>& modelSpeeds() const { return model_; }
  /// Rotor i's learned standard deviation of (reading - model), rad/s: the sigma of its model speed.
  Scalar modelSigma(int i) const {
    using std::sqrt;
    return i >= 0 && i < N ? sqrt(rotor_[i].var) : sqrt(maxVar_);
  }
  std::int64_t modelTimeUs() const { return modelUs_; }
  /// Advances the model to tUs on the last command, writes its speeds and deviations (for a
  /// silent tachometer stream). False (nothing written) without a fresh command.
  bool predict(std::int64_t tUs, RotorSpeeds<Scalar, N>& omega, RotorSpeeds<Scalar, N>& sigma) {
    if (!validTimeUs(tUs) || !fresh(tUs)) return false;
    advance(tUs);
    omega = model_;
    for (int i = 0; i < N; ++i) sigma(i) = modelSigma(i);
    return true;
  }
  /// Whether a fresh command makes the checks possible at tUs.
  bool fresh(std::int64_t tUs) const {
    if (cmdUs_ < 0 || !validTimeUs(tUs)) return false;
    const std::int64_t age = tUs >= cmdUs_ ? tUs - cmdUs_ : cmdUs_ - tUs;
    return age <= durationUs(p_.commandTimeoutS);
  }
  /// Bit i: rotor i's tachometer is faulted (latched until it agrees for recoverS).
  std::uint32_t faultMask() const {
    std::uint32_t m = 0;
    for (int i = 0; i < N; ++i)
      if (rotor_[i].faulted) m |= std::uint32_t(1) << i;
    return m;
  }
  /// Bit i: the last check() used the model for rotor i.
  std::uint32_t modelMask() const { return modelMask_; }
  /// Ok; Degraded while any tachometer is faulted (its rotor flies on the model).
  Health health() const { return faultMask() ? Health::Degraded : Health::Ok; }
  const Params& params() const { return p_; }

 private:
  struct Rotor {
    Scalar noise2{0};
    Scalar var{1};       ///< learned variance of d = reading - model
    Scalar noiseVar{1};  ///< learned variance of d's sample-to-sample change
    Scalar lastD{std::numeric_limits<Scalar>::quiet_NaN()};
    Scalar reading{0};
    std::int64_t readingUs{-1};
    Scalar lo{0}, hi{0};  ///< model's range while the reading stayed the same
    int inconsistentRun{0};
    std::int64_t goodSinceUs{-1};
    bool faulted{false};
  };

  struct Pending {
    std::int64_t tUs{0};
    RotorSpeeds<Scalar, N> cmd{RotorSpeeds<Scalar, N>::Zero()};
  };

  /// Advances the model to tUs, switching to each held command commandDelayS after it was sent.
  void advance(std::int64_t tUs) {
    if (modelUs_ < 0) return;
    const std::int64_t delay = durationUs(p_.commandDelayS);
    while (count_ > 0 && queue_[head_].tUs + delay <= tUs) {
      stepTo(queue_[head_].tUs + delay);
      cmd_ = queue_[head_].cmd;
      pop();
    }
    stepTo(tUs);
  }
  void stepTo(std::int64_t tUs) {
    if (tUs <= modelUs_) return;
    const Scalar dt = Scalar(double(tUs - modelUs_) * 1e-6);
    if (!(dt <= p_.maxStepS)) {
      model_ = lagged_ = cmd_;
    } else {
      for (int i = 0; i < N; ++i) model_(i) = motor_.step(model_(i), cmd_(i), dt);
      using std::exp;
      if (p_.readingLagS > Scalar(0)) lagged_ += (Scalar(1) - exp(-dt / p_.readingLagS)) * (model_ - lagged_);
    }
    modelUs_ = tUs;
  }
  void pop() {
    head_ = (head_ + 1) % kQueue;
    --count_;
  }
  /// EWMA weight of the sample at tUs for time constant tau (s).
  Scalar alpha(std::int64_t tUs, Scalar tau) const {
    using std::exp;
    if (lastCheckUs_ < 0 || tUs <= lastCheckUs_ || !(tau > Scalar(0))) return Scalar(lastCheckUs_ < 0);
    const Scalar dt = Scalar(double(tUs - lastCheckUs_) * 1e-6);
    return Scalar(1) - exp(-dt / tau);
  }

  MotorLimits<Scalar> motor_{};
  Params p_{};
  Scalar minVar_{1}, maxVar_{1};                                ///< bounds of (reading - model)'s learned variance
  Scalar minNoiseVar_{1};                                       ///< floor of its change's learned variance
  RotorSpeeds<Scalar, N> cmd_{RotorSpeeds<Scalar, N>::Zero()};  ///< the command acting on the model now
  Pending queue_[kQueue]{};                                     ///< sent, not yet acting (commandDelayS)
  int head_{0}, count_{0};
  RotorSpeeds<Scalar, N> model_{RotorSpeeds<Scalar, N>::Zero()};
  RotorSpeeds<Scalar, N> lagged_{RotorSpeeds<Scalar, N>::Zero()};  ///< the model through the readings' lag
  std::int64_t cmdUs_{-1}, modelUs_{-1}, lastCheckUs_{-1};
  Rotor rotor_[N]{};
  std::uint32_t modelMask_{0};
};

}  // namespace mars
