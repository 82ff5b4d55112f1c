#pragma once
/// @file
/// Per-rotor aerodynamic force F_i and moment M_i (paper eqs. 1 and 2, after Martin & Salaun).
///
/// Everything is expressed in the body frame (FRD). k_b is the unit rotor-plane normal pointing
/// down (+z for a flat rotor). The spin sign epsilon_i is defined so that the rotor's angular
/// velocity is epsilon_i * omega_i * k_b: epsilon = +1 for a propeller turning clockwise seen from
/// above, -1 counter-clockwise. With this reading of the paper's "epsilon > 0 is CCW" (CCW about
/// k_b, i.e. seen from below) the reaction moment -b*epsilon*omega^2*k_b has the physical sign:
/// a CCW-from-above rotor yaws the vehicle nose-right (+z torque in FRD).

#include "mars/core/math.hpp"

namespace mars {

/// Direction of rotation of a propeller, seen from above the vehicle.
enum class Spin : signed char { Clockwise = 1, CounterClockwise = -1 };

/// The paper's epsilon_i for a spin direction (rotor angular velocity = epsilon*omega*k_b).
template <typename Scalar> constexpr Scalar spinSign(Spin s) { return Scalar(static_cast<signed char>(s)); }

/// The ten rotor coefficients of eq. (1), shared by all rotors of an airframe, and two terms
/// beyond the paper (zero by default, then eqs. 1-2 exactly): a spin-independent flapping moment
/// mu5 and the rotor inertia J_r of the spin-up reaction torque (rotorMomentTorque).
/// Gazebo's multicopter motor model maps onto them as a = motorConstant [N/(rad/s)^2],
/// b = a * momentConstant [N m/(rad/s)^2], lambda1 = rotorDragCoefficient [N/(m/s)/(rad/s)],
/// mu1 = rollingMomentCoefficient [N m/(m/s)/(rad/s)]; Gazebo has no lambda2-4, mu2-4 (zero).
template <typename Scalar> struct RotorCoefficients {
  Scalar a{0};             ///< thrust coefficient, N/(rad/s)^2
  Scalar b{0};             ///< drag-moment coefficient, N m/(rad/s)^2
  Scalar lambda1{0};       ///< in-plane rotor drag from V_perp, N s/m per rad/s
  Scalar lambda2{0};       ///< force from Omega x k_b, N s per rad/s
  Scalar lambda3{0};       ///< side force from V x k_b (spin-dependent), N s/m per rad/s
  Scalar lambda4{0};       ///< force from Omega_perp (spin-dependent), N s per rad/s
  Scalar mu1{0};           ///< rolling moment from V_perp, N s per rad/s
  Scalar mu2{0};           ///< moment from Omega x k_b, N m s per rad/s
  Scalar mu3{0};           ///< moment from V x k_b (spin-dependent), N s per rad/s
  Scalar mu4{0};           ///< moment from Omega_perp (spin-dependent), N m s per rad/s
  Scalar mu5{0};           ///< moment -omega mu5 (V x k_b), spin-independent (beyond the paper), N s per rad/s
  Scalar rotorInertia{0};  ///< J_r, kg m^2: rotor and motor bell about the spin axis (beyond the paper)

  /// Coefficients from Gazebo's motor-model constants (see the mapping above).
  static RotorCoefficients fromGazebo(Scalar motorConstant, Scalar momentConstant, Scalar rotorDragCoefficient,
                                      Scalar rollingMomentCoefficient) {
    RotorCoefficients c;
    c.a = motorConstant;
    c.b = motorConstant * momentConstant;
    c.lambda1 = rotorDragCoefficient;
    c.mu1 = rollingMomentCoefficient;
    return c;
  }

  template <typename Other> RotorCoefficients<Other> cast() const {
    return {Other(a),   Other(b),   Other(lambda1), Other(lambda2), Other(lambda3), Other(lambda4),
            Other(mu1), Other(mu2), Other(mu3),     Other(mu4),     Other(mu5),     Other(rotorInertia)};
  }
};

/// Where a rotor sits and how it turns.
template <typename Scalar> struct RotorGeometry {
  Vector3<Scalar> position{Vector3<Scalar>::Zero()};  ///< CA_i: hub relative to the centre of mass, body FRD, m
  Scalar epsilon{1};                                  ///< spin sign, see spinSign()
  Vector3<Scalar> normal{Vector3<Scalar>::UnitZ()};   ///< k_b: unit rotor-plane normal, pointing down

  template <typename Other> RotorGeometry<Other> cast() const {
    return {position.template cast<Other>(), Other(epsilon), normal.template cast<Other>()};
  }
};

/// A force and a moment (or torque), body frame: N and N m.
template <typename Scalar> struct Wrench {
  Vector3<Scalar> force{Vector3<Scalar>::Zero()};
  Vector3<Scalar> torque{Vector3<Scalar>::Zero()};
};

namespace detail {
/// Component of v in the rotor plane: v - (v.k) k.
template <typename Scalar> Vector3<Scalar> inPlane(const Vector3<Scalar>& v, const Vector3<Scalar>& k) {
  return v - v.dot(k) * k;
}
}  // namespace detail

/// Full rotor model, eq. (1): F_i and M_i at the hub for rotor speed omega (rad/s, >= 0),
/// hub air velocity vA = V_C + Omega x CA_i and body rate Omega, both body frame.
template <typename Scalar>
Wrench<Scalar> rotorFull(const RotorCoefficients<Scalar>& c, const RotorGeometry<Scalar>& g, NonDeduced<Scalar> omega,
                         const NonDeduced<Vector3<Scalar>>& vA, const NonDeduced<Vector3<Scalar>>& Omega) {
  const Vector3<Scalar>& k = g.normal;
  const Scalar e = g.epsilon;
  const Vector3<Scalar> vPerp = detail::inPlane(vA, k);
  const Vector3<Scalar> wPerp = detail::inPlane(Omega, k);
  const Vector3<Scalar> vxk = vA.cross(k);
  const Vector3<Scalar> wxk = Omega.cross(k);
  Wrench<Scalar> w;
  w.force = -c.a * omega * omega * k - omega * (c.lambda1 * vPerp - c.lambda2 * wxk) +
            e * omega * (c.lambda3 * vxk - c.lambda4 * wPerp);
  w.torque = -c.b * e * omega * omega * k - omega * (c.mu1 * vPerp + c.mu2 * wxk + c.mu5 * vxk) -
             e * omega * (c.mu3 * vxk + c.mu4 * wPerp);
  return w;
}

/// Near-hover rotor model, eq. (2): body-rate terms dropped, every hub moves with the centre of
/// mass (air velocity v, body frame). The paper prints the lambda3/mu3 terms as epsilon*omega*V;
/// we keep eq. (1)'s V x k_b so that eq. (2) is exactly eq. (1) at Omega = 0 (tested).
template <typename Scalar>
Wrench<Scalar> rotorNearHover(const RotorCoefficients<Scalar>& c, const RotorGeometry<Scalar>& g,
                              NonDeduced<Scalar> omega, const NonDeduced<Vector3<Scalar>>& v) {
  const Vector3<Scalar>& k = g.normal;
  const Scalar e = g.epsilon;
  const Vector3<Scalar> vPerp = detail::inPlane(v, k);
  const Vector3<Scalar> vxk = v.cross(k);
  Wrench<Scalar> w;
  w.force = -c.a * omega * omega * k - omega * c.lambda1 * vPerp + e * omega * c.lambda3 * vxk;
  w.torque = -c.b * e * omega * omega * k - omega * (c.mu1 * vPerp + c.mu5 * vxk) - e * omega * c.mu3 * vxk;
  return w;
}

/// Torque on the body from the spinning rotors' angular momentum h = sum_i J_r eps_i omega_i k_b,i
/// (beyond the paper; Euler's equation of a body carrying rotors): -(dh/dt + Omega x h), the
/// spin-up reaction -eps_i J_r domega_i/dt k_b (a rotor speeding up yaws the body against its
/// spin) and the gyroscopic term. omegaDot: rotor accelerations, rad/s^2; Omega: body rate.
template <typename Scalar, typename Geometry, typename Speeds, typename Accelerations>
Vector3<Scalar> rotorMomentTorque(const RotorCoefficients<Scalar>& c, const Geometry& rotors, const Speeds& omega,
                                  const Accelerations& omegaDot, const NonDeduced<Vector3<Scalar>>& Omega) {
  Vector3<Scalar> hDot = Vector3<Scalar>::Zero(), h = Vector3<Scalar>::Zero();
  for (int i = 0; i < int(rotors.size()); ++i) {
    const Vector3<Scalar> n = rotors[std::size_t(i)].epsilon * rotors[std::size_t(i)].normal;  // spin axis
    hDot += omegaDot(i) * n;
    h += omega(i) * n;
  }
  return -c.rotorInertia * (hDot + Omega.cross(h));
}

}  // namespace mars
