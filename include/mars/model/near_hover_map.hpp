#pragma once
/// @file
/// The near-hover net wrench (eqs. 2-3) as a linear map precomputed from an airframe.
///
/// At fixed rotor speeds eq. (2) is linear in the air velocity vC, so with W = [f; tau] about
/// the centre of mass, per rotor i (H_i 6x3 and q_i 6x1 fixed by geometry and coefficients):
///   W      = sum_i omega_i (H_i vC + omega_i q_i)
///   dW/domega_i = H_i vC + 2 omega_i q_i          (column i of the speed Jacobian G)
/// with H_i = [A_i; [CA_i]x A_i + M_i], A_i = -lambda1 (I - k k^T) - eps lambda3 [k]x,
/// M_i = -mu1 (I - k k^T) + (eps mu3 + mu5) [k]x, q_i = [-a k; -a CA_i x k - b eps k]. The same values
/// as netWrenchNearHover with G (to rounding), every operation an axpy on contiguous 6-vectors:
/// 3-4x faster on x86 (BM_RotorWrenchJacobian*). The resilient estimator evaluates it at every
/// tachometer sample.

#include "mars/core/math.hpp"
#include "mars/model/airframe.hpp"
#include "mars/model/rotor.hpp"
#include "mars/model/wrench.hpp"

namespace mars {

/// Precomputed near-hover wrench of an N-rotor airframe (see above); call set() after changing it.
template <typename Scalar, int N> class NearHoverWrenchMap {
 public:
  using Vector6 = Eigen::Matrix<Scalar, 6, 1>;

  NearHoverWrenchMap() = default;
  explicit NearHoverWrenchMap(const Airframe<Scalar, N>& af) { set(af); }

  /// Precomputes H_i and q_i from the airframe, read off rotorNearHover itself (so the map is
  /// eq. 2 by construction): H_i e_j is the wrench at omega = 1, vC = e_j of the coefficients
  /// without a and b (the part linear in vC), q_i the wrench at omega = 1, vC = 0.
  void set(const Airframe<Scalar, N>& af) {
    RotorCoefficients<Scalar> linear = af.rotor;
    linear.a = linear.b = Scalar(0);
    for (int i = 0; i < N; ++i) {
      const RotorGeometry<Scalar>& g = af.rotors[i];
      for (int j = 0; j < 4; ++j) {
        const Wrench<Scalar> w = j < 3 ? rotorNearHover(linear, g, Scalar(1), Vector3<Scalar>::Unit(j))
                                       : rotorNearHover(af.rotor, g, Scalar(1), Vector3<Scalar>::Zero());
        Vector6 col;
        col << w.force, g.position.cross(w.force) + w.torque;  // about the centre of mass (eq. 3)
        if (j < 3)
          H_.col(3 * i + j) = col;
        else
          q_.col(i) = col;
        if (j < 3) {  // eq. (1)'s body-rate part: hub velocity Omega x CA_i and the Omega terms, Omega = e_j
          const Vector3<Scalar> e = Vector3<Scalar>::Unit(j);
          const Wrench<Scalar> r = rotorFull(linear, g, Scalar(1), Vector3<Scalar>(e.cross(g.position)), e);
          HOmega_.col(3 * i + j) << r.force, g.position.cross(r.force) + r.torque;
        }
      }
    }
  }

  /// Net wrench at rotor speeds omega (rad/s) and air velocity vC (body axes, m/s); writes the
  /// speed Jacobian G (column i = dW/domega_i, rows [f; tau]).
  Wrench<Scalar> operator()(const NonDeduced<RotorSpeeds<Scalar, N>>& omega, const NonDeduced<Vector3<Scalar>>& vC,
                            Eigen::Matrix<Scalar, 6, N>& G) const {
    return evaluate<false>(omega, vC, Vector3<Scalar>::Zero(), G);
  }

  /// The full model's wrench (eqs. 1 and 3) at rotor speeds omega, air velocity vC and body rate
  /// Omega (body axes): the near-hover terms above plus those linear in Omega (hub velocities
  /// Omega x CA_i, lambda2/4 and mu2/4); writes the speed Jacobian G.
  Wrench<Scalar> operator()(const NonDeduced<RotorSpeeds<Scalar, N>>& omega, const NonDeduced<Vector3<Scalar>>& vC,
                            const NonDeduced<Vector3<Scalar>>& Omega, Eigen::Matrix<Scalar, 6, N>& G) const {
    return evaluate<true>(omega, vC, Omega, G);
  }

  /// Sensitivity of the net wrench to the air velocity at rotor speeds omega: dW/dvC =
  /// sum_i omega_i H_i (6x3, body axes; the wrench is linear in vC at fixed speeds).
  Eigen::Matrix<Scalar, 6, 3> velocityJacobian(const NonDeduced<RotorSpeeds<Scalar, N>>& omega) const {
    return weighted(H_, omega);
  }

  /// Sensitivity of the full model's wrench to the body rate at rotor speeds omega (6x3).
  Eigen::Matrix<Scalar, 6, 3> rateJacobian(const NonDeduced<RotorSpeeds<Scalar, N>>& omega) const {
    return weighted(HOmega_, omega);
  }

 private:
  /// sum_i omega_i (h_i + omega_i q_i) with h_i = H_i vC (+ HOmega_i Omega with kRate), and G.
  template <bool kRate>
  Wrench<Scalar> evaluate(const RotorSpeeds<Scalar, N>& omega, const Vector3<Scalar>& vC, const Vector3<Scalar>& Omega,
                          Eigen::Matrix<Scalar, 6, N>& G) const {
    Vector6 W = Vector6::Zero();
    for (int i = 0; i < N; ++i) {
      const Scalar w = omega(i);
      Vector6 h = vC.x() * H_.col(3 * i) + vC.y() * H_.col(3 * i + 1) + vC.z() * H_.col(3 * i + 2);
      if constexpr (kRate)
        h += Omega.x() * HOmega_.col(3 * i) + Omega.y() * HOmega_.col(3 * i + 1) + Omega.z() * HOmega_.col(3 * i + 2);
      G.col(i) = h + (Scalar(2) * w) * q_.col(i);
      W += w * (h + w * q_.col(i));
    }
    Wrench<Scalar> out;
    out.force = W.template head<3>();
    out.torque = W.template tail<3>();
    return out;
  }
  /// sum_i omega_i M_i over the 6x3 blocks of M.
  static Eigen::Matrix<Scalar, 6, 3> weighted(const Eigen::Matrix<Scalar, 6, 3 * N>& M,
                                              const RotorSpeeds<Scalar, N>& omega) {
    Eigen::Matrix<Scalar, 6, 3> J = omega(0) * M.template middleCols<3>(0);
    for (int i = 1; i < N; ++i) J += omega(i) * M.template middleCols<3>(3 * i);
    return J;
  }

  Eigen::Matrix<Scalar, 6, 3 * N> H_{Eigen::Matrix<Scalar, 6, 3 * N>::Zero()};       ///< [H_1 ... H_N]
  Eigen::Matrix<Scalar, 6, N> q_{Eigen::Matrix<Scalar, 6, N>::Zero()};               ///< [q_1 ... q_N]
  Eigen::Matrix<Scalar, 6, 3 * N> HOmega_{Eigen::Matrix<Scalar, 6, 3 * N>::Zero()};  ///< body-rate part of eq. (1)
};

template <int N = 4> using NearHoverWrenchMapd = NearHoverWrenchMap<double, N>;
template <int N = 4> using NearHoverWrenchMapf = NearHoverWrenchMap<float, N>;

}  // namespace mars
