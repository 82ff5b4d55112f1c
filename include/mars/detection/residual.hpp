#pragma once
/// @file Residual generation (paper Sec. III-B): r_k = Y_s,k - h_r(x_r,k), the IMU readings
/// against what the resilient estimate implies (ImuPrediction: the gyroscope against Omega_hat,
/// the accelerometer against the specific force of the estimated wrench, drag, attitude and
/// disturbances), whitened by its predicted covariance: the RSE covariance mapped through h_r,
/// plus a per-axis noise floor (sensor noise, vibration, fast model error); and, beyond the
/// paper, the standard estimator's attitude against the resilient one (what a slow gyroscope
/// offset corrupts before the vehicle drifts away), whitened the same way. Aggressive flight
/// widens the band through the RSE's own uncertainty; nothing is learned from the IMU, so no
/// attack can move the normaliser or the prediction (docs/detection.md).

#include <cmath>

#include "mars/core/cholesky.hpp"
#include "mars/core/math.hpp"
#include "mars/estimation/state.hpp"

namespace mars {

/// Noise floor of each residual axis, added to the predicted covariance (standard deviations
/// per sample): IMU noise and vibration, and model error faster than the RSE can follow.
template <typename Scalar> struct ResidualScale {
  Vector3<Scalar> gyro{Vector3<Scalar>::Constant(Scalar(0.03))};  ///< rad/s
  Vector3<Scalar> accel{Vector3<Scalar>::Constant(Scalar(0.15))};  ///< m/s^2
  /// rad per axis: the standard estimator's own attitude error and what the RSE's covariance
  /// leaves out; 0 leaves the attitude out of the residual (the paper's 6-axis residual).
  Scalar attitude{Scalar(0.03)};
};

template <typename Scalar> struct ImuResidual {
  Vector3<Scalar> gyro{Vector3<Scalar>::Zero()};   ///< gyro - h_gyro, rad/s
  Vector3<Scalar> accel{Vector3<Scalar>::Zero()};  ///< accel - h_acc, m/s^2
  Vector3<Scalar> attitude{Vector3<Scalar>::Zero()};  ///< Log(q_r^-1 q_s), body frame, rad (0 without it)
  Eigen::Matrix<Scalar, 6, 1> normalised{Eigen::Matrix<Scalar, 6, 1>::Zero()};  ///< L^-1 r (S = L L^T)
  Vector3<Scalar> attitudeNormalised{Vector3<Scalar>::Zero()};
  Scalar chiSquare{0};  ///< r^T S^-1 r over all axes, ~ chi^2(dof) without attack
  int dof{6};           ///< 6, or 9 with the attitude
  Scalar score{0};      ///< sqrt(chiSquare / dof), ~1 without attack: the CUSUM input r_k
};

/// h_r's normaliser and the residual of each IMU sample against it.
template <typename Scalar> class ResidualGenerator {
 public:
  ResidualGenerator() = default;
  explicit ResidualGenerator(const ResidualScale<Scalar>& scale) : scale_(scale) {}

  /// Takes a new prediction: S = its covariance + diag(floor^2), factorised once (the estimate
  /// changes at the tachometer and fix rates; IMU samples between reuse it). Returns false, and
  /// keeps no prediction, if it is invalid or S is not positive definite.
  bool prepare(const ImuPrediction<Scalar>& p) {
    ready_ = false;
    if (!p.valid) return false;
    Eigen::Matrix<Scalar, 6, 6> S = p.covariance;
    for (int i = 0; i < 3; ++i) {
      S(i, i) += scale_.gyro(i) * scale_.gyro(i);
      S(i + 3, i + 3) += scale_.accel(i) * scale_.accel(i);
    }
    S = (Scalar(0.5) * (S + S.transpose())).eval();
    if (!chol_.compute(S)) return false;
    if (scale_.attitude > Scalar(0)) {
      Matrix3<Scalar> Sa = Scalar(0.5) * (p.attitudeCovariance + p.attitudeCovariance.transpose());
      Sa.diagonal().array() += scale_.attitude * scale_.attitude;
      if (!cholAtt_.compute(Sa)) return false;
    }
    prediction_ = p;
    return ready_ = true;
  }
  bool ready() const { return ready_; }

  /// Residual of one gyro/accelerometer sample against the prepared prediction, and of the
  /// standard estimator's attitude qStandard when the attitude floor is set (else pass nullptr).
  ImuResidual<Scalar> compute(const Vector3<Scalar>& gyro, const Vector3<Scalar>& accel,
                              const Quaternion<Scalar>* qStandard = nullptr) const {
    using std::sqrt;
    ImuResidual<Scalar> r;
    r.gyro = gyro - prediction_.gyro;
    r.accel = accel - prediction_.accel;
    Eigen::Matrix<Scalar, 6, 1> v;
    v << r.gyro, r.accel;
    r.normalised = chol_.solveLower(v);
    r.chiSquare = r.normalised.squaredNorm();
    if (qStandard && scale_.attitude > Scalar(0)) {
      r.attitude = quatLog(Quaternion<Scalar>(prediction_.q.conjugate() * *qStandard));
      r.attitudeNormalised = cholAtt_.solveLower(r.attitude);
      r.chiSquare += r.attitudeNormalised.squaredNorm();
      r.dof = 9;
    }
    r.score = sqrt(r.chiSquare / Scalar(r.dof));
    return r;
  }

  const ImuPrediction<Scalar>& prediction() const { return prediction_; }
  const ResidualScale<Scalar>& scale() const { return scale_; }

 private:
  ResidualScale<Scalar> scale_{};
  ImuPrediction<Scalar> prediction_{};
  SmallCholesky<Scalar, 6> chol_{};
  SmallCholesky<Scalar, 3> cholAtt_{};
  bool ready_{false};
};

}  // namespace mars
