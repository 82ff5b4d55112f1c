#pragma once
/// @file
/// Residual generation (paper Sec. III-B): r_k = Y_s,k - h_r(x_r,k), the IMU readings
/// against what the resilient estimate implies (ImuPrediction: the gyroscope against Omega_hat,
/// the accelerometer against the specific force of the estimated wrench, drag, attitude and
/// disturbances), whitened by its predicted covariance: the RSE covariance mapped through h_r,
/// plus a per-axis noise floor (sensor noise, vibration, fast model error); and, beyond the
/// paper, the standard estimator's tilt (roll and pitch) against the resilient one (what a slow
/// gyroscope offset corrupts before the vehicle drifts away; heading is left out, as both
/// estimators may drift in yaw together without a compass), whitened jointly. Aggressive flight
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
  Vector3<Scalar> gyro{Vector3<Scalar>::Constant(Scalar(0.03))};   ///< rad/s
  Vector3<Scalar> accel{Vector3<Scalar>::Constant(Scalar(0.15))};  ///< m/s^2
  /// rad per tilt axis: the standard estimator's own attitude error and what the RSE's
  /// covariance leaves out; 0 leaves the tilt out of the residual (the paper's 6-axis residual).
  Scalar attitude{Scalar(0.03)};
};

template <typename Scalar> struct ImuResidual {
  Vector3<Scalar> gyro{Vector3<Scalar>::Zero()};   ///< gyro - h_gyro, rad/s
  Vector3<Scalar> accel{Vector3<Scalar>::Zero()};  ///< accel - h_acc, m/s^2
  /// Log(q_r^-1 q_s), body frame, rad (0 without it); x and y (the tilt) enter the residual
  Vector3<Scalar> attitude{Vector3<Scalar>::Zero()};
  Eigen::Matrix<Scalar, 6, 1> normalised{Eigen::Matrix<Scalar, 6, 1>::Zero()};  ///< L^-1 r (S = L L^T)
  Eigen::Matrix<Scalar, 2, 1> attitudeNormalised{Eigen::Matrix<Scalar, 2, 1>::Zero()};
  Scalar chiSquare{0};  ///< r^T S^-1 r over all axes, ~ chi^2(dof) without attack
  int dof{6};           ///< 6, or 8 with the tilt
  Scalar score{0};      ///< sqrt(chiSquare / dof), ~1 without attack: the CUSUM input r_k
};

/// h_r's normaliser and the residual of each IMU sample against it.
template <typename Scalar> class ResidualGenerator {
 public:
  ResidualGenerator() = default;
  explicit ResidualGenerator(const ResidualScale<Scalar>& scale) : scale_(scale) {}

  /// Takes a new prediction: S = its covariance + diag(floor^2), factorised once (the estimate
  /// changes at the tachometer and fix rates; IMU samples between reuse it). extraSigma, if
  /// given, adds its squares to the six floors (gyro x, y, z, accelerometer x, y, z; the
  /// pipeline's unaided widening). Returns false, and keeps no prediction, if it is invalid or
  /// S is not positive definite.
  bool prepare(const ImuPrediction<Scalar>& p, const Eigen::Matrix<Scalar, 6, 1>* extraSigma = nullptr) {
    ready_ = false;
    if (!p.valid) return false;
    Eigen::Matrix<Scalar, 6, 6> S = p.covariance;
    for (int i = 0; i < 3; ++i) {
      S(i, i) += scale_.gyro(i) * scale_.gyro(i);
      S(i + 3, i + 3) += scale_.accel(i) * scale_.accel(i);
    }
    if (extraSigma) S.diagonal() += extraSigma->cwiseAbs2();
    S = (Scalar(0.5) * (S + S.transpose())).eval();
    if (!chol_.compute(S)) return false;
    if (scale_.attitude > Scalar(0)) {
      // joint [gyro; accel; tilt]: the tilt error is correlated with the accelerometer
      // prediction (tilt and wind are told apart only slowly), so the eight are whitened together
      Eigen::Matrix<Scalar, 8, 8> S8;
      S8.template topLeftCorner<6, 6>() = S;
      S8.template topRightCorner<6, 2>() = p.attitudeCross.template leftCols<2>();
      S8.template bottomLeftCorner<2, 6>() = p.attitudeCross.template leftCols<2>().transpose();
      S8.template bottomRightCorner<2, 2>() =
          Scalar(0.5) * (p.attitudeCovariance.template topLeftCorner<2, 2>() +
                         p.attitudeCovariance.template topLeftCorner<2, 2>().transpose());
      S8(6, 6) += scale_.attitude * scale_.attitude;
      S8(7, 7) += scale_.attitude * scale_.attitude;
      if (!chol8_.compute(S8)) return false;
    }
    prediction_ = p;
    return ready_ = true;
  }
  /// Takes a new prediction's means (gyro, accel, q) and keeps the normaliser of the last
  /// prepare(): for an estimate whose covariance has not changed since (the RSE's propagation
  /// interval; the normaliser then lags the state's effect on h_r's Jacobian by at most that
  /// interval). Returns false, and keeps the old prediction, if nothing was prepared or the
  /// means are not finite.
  bool prepareMean(const ImuPrediction<Scalar>& p) {
    if (!ready_ || !p.valid) return false;
    prediction_.gyro = p.gyro;
    prediction_.accel = p.accel;
    prediction_.q = p.q;
    return true;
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
    if (qStandard && scale_.attitude > Scalar(0)) {
      r.attitude = quatLog(Quaternion<Scalar>(prediction_.q.conjugate() * *qStandard));
      Eigen::Matrix<Scalar, 8, 1> v8;
      v8 << v, r.attitude.template head<2>();
      const Eigen::Matrix<Scalar, 8, 1> w = chol8_.solveLower(v8);
      r.normalised = w.template head<6>();
      r.attitudeNormalised = w.template tail<2>();
      r.chiSquare = w.squaredNorm();
      r.dof = 8;
    } else {
      r.normalised = chol_.solveLower(v);
      r.chiSquare = r.normalised.squaredNorm();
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
  SmallCholesky<Scalar, 8> chol8_{};
  bool ready_{false};
};

}  // namespace mars
