#pragma once
/// @file
/// Net thrust and torque at the centre of mass (paper eq. 3) and the dynamic torque
/// compensation (eq. 4).

#include "mars/core/math.hpp"
#include "mars/model/airframe.hpp"
#include "mars/model/rotor.hpp"

namespace mars {

template <typename Scalar, int N> using RotorSpeeds = Eigen::Matrix<Scalar, N, 1>;

/// Net wrench of the full model, eqs. (1) and (3): f = sum F_i, tau = sum CA_i x F_i + M_i.
/// vC: air velocity of the centre of mass in body axes (m/s); Omega: body rate (rad/s).
template <typename Scalar, int N>
Wrench<Scalar> netWrenchFull(const Airframe<Scalar, N>& af, const NonDeduced<RotorSpeeds<Scalar, N>>& omega,
                             const NonDeduced<Vector3<Scalar>>& vC, const NonDeduced<Vector3<Scalar>>& Omega) {
  Wrench<Scalar> total;
  for (int i = 0; i < N; ++i) {
    const RotorGeometry<Scalar>& g = af.rotors[i];
    const Vector3<Scalar> vA = vC + Omega.cross(g.position);  // V_Ai = V_C + Omega x CA_i
    const Wrench<Scalar> w = rotorFull(af.rotor, g, omega(i), vA, Omega);
    total.force += w.force;
    total.torque += g.position.cross(w.force) + w.torque;
  }
  return total;
}

/// Net wrench of the near-hover model, eqs. (2) and (3): every hub moves with the centre of
/// mass at vC (body axes, m/s), body-rate terms dropped.
template <typename Scalar, int N>
Wrench<Scalar> netWrenchNearHover(const Airframe<Scalar, N>& af, const NonDeduced<RotorSpeeds<Scalar, N>>& omega,
                                  const NonDeduced<Vector3<Scalar>>& vC) {
  Wrench<Scalar> total;
  for (int i = 0; i < N; ++i) {
    const RotorGeometry<Scalar>& g = af.rotors[i];
    const Wrench<Scalar> w = rotorNearHover(af.rotor, g, omega(i), vC);
    total.force += w.force;
    total.torque += g.position.cross(w.force) + w.torque;
  }
  return total;
}

/// Near-hover net wrench (as netWrenchNearHover) and its sensitivity G to the rotor speeds
/// (as nearHoverSpeedJacobian) in one pass: per rotor, F_i = omega_i (omega_i A_i + B_i(vC))
/// and dF_i/domega_i = 2 omega_i A_i + B_i(vC), likewise for M_i (eq. 2).
template <typename Scalar, int N>
Wrench<Scalar> netWrenchNearHover(const Airframe<Scalar, N>& af, const NonDeduced<RotorSpeeds<Scalar, N>>& omega,
                                  const NonDeduced<Vector3<Scalar>>& vC, Eigen::Matrix<Scalar, 6, N>& G) {
  const RotorCoefficients<Scalar>& c = af.rotor;
  Wrench<Scalar> total;
  for (int i = 0; i < N; ++i) {
    const RotorGeometry<Scalar>& g = af.rotors[i];
    const Vector3<Scalar>& k = g.normal;
    const Scalar e = g.epsilon, w = omega(i);
    const Vector3<Scalar> vPerp = detail::inPlane(vC, k);
    const Vector3<Scalar> vxk = vC.cross(k);
    const Vector3<Scalar> Bf = e * c.lambda3 * vxk - c.lambda1 * vPerp;
    const Vector3<Scalar> Bm = -c.mu1 * vPerp - (e * c.mu3 + c.mu5) * vxk;
    const Vector3<Scalar> Af = -c.a * w * k, Am = -c.b * e * w * k;  // omega_i A_i
    const Vector3<Scalar> f = w * (Af + Bf), dF = Scalar(2) * Af + Bf;
    total.force += f;
    total.torque += g.position.cross(f) + w * (Am + Bm);
    G.template block<3, 1>(0, i) = dF;
    G.template block<3, 1>(3, i) = g.position.cross(dF) + Scalar(2) * Am + Bm;
  }
  return total;
}

/// Sensitivity of the near-hover net wrench to each rotor speed: column i is
/// d[f; tau]/d omega_i (6 x N). Used to propagate tachometer noise into the wrench covariance
/// and by the identification tool.
template <typename Scalar, int N>
Eigen::Matrix<Scalar, 6, N> nearHoverSpeedJacobian(const Airframe<Scalar, N>& af,
                                                   const NonDeduced<RotorSpeeds<Scalar, N>>& omega,
                                                   const NonDeduced<Vector3<Scalar>>& vC) {
  Eigen::Matrix<Scalar, 6, N> G;
  const RotorCoefficients<Scalar>& c = af.rotor;
  for (int i = 0; i < N; ++i) {
    const RotorGeometry<Scalar>& g = af.rotors[i];
    const Vector3<Scalar>& k = g.normal;
    const Vector3<Scalar> vPerp = detail::inPlane(vC, k);
    const Vector3<Scalar> vxk = vC.cross(k);
    const Vector3<Scalar> dF = -Scalar(2) * c.a * omega(i) * k - c.lambda1 * vPerp + g.epsilon * c.lambda3 * vxk;
    const Vector3<Scalar> dM =
        -Scalar(2) * c.b * g.epsilon * omega(i) * k - c.mu1 * vPerp - (g.epsilon * c.mu3 + c.mu5) * vxk;
    G.template block<3, 1>(0, i) = dF;
    G.template block<3, 1>(3, i) = g.position.cross(dF) + dM;
  }
  return G;
}

/// Dynamic torque compensation, eq. (4): tau_cp = tau + K_cp V_C^B + tau_b.
/// The paper's K_cp is a per-axis vector (a diagonal Kcp); a full 3x3 gain is allowed so that a
/// cross-axis braking law (v_x -> tau_y) or an identified matrix fits the same type.
template <typename Scalar> struct TorqueCompensation {
  Matrix3<Scalar> Kcp{Matrix3<Scalar>::Zero()};   ///< N m per m/s
  Vector3<Scalar> tauB{Vector3<Scalar>::Zero()};  ///< torque bias tau_b, N m

  /// Paper form: K_cp = diag(k_cp,x, k_cp,y, k_cp,z).
  static TorqueCompensation diagonal(const Vector3<Scalar>& k, const Vector3<Scalar>& bias) {
    TorqueCompensation c;
    c.Kcp = k.asDiagonal();
    c.tauB = bias;
    return c;
  }

  /// tau_cp for the net torque tau and the heading-frame velocity vHeading = R_z(psi)^T v_earth
  /// (see earthToHeading(); the paper rotates by the compass yaw only).
  Vector3<Scalar> apply(const Vector3<Scalar>& tau, const Vector3<Scalar>& vHeading) const {
    return tau + Kcp * vHeading + tauB;
  }

  template <typename Other> TorqueCompensation<Other> cast() const {
    TorqueCompensation<Other> o;
    o.Kcp = Kcp.template cast<Other>();
    o.tauB = tauB.template cast<Other>();
    return o;
  }
};

/// Near-hover wrench with compensated torque, as fed to the resilient estimator: the rotor
/// model sees the heading-frame velocity, and eq. (4) is applied to its torque.
template <typename Scalar, int N>
Wrench<Scalar> compensatedWrench(const Airframe<Scalar, N>& af, const TorqueCompensation<Scalar>& comp,
                                 const NonDeduced<RotorSpeeds<Scalar, N>>& omega,
                                 const NonDeduced<Vector3<Scalar>>& vEarth, NonDeduced<Scalar> psi) {
  const Vector3<Scalar> vH = earthToHeading(vEarth, psi);
  Wrench<Scalar> w = netWrenchNearHover(af, omega, vH);
  w.torque = comp.apply(w.torque, vH);
  return w;
}

}  // namespace mars
