#pragma once
/// @file
/// The standard estimator: an IMU-driven strapdown EKF over [p, v, q, b_g, b_a] fusing
/// position/velocity and compass heading; a compact stand-in for PX4's EKF2 in normal flight.
/// Its innovations feed the baseline ("standard chi-square / CUSUM") detectors.

#include <cstdint>

#include "mars/core/math.hpp"
#include "mars/core/status.hpp"
#include "mars/estimation/aided_filter.hpp"
#include "mars/estimation/detail/delay_line.hpp"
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
/// Compact: the Ekf's size-optimised kernels (see Ekf). Delay: capacity of the delay line in IMU
/// samples for late fixes (AidingParams::fixDelayS; 0: none, no memory spent).
template <typename Scalar, bool Compact = kCompactDefault, int Delay = 0> class StandardEstimator {
  static_assert(Delay >= 0, "the delay line's capacity is a number of samples");

 public:
  using State = ImuNavState<Scalar>;
  using Covariance = typename AidedFilter<State, Compact>::Covariance;
  using Params = StandardParams<Scalar>;
  static constexpr int kDelay = Delay;

  explicit StandardEstimator(const Params& params = Params{}) { setParams(params); }
  void setParams(const Params& params) {
    params_ = params;
    model_.noise = params.imuNoise;
    using Filter = typename AidedFilter<State, Compact>::Filter;
    const int k = params.propagationInterval;
    filter_.setPropagationInterval(k < 1                                 ? 1
                                   : k > Filter::kMaxPropagationInterval ? Filter::kMaxPropagationInterval
                                                                         : k);
    if constexpr (kDelay > 0) {
      const bool on = params.aiding.fixDelayS > Scalar(0);
      if (out_.active && !on) flushHorizon();  // the horizon catches up with what is held
      if (!out_.active && on && filter_.initialized()) out_.reset(filter_.state(), filter_.timeUs());
      out_.active = on;
    }
  }
  const Params& params() const { return params_; }

  Status initialize(std::int64_t tUs, const State& x0, const Covariance& P0) {
    const Status s = filter_.initialize(tUs, x0, P0);
    if constexpr (kDelay > 0)
      if (s == Status::Ok) out_.reset(filter_.state(), filter_.timeUs());
    return s;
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

  /// Predicts to tUs with one IMU sample (with a delayed horizon: the output predictor, and the
  /// filter with the samples the horizon reached).
  Status predict(std::int64_t tUs, const ImuSample<Scalar>& imu) {
    Status s;
    if constexpr (kDelay > 0)
      s = out_.active ? outputStep(tUs, imu) : filter_.predict(model_, imu, tUs, params_.aiding);
    else
      s = filter_.predict(model_, imu, tUs, params_.aiding);
    if (accepted(s)) lastImu_ = imu;
    return s;
  }

  /// Fuses a position/velocity fix stamped tUs (when measured); with a delayed horizon one
  /// stamped after the horizon is held until it reaches it (Deferred; info not written).
  Status updatePositionVelocity(std::int64_t tUs, const Vector3<Scalar>& p, const Vector3<Scalar>& v,
                                Innovation<Scalar, 6>* info = nullptr) {
    if constexpr (kDelay > 0) {
      if (out_.active && filter_.initialized() && validTimeUs(tUs) && tUs > filter_.timeUs()) {
        if (!(p.allFinite() && v.allFinite())) return Status::NonFinite;
        return out_.defer(tUs, &p, &v, Scalar(0), params_.aiding.maxMeasurementLeadUs, fuseHeld());
      }
    }
    return filter_.updatePositionVelocity(tUs, p, v, params_.aiding, info);
  }
  /// The outcome of the last held fix or heading the horizon fused (Ok before any).
  Status deferredStatus() const { return out_.deferred(); }
  /// Samples the delayed horizon had to take early because its line was full (the Delay
  /// capacity holds less than fixDelayS of samples): late fixes were then fused stale. 0 when
  /// the line is long enough.
  std::uint32_t horizonShortfalls() const { return out_.shortfallCount(); }
  /// How far the filter's horizon is behind the estimate (us; 0 without a delayed horizon).
  std::int64_t horizonLagUs() const { return out_.lagUs(filter_.timeUs()); }
  /// The filter's own state, at its horizon.
  const State& horizonState() const { return filter_.state(); }
  /// Position/velocity resets at a jump of the fixes (AidingParams::fixJumpM) since construction.
  std::uint32_t fixJumps() const { return filter_.fixJumps(); }
  /// The scale its fixes' position sigma is fused with, learned from them (AidingParams::maxFixNoiseScale).
  Scalar fixNoiseScale() const { return filter_.fixNoiseScale(); }
  /// The same for the velocity sigma.
  Scalar fixVelocityNoiseScale() const { return filter_.fixVelocityNoiseScale(); }
  /// Compass headings that jumped out of their gate (AidingParams::headingJumpHoldUs) since construction.
  std::uint32_t headingJumps() const { return filter_.headingJumps(); }
  /// Whether the compass is held as jumped now (Debiased or rejected; AidingParams::headingJumpHoldUs).
  bool headingHeld() const { return filter_.headingHeld(); }

  /// Fuses a compass heading stamped tUs; held for a delayed horizon as a fix is.
  Status updateHeading(std::int64_t tUs, Scalar psi, Innovation<Scalar, 1>* info = nullptr) {
    if constexpr (kDelay > 0) {
      if (out_.active && filter_.initialized() && validTimeUs(tUs) && tUs > filter_.timeUs()) {
        if (!std::isfinite(psi)) return Status::NonFinite;
        return out_.defer(tUs, nullptr, nullptr, psi, params_.aiding.maxMeasurementLeadUs, fuseHeld());
      }
    }
    return filter_.updateHeading(tUs, psi, params_.aiding, info);
  }

  /// Fuses one measurement of any model (mars/concepts.hpp) on the caller's channel: see
  /// AidedFilter::update. With a delayed horizon one stamped after the horizon is held until the
  /// horizon reaches it (Deferred; info not written; the channel must outlive it); one too large
  /// to hold is fused on arrival and counted (unheldMeasurements()).
  template <typename Meas, int M = Meas::Dim>
  Status update(std::int64_t tUs, const Meas& model, const typename Meas::Measurement& z,
                const Eigen::Matrix<Scalar, M, M>& R, MeasurementChannel<Scalar>& channel,
                Innovation<Scalar, M>* info = nullptr) {
    if constexpr (kDelay > 0) {
      Status s = Status::Ok;
      if (out_.active && filter_.initialized() && validTimeUs(tUs) && tUs > filter_.timeUs() &&
          out_.holdMeasurement(tUs, model, z, R, channel, &fuseHeldMeasurement<Meas, M>, fuseHeld(), s))
        return s;
    }
    return filter_.update(model, z, R, tUs, channel, info);
  }
  /// Measurements of any model fused on arrival by a delayed horizon because they were too large
  /// to hold (detail::DelayedHorizon::kPayloadBytes); 0 without a delayed horizon.
  std::uint32_t unheldMeasurements() const { return out_.unheldCount(); }

  /// Current estimate; Omega is the last gyro sample minus the estimated bias.
  Estimate<Scalar> estimate() const {
    Estimate<Scalar> e;
    const State& x = state();
    e.timeUs = timeUs();
    e.p = x.p;
    e.v = x.v;
    e.q = x.q;
    e.Omega = lastImu_.gyro - x.bg;
    e.valid = filter_.initialized();
    return e;
  }

  /// The estimate at timeUs(): with a delayed horizon the output predictor's.
  const State& state() const {
    if constexpr (kDelay > 0)
      if (out_.active) return out_.x;
    return filter_.state();
  }
  /// The filter's covariance (with a delayed horizon, as of the horizon).
  const Covariance& covariance() const { return filter_.covariance(); }
  std::int64_t timeUs() const {
    if constexpr (kDelay > 0)
      if (out_.active) return out_.tUs;
    return filter_.timeUs();
  }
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
  // ---- the delayed horizon (as ResilientEstimator's; member templates, so that an explicit
  // instantiation without a line leaves them out)
  template <int D = Delay> Status outputStep(std::int64_t tUs, const ImuSample<Scalar>& imu) {
    if (!filter_.initialized()) return Status::NotInitialized;
    if (!validTimeUs(tUs)) return Status::BadTimestamp;
    if (!model_.inputFinite(imu)) return Status::NonFinite;
    const AidingParams<Scalar>& a = params_.aiding;
    int steps = 1;
    const Status c = out_.admit(tUs, a.maxDt, a.maxBridgeS, steps);
    if (c != Status::Ok) return c;
    out_.makeRoom(horizon());
    const Scalar dt = Scalar(double(tUs - out_.tUs) * 1e-6) / Scalar(steps > 0 ? steps : 1);
    State x = out_.x;
    for (int k = 0; k < steps; ++k) x = model_.propagate(x, imu, dt, nullptr, nullptr);
    if (!x.allFinite()) return Status::NonFinite;
    out_.push(x, tUs, imu);
    out_.advance(durationUs(a.fixDelayS), horizon());
    return steps > 1 ? Status::Bridged : steps == 0 ? Status::Reanchored : Status::Ok;
  }
  template <int D = Delay> auto horizon() {
    return [this](const auto& e) {
      out_.fuseDue(e.tUs - 1, fuseHeld());
      const Status s = filter_.predict(model_, e.sample, e.tUs, params_.aiding);
      if (accepted(s) && filter_.timeUs() == e.tUs) out_.correct(filter_.state(), e);
    };
  }
  template <typename Meas, int M> static Status fuseHeldMeasurement(void* self, const void* payload) {
    const auto& h = *static_cast<const detail::HeldMeasurement<MeasurementChannel<Scalar>, Meas, M>*>(payload);
    return static_cast<StandardEstimator*>(self)->filter_.update(h.model, h.z, h.R, h.tUs, *h.channel,
                                                                 static_cast<Innovation<Scalar, M>*>(nullptr));
  }
  template <int D = Delay> auto fuseHeld() {
    return [this](const detail::HeldAiding<Scalar>& m) {
      if (m.fuse) return m.fuse(this, out_.payload(m.slot));
      return m.heading ? filter_.updateHeading(m.tUs, m.psi, params_.aiding, nullptr)
                       : filter_.updatePositionVelocity(m.tUs, m.p, m.v, params_.aiding, nullptr);
    };
  }
  template <int D = Delay> void flushHorizon() { out_.flush(horizon(), fuseHeld()); }

  Params params_{};
  ImuProcessModel<Scalar> model_{};
  AidedFilter<State, Compact> filter_{};
  ImuSample<Scalar> lastImu_{};
  detail::DelayedHorizonOf<State, ImuSample<Scalar>, Delay> out_{};  ///< the delayed horizon (nothing without a line)
};

using StandardEstimatord = StandardEstimator<double>;
using StandardEstimatorf = StandardEstimator<float>;

}  // namespace mars
