#pragma once
/// @file Manifold states of the estimators: R^3 x R^3 x S^3 x R^3 (resilient) and
/// R^3 x R^3 x S^3 x R^3 x R^3 (IMU-driven, with gyro and accelerometer biases).
///
/// Attitude errors are multiplicative and local: q = q_hat (x) Exp(dtheta), so dtheta is a
/// body-frame rotation vector. Tangent layout: [dp(0..2), dv(3..5), dtheta(6..8), ...].

#include <cmath>
#include <cstdint>

#include "mars/core/math.hpp"

namespace mars {

/// State of the resilient estimator: x = [p, v, q, Omega] (paper Sec. III-A.3).
template <typename Scalar_> struct NavState {
  using Scalar = Scalar_;
  static constexpr int DoF = 12;
  static constexpr int kPos = 0, kVel = 3, kAtt = 6, kRate = 9;
  using Tangent = Eigen::Matrix<Scalar, DoF, 1>;

  Vector3<Scalar> p{Vector3<Scalar>::Zero()};      ///< position, NED, m
  Vector3<Scalar> v{Vector3<Scalar>::Zero()};      ///< velocity, NED, m/s
  Quaternion<Scalar> q{Quaternion<Scalar>::Identity()};  ///< body -> earth
  Vector3<Scalar> Omega{Vector3<Scalar>::Zero()};  ///< body rate, FRD, rad/s

  NavState plus(const Tangent& d) const {
    NavState y;
    y.p = p + d.template segment<3>(kPos);
    y.v = v + d.template segment<3>(kVel);
    y.q = (q * quatExp(d.template segment<3>(kAtt))).normalized();
    y.Omega = Omega + d.template segment<3>(kRate);
    return y;
  }
  Tangent minus(const NavState& o) const {
    Tangent d;
    d.template segment<3>(kPos) = p - o.p;
    d.template segment<3>(kVel) = v - o.v;
    d.template segment<3>(kAtt) = quatLog(Quaternion<Scalar>(o.q.conjugate() * q));
    d.template segment<3>(kRate) = Omega - o.Omega;
    return d;
  }
  /// No NaN or Inf: one sum, which any of them makes non-finite (as does overflow, far beyond a real state).
  bool allFinite() const {
    using std::isfinite;
    return isfinite((p.sum() + v.sum()) + (q.coeffs().sum() + Omega.sum()));
  }
};

/// State of the IMU-driven standard estimator: [p, v, q, gyro bias, accelerometer bias].
template <typename Scalar_> struct ImuNavState {
  using Scalar = Scalar_;
  static constexpr int DoF = 15;
  static constexpr int kPos = 0, kVel = 3, kAtt = 6, kGyroBias = 9, kAccBias = 12;
  using Tangent = Eigen::Matrix<Scalar, DoF, 1>;

  Vector3<Scalar> p{Vector3<Scalar>::Zero()};
  Vector3<Scalar> v{Vector3<Scalar>::Zero()};
  Quaternion<Scalar> q{Quaternion<Scalar>::Identity()};
  Vector3<Scalar> bg{Vector3<Scalar>::Zero()};  ///< gyroscope bias, rad/s
  Vector3<Scalar> ba{Vector3<Scalar>::Zero()};  ///< accelerometer bias, m/s^2

  ImuNavState plus(const Tangent& d) const {
    ImuNavState y;
    y.p = p + d.template segment<3>(kPos);
    y.v = v + d.template segment<3>(kVel);
    y.q = (q * quatExp(d.template segment<3>(kAtt))).normalized();
    y.bg = bg + d.template segment<3>(kGyroBias);
    y.ba = ba + d.template segment<3>(kAccBias);
    return y;
  }
  Tangent minus(const ImuNavState& o) const {
    Tangent d;
    d.template segment<3>(kPos) = p - o.p;
    d.template segment<3>(kVel) = v - o.v;
    d.template segment<3>(kAtt) = quatLog(Quaternion<Scalar>(o.q.conjugate() * q));
    d.template segment<3>(kGyroBias) = bg - o.bg;
    d.template segment<3>(kAccBias) = ba - o.ba;
    return d;
  }
  /// No NaN or Inf (one sum, as NavState::allFinite).
  bool allFinite() const {
    using std::isfinite;
    return isfinite((p.sum() + v.sum()) + (q.coeffs().sum() + (bg.sum() + ba.sum())));
  }
};

/// What every estimator hands to the controller, detectors and policy: the same type whatever
/// its source. Time stamps are microseconds (int64), as PX4's hrt_abstime.
template <typename Scalar> struct Estimate {
  std::int64_t timeUs{0};
  Vector3<Scalar> p{Vector3<Scalar>::Zero()};
  Vector3<Scalar> v{Vector3<Scalar>::Zero()};
  Quaternion<Scalar> q{Quaternion<Scalar>::Identity()};
  Vector3<Scalar> Omega{Vector3<Scalar>::Zero()};
  bool valid{false};
};

}  // namespace mars
