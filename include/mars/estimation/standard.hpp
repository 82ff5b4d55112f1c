#pragma once
/// @file The standard estimator: an IMU-driven strapdown EKF over [p, v, q, b_g, b_a] fusing
/// position/velocity and compass heading; a compact stand-in for PX4's EKF2 in normal flight.
/// Its innovations feed the baseline ("standard chi-square / CUSUM") detectors.

#include <cstdint>

#include "mars/core/math.hpp"
#include "mars/core/status.hpp"
#include "mars/estimation/ekf.hpp"
#include "mars/estimation/measurements.hpp"
#include "mars/estimation/resilient.hpp"
#include "mars/estimation/state.hpp"

namespace mars {

/// One IMU sample: gyroscope (rad/s) and accelerometer specific force (m/s^2), body FRD.
template <typename Scalar> struct ImuSample {
  Vector3<Scalar> gyro{Vector3<Scalar>::Zero()};
  Vector3<Scalar> accel{Vector3<Scalar>::Zero()};
};

/// IMU noise densities and bias random walks (continuous time).
template <typename Scalar> struct ImuNoise {
  Scalar gyro{Scalar(0.005)};          ///< rad/s/sqrt(Hz)
  Scalar accel{Scalar(0.05)};          ///< m/s^2/sqrt(Hz)
  Scalar gyroBiasWalk{Scalar(1e-4)};   ///< rad/s^2/sqrt(Hz)
  Scalar accelBiasWalk{Scalar(1e-3)};  ///< m/s^3/sqrt(Hz)
};

/// Strapdown process model: v+ = v + dt (R (a - b_a) + g), p+ = p + dt v, q+ = q Exp(dt (w - b_g)).
template <typename Scalar> struct ImuProcessModel {
  using State = ImuNavState<Scalar>;
  using Input = ImuSample<Scalar>;
  using Matrix15 = Eigen::Matrix<Scalar, 15, 15>;

  ImuNoise<Scalar> noise{};
  Scalar gravity{kGravity<Scalar>};

  bool inputFinite(const Input& u) const { return u.gyro.allFinite() && u.accel.allFinite(); }

  State propagate(const State& x, const Input& u, Scalar dt, Matrix15* F, Matrix15* Q) const {
    const Matrix3<Scalar> R = x.q.toRotationMatrix();
    const Vector3<Scalar> a = u.accel - x.ba;
    const Vector3<Scalar> phi = dt * (u.gyro - x.bg);
    State y = x;
    y.p = x.p + dt * x.v;
    y.v = x.v + dt * (R * a + Vector3<Scalar>(0, 0, gravity));
    y.q = (x.q * quatExp(phi)).normalized();
    if (F) {
      const Matrix3<Scalar> I3 = Matrix3<Scalar>::Identity();
      F->setIdentity();
      F->template block<3, 3>(State::kPos, State::kVel) = dt * I3;
      F->template block<3, 3>(State::kVel, State::kAtt) = -dt * R * skew(a);
      F->template block<3, 3>(State::kVel, State::kAccBias) = -dt * R;
      F->template block<3, 3>(State::kAtt, State::kAtt) = quatExp(phi).toRotationMatrix().transpose();
      F->template block<3, 3>(State::kAtt, State::kGyroBias) = -dt * rightJacobian(phi);
    }
    if (Q) {
      Q->setZero();
      Q->template block<3, 3>(State::kVel, State::kVel).diagonal().setConstant(noise.accel * noise.accel * dt);
      Q->template block<3, 3>(State::kAtt, State::kAtt).diagonal().setConstant(noise.gyro * noise.gyro * dt);
      Q->template block<3, 3>(State::kGyroBias, State::kGyroBias).diagonal().setConstant(noise.gyroBiasWalk * noise.gyroBiasWalk * dt);
      Q->template block<3, 3>(State::kAccBias, State::kAccBias).diagonal().setConstant(noise.accelBiasWalk * noise.accelBiasWalk * dt);
      Q->template block<3, 3>(State::kPos, State::kPos).diagonal().setConstant(Scalar(1e-6) * dt);
    }
    return y;
  }
};

/// Parameters of the standard estimator.
template <typename Scalar> struct StandardParams {
  ImuNoise<Scalar> imuNoise{};
  AidingParams<Scalar> aiding{};
  Scalar gyroBiasSigma{Scalar(0.01)};   ///< rad/s, initial
  Scalar accelBiasSigma{Scalar(0.1)};   ///< m/s^2, initial
};

/// Averages IMU samples over a stationary period and yields roll, pitch and gyro bias.
template <typename Scalar> class StationaryInitializer {
 public:
  /// Adds one sample; returns NonFinite (and ignores it) for non-finite data.
  Status add(const ImuSample<Scalar>& s) {
    if (!s.gyro.allFinite() || !s.accel.allFinite()) return Status::NonFinite;
    sumGyro_ += s.gyro;
    sumAccel_ += s.accel;
    ++count_;
    return Status::Ok;
  }
  int count() const { return count_; }
  /// Gyro bias: the mean gyro reading at rest.
  Vector3<Scalar> gyroBias() const { return count_ ? Vector3<Scalar>(sumGyro_ / Scalar(count_)) : Vector3<Scalar>::Zero(); }
  /// Attitude with roll and pitch from the mean specific force (f = -R^T g at rest) and heading psi.
  Quaternion<Scalar> attitude(Scalar psi) const {
    using std::atan2;
    using std::sqrt;
    const Vector3<Scalar> f = count_ ? Vector3<Scalar>(sumAccel_ / Scalar(count_)) : Vector3<Scalar>(0, 0, -1);
    const Scalar roll = atan2(-f.y(), -f.z());
    const Scalar pitch = atan2(f.x(), sqrt(f.y() * f.y() + f.z() * f.z()));
    return quatFromEuler(roll, pitch, psi);
  }

 private:
  Vector3<Scalar> sumGyro_{Vector3<Scalar>::Zero()};
  Vector3<Scalar> sumAccel_{Vector3<Scalar>::Zero()};
  int count_{0};
};

/// The IMU-driven standard estimator. Same status rules and time stamps as ResilientEstimator.
template <typename Scalar> class StandardEstimator {
 public:
  using State = ImuNavState<Scalar>;
  using Filter = Ekf<State>;
  using Covariance = typename Filter::Covariance;
  using Params = StandardParams<Scalar>;

  explicit StandardEstimator(const Params& params = Params{}) { setParams(params); }
  void setParams(const Params& params) {
    params_ = params;
    model_.noise = params.imuNoise;
  }
  const Params& params() const { return params_; }

  Status initialize(std::int64_t tUs, const State& x0, const Covariance& P0) {
    const Status s = ekf_.reset(x0, P0);
    if (s != Status::Ok) return s;
    clock_ = detail::EstimatorClock{};
    clock_.stateUs = tUs;
    return Status::Ok;
  }

  /// Stationary initialisation: attitude and gyro bias from an averaged IMU period.
  Status initializeStationary(std::int64_t tUs, const StationaryInitializer<Scalar>& init, const Vector3<Scalar>& p,
                              Scalar psi, const InitSigmas<Scalar>& s = InitSigmas<Scalar>{}) {
    if (init.count() == 0) return Status::InvalidArgument;
    State x;
    x.p = p;
    x.q = init.attitude(psi);
    x.bg = init.gyroBias();
    return initialize(tUs, x, covarianceFrom(s));
  }

  /// Predicts to tUs with one IMU sample.
  Status predict(std::int64_t tUs, const ImuSample<Scalar>& imu) {
    if (!ekf_.initialized()) return Status::NotInitialized;
    if (!model_.inputFinite(imu)) return Status::NonFinite;
    Scalar dt{};
    const Status ts = clock_.stepTo(tUs, params_.aiding.maxDt, &dt);
    if (ts != Status::Ok) return ts;
    const Status s = ekf_.predict(model_, imu, dt, params_.aiding.maxDt);
    if (s == Status::Ok) {
      clock_.stateUs = tUs;
      lastImu_ = imu;
    }
    return s;
  }

  Status updatePositionVelocity(std::int64_t tUs, const Vector3<Scalar>& p, const Vector3<Scalar>& v,
                                Innovation<Scalar, 6>* info = nullptr) {
    const Status a = clock_.admit(tUs, clock_.lastPosVelUs, params_.aiding.maxMeasurementAgeUs);
    if (a != Status::Ok) return a;
    Eigen::Matrix<Scalar, 6, 1> z, sig;
    z.template head<3>() = p;
    z.template tail<3>() = v;
    sig.template head<3>().setConstant(params_.aiding.positionSigma);
    sig.template tail<3>().setConstant(params_.aiding.velocitySigma);
    const Status s = ekf_.update(PositionVelocityMeasurement<State>{}, z,
                                 detail::diagonalCovariance<State, 6>(sig), info, params_.aiding.positionVelocityGate);
    if (s == Status::Ok || s == Status::Rejected) clock_.lastPosVelUs = tUs;
    return s;
  }

  Status updateHeading(std::int64_t tUs, Scalar psi, Innovation<Scalar, 1>* info = nullptr) {
    const Status a = clock_.admit(tUs, clock_.lastHeadingUs, params_.aiding.maxMeasurementAgeUs);
    if (a != Status::Ok) return a;
    const Eigen::Matrix<Scalar, 1, 1> z(psi);
    const Eigen::Matrix<Scalar, 1, 1> R(params_.aiding.headingSigma * params_.aiding.headingSigma);
    const Status s = ekf_.update(HeadingMeasurement<State>{}, z, R, info, params_.aiding.headingGate);
    if (s == Status::Ok || s == Status::Rejected) clock_.lastHeadingUs = tUs;
    return s;
  }

  /// Current estimate; Omega is the last gyro sample minus the estimated bias.
  Estimate<Scalar> estimate() const {
    Estimate<Scalar> e;
    const State& x = ekf_.state();
    e.timeUs = clock_.stateUs;
    e.p = x.p;
    e.v = x.v;
    e.q = x.q;
    e.Omega = lastImu_.gyro - x.bg;
    e.valid = ekf_.initialized();
    return e;
  }

  const State& state() const { return ekf_.state(); }
  const Covariance& covariance() const { return ekf_.covariance(); }
  std::int64_t timeUs() const { return clock_.stateUs; }
  bool initialized() const { return ekf_.initialized(); }

  Covariance covarianceFrom(const InitSigmas<Scalar>& s) const {
    Eigen::Matrix<Scalar, 15, 1> sig;
    sig << Vector3<Scalar>::Constant(s.position), Vector3<Scalar>::Constant(s.velocity),
        Vector3<Scalar>::Constant(s.attitude), Vector3<Scalar>::Constant(params_.gyroBiasSigma),
        Vector3<Scalar>::Constant(params_.accelBiasSigma);
    return detail::diagonalCovariance<State, 15>(sig);
  }

 private:
  Params params_{};
  ImuProcessModel<Scalar> model_{};
  Filter ekf_{};
  detail::EstimatorClock clock_{};
  ImuSample<Scalar> lastImu_{};
};

using StandardEstimatord = StandardEstimator<double>;
using StandardEstimatorf = StandardEstimator<float>;

}  // namespace mars
