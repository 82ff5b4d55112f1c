#pragma once
/// @file
/// The multi-stage recovery policy (paper Sec. III-C, Fig. 4) as a state machine:
///   Nominal --alarm--> Braking --speed below brakeSpeed, or maxBrakeS--> NearHoverRestore
///   --speed, body rate and tilt under thresholds for dwellS, or maxRestoreS--> RecoveredFlight
///   --alarm clear for clearHoldS--> Nominal.
/// Every resilient stage has a bounded duration, so no condition the estimate cannot meet (a
/// wind-trim tilt, a noisy speed) can hold the vehicle in it: near hover is judged by the
/// convergence of velocity and body rate, the tilt only by a generous bound (hoverTilt).
/// It reads only the system alarm and the resilient estimate, and says which estimate feeds the
/// controller, what the mission must do, and which events happened this step.

#include <cmath>
#include <cstdint>

#include "mars/core/math.hpp"
#include "mars/estimation/state.hpp"

namespace mars {

enum class RecoveryMode : unsigned char { Nominal = 0, Braking = 1, NearHoverRestore = 2, RecoveredFlight = 3 };

inline const char* toString(RecoveryMode m) {
  switch (m) {
    case RecoveryMode::Nominal:
      return "nominal";
    case RecoveryMode::Braking:
      return "braking";
    case RecoveryMode::NearHoverRestore:
      return "near-hover restore";
    case RecoveryMode::RecoveredFlight:
      return "recovered flight";
  }
  return "?";
}

/// Which estimate the controller must use.
enum class EstimateSource : unsigned char { Standard, Resilient };

/// What the mission must do (the high-level command of the paper's Fig. 4).
enum class MissionOverride : unsigned char {
  None,   ///< fly the mission
  Brake,  ///< stop: hold the position where the vehicle is, zero velocity
  Hold    ///< keep hovering at the held point
};

/// What happened in one policy step; several may happen in one step (RecoveryEvents).
enum class RecoveryEvent : std::uint8_t {
  AlarmRaised = 1 << 0,      ///< alarm rose while Nominal: recovery starts
  BrakingDone = 1 << 1,      ///< Braking -> NearHoverRestore
  HoverRestored = 1 << 2,    ///< NearHoverRestore -> RecoveredFlight
  AlarmCleared = 1 << 3,     ///< alarm fell (any resilient mode)
  BackToNominal = 1 << 4,    ///< RecoveredFlight -> Nominal
  AlarmReasserted = 1 << 5,  ///< alarm rose again during recovery
  BrakeTimeout = 1 << 6,     ///< Braking ended by maxBrakeS, not by the speed
  RestoreTimeout = 1 << 7    ///< NearHoverRestore ended by maxRestoreS, not by convergence
};

/// The set of RecoveryEvent of one step.
struct RecoveryEvents {
  std::uint8_t bits{0};
  constexpr RecoveryEvents() = default;
  constexpr RecoveryEvents(RecoveryEvent e) : bits(std::uint8_t(e)) {}  // NOLINT: a one-event set
  constexpr bool has(RecoveryEvent e) const { return (bits & std::uint8_t(e)) != 0; }
  constexpr bool empty() const { return bits == 0; }
  constexpr RecoveryEvents& operator|=(RecoveryEvents e) {
    bits = std::uint8_t(bits | e.bits);
    return *this;
  }
  friend constexpr RecoveryEvents operator|(RecoveryEvents a, RecoveryEvents b) { return a |= b; }
  friend constexpr bool operator==(RecoveryEvents a, RecoveryEvents b) { return a.bits == b.bits; }
  friend constexpr bool operator!=(RecoveryEvents a, RecoveryEvents b) { return a.bits != b.bits; }
};
constexpr RecoveryEvents operator|(RecoveryEvent a, RecoveryEvent b) { return RecoveryEvents(a) | b; }

template <typename Scalar> struct PolicyParams {
  Scalar brakeSpeed{Scalar(0.5)};  ///< m/s: braking is over below this speed
  Scalar hoverSpeed{Scalar(0.3)};  ///< m/s: near-hover speed threshold
  Scalar hoverRate{Scalar(0.3)};   ///< rad/s: near-hover body-rate threshold
  /// rad: near-hover tilt bound. Generous: in steady wind the trim tilt is not zero (6 m/s on
  /// the x500: about 0.1 rad), and the RSE's tilt is the least certain of its states.
  Scalar hoverTilt{Scalar(0.35)};
  Scalar dwellS{Scalar(1.0)};       ///< s the near-hover condition must hold
  Scalar maxBrakeS{Scalar(5.0)};    ///< s: Braking ends after this at the latest
  Scalar maxRestoreS{Scalar(8.0)};  ///< s: NearHoverRestore ends after this at the latest
  Scalar clearHoldS{Scalar(2.0)};   ///< s the alarm must stay clear before Nominal
  int nominalRateHz{250};           ///< rate loop in standard mode
  int resilientRateHz{200};         ///< rate loop in resilient modes (paper: 200 Hz)
};

struct PolicyOutput {
  RecoveryMode mode{RecoveryMode::Nominal};
  EstimateSource source{EstimateSource::Standard};
  MissionOverride mission{MissionOverride::None};
  int rateLoopHz{250};
  RecoveryEvents events{};
};

template <typename Scalar> class RecoveryPolicy {
 public:
  explicit RecoveryPolicy(const PolicyParams<Scalar>& p = PolicyParams<Scalar>{}) : p_(p) {}

  /// One step at time tUs with the system alarm and the resilient estimate.
  PolicyOutput update(std::int64_t tUs, bool alarm, const Estimate<Scalar>& resilient) {
    using std::acos;
    RecoveryEvents ev;
    const Scalar speed = resilient.v.norm();
    const Vector3<Scalar> zb = resilient.q * Vector3<Scalar>::UnitZ();
    const Scalar c = zb.z() > Scalar(1) ? Scalar(1) : (zb.z() < Scalar(-1) ? Scalar(-1) : zb.z());
    const Scalar tilt = acos(c);
    const Scalar rate = resilient.Omega.norm();
    if (alarm && !lastAlarm_ && mode_ != RecoveryMode::Nominal) ev |= RecoveryEvent::AlarmReasserted;
    if (!alarm && lastAlarm_) {
      ev |= RecoveryEvent::AlarmCleared;
      clearSinceUs_ = tUs;
    }
    lastAlarm_ = alarm;
    switch (mode_) {
      case RecoveryMode::Nominal:
        if (alarm) {
          mode_ = RecoveryMode::Braking;
          modeSinceUs_ = tUs;
          ev |= RecoveryEvent::AlarmRaised;
        }
        break;
      case RecoveryMode::Braking: {
        const bool timeout = !(seconds(tUs - modeSinceUs_) < p_.maxBrakeS);
        if (speed < p_.brakeSpeed || timeout) {
          mode_ = RecoveryMode::NearHoverRestore;
          modeSinceUs_ = tUs;
          hoverSinceUs_ = -1;
          ev |= RecoveryEvent::BrakingDone;
          if (!(speed < p_.brakeSpeed)) ev |= RecoveryEvent::BrakeTimeout;
        }
        break;
      }
      case RecoveryMode::NearHoverRestore: {
        const bool near = speed < p_.hoverSpeed && rate < p_.hoverRate && tilt < p_.hoverTilt;
        if (near) {
          if (hoverSinceUs_ < 0) hoverSinceUs_ = tUs;
        } else {
          hoverSinceUs_ = -1;
        }
        const bool settled = near && seconds(tUs - hoverSinceUs_) >= p_.dwellS;
        if (settled || !(seconds(tUs - modeSinceUs_) < p_.maxRestoreS)) {
          mode_ = RecoveryMode::RecoveredFlight;
          ev |= RecoveryEvent::HoverRestored;
          if (!settled) ev |= RecoveryEvent::RestoreTimeout;
        }
        break;
      }
      case RecoveryMode::RecoveredFlight:
        if (!alarm && seconds(tUs - clearSinceUs_) >= p_.clearHoldS) {
          mode_ = RecoveryMode::Nominal;
          ev |= RecoveryEvent::BackToNominal;
        }
        break;
    }
    PolicyOutput out;
    out.mode = mode_;
    out.events = ev;
    out.source = mode_ == RecoveryMode::Nominal ? EstimateSource::Standard : EstimateSource::Resilient;
    out.mission = mode_ == RecoveryMode::Braking            ? MissionOverride::Brake
                  : mode_ == RecoveryMode::NearHoverRestore ? MissionOverride::Hold
                                                            : MissionOverride::None;
    out.rateLoopHz = mode_ == RecoveryMode::Nominal ? p_.nominalRateHz : p_.resilientRateHz;
    return out;
  }

  RecoveryMode mode() const { return mode_; }
  void reset() {
    mode_ = RecoveryMode::Nominal;
    lastAlarm_ = false;
    hoverSinceUs_ = -1;
    clearSinceUs_ = 0;
    modeSinceUs_ = 0;
  }
  const PolicyParams<Scalar>& params() const { return p_; }

 private:
  static Scalar seconds(std::int64_t us) { return Scalar(double(us) * 1e-6); }
  PolicyParams<Scalar> p_;
  RecoveryMode mode_{RecoveryMode::Nominal};
  bool lastAlarm_{false};
  std::int64_t hoverSinceUs_{-1};
  std::int64_t clearSinceUs_{0};
  std::int64_t modeSinceUs_{0};  ///< when the current resilient stage began
};

}  // namespace mars
