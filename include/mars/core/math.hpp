#pragma once
/// @file
/// Small fixed-size math helpers: finiteness checks, skew matrices, SO(3) exp/log.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace mars {

template <typename Scalar> using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
template <typename Scalar> using Matrix3 = Eigen::Matrix<Scalar, 3, 3>;
template <typename Scalar> using Quaternion = Eigen::Quaternion<Scalar>;

/// Blocks template argument deduction, so Eigen expressions (e.g. Vector3d::Zero()) bind to
/// fixed-size parameters whose Scalar is deduced from another argument.
template <typename T> struct TypeIdentity { using type = T; };
template <typename T> using NonDeduced = typename TypeIdentity<T>::type;

/// pi in double precision (EIGEN_PI is long double).
constexpr double kPi = 3.14159265358979323846;

/// Standard gravity, m/s^2 (acts along +z of the NED earth frame).
template <typename Scalar> inline const Scalar kGravity = Scalar(9.80665);

/// True when every coefficient of a fixed-size Eigen expression is finite.
template <typename Derived> bool allFinite(const Eigen::MatrixBase<Derived>& m) { return m.allFinite(); }
/// True when a scalar is finite.
template <typename Scalar> bool isFinite(Scalar s) { return std::isfinite(s); }
/// True when all four quaternion coefficients are finite.
template <typename Scalar> bool allFinite(const Quaternion<Scalar>& q) { return q.coeffs().allFinite(); }

/// Skew-symmetric matrix: skew(a) * b == a.cross(b).
template <typename Derived> Matrix3<typename Derived::Scalar> skew(const Eigen::MatrixBase<Derived>& a) {
  using S = typename Derived::Scalar;
  Matrix3<S> m;
  m << S(0), -a(2), a(1), a(2), S(0), -a(0), -a(1), a(0), S(0);
  return m;
}

/// Unit quaternion of the rotation vector phi (exponential map of SO(3)). Written with
/// unqualified math calls so that automatic-differentiation scalars work through ADL.
template <typename Derived> Quaternion<typename Derived::Scalar> quatExp(const Eigen::MatrixBase<Derived>& phi) {
  using S = typename Derived::Scalar;
  using std::cos;
  using std::sin;
  using std::sqrt;
  const S angle2 = phi.squaredNorm();
  S k;  // sin(angle/2)/angle
  S w;
  if (angle2 < S(0.01)) {
    // Taylor series in x^2 = (angle/2)^2 (an IMU or rotor step is far below 0.1 rad); the first
    // omitted terms are below 1e-16 relative: no sin, cos or sqrt call on a flight controller
    const S x2 = S(0.25) * angle2;  // constants as reciprocals: a multiply, not a divide
    k = S(0.5) *
        (S(1) - x2 * S(1.0 / 6) * (S(1) - x2 * S(1.0 / 20) * (S(1) - x2 * S(1.0 / 42) * (S(1) - x2 * S(1.0 / 72)))));
    w = S(1) - x2 * S(0.5) * (S(1) - x2 * S(1.0 / 12) * (S(1) - x2 * S(1.0 / 30) * (S(1) - x2 * S(1.0 / 56))));
  } else {
    const S angle = sqrt(angle2);
    k = sin(angle / S(2)) / angle;
    w = cos(angle / S(2));
  }
  return Quaternion<S>(w, k * phi(0), k * phi(1), k * phi(2));
}

/// Rotation vector of a unit quaternion (logarithm of SO(3)), angle in [0, pi].
template <typename Scalar> Vector3<Scalar> quatLog(const Quaternion<Scalar>& qin) {
  using std::atan2;
  using std::sqrt;
  Quaternion<Scalar> q = qin;
  if (q.w() < Scalar(0)) q.coeffs() = -q.coeffs();  // shortest rotation
  const Vector3<Scalar> v = q.vec();
  const Scalar s2 = v.squaredNorm();
  if (s2 < Scalar(1e-12)) return (Scalar(2) / q.w()) * v;  // small-angle limit
  const Scalar s = sqrt(s2);
  const Scalar angle = Scalar(2) * atan2(s, q.w());
  return (angle / s) * v;
}

/// Right Jacobian of SO(3): Exp(phi + d) ~= Exp(phi) Exp(Jr(phi) d) for small d.
template <typename Scalar> Matrix3<Scalar> rightJacobian(const Vector3<Scalar>& phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  using S = Scalar;
  const S t2 = phi.squaredNorm();
  S c1, c2;  // (1 - cos t)/t^2 and (t - sin t)/t^3
  if (t2 < S(0.01)) {
    // Taylor series below 0.1 rad, first omitted terms below 1e-16 relative
    c1 = S(0.5) *
         (S(1) - t2 * S(1.0 / 12) * (S(1) - t2 * S(1.0 / 30) * (S(1) - t2 * S(1.0 / 56) * (S(1) - t2 * S(1.0 / 90)))));
    c2 = S(1.0 / 6) *
         (S(1) - t2 * S(1.0 / 20) * (S(1) - t2 * S(1.0 / 42) * (S(1) - t2 * S(1.0 / 72) * (S(1) - t2 * S(1.0 / 110)))));
  } else {
    const S t = sqrt(t2);
    c1 = (S(1) - cos(t)) / t2;
    c2 = (t - sin(t)) / (t2 * t);
  }
  // I - c1 [phi]x + c2 [phi]x^2, with [phi]x^2 = phi phi^T - t^2 I
  const S x = phi(0), y = phi(1), z = phi(2);
  const S d = S(1) - c2 * t2;
  Matrix3<S> J;
  J << d + c2 * x * x, c1 * z + c2 * x * y, -c1 * y + c2 * x * z,  //
      -c1 * z + c2 * x * y, d + c2 * y * y, c1 * x + c2 * y * z,   //
      c1 * y + c2 * x * z, -c1 * x + c2 * y * z, d + c2 * z * z;
  return J;
}

/// Yaw (heading) of a body-to-earth quaternion, ZYX Euler convention, rad in (-pi, pi].
template <typename Scalar> Scalar yawOf(const Quaternion<Scalar>& q) {
  using std::atan2;
  return atan2(Scalar(2) * (q.w() * q.z() + q.x() * q.y()), Scalar(1) - Scalar(2) * (q.y() * q.y() + q.z() * q.z()));
}

/// Roll, pitch, yaw (ZYX Euler angles, rad) of a body-to-earth quaternion.
template <typename Scalar> Vector3<Scalar> eulerOf(const Quaternion<Scalar>& q) {
  const Scalar sinp = Scalar(2) * (q.w() * q.y() - q.z() * q.x());
  const Scalar pitch = std::abs(sinp) >= Scalar(1) ? std::copysign(Scalar(EIGEN_PI / 2), sinp) : std::asin(sinp);
  const Scalar roll =
      std::atan2(Scalar(2) * (q.w() * q.x() + q.y() * q.z()), Scalar(1) - Scalar(2) * (q.x() * q.x() + q.y() * q.y()));
  return Vector3<Scalar>(roll, pitch, yawOf(q));
}

/// Body-to-earth quaternion from ZYX Euler angles (roll, pitch, yaw), rad.
template <typename Scalar> Quaternion<Scalar> quatFromEuler(Scalar roll, Scalar pitch, Scalar yaw) {
  using AA = Eigen::AngleAxis<Scalar>;
  return Quaternion<Scalar>(AA(yaw, Vector3<Scalar>::UnitZ()) * AA(pitch, Vector3<Scalar>::UnitY()) *
                            AA(roll, Vector3<Scalar>::UnitX()));
}

/// Wrap an angle to (-pi, pi].
template <typename Scalar> Scalar wrapPi(Scalar a) {
  const Scalar twoPi = Scalar(2 * EIGEN_PI);
  a = std::fmod(a + Scalar(EIGEN_PI), twoPi);
  if (a < Scalar(0)) a += twoPi;
  return a - Scalar(EIGEN_PI);
}

/// earthToHeading() below with c = cos(psi) and s = sin(psi) given.
template <typename Scalar> Vector3<Scalar> earthToHeading(const Vector3<Scalar>& v, Scalar c, Scalar s) {
  return Vector3<Scalar>(c * v.x() + s * v.y(), -s * v.x() + c * v.y(), v.z());
}

/// Rotate an earth-frame vector into the yaw-only ("heading") frame: R_z(psi)^T v.
/// This is the projection the paper uses for V_C^B in the torque compensation (eq. 4),
/// because roll and pitch are unknown while the IMU is under attack.
template <typename Scalar> Vector3<Scalar> earthToHeading(const Vector3<Scalar>& v, Scalar psi) {
  return earthToHeading(v, std::cos(psi), std::sin(psi));
}

/// cos and sin of the heading yawOf(q) of a unit quaternion, without trigonometric functions:
/// the normalised first column (R00, R10) of R(q); (1, 0) at gimbal lock, where yawOf gives 0.
template <typename Scalar> void headingCosSin(const Quaternion<Scalar>& q, Scalar& c, Scalar& s) {
  const Scalar r00 = Scalar(1) - Scalar(2) * (q.y() * q.y() + q.z() * q.z());
  const Scalar r10 = Scalar(2) * (q.w() * q.z() + q.x() * q.y());
  const Scalar h = std::sqrt(r00 * r00 + r10 * r10);
  if (h > Scalar(0))
    c = r00 / h, s = r10 / h;
  else
    c = Scalar(1), s = Scalar(0);
}

}  // namespace mars
