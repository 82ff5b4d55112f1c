#pragma once
/// @file
/// The simulated vehicle: 6-DoF rigid body (model/dynamics.hpp) integrated with RK4 and
/// driven by the FULL rotor model (eq. 1, body-rate and per-rotor velocity terms), first-order
/// motors with separate up/down time constants and limits, body drag, wind, ground contact and
/// a crash rule.

#include <cmath>
#include <cstdint>

#include "mars/model/airframe.hpp"
#include "mars/model/dynamics.hpp"
#include "mars/model/wrench.hpp"
#include "mars/sim/wind.hpp"

namespace mars::sim {

enum class CrashCause : unsigned char { None, GroundImpact, Tilt, OutOfBounds, NonFinite };

inline const char* toString(CrashCause c) {
  switch (c) {
    case CrashCause::None:
      return "none";
    case CrashCause::GroundImpact:
      return "ground impact";
    case CrashCause::Tilt:
      return "tilt beyond 90 deg";
    case CrashCause::OutOfBounds:
      return "left the box";
    case CrashCause::NonFinite:
      return "non-finite state";
  }
  return "?";
}

/// Crash rule parameters.
struct CrashRule {
  double maxImpactSpeed{1.0};  ///< m/s, vertical speed at ground contact
  double maxTilt{kPi / 2};     ///< rad, angle between body z and earth z
  double boxHalfWidth{50.0};   ///< m, |x|, |y| and altitude limit around the origin
};

template <int N> class Plant {
 public:
  using S = double;
  Plant(const Airframe<S, N>& af, const WindConfig& wind = {}, std::uint64_t seed = 1, CrashRule rule = {})
      : af_(af), body_(RigidBodyParams<S>::fromAirframe(af)), wind_(wind, seed), rule_(rule) {
    omega_.setZero();
    cmd_.setZero();
  }

  /// Places the vehicle (e.g. hovering at altitude) with rotors at `omega`.
  void reset(const RigidBodyState<S>& x, const RotorSpeeds<S, N>& omega) {
    x_ = x;
    omega_ = omega;
    cmd_ = omega;
    omegaDot_.setZero();
    timeUs_ = 0;
    crash_ = CrashCause::None;
    crashTimeUs_ = -1;
    onGround_ = x.p.z() >= 0;
  }

  /// Rotor-speed command (rad/s), clamped to the motor limits.
  void command(const RotorSpeeds<S, N>& w) {
    for (int i = 0; i < N; ++i) cmd_(i) = af_.motor.clamp(w(i));
  }

  /// Advances by dtUs microseconds: motors (exact first-order step), then RK4 on the body.
  void step(std::int64_t dtUs) {
    if (crashed()) {
      timeUs_ += dtUs;
      return;
    }
    const S dt = S(dtUs) * 1e-6;
    for (int i = 0; i < N; ++i) {
      const S before = omega_(i);
      omega_(i) = af_.motor.step(omega_(i), cmd_(i), dt);
      omegaDot_(i) = dt > 0 ? (omega_(i) - before) / dt : S(0);  // the step's mean rotor acceleration
    }
    const S altitude = -x_.p.z();
    wind_.step(dt, altitude, (x_.v - wind_.velocity()).norm());
    const Vector3<S> w = wind_.velocity();
    x_ = rk4Step(
        body_, x_, dt, [this, &w](const RigidBodyState<S>& s) { return rotorWrench(s, w); }, w);
    timeUs_ += dtUs;
    groundAndCrash();
  }

  /// Net rotor wrench (full model) at state s, body frame, with air velocity wind; with a rotor
  /// inertia, plus the torque of the rotors' angular momentum (rotorMomentTorque).
  Wrench<S> rotorWrench(const RigidBodyState<S>& s, const Vector3<S>& wind) const {
    Wrench<S> w = netWrenchFull(af_, omega_, Vector3<S>(s.q.conjugate() * (s.v - wind)), s.Omega);
    if (af_.rotor.rotorInertia != S(0))
      w.torque += rotorMomentTorque(af_.rotor, af_.rotors, omega_, omegaDot_, s.Omega);
    return w;
  }
  /// Specific force the accelerometer senses, body frame (m/s^2), at the airframe's imuPosition
  /// (the centre of mass's plus Omega_dot x r + Omega x (Omega x r)); zero-g free fall gives 0.
  Vector3<S> specificForce() const {
    if (onGround_) return x_.q.conjugate() * Vector3<S>(0, 0, -body_.gravity);
    const Vector3<S> w = wind_.velocity();
    const auto d = derivative(body_, x_, rotorWrench(x_, w), w);
    const Vector3<S>& r = af_.imuPosition;
    return x_.q.conjugate() * (d.vDot - Vector3<S>(0, 0, body_.gravity)) + d.OmegaDot.cross(r) +
           x_.Omega.cross(x_.Omega.cross(r));
  }

  const RigidBodyState<S>& state() const { return x_; }
  const RotorSpeeds<S, N>& rotorSpeeds() const { return omega_; }
  /// Rotor accelerations over the last step, rad/s^2.
  const RotorSpeeds<S, N>& rotorAccelerations() const { return omegaDot_; }
  const RotorSpeeds<S, N>& commandedSpeeds() const { return cmd_; }
  const Airframe<S, N>& airframe() const { return af_; }
  Vector3<S> wind() const { return wind_.velocity(); }
  std::int64_t timeUs() const { return timeUs_; }
  bool crashed() const { return crash_ != CrashCause::None; }
  CrashCause crashCause() const { return crash_; }
  std::int64_t crashTimeUs() const { return crashTimeUs_; }
  bool onGround() const { return onGround_; }

 private:
  void crash(CrashCause c) {
    crash_ = c;
    crashTimeUs_ = timeUs_;
  }

  void groundAndCrash() {
    if (!x_.p.allFinite() || !x_.v.allFinite() || !x_.q.coeffs().allFinite()) return crash(CrashCause::NonFinite);
    const Vector3<S> zb = x_.q * Vector3<S>::UnitZ();
    if (std::acos(std::clamp(zb.z(), -1.0, 1.0)) > rule_.maxTilt) return crash(CrashCause::Tilt);
    if (std::abs(x_.p.x()) > rule_.boxHalfWidth || std::abs(x_.p.y()) > rule_.boxHalfWidth ||
        -x_.p.z() > rule_.boxHalfWidth)
      return crash(CrashCause::OutOfBounds);
    if (x_.p.z() >= 0) {  // ground at z = 0 (NED)
      if (!onGround_ && x_.v.z() > rule_.maxImpactSpeed) return crash(CrashCause::GroundImpact);
      x_.p.z() = 0;
      if (x_.v.z() > 0) {
        x_.v.setZero();
        x_.Omega.setZero();
      }
      onGround_ = true;
    } else {
      onGround_ = false;
    }
  }

  Airframe<S, N> af_;
  RigidBodyParams<S> body_;
  Wind wind_;
  CrashRule rule_;
  RigidBodyState<S> x_{};
  RotorSpeeds<S, N> omega_, cmd_;
  RotorSpeeds<S, N> omegaDot_{RotorSpeeds<S, N>::Zero()};
  std::int64_t timeUs_{0};
  CrashCause crash_{CrashCause::None};
  std::int64_t crashTimeUs_{-1};
  bool onGround_{false};
};

}  // namespace mars::sim
