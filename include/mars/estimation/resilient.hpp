#pragma once
/// @file The resilient state estimator (RSE): an EKF over x = [p, v, q, Omega] driven by the
/// rotor-model wrench u = [f^B, tau^B] instead of the IMU (paper Sec. III-A, appendix eqs. 8-13),
/// fusing position/velocity (GPS or motion capture) and compass heading.

#include <cmath>
#include <cstdint>

#include "mars/core/math.hpp"
#include "mars/core/status.hpp"
#include "mars/estimation/aided_filter.hpp"
#include "mars/estimation/state.hpp"
#include "mars/model/airframe.hpp"
#include "mars/model/dynamics.hpp"
#include "mars/model/near_hover_map.hpp"
#include "mars/model/wrench.hpp"

namespace mars {

/// Input of the RSE process model: the net wrench and its covariance (6x6, [f; tau]).
template <typename Scalar> struct RseInput {
  Wrench<Scalar> u{};
  Eigen::Matrix<Scalar, 6, 6> covariance{Eigen::Matrix<Scalar, 6, 6>::Zero()};
};

/// Process noise of the RSE beyond the wrench covariance: continuous-time white-noise densities
/// covering model mismatch (near-hover simplification, unmodelled aerodynamics).
template <typename Scalar> struct RseProcessNoise {
  Scalar position{Scalar(0.0005)};  ///< m/sqrt(s)
  /// m/s^2/sqrt(Hz) per earth axis (x, y horizontal; z vertical)
  Vector3<Scalar> acceleration{Scalar(0.01), Scalar(0.01), Scalar(0.0015)};
  Scalar attitude{Scalar(0.0002)};  ///< rad/sqrt(s)
  /// rad/s^2/sqrt(Hz) per body axis (roll, pitch, yaw)
  Vector3<Scalar> angularAcceleration{Scalar(0.005), Scalar(0.005), Scalar(0.0004)};
};

/// Discrete RSE process model (explicit Euler of eqs. 8 and 9, exact exponential for q):
///   p+ = p + dt v;  v+ = v + dt ((R f + f_a(v))/m + g);  q+ = q Exp(dt Omega);
///   Omega+ = Omega + dt I^-1 (tau - Omega x I Omega).
/// Templated on Scalar so the Jacobian can be checked with automatic differentiation.
template <typename Scalar> struct RseProcessModel {
  using State = NavState<Scalar>;
  using Input = RseInput<Scalar>;
  using Matrix12 = Eigen::Matrix<Scalar, 12, 12>;

  RigidBodyParams<Scalar> body{};
  RseProcessNoise<Scalar> noise{};

  /// Block structure of F below (rows/columns: p, v, attitude, Omega).
  static constexpr unsigned char kJacobianBlocks[4][4] = {{kIdentity, kScaled, kZero, kZero},
                                                          {kZero, kGeneral, kGeneral, kZero},
                                                          {kZero, kZero, kGeneral, kGeneral},
                                                          {kZero, kZero, kZero, kGeneral}};
  /// Q below: block diagonal plus the velocity-rate coupling of the wrench covariance.
  static constexpr bool kNoiseBlocks[4][4] = {{true, false, false, false},
                                              {false, true, false, true},
                                              {false, false, true, false},
                                              {false, true, false, true}};

  /// A NaN or Inf anywhere in the input makes the sum non-finite (a finite input whose sum
  /// overflows, beyond any real wrench, is rejected too): one pass instead of 42 tests.
  bool inputFinite(const Input& in) const {
    using std::isfinite;
    return isfinite(in.u.force.sum() + in.u.torque.sum() + in.covariance.sum());
  }

  /// With blocksOnly, F and Q are written only on the blocks kJacobianBlocks declares kScaled or
  /// kGeneral and kNoiseBlocks declares non-zero (what the filter reads); the rest is left as is.
  State propagate(const State& x, const Input& in, Scalar dt, Matrix12* F, Matrix12* Q, bool blocksOnly = false) const {
    const Matrix3<Scalar> R = x.q.toRotationMatrix();
    const Vector3<Scalar> IOm = body.inertia * x.Omega;
    const Vector3<Scalar> acc = (R * in.u.force + body.drag.force(x.v)) / body.mass + Vector3<Scalar>(0, 0, body.gravity);
    const Vector3<Scalar> OmDot = body.inertiaInv * (in.u.torque - x.Omega.cross(IOm));
    const Vector3<Scalar> phi = dt * x.Omega;
    const Quaternion<Scalar> dq = quatExp(phi);
    State y;
    y.p = x.p + dt * x.v;
    y.v = x.v + dt * acc;
    y.q = (x.q * dq).normalized();
    y.Omega = x.Omega + dt * OmDot;
    if (F) {
      const Matrix3<Scalar> I3 = Matrix3<Scalar>::Identity();
      if (!blocksOnly) F->setIdentity();
      F->template block<3, 3>(State::kPos, State::kVel) = dt * I3;
      F->template block<3, 3>(State::kVel, State::kVel) = I3 + (dt / body.mass) * body.drag.jacobian(x.v);
      // -(dt/m) R [f]x, column by column ([f]x e_j = f x e_j)
      const Scalar s = -dt / body.mass;
      const Vector3<Scalar>& f = in.u.force;
      auto Fva = F->template block<3, 3>(State::kVel, State::kAtt);
      Fva.col(0) = s * (f.z() * R.col(1) - f.y() * R.col(2));
      Fva.col(1) = s * (f.x() * R.col(2) - f.z() * R.col(0));
      Fva.col(2) = s * (f.y() * R.col(0) - f.x() * R.col(1));
      F->template block<3, 3>(State::kAtt, State::kAtt) = dq.toRotationMatrix().transpose();
      F->template block<3, 3>(State::kAtt, State::kRate) = dt * rightJacobian(phi);
      F->template block<3, 3>(State::kRate, State::kRate) = I3 + dt * body.inertiaInv * (skew(IOm) - skew(x.Omega) * body.inertia);
    }
    if (Q) {
      if (!blocksOnly) Q->setZero();
      // Wrench uncertainty enters through dv = dt R df / m and dOmega = dt I^-1 dtau:
      // Q_u = B C B^T with B = diag(dt R / m, dt I^-1), block by block.
      // (R C_ff R^T, I^-1 C_tt I^-T, R C_ft I^-T scaled once at the end)
      const Scalar sf = dt / body.mass;
      const Matrix3<Scalar>& Ii = body.inertiaInv;
      const Matrix3<Scalar> RC = R.lazyProduct(in.covariance.template block<3, 3>(0, 0));
      const Matrix3<Scalar> IC = Ii.lazyProduct(in.covariance.template block<3, 3>(3, 3));
      const Matrix3<Scalar> RCft = R.lazyProduct(in.covariance.template block<3, 3>(0, 3));
      Q->template block<3, 3>(State::kVel, State::kVel) = (sf * sf) * RC.lazyProduct(R.transpose());
      Q->template block<3, 3>(State::kRate, State::kRate) = (dt * dt) * IC.lazyProduct(Ii.transpose());
      Q->template block<3, 3>(State::kRate, State::kVel) = (sf * dt) * Ii.lazyProduct(RCft.transpose());
      Q->template block<3, 3>(State::kVel, State::kRate) = Q->template block<3, 3>(State::kRate, State::kVel).transpose();
      Q->template block<3, 3>(State::kVel, State::kVel).diagonal() += dt * noise.acceleration.cwiseAbs2();
      Q->template block<3, 3>(State::kRate, State::kRate).diagonal() += dt * noise.angularAcceleration.cwiseAbs2();
      Q->template block<3, 3>(State::kPos, State::kPos) = (noise.position * noise.position * dt) * Matrix3<Scalar>::Identity();
      Q->template block<3, 3>(State::kAtt, State::kAtt) = (noise.attitude * noise.attitude * dt) * Matrix3<Scalar>::Identity();
    }
    return y;
  }
};

/// The RSE's aiding defaults: as AidingParams, but its gates reject gross outliers only
/// (position/velocity NIS 1000: a jump of metres on a consistent filter; heading NIS 100). Under model mismatch
/// (wind acting on air-relative velocity, which the RSE does not yet model) its NIS runs far
/// above chi-square, and the chi-square gate then rejects good fixes and starves the filter:
/// measured in 3 m/s wind (x500, seeds 1-8), 8 of 8 hovers raised a false alarm with the 1e-6
/// chi-square gate, 2 of 8 with this one: the same 2 as with no gate.
template <typename Scalar> AidingParams<Scalar> rseAiding() {
  AidingParams<Scalar> a;
  a.positionVelocityGate = Scalar(1000);
  a.headingGate = Scalar(100);
  return a;
}

/// Parameters of the resilient estimator.
template <typename Scalar, int N> struct RseParams {
  Airframe<Scalar, N> airframe{};
  TorqueCompensation<Scalar> compensation{};  ///< eq. 4, zero by default
  Scalar tachometerSigma{Scalar(2)};          ///< rad/s per rotor, propagated into the wrench covariance
  /// A rotor speed beyond this multiple of airframe.motor.maxSpeed (or below minus the same
  /// margin), or changing faster than the motor can (motor limits and time constants, plus 6
  /// tachometerSigma), is replaced by the rotor's last plausible speed (Status::Substituted).
  /// A slew beyond the bound for more than maxSubstitutions samples in a row is accepted (a
  /// real change the bound did not foresee); the speed bound is not. 0 disables both checks.
  Scalar plausibleSpeedFactor{Scalar(1.5)};
  int maxSubstitutions{25};
  Scalar maxBodyRate{Scalar(35)};             ///< rad/s: a faster body-rate estimate is Diverged
  /// Over a gap in the tachometer stream the wrench is unknown: the bridge's sub-steps use the
  /// held wrench with these standard deviations added (force N, per axis; torque N m, per axis).
  /// 0: from the airframe, a quarter of its weight and a tenth of that times its arm length.
  Scalar gapForceSigma{Scalar(0)};
  Scalar gapTorqueSigma{Scalar(0)};
  RseProcessNoise<Scalar> processNoise{};
  AidingParams<Scalar> aiding{rseAiding<Scalar>()};
};

/// The MARS resilient state estimator for an N-rotor airframe. All calls return a Status;
/// anything but Ok leaves state, covariance and clock untouched. Time stamps in microseconds.
template <typename Scalar, int N> class ResilientEstimator {
 public:
  using State = NavState<Scalar>;
  using Covariance = typename AidedFilter<State>::Covariance;
  using Params = RseParams<Scalar, N>;

  explicit ResilientEstimator(const Params& params = Params{}) { setParams(params); }

  /// Replaces the parameters (keeps the state).
  void setParams(const Params& params) {
    params_ = params;
    model_.body = RigidBodyParams<Scalar>::fromAirframe(params.airframe);
    model_.noise = params.processNoise;
    wrench_.set(params.airframe);
    Scalar arm(0);
    for (const auto& r : params.airframe.rotors) arm = r.position.norm() > arm ? r.position.norm() : arm;
    const Scalar weight = params.airframe.mass * kGravity<Scalar>;
    const Scalar sf = params.gapForceSigma > Scalar(0) ? params.gapForceSigma : Scalar(0.25) * weight;
    const Scalar st = params.gapTorqueSigma > Scalar(0) ? params.gapTorqueSigma : Scalar(0.0025) * weight * arm;
    gapWrenchVariance_ << Vector3<Scalar>::Constant(sf * sf), Vector3<Scalar>::Constant(st * st);
  }
  const Params& params() const { return params_; }

  /// Starts the filter at time tUs from a state and covariance.
  /// Rejects a time stamp out of range and a quaternion whose norm is not 1.
  Status initialize(std::int64_t tUs, const State& x0, const Covariance& P0) {
    const Status s = filter_.initialize(tUs, x0, P0);
    if (s == Status::Ok) {
      hasHeld_ = false;
      lastOmegaUs_ = -1;
      for (int& k : substitutions_) k = 0;
    }
    return s;
  }

  /// Starts from an estimate (hand-over from the standard estimator, or any Estimate source).
  Status initialize(const Estimate<Scalar>& e, const InitSigmas<Scalar>& s = InitSigmas<Scalar>{}) {
    State x;
    x.p = e.p;
    x.v = e.v;
    x.q = e.q;  // |q| is checked, then normalised, by the filter
    x.Omega = e.Omega;
    return initialize(e.timeUs, x, covarianceFrom(s));
  }

  /// Starts level and at rest on the ground (stationary initialisation) at position p, heading psi.
  Status initializeStationary(std::int64_t tUs, const Vector3<Scalar>& p, Scalar psi,
                              const InitSigmas<Scalar>& s = InitSigmas<Scalar>{}) {
    Estimate<Scalar> e;
    e.timeUs = tUs;
    e.p = p;
    e.q = quatFromEuler(Scalar(0), Scalar(0), psi);
    return initialize(e, s);
  }

  /// Tachometer step at tUs with the rotor speeds measured then. Zero-order hold, as the
  /// rotors really are driven: predicts to tUs with the wrench of the previous sample, then
  /// forms the wrench for the next interval from omega: the near-hover model (eqs. 2-3) at the
  /// heading-frame velocity estimate, the torque compensation (eq. 4), and the tachometer noise
  /// propagated into its covariance. The first call after initialisation uses omega for both.
  /// An implausible rotor speed is replaced by the rotor's last plausible one (see
  /// RseParams::plausibleSpeedFactor); the call then returns Substituted.
  Status propagate(std::int64_t tUs, const RotorSpeeds<Scalar, N>& omega) {
    if (!filter_.initialized()) return Status::NotInitialized;
    if (!omega.allFinite()) return Status::NonFinite;
    RotorSpeeds<Scalar, N> w = omega;
    int substitutions[N];
    const bool replaced = plausible(tUs, w, substitutions);
    if (!hasHeld_) formInput(w, inputs_[held_]);
    RseInput<Scalar> gap = inputs_[held_];  // used only if a gap is bridged
    gap.covariance.diagonal() += gapWrenchVariance_;
    const Status s = filter_.predict(model_, inputs_[held_], tUs, params_.aiding, &gap);
    if (!accepted(s)) return s;
    last_ = held_;  // the slots swap roles: no copy of the inputs
    held_ ^= 1;
    formInput(w, inputs_[held_]);
    hasHeld_ = true;
    lastOmega_ = w;
    lastOmegaUs_ = tUs;
    for (int i = 0; i < N; ++i) substitutions_[i] = substitutions[i];
    return replaced && s == Status::Ok ? Status::Substituted : s;
  }

  /// The wrench input the rotor speeds omega give at the current estimate.
  RseInput<Scalar> inputFrom(const RotorSpeeds<Scalar, N>& omega) const {
    RseInput<Scalar> in;
    formInput(omega, in);
    return in;
  }

  /// Predicts to tUs with a wrench the caller computed (and its covariance).
  Status predict(std::int64_t tUs, const RseInput<Scalar>& in) {
    const Status s = filter_.predict(model_, in, tUs, params_.aiding);
    if (accepted(s)) {
      last_ = held_ ^ 1;
      inputs_[last_] = in;
    }
    return s;
  }

  /// Fuses one position + velocity fix (earth frame) stamped tUs.
  Status updatePositionVelocity(std::int64_t tUs, const Vector3<Scalar>& p, const Vector3<Scalar>& v,
                                Innovation<Scalar, 6>* info = nullptr) {
    return filter_.updatePositionVelocity(tUs, p, v, params_.aiding, info);
  }

  /// Fuses one compass heading (rad) stamped tUs.
  Status updateHeading(std::int64_t tUs, Scalar psi, Innovation<Scalar, 1>* info = nullptr) {
    return filter_.updateHeading(tUs, psi, params_.aiding, info);
  }

  /// The current estimate (q, Omega, p, v) at the state time.
  Estimate<Scalar> estimate() const {
    Estimate<Scalar> e;
    const State& x = filter_.state();
    e.timeUs = filter_.timeUs();
    e.p = x.p;
    e.v = x.v;
    e.q = x.q;
    e.Omega = x.Omega;
    e.valid = filter_.initialized();
    return e;
  }

  const State& state() const { return filter_.state(); }
  const Covariance& covariance() const { return filter_.covariance(); }
  /// The wrench (and covariance) used by the last accepted prediction.
  const RseInput<Scalar>& lastInput() const { return inputs_[last_]; }
  /// The wrench acting now: formed from the latest tachometer sample, held until the next.
  const RseInput<Scalar>& currentInput() const { return inputs_[held_]; }
  /// Whether a tachometer sample has arrived since initialisation (currentInput() is valid).
  bool hasInput() const { return hasHeld_; }
  std::int64_t timeUs() const { return filter_.timeUs(); }
  bool initialized() const { return filter_.initialized(); }
  /// Health: the filter's own (AidedFilter::health), and Diverged beyond maxBodyRate.
  Health health() const {
    const Health h = filter_.health(params_.aiding);
    if (filter_.initialized() && !(filter_.state().Omega.norm() <= params_.maxBodyRate)) return Health::Diverged;
    return h;
  }
  /// The position/velocity NIS per degree of freedom, averaged over fixes.
  Scalar averageNis() const { return filter_.averageNis(); }

  static Covariance covarianceFrom(const InitSigmas<Scalar>& s) {
    Eigen::Matrix<Scalar, 12, 1> sig;
    sig << Vector3<Scalar>::Constant(s.position), Vector3<Scalar>::Constant(s.velocity),
        Vector3<Scalar>::Constant(s.attitude), Vector3<Scalar>::Constant(s.rate);
    return detail::diagonalCovariance<State, 12>(sig);
  }

 private:
  /// Writes inputFrom(omega) into in (formed in place: no copy of the 6x6 covariance).
  void formInput(const RotorSpeeds<Scalar, N>& omega, RseInput<Scalar>& in) const {
    const State& x = filter_.state();
    Scalar c, s;
    headingCosSin(x.q, c, s);
    const Vector3<Scalar> vH = earthToHeading(x.v, c, s);
    Eigen::Matrix<Scalar, 6, N> G;
    in.u = wrench_(omega, vH, G);
    in.u.torque = params_.compensation.apply(in.u.torque, vH);
    // covariance sigma^2 G G^T column by column (sum_i G(j, i) G.col(i)): exactly symmetric,
    // as both triangles sum the same products in the same order
    const Scalar var = params_.tachometerSigma * params_.tachometerSigma;
    for (int j = 0; j < 6; ++j) {
      Eigen::Matrix<Scalar, 6, 1> cj = G(j, 0) * G.col(0);
      for (int i = 1; i < N; ++i) cj += G(j, i) * G.col(i);
      in.covariance.col(j) = var * cj;
    }
  }

  /// Replaces implausible speeds in w by the last plausible ones; counts slew substitutions.
  bool plausible(std::int64_t tUs, RotorSpeeds<Scalar, N>& w, int* substitutions) const {
    for (int i = 0; i < N; ++i) substitutions[i] = substitutions_[i];
    const Scalar k = params_.plausibleSpeedFactor;
    if (!(k > Scalar(0))) return false;
    const MotorLimits<Scalar>& m = params_.airframe.motor;
    const Scalar bound = k * m.maxSpeed;
    using std::abs;
    using std::min;
    const Scalar dt = lastOmegaUs_ >= 0 && tUs > lastOmegaUs_ ? Scalar(double(tUs - lastOmegaUs_) * 1e-6) : Scalar(0);
    const Scalar slew = (m.maxSpeed - m.minSpeed) / min(m.timeConstantUp, m.timeConstantDown) * dt +
                        Scalar(6) * params_.tachometerSigma;
    bool replaced = false;
    for (int i = 0; i < N; ++i) {
      const Scalar fallback = lastOmegaUs_ >= 0 ? lastOmega_(i) : params_.airframe.hoverSpeed();
      if (!(abs(w(i)) <= bound)) {
        w(i) = fallback;
        replaced = true;
      } else if (lastOmegaUs_ >= 0 && !(abs(w(i) - lastOmega_(i)) <= slew)) {
        if (++substitutions[i] <= params_.maxSubstitutions) {
          w(i) = lastOmega_(i);
          replaced = true;
        } else {
          substitutions[i] = 0;
        }
      } else {
        substitutions[i] = 0;
      }
    }
    return replaced;
  }

  Params params_{};
  RseProcessModel<Scalar> model_{};
  NearHoverWrenchMap<Scalar, N> wrench_{};  ///< eqs. 2-3 precomputed from params_.airframe
  AidedFilter<State> filter_{};
  RseInput<Scalar> inputs_[2]{};  ///< the held input and the one last used, by index
  int held_{0};                   ///< index of currentInput()
  int last_{1};                   ///< index of lastInput()
  bool hasHeld_{false};
  RotorSpeeds<Scalar, N> lastOmega_{RotorSpeeds<Scalar, N>::Zero()};  ///< last plausible rotor speeds
  std::int64_t lastOmegaUs_{-1};
  int substitutions_[N]{};  ///< slew substitutions in a row, per rotor
  Eigen::Matrix<Scalar, 6, 1> gapWrenchVariance_{Eigen::Matrix<Scalar, 6, 1>::Zero()};
};

template <int N = 4> using ResilientEstimatord = ResilientEstimator<double, N>;
template <int N = 4> using ResilientEstimatorf = ResilientEstimator<float, N>;

}  // namespace mars
