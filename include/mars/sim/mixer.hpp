#pragma once
/// @file
/// Control allocation: collective thrust and body torque to rotor-speed commands through
/// the near-hover effectiveness matrix, with PX4-style desaturation (roll/pitch before yaw,
/// collective shifted to keep the attitude authority, yaw reduced first).

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "mars/model/airframe.hpp"
#include "mars/model/wrench.hpp"

namespace mars::sim {

template <typename Scalar, int N> class Mixer {
 public:
  using Vec = Eigen::Matrix<Scalar, N, 1>;
  using Vector4 = Eigen::Matrix<Scalar, 4, 1>;

  /// idleFraction: lowest commanded speed as a fraction of maxSpeed (motors never stop in flight).
  explicit Mixer(const Airframe<Scalar, N>& af, Scalar idleFraction = Scalar(0.15)) : af_(af) {
    // Effectiveness per omega^2 at rest: rows [thrust up, tau_x, tau_y, tau_z].
    Eigen::Matrix<Scalar, 4, N> B;
    for (int i = 0; i < N; ++i) {
      const Wrench<Scalar> w = rotorNearHover(af.rotor, af.rotors[i], Scalar(1), Vector3<Scalar>::Zero());
      const Vector3<Scalar> tau = af.rotors[i].position.cross(w.force) + w.torque;
      B.col(i) << -w.force.z(), tau;
    }
    const Eigen::Matrix<Scalar, 4, 4> BBt = B * B.transpose();
    pinv_ = B.transpose() * BBt.inverse();  // minimum-norm allocation
    lo_ = idleFraction * af.motor.maxSpeed;
    lo_ *= lo_;
    hi_ = af.motor.maxSpeed * af.motor.maxSpeed;
  }

  /// Rotor speeds (rad/s) for thrust T (N, up) and torque tau (N m, body FRD).
  RotorSpeeds<Scalar, N> mix(Scalar T, const Vector3<Scalar>& tau) const {
    const Vec uT = pinv_.col(0) * T;
    const Vec uRP = pinv_.col(1) * tau.x() + pinv_.col(2) * tau.y();
    const Vec uY = pinv_.col(3) * tau.z();
    const Vec ones = Vec::Ones();
    // 1) roll/pitch: shrink if their spread alone exceeds the range, then shift the collective.
    Vec u = uT + uRP;
    const Scalar span = uRP.maxCoeff() - uRP.minCoeff();
    if (span > hi_ - lo_) u = uT + uRP * ((hi_ - lo_) / span);
    if (u.maxCoeff() > hi_) u -= ones * (u.maxCoeff() - hi_);
    if (u.minCoeff() < lo_) u += ones * (lo_ - u.minCoeff());
    // 2) yaw: the largest fraction of the demand that still fits.
    Scalar s = Scalar(1);
    for (int i = 0; i < N; ++i) {
      if (uY(i) > 0) s = std::min(s, std::max(Scalar(0), (hi_ - u(i)) / uY(i)));
      if (uY(i) < 0) s = std::min(s, std::max(Scalar(0), (lo_ - u(i)) / uY(i)));
    }
    u += s * uY;
    RotorSpeeds<Scalar, N> w;
    for (int i = 0; i < N; ++i) w(i) = std::sqrt(std::clamp(u(i), lo_, hi_));
    return w;
  }

  Scalar maxThrust() const { return Scalar(N) * af_.rotor.a * hi_; }

 private:
  Airframe<Scalar, N> af_;
  Eigen::Matrix<Scalar, N, 4> pinv_;
  Scalar lo_, hi_;
};

}  // namespace mars::sim
