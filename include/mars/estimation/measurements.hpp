#pragma once
/// @file
/// Measurement models shared by both estimators (paper's y = [p, v, psi]): GPS or
/// motion-capture position and velocity, compass heading, and the direction of the magnetic
/// field in the body frame (a 3-axis magnetometer). Each is templated on a State exposing p, v,
/// q and the tangent offsets kPos, kVel, kAtt.

#include "mars/core/math.hpp"

namespace mars {

/// One earth-frame 3-vector of the state observed directly: position (Offset = kPos, m, GPS or
/// motion capture) or velocity (Offset = kVel, m/s).
template <typename State, int Offset> struct Vector3Measurement {
  static_assert(Offset == State::kPos || Offset == State::kVel, "observes position or velocity");
  using Scalar = typename State::Scalar;
  static constexpr int Dim = 3;
  using Measurement = Vector3<Scalar>;
  Vector3<Scalar> predict(const State& x, Eigen::Matrix<Scalar, 3, State::DoF>* H) const {
    if (H) {
      H->setZero();
      H->template block<3, 3>(0, Offset).setIdentity();
    }
    return Offset == State::kPos ? x.p : x.v;
  }
  Vector3<Scalar> residual(const Measurement& z, const Vector3<Scalar>& zHat) const { return z - zHat; }
  bool finite(const Measurement& z) const { return z.allFinite(); }
};

template <typename State> using PositionMeasurement = Vector3Measurement<State, State::kPos>;
template <typename State> using VelocityMeasurement = Vector3Measurement<State, State::kVel>;

/// Position and velocity together, [p; v] (one GPS fix).
template <typename State> struct PositionVelocityMeasurement {
  using Scalar = typename State::Scalar;
  static constexpr int Dim = 6;
  using Vector6 = Eigen::Matrix<Scalar, 6, 1>;
  using Measurement = Vector6;
  Vector6 predict(const State& x, Eigen::Matrix<Scalar, 6, State::DoF>* H) const {
    if (H) {
      H->setZero();
      H->template block<3, 3>(0, State::kPos).setIdentity();
      H->template block<3, 3>(3, State::kVel).setIdentity();
    }
    Vector6 z;
    z << x.p, x.v;
    return z;
  }
  Vector6 residual(const Measurement& z, const Vector6& zHat) const { return z - zHat; }
  bool finite(const Measurement& z) const { return z.allFinite(); }
};

/// Compass heading psi = atan2(R10, R00), rad; the residual is wrapped to (-pi, pi].
template <typename State> struct HeadingMeasurement {
  using Scalar = typename State::Scalar;
  static constexpr int Dim = 1;
  using Vector1 = Eigen::Matrix<Scalar, 1, 1>;
  using Measurement = Vector1;
  Vector1 predict(const State& x, Eigen::Matrix<Scalar, 1, State::DoF>* H) const {
    const Matrix3<Scalar> R = x.q.toRotationMatrix();
    if (H) {
      // q (x) Exp(dtheta): dR = R skew(dtheta), so d[R00, R10] = [R01 dz - R02 dy, R11 dz - R12 dy].
      const Scalar n = R(0, 0) * R(0, 0) + R(1, 0) * R(1, 0);
      H->setZero();
      (*H)(0, State::kAtt + 1) = (R(1, 0) * R(0, 2) - R(0, 0) * R(1, 2)) / n;
      (*H)(0, State::kAtt + 2) = (R(0, 0) * R(1, 1) - R(1, 0) * R(0, 1)) / n;
    }
    using std::atan2;
    return Vector1(atan2(R(1, 0), R(0, 0)));
  }
  Vector1 residual(const Measurement& z, const Vector1& zHat) const { return Vector1(wrapPi(Scalar(z(0) - zHat(0)))); }
  bool finite(const Measurement& z) const { return z.allFinite(); }
};

/// Unit vector of the earth's magnetic field in NED from its inclination (dip, positive
/// downward) and declination (east of true north), rad: what a world magnetic model gives for
/// the flight's location.
template <typename Scalar> Vector3<Scalar> earthMagneticField(Scalar inclination, Scalar declination) {
  using std::cos;
  using std::sin;
  return Vector3<Scalar>(cos(inclination) * cos(declination), cos(inclination) * sin(declination), sin(inclination));
}

/// Direction of the magnetic field in the body frame, b = R^T m (m: the earth field's unit
/// vector, NED; z: the calibrated magnetometer reading normalised). Unlike a heading, it needs
/// no tilt from elsewhere, and it observes the attitude about both axes normal to m: with the
/// field's dip, tilt as well as heading. Rotation about m stays unobserved.
template <typename State> struct MagneticFieldMeasurement {
  using Scalar = typename State::Scalar;
  static constexpr int Dim = 3;
  using Measurement = Vector3<Scalar>;
  Vector3<Scalar> earthField{earthMagneticField(Scalar(1.1), Scalar(0))};  ///< unit, NED

  Vector3<Scalar> predict(const State& x, Eigen::Matrix<Scalar, 3, State::DoF>* H) const {
    const Vector3<Scalar> b = x.q.conjugate() * earthField;
    if (H) {
      // q (x) Exp(dtheta): (R (I + [dtheta]x))^T m = b - dtheta x b = b + [b]x dtheta
      H->setZero();
      H->template block<3, 3>(0, State::kAtt) = skew(b);
    }
    return b;
  }
  Vector3<Scalar> residual(const Measurement& z, const Vector3<Scalar>& zHat) const { return z - zHat; }
  bool finite(const Measurement& z) const { return z.allFinite(); }
};

}  // namespace mars
