#pragma once
/// @file
/// Airframe description: mass, inertia, body drag, rotor coefficients and geometry, presets.

#include <array>
#include <cmath>

#include "mars/core/math.hpp"
#include "mars/model/rotor.hpp"

namespace mars {

/// Body drag of the appendix model, earth frame:
/// f_a = [-k_dx v_x, -k_dy v_y, -k_dz v_z + k_h (v_x^2 + v_y^2)] (v: air-relative velocity, NED).
template <typename Scalar> struct BodyDrag {
  Scalar kdx{0}, kdy{0}, kdz{0};  ///< linear drag, N/(m/s)
  Scalar kh{0};                   ///< quadratic "lift loss" term along +z (down), N/(m/s)^2

  /// f_a for the air-relative earth-frame velocity v.
  Vector3<Scalar> force(const Vector3<Scalar>& v) const {
    return Vector3<Scalar>(-kdx * v.x(), -kdy * v.y(), -kdz * v.z() + kh * (v.x() * v.x() + v.y() * v.y()));
  }
  /// Jacobian d f_a / d v.
  Matrix3<Scalar> jacobian(const Vector3<Scalar>& v) const {
    Matrix3<Scalar> J = Matrix3<Scalar>::Zero();
    J(0, 0) = -kdx;
    J(1, 1) = -kdy;
    J(2, 2) = -kdz;
    J(2, 0) = Scalar(2) * kh * v.x();
    J(2, 1) = Scalar(2) * kh * v.y();
    return J;
  }
  template <typename Other> BodyDrag<Other> cast() const { return {Other(kdx), Other(kdy), Other(kdz), Other(kh)}; }
};

/// First-order motor dynamics and speed limits (used by the simulator and the mixer).
template <typename Scalar> struct MotorLimits {
  Scalar minSpeed{0};              ///< rad/s
  Scalar maxSpeed{1000};           ///< rad/s
  Scalar timeConstantUp{0.0125};   ///< s, spinning up
  Scalar timeConstantDown{0.025};  ///< s, spinning down
  /// Clamps a speed command to [minSpeed, maxSpeed].
  Scalar clamp(Scalar cmd) const { return cmd < minSpeed ? minSpeed : cmd > maxSpeed ? maxSpeed : cmd; }
  /// Exact first-order step over dt seconds of a rotor at omega towards the (clamped) command.
  Scalar step(Scalar omega, Scalar cmd, Scalar dt) const {
    using std::exp;
    const Scalar c = clamp(cmd);
    const Scalar tau = c > omega ? timeConstantUp : timeConstantDown;
    return c + (omega - c) * exp(-dt / tau);
  }
  template <typename Other> MotorLimits<Other> cast() const {
    return {Other(minSpeed), Other(maxSpeed), Other(timeConstantUp), Other(timeConstantDown)};
  }
};

/// A multirotor with N rotors: everything the models need, SI units, body FRD.
template <typename Scalar, int N> struct Airframe {
  static_assert(N >= 1, "an airframe needs rotors");
  static constexpr int kRotors = N;
  Scalar mass{1};                                        ///< kg
  Matrix3<Scalar> inertia{Matrix3<Scalar>::Identity()};  ///< kg m^2, about the centre of mass
  BodyDrag<Scalar> drag{};
  RotorCoefficients<Scalar> rotor{};
  std::array<RotorGeometry<Scalar>, N> rotors{};
  MotorLimits<Scalar> motor{};
  /// Where the IMU (its accelerometer) sits relative to the centre of mass, body FRD, m. Off the
  /// centre it senses the lever arm's Omega_dot x r + Omega x (Omega x r) besides the centre's
  /// specific force: 1.4 m/s^2 at a 5-inch quadrotor's yaw onsets (130 rad/s^2) 1.2 cm off
  /// (the shared real flights). The resilient estimator's IMU prediction adds it; mars-identify
  /// fits it (`imu_position_m`). PX4: EKF2_IMU_POS_X/Y/Z; ArduPilot: INS_POS1_X/Y/Z.
  Vector3<Scalar> imuPosition{Vector3<Scalar>::Zero()};

  /// Equal rotor speed (rad/s) whose total thrust balances gravity, for rotor normals k_b.
  Scalar hoverSpeed(Scalar g = kGravity<Scalar>) const {
    Scalar kz = 0;
    for (const auto& r : rotors) kz += r.normal.z();
    return std::sqrt(mass * g / (rotor.a * kz));
  }

  template <typename Other> Airframe<Other, N> cast() const {
    Airframe<Other, N> o;
    o.mass = Other(mass);
    o.inertia = inertia.template cast<Other>();
    o.drag = drag.template cast<Other>();
    o.rotor = rotor.template cast<Other>();
    for (int i = 0; i < N; ++i) o.rotors[i] = rotors[i].template cast<Other>();
    o.motor = motor.template cast<Other>();
    o.imuPosition = imuPosition.template cast<Other>();
    return o;
  }
};

template <typename Scalar> using Quadrotor = Airframe<Scalar, 4>;
template <typename Scalar> using Hexarotor = Airframe<Scalar, 6>;
template <typename Scalar> using Octorotor = Airframe<Scalar, 8>;

/// Rotors on a flat star: rotor i at azimuth angleDeg[i] (0 = forward, +90 = right), arm length m.
template <typename Scalar, int N>
std::array<RotorGeometry<Scalar>, N> radialGeometry(Scalar arm, const std::array<Scalar, N>& angleDeg,
                                                    const std::array<Spin, N>& spin) {
  std::array<RotorGeometry<Scalar>, N> r{};
  for (int i = 0; i < N; ++i) {
    const Scalar az = angleDeg[i] * Scalar(EIGEN_PI / 180.0);
    r[i].position = Vector3<Scalar>(arm * std::cos(az), arm * std::sin(az), Scalar(0));
    r[i].epsilon = spinSign<Scalar>(spin[i]);
  }
  return r;
}

/// PX4 quad-x numbering: 1 front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW.
/// Rotor positions are given front/right distances per corner (FRD).
template <typename Scalar>
std::array<RotorGeometry<Scalar>, 4> quadXGeometry(Scalar xFront, Scalar yFront, Scalar xRear, Scalar yRear) {
  std::array<RotorGeometry<Scalar>, 4> r{};
  r[0].position = Vector3<Scalar>(xFront, yFront, 0);
  r[1].position = Vector3<Scalar>(-xRear, -yRear, 0);
  r[2].position = Vector3<Scalar>(xFront, -yFront, 0);
  r[3].position = Vector3<Scalar>(-xRear, yRear, 0);
  r[0].epsilon = r[1].epsilon = spinSign<Scalar>(Spin::CounterClockwise);
  r[2].epsilon = r[3].epsilon = spinSign<Scalar>(Spin::Clockwise);
  return r;
}

/// PX4 Gazebo x500: 2.0 kg, motor constant 8.54858e-6, moment constant 0.016,
/// rotor drag 8.06428e-5, rolling moment 1e-6, 1000 rad/s, tau 0.0125 s up / 0.025 s down,
/// rotors at (+-0.174, +-0.174) m. The Gazebo model has no body drag: the rotor drag
/// (lambda1) is the only aerodynamic damping, so BodyDrag is zero.
template <typename Scalar> Quadrotor<Scalar> x500() {
  Quadrotor<Scalar> af;
  af.mass = Scalar(2.0);
  af.inertia = Vector3<Scalar>(Scalar(0.02167), Scalar(0.02167), Scalar(0.04)).asDiagonal();
  af.rotor = RotorCoefficients<Scalar>::fromGazebo(Scalar(8.54858e-6), Scalar(0.016), Scalar(8.06428e-5), Scalar(1e-6));
  af.rotors = quadXGeometry<Scalar>(Scalar(0.174), Scalar(0.174), Scalar(0.174), Scalar(0.174));
  af.motor = {Scalar(0), Scalar(1000), Scalar(0.0125), Scalar(0.025)};
  return af;
}

/// PX4 Gazebo iris: 1.5 kg, inertia diag(0.029125, 0.029125, 0.055225), motor constant 5.84e-6,
/// moment constant 0.06, rotor drag 1.75e-4, rolling moment 1e-6, 1100 rad/s, front rotors at
/// (0.13, +-0.22) m and rear rotors at (-0.13, +-0.20) m. No body drag (as x500).
template <typename Scalar> Quadrotor<Scalar> iris() {
  Quadrotor<Scalar> af;
  af.mass = Scalar(1.5);
  af.inertia = Vector3<Scalar>(Scalar(0.029125), Scalar(0.029125), Scalar(0.055225)).asDiagonal();
  af.rotor = RotorCoefficients<Scalar>::fromGazebo(Scalar(5.84e-6), Scalar(0.06), Scalar(1.75e-4), Scalar(1e-6));
  af.rotors = quadXGeometry<Scalar>(Scalar(0.13), Scalar(0.22), Scalar(0.13), Scalar(0.20));
  af.motor = {Scalar(0), Scalar(1100), Scalar(0.0125), Scalar(0.025)};
  return af;
}

/// A hexa-x in PX4's numbering (1 right CW, 2 left CCW, 3 front-left CW, 4 rear-right CCW,
/// 5 front-right CCW, 6 rear-left CW), with x500 rotors and mass scaled by 1.5.
template <typename Scalar> Hexarotor<Scalar> hexaX(Scalar arm = Scalar(0.25)) {
  Hexarotor<Scalar> af;
  const Quadrotor<Scalar> q = x500<Scalar>();
  af.mass = Scalar(3.0);
  af.inertia = Vector3<Scalar>(Scalar(0.045), Scalar(0.045), Scalar(0.08)).asDiagonal();
  af.rotor = q.rotor;
  af.motor = q.motor;
  using S = Spin;
  af.rotors = radialGeometry<Scalar, 6>(
      arm, {Scalar(90), Scalar(270), Scalar(330), Scalar(150), Scalar(30), Scalar(210)},
      {S::Clockwise, S::CounterClockwise, S::Clockwise, S::CounterClockwise, S::CounterClockwise, S::Clockwise});
  return af;
}

/// An octo-x (rotors every 45 deg from 22.5 deg, spins alternating CCW/CW clockwise around the
/// frame), with x500 rotors and mass 4 kg.
template <typename Scalar> Octorotor<Scalar> octoX(Scalar arm = Scalar(0.3)) {
  Octorotor<Scalar> af;
  const Quadrotor<Scalar> q = x500<Scalar>();
  af.mass = Scalar(4.0);
  af.inertia = Vector3<Scalar>(Scalar(0.09), Scalar(0.09), Scalar(0.16)).asDiagonal();
  af.rotor = q.rotor;
  af.motor = q.motor;
  std::array<Scalar, 8> az{};
  std::array<Spin, 8> spin{};
  for (int i = 0; i < 8; ++i) {
    az[i] = Scalar(22.5 + 45.0 * i);
    spin[i] = (i % 2 == 0) ? Spin::CounterClockwise : Spin::Clockwise;
  }
  af.rotors = radialGeometry<Scalar, 8>(arm, az, spin);
  return af;
}

}  // namespace mars
