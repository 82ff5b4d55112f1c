#pragma once
/// @file
/// Manifold states of the estimators: R^3 x R^3 x S^3 x R^3 (resilient) and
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
  /// Ceiling of each 3-block's standard deviation (m, m/s, rad, rad/s): the filter holds every
  /// variance under it (Ekf::capVariances), so a long loss of aiding leaves it finite and lost,
  /// not overflowed. Far above anything a flight meets; an attitude sigma of pi means unknown.
  static constexpr double kMaxSigma[DoF / 3] = {1e4, 1e3, kPi, 1e2};
  using Tangent = Eigen::Matrix<Scalar, DoF, 1>;

  Vector3<Scalar> p{Vector3<Scalar>::Zero()};            ///< position, NED, m
  Vector3<Scalar> v{Vector3<Scalar>::Zero()};            ///< velocity, NED, m/s
  Quaternion<Scalar> q{Quaternion<Scalar>::Identity()};  ///< body -> earth
  Vector3<Scalar> Omega{Vector3<Scalar>::Zero()};        ///< body rate, FRD, rad/s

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

/// State of the disturbance-aware resilient estimator: the paper's [p, v, q, Omega] plus three
/// unknown inputs that would otherwise end up in the attitude and the residual:
/// wind (earth-frame air-mass velocity; only its horizontal part acts, see RseDisturbanceModel),
/// a body-frame force and a body-frame torque disturbance (model error, centre-of-mass offset).
template <typename Scalar_> struct DisturbedNavState {
  using Scalar = Scalar_;
  static constexpr int DoF = 21;
  static constexpr int kPos = 0, kVel = 3, kAtt = 6, kRate = 9, kWind = 12, kForce = 15, kTorque = 18;
  /// Ceiling of each 3-block's standard deviation (m, m/s, rad, rad/s, m/s, N, N m): see NavState.
  static constexpr double kMaxSigma[DoF / 3] = {1e4, 1e3, kPi, 1e2, 1e2, 1e3, 1e2};
  using Tangent = Eigen::Matrix<Scalar, DoF, 1>;

  Vector3<Scalar> p{Vector3<Scalar>::Zero()};            ///< position, NED, m
  Vector3<Scalar> v{Vector3<Scalar>::Zero()};            ///< velocity, NED, m/s
  Quaternion<Scalar> q{Quaternion<Scalar>::Identity()};  ///< body -> earth
  Vector3<Scalar> Omega{Vector3<Scalar>::Zero()};        ///< body rate, FRD, rad/s
  Vector3<Scalar> wind{Vector3<Scalar>::Zero()};         ///< air-mass velocity, NED, m/s
  Vector3<Scalar> force{Vector3<Scalar>::Zero()};        ///< force disturbance, body FRD, N
  Vector3<Scalar> torque{Vector3<Scalar>::Zero()};       ///< torque disturbance about the centre of mass, body FRD, N m

  DisturbedNavState plus(const Tangent& d) const {
    DisturbedNavState y;
    y.p = p + d.template segment<3>(kPos);
    y.v = v + d.template segment<3>(kVel);
    y.q = (q * quatExp(d.template segment<3>(kAtt))).normalized();
    y.Omega = Omega + d.template segment<3>(kRate);
    y.wind = wind + d.template segment<3>(kWind);
    y.force = force + d.template segment<3>(kForce);
    y.torque = torque + d.template segment<3>(kTorque);
    return y;
  }
  Tangent minus(const DisturbedNavState& o) const {
    Tangent d;
    d.template segment<3>(kPos) = p - o.p;
    d.template segment<3>(kVel) = v - o.v;
    d.template segment<3>(kAtt) = quatLog(Quaternion<Scalar>(o.q.conjugate() * q));
    d.template segment<3>(kRate) = Omega - o.Omega;
    d.template segment<3>(kWind) = wind - o.wind;
    d.template segment<3>(kForce) = force - o.force;
    d.template segment<3>(kTorque) = torque - o.torque;
    return d;
  }
  /// No NaN or Inf (one sum, as NavState::allFinite).
  bool allFinite() const {
    using std::isfinite;
    return isfinite((p.sum() + v.sum()) + (q.coeffs().sum() + Omega.sum()) + (wind.sum() + force.sum() + torque.sum()));
  }
};

/// State of the IMU-driven standard estimator: [p, v, q, gyro bias, accelerometer bias].
template <typename Scalar_> struct ImuNavState {
  using Scalar = Scalar_;
  static constexpr int DoF = 15;
  static constexpr int kPos = 0, kVel = 3, kAtt = 6, kGyroBias = 9, kAccBias = 12;
  /// Ceiling of each 3-block's standard deviation (m, m/s, rad, rad/s, m/s^2): see NavState.
  static constexpr double kMaxSigma[DoF / 3] = {1e4, 1e3, kPi, 1.0, 10.0};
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

/// What the resilient estimate predicts the IMU reads now (h_r of Sec. III-B) and how
/// uncertain that prediction is: the RSE covariance mapped through h_r plus the wrench
/// uncertainty (6x6, [gyro; accelerometer]). Independent of the IMU by construction.
template <typename Scalar> struct ImuPrediction {
  Vector3<Scalar> gyro{Vector3<Scalar>::Zero()};   ///< Omega_hat, rad/s
  Vector3<Scalar> accel{Vector3<Scalar>::Zero()};  ///< specific force h_acc, body FRD, m/s^2
  Eigen::Matrix<Scalar, 6, 6> covariance{Eigen::Matrix<Scalar, 6, 6>::Zero()};
  Quaternion<Scalar> q{Quaternion<Scalar>::Identity()};         ///< attitude estimate, body -> earth
  Matrix3<Scalar> attitudeCovariance{Matrix3<Scalar>::Zero()};  ///< of its body-frame error, rad^2
  /// Cross-covariance of the predicted readings [gyro; accel] with the attitude error (6x3).
  Eigen::Matrix<Scalar, 6, 3> attitudeCross{Eigen::Matrix<Scalar, 6, 3>::Zero()};
  bool valid{false};
};

}  // namespace mars
