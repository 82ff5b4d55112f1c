#pragma once
/// @file Residual generation (paper Sec. III-B): r_k = Y_s,k - h_r(x_r,k), the IMU readings
/// against what the resilient estimate implies: the gyroscope against Omega_hat, the
/// accelerometer against the specific force of the estimated thrust, drag and attitude,
/// h_acc = (f^B + R(q_hat)^T f_a(v_hat)) / m. Per-axis residuals are normalised by their
/// attack-free standard deviations and folded into one scalar score.

#include <cmath>

#include "mars/core/math.hpp"
#include "mars/estimation/state.hpp"
#include "mars/model/airframe.hpp"
#include "mars/model/rotor.hpp"

namespace mars {

/// Attack-free standard deviation of each residual axis (sensor noise plus estimate error).
template <typename Scalar> struct ResidualScale {
  Vector3<Scalar> gyro{Vector3<Scalar>::Constant(Scalar(0.03))};  ///< rad/s
  Vector3<Scalar> accel{Vector3<Scalar>::Constant(Scalar(0.15))};  ///< m/s^2
};

template <typename Scalar> struct ImuResidual {
  Vector3<Scalar> gyro{Vector3<Scalar>::Zero()};   ///< gyro - Omega_hat, rad/s
  Vector3<Scalar> accel{Vector3<Scalar>::Zero()};  ///< accel - h_acc, m/s^2
  Eigen::Matrix<Scalar, 6, 1> normalised{Eigen::Matrix<Scalar, 6, 1>::Zero()};  ///< per axis / scale
  Scalar chiSquare{0};  ///< |normalised|^2, ~ chi^2(6) without attack
  Scalar score{0};      ///< RMS of the normalised axes, ~1 without attack: the CUSUM input r_k
};

/// h_r and the residual for one IMU sample.
template <typename Scalar> class ResidualGenerator {
 public:
  ResidualGenerator() = default;
  ResidualGenerator(Scalar mass, const BodyDrag<Scalar>& drag, const ResidualScale<Scalar>& scale)
      : mass_(mass), drag_(drag), scale_(scale) {}

  /// Specific force implied by the resilient estimate and its wrench, body frame (h_acc).
  Vector3<Scalar> expectedSpecificForce(const Estimate<Scalar>& e, const Vector3<Scalar>& thrustForce) const {
    return (thrustForce + e.q.conjugate() * drag_.force(e.v)) / mass_;
  }

  /// Residual of a gyro/accelerometer sample against the estimate e and its body force.
  ImuResidual<Scalar> compute(const Vector3<Scalar>& gyro, const Vector3<Scalar>& accel, const Estimate<Scalar>& e,
                              const Vector3<Scalar>& thrustForce) const {
    using std::sqrt;
    ImuResidual<Scalar> r;
    r.gyro = gyro - e.Omega;
    r.accel = accel - expectedSpecificForce(e, thrustForce);
    r.normalised.template head<3>() = r.gyro.cwiseQuotient(scale_.gyro);
    r.normalised.template tail<3>() = r.accel.cwiseQuotient(scale_.accel);
    r.chiSquare = r.normalised.squaredNorm();
    r.score = sqrt(r.chiSquare / Scalar(6));
    return r;
  }

  const ResidualScale<Scalar>& scale() const { return scale_; }

 private:
  Scalar mass_{1};
  BodyDrag<Scalar> drag_{};
  ResidualScale<Scalar> scale_{};
};

/// Tracks slowly varying residual offsets (wind acting through the rotor drag, model mismatch)
/// with a first-order filter of time constant tauS, so they are not mistaken for an attack. It
/// adapts only on residuals within `gate` sigma and while no alarm is raised, so an attack is
/// never learned away.
template <typename Scalar> class ResidualBiasTracker {
 public:
  explicit ResidualBiasTracker(Scalar tauS = Scalar(1), Scalar gate = Scalar(20)) : tau_(tauS), gate_(gate) {}

  /// Removes the tracked offset from r (normalised units) and, if allowed, adapts it.
  void apply(ImuResidual<Scalar>& r, Scalar dt, bool alarm) {
    using std::sqrt;
    const Eigen::Matrix<Scalar, 6, 1> raw = r.normalised;
    r.normalised -= bias_;
    r.chiSquare = r.normalised.squaredNorm();
    r.score = sqrt(r.chiSquare / Scalar(6));
    if (alarm || !(tau_ > Scalar(0)) || !(dt > Scalar(0)) || !raw.allFinite()) return;
    if (r.normalised.cwiseAbs().maxCoeff() > gate_) return;
    const Scalar a = dt / (tau_ + dt);
    bias_ += a * (raw - bias_);
  }
  const Eigen::Matrix<Scalar, 6, 1>& bias() const { return bias_; }
  void reset() { bias_.setZero(); }

 private:
  Scalar tau_, gate_;
  Eigen::Matrix<Scalar, 6, 1> bias_{Eigen::Matrix<Scalar, 6, 1>::Zero()};
};

}  // namespace mars
