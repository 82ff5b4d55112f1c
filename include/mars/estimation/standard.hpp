#pragma once
/// @file
/// The standard estimator: an IMU-driven strapdown EKF over [p, v, q, b_g, b_a] fusing
/// position/velocity and compass heading; a compact stand-in for PX4's EKF2 in normal flight.
/// Its innovations feed the baseline ("standard chi-square / CUSUM") detectors.

#include <cstdint>

#include "mars/core/math.hpp"
#include "mars/core/status.hpp"
#include "mars/estimation/aided_filter.hpp"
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
  /// m/sqrt(Hz): position noise beyond the integrated velocity (keeps P_pp positive definite)
  Scalar position{Scalar(1e-3)};
};

/// Strapdown process model: v+ = v + dt (R (a - b_a) + g), p+ = p + dt v, q+ = q Exp(dt (w - b_g)).
template <typename Scalar> struct ImuProcessModel {
  using State = ImuNavState<Scalar>;
  using Input = ImuSample<Scalar>;
  using Matrix15 = Eigen::Matrix<Scalar, 15, 15>;

  ImuNoise<Scalar> noise{};
  Scalar gravity{kGravity<Scalar>};

  /// Block structure of F below (p, v, attitude, gyro bias, accelerometer bias).
  static constexpr BlockPattern<5> kJacobianBlocks = blockPattern("IS000",   // p
                                                                  "0IG0G",   // v
                                                                  "00GG0",   // attitude
                                                                  "000I0",   // gyro bias
                                                                  "0000I");  // accelerometer bias
  /// Q below is block diagonal.
  static constexpr BlockPattern<5> kNoiseBlocks = blockPattern("G0000", "0G000", "00G00", "000G0", "0000G");

  bool inputFinite(const Input& u) const { return u.gyro.allFinite() && u.accel.allFinite(); }

  /// With blocksOnly, F and Q are written only on the blocks kJacobianBlocks declares Scaled or
  /// General and kNoiseBlocks declares non-zero (what the filter reads); the rest is left as is.
  State propagate(const State& x, const Input& u, Scalar dt, Matrix15* F, Matrix15* Q, bool blocksOnly = false) const {
    const Matrix3<Scalar> R = x.q.toRotationMatrix();
    const Vector3<Scalar> a = u.accel - x.ba;
    const Vector3<Scalar> phi = dt * (u.gyro - x.bg);
    const Quaternion<Scalar> dq = quatExp(phi);
    State y = x;
    y.p = x.p + dt * x.v;
    y.v = x.v + dt * (R * a + Vector3<Scalar>(0, 0, gravity));
    y.q = (x.q * dq).normalized();
    if (F) {
      const Matrix3<Scalar> I3 = Matrix3<Scalar>::Identity();
      if (!blocksOnly) F->setIdentity();
      F->template block<3, 3>(State::kPos, State::kVel) = dt * I3;
      F->template block<3, 3>(State::kVel, State::kAtt) = -dt * R * skew(a);
      F->template block<3, 3>(State::kVel, State::kAccBias) = -dt * R;
      F->template block<3, 3>(State::kAtt, State::kAtt) = dq.toRotationMatrix().transpose();
      F->template block<3, 3>(State::kAtt, State::kGyroBias) = -dt * rightJacobian(phi);
    }
    if (Q) {
      if (!blocksOnly) Q->setZero();
      const Matrix3<Scalar> I3 = Matrix3<Scalar>::Identity();
      Q->template block<3, 3>(State::kPos, State::kPos) = (noise.position * noise.position * dt) * I3;
      Q->template block<3, 3>(State::kVel, State::kVel) = (noise.accel * noise.accel * dt) * I3;
      Q->template block<3, 3>(State::kAtt, State::kAtt) = (noise.gyro * noise.gyro * dt) * I3;
      Q->template block<3, 3>(State::kGyroBias, State::kGyroBias) = (noise.gyroBiasWalk * noise.gyroBiasWalk * dt) * I3;
      Q->template block<3, 3>(State::kAccBias, State::kAccBias) = (noise.accelBiasWalk * noise.accelBiasWalk * dt) * I3;
    }
    return y;
  }
};

/// Parameters of the standard estimator.
template <typename Scalar> struct StandardParams {
  ImuNoise<Scalar> imuNoise{};
  AidingParams<Scalar> aiding{};
  Scalar gyroBiasSigma{Scalar(0.01)};  ///< rad/s, initial
  Scalar accelBiasSigma{Scalar(0.1)};  ///< m/s^2, initial
  /// Covariance propagation once every this many IMU predictions (Ekf::setPropagationInterval;
  /// the state is predicted on every one), clamped to [1, Ekf::kMaxPropagationInterval].
  int propagationInterval{4};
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
  Vector3<Scalar> gyroBias() const {
    return count_ ? Vector3<Scalar>(sumGyro_ / Scalar(count_)) : Vector3<Scalar>::Zero();
  }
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
/// Compact: the Ekf's size-optimised kernels (see Ekf).
template <typename Scalar, bool Compact = kCompactDefault> class StandardEstimator {
 public:
  using State = ImuNavState<Scalar>;
  using Covariance = typename AidedFilter<State, Compact>::Covariance;
  using Params = StandardParams<Scalar>;

  explicit StandardEstimator(const Params& params = Params{}) { setParams(params); }
  void setParams(const Params& params) {
    params_ = params;
    model_.noise = params.imuNoise;
    using Filter = typename AidedFilter<State, Compact>::Filter;
    const int k = params.propagationInterval;
    filter_.setPropagationInterval(k < 1                                 ? 1
                                   : k > Filter::kMaxPropagationInterval ? Filter::kMaxPropagationInterval
                                                                         : k);
  }
  const Params& params() const { return params_; }

  Status initialize(std::int64_t tUs, const State& x0, const Covariance& P0) { return filter_.initialize(tUs, x0, P0); }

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
    const Status s = filter_.predict(model_, imu, tUs, params_.aiding);
    if (accepted(s)) lastImu_ = imu;
    return s;
  }

  Status updatePositionVelocity(std::int64_t tUs, const Vector3<Scalar>& p, const Vector3<Scalar>& v,
                                Innovation<Scalar, 6>* info = nullptr) {
    return filter_.updatePositionVelocity(tUs, p, v, params_.aiding, info);
  }
  /// Position/velocity resets at a jump of the fixes (AidingParams::fixJumpM) since construction.
  std::uint32_t fixJumps() const { return filter_.fixJumps(); }

  Status updateHeading(std::int64_t tUs, Scalar psi, Innovation<Scalar, 1>* info = nullptr) {
    return filter_.updateHeading(tUs, psi, params_.aiding, info);
  }

  /// Fuses one measurement of any model (mars/concepts.hpp) on the caller's channel: see
  /// AidedFilter::update.
  template <typename Meas, int M = Meas::Dim>
  Status update(std::int64_t tUs, const Meas& model, const typename Meas::Measurement& z,
                const Eigen::Matrix<Scalar, M, M>& R, MeasurementChannel<Scalar>& channel,
                Innovation<Scalar, M>* info = nullptr) {
    return filter_.update(model, z, R, tUs, channel, info);
  }

  /// Current estimate; Omega is the last gyro sample minus the estimated bias.
  Estimate<Scalar> estimate() const {
    Estimate<Scalar> e;
    const State& x = filter_.state();
    e.timeUs = filter_.timeUs();
    e.p = x.p;
    e.v = x.v;
    e.q = x.q;
    e.Omega = lastImu_.gyro - x.bg;
    e.valid = filter_.initialized();
    return e;
  }

  const State& state() const { return filter_.state(); }
  const Covariance& covariance() const { return filter_.covariance(); }
  std::int64_t timeUs() const { return filter_.timeUs(); }
  bool initialized() const { return filter_.initialized(); }
  /// Health from the filter's own evidence (AidedFilter::health).
  Health health() const { return filter_.health(params_.aiding); }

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
  AidedFilter<State, Compact> filter_{};
  ImuSample<Scalar> lastImu_{};
};

using StandardEstimatord = StandardEstimator<double>;
using StandardEstimatorf = StandardEstimator<float>;

}  // namespace mars
