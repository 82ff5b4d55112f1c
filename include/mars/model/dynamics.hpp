#pragma once
/// @file
/// Rigid-body dynamics of the appendix model (eqs. 8 and 9) and an RK4 step.

#include <type_traits>

#include "mars/core/math.hpp"
#include "mars/model/airframe.hpp"
#include "mars/model/rotor.hpp"

namespace mars {

/// Vehicle state: position and velocity in NED (m, m/s), unit quaternion body->earth, body rate (rad/s, FRD).
template <typename Scalar> struct RigidBodyState {
  Vector3<Scalar> p{Vector3<Scalar>::Zero()};
  Vector3<Scalar> v{Vector3<Scalar>::Zero()};
  Quaternion<Scalar> q{Quaternion<Scalar>::Identity()};
  Vector3<Scalar> Omega{Vector3<Scalar>::Zero()};
};

/// Time derivative of RigidBodyState; qDot holds (w, x, y, z).
template <typename Scalar> struct RigidBodyDerivative {
  Vector3<Scalar> pDot, vDot;
  Eigen::Matrix<Scalar, 4, 1> qDot;
  Vector3<Scalar> OmegaDot;
};

/// Mass properties and drag the rigid-body model needs, with the inverse inertia precomputed.
template <typename Scalar> struct RigidBodyParams {
  Scalar mass{1};
  Matrix3<Scalar> inertia{Matrix3<Scalar>::Identity()};
  Matrix3<Scalar> inertiaInv{Matrix3<Scalar>::Identity()};
  BodyDrag<Scalar> drag{};
  Scalar gravity{kGravity<Scalar>};

  template <int N> static RigidBodyParams fromAirframe(const Airframe<Scalar, N>& af) {
    RigidBodyParams p;
    p.mass = af.mass;
    p.inertia = af.inertia;
    p.inertiaInv = af.inertia.inverse();
    p.drag = af.drag;
    return p;
  }
};

/// (w, x, y, z) of q (x) [0, Omega] / 2: quaternion kinematics for a body-frame rate.
template <typename Scalar>
Eigen::Matrix<Scalar, 4, 1> quatDerivative(const Quaternion<Scalar>& q, const Vector3<Scalar>& Omega) {
  const Scalar h = Scalar(0.5);
  return Eigen::Matrix<Scalar, 4, 1>(h * (-q.x() * Omega.x() - q.y() * Omega.y() - q.z() * Omega.z()),
                                     h * (q.w() * Omega.x() + q.y() * Omega.z() - q.z() * Omega.y()),
                                     h * (q.w() * Omega.y() - q.x() * Omega.z() + q.z() * Omega.x()),
                                     h * (q.w() * Omega.z() + q.x() * Omega.y() - q.y() * Omega.x()));
}

/// Continuous-time derivative. u: body-frame force and torque from the rotors; wind: earth-frame
/// air velocity (drag acts on v - wind).
///   p' = v;  v' = (R f^B + f_a)/m + g  (eq. 8);  q' = q (x) [0, Omega]/2;
///   I Omega' = -Omega x I Omega + tau^B  (eq. 9)
template <typename Scalar>
RigidBodyDerivative<Scalar> derivative(const RigidBodyParams<Scalar>& par, const RigidBodyState<Scalar>& x,
                                       const NonDeduced<Wrench<Scalar>>& u,
                                       const NonDeduced<Vector3<Scalar>>& wind = Vector3<Scalar>::Zero()) {
  RigidBodyDerivative<Scalar> d;
  d.pDot = x.v;
  d.vDot = (x.q * u.force + par.drag.force(x.v - wind)) / par.mass + Vector3<Scalar>(0, 0, par.gravity);
  d.qDot = quatDerivative(x.q, x.Omega);
  d.OmegaDot = par.inertiaInv * (u.torque - x.Omega.cross(par.inertia * x.Omega));
  return d;
}

namespace detail {
template <typename Scalar>
RigidBodyState<Scalar> advance(const RigidBodyState<Scalar>& x, const RigidBodyDerivative<Scalar>& d, Scalar h) {
  RigidBodyState<Scalar> y;
  y.p = x.p + h * d.pDot;
  y.v = x.v + h * d.vDot;
  y.q.coeffs() = x.q.coeffs();
  y.q.w() += h * d.qDot(0);
  y.q.vec() += h * d.qDot.template tail<3>();
  y.Omega = x.Omega + h * d.OmegaDot;
  return y;
}
}  // namespace detail

/// One classical RK4 step of length dt. wrenchOf(state) returns the body wrench at that state,
/// so state-dependent rotor aerodynamics are evaluated at every stage. The quaternion is
/// re-normalised at the end of the step.
template <typename Scalar, typename WrenchFn,
          typename = std::enable_if_t<!std::is_same_v<std::decay_t<WrenchFn>, Wrench<Scalar>>>>
RigidBodyState<Scalar> rk4Step(const RigidBodyParams<Scalar>& par, const RigidBodyState<Scalar>& x,
                               NonDeduced<Scalar> dt, WrenchFn&& wrenchOf,
                               const NonDeduced<Vector3<Scalar>>& wind = Vector3<Scalar>::Zero()) {
  const Scalar h = dt / Scalar(2);
  const RigidBodyDerivative<Scalar> k1 = derivative(par, x, wrenchOf(x), wind);
  const RigidBodyState<Scalar> x2 = detail::advance(x, k1, h);
  const RigidBodyDerivative<Scalar> k2 = derivative(par, x2, wrenchOf(x2), wind);
  const RigidBodyState<Scalar> x3 = detail::advance(x, k2, h);
  const RigidBodyDerivative<Scalar> k3 = derivative(par, x3, wrenchOf(x3), wind);
  const RigidBodyState<Scalar> x4 = detail::advance(x, k3, dt);
  const RigidBodyDerivative<Scalar> k4 = derivative(par, x4, wrenchOf(x4), wind);
  RigidBodyDerivative<Scalar> k;
  const Scalar s = Scalar(1) / Scalar(6);
  k.pDot = s * (k1.pDot + Scalar(2) * (k2.pDot + k3.pDot) + k4.pDot);
  k.vDot = s * (k1.vDot + Scalar(2) * (k2.vDot + k3.vDot) + k4.vDot);
  k.qDot = s * (k1.qDot + Scalar(2) * (k2.qDot + k3.qDot) + k4.qDot);
  k.OmegaDot = s * (k1.OmegaDot + Scalar(2) * (k2.OmegaDot + k3.OmegaDot) + k4.OmegaDot);
  RigidBodyState<Scalar> y = detail::advance(x, k, dt);
  y.q.normalize();
  return y;
}

/// RK4 step with a wrench held constant over the step.
template <typename Scalar>
RigidBodyState<Scalar> rk4Step(const RigidBodyParams<Scalar>& par, const RigidBodyState<Scalar>& x,
                               NonDeduced<Scalar> dt, const NonDeduced<Wrench<Scalar>>& u,
                               const NonDeduced<Vector3<Scalar>>& wind = Vector3<Scalar>::Zero()) {
  return rk4Step(
      par, x, dt, [&u](const RigidBodyState<Scalar>&) { return u; }, wind);
}

}  // namespace mars
