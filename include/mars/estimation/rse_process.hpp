#pragma once
/// @file
/// Process models of the resilient estimator: the paper's 12-state model (eqs. 8-9) and
/// the disturbance-aware 21-state model (wind, body force and torque as unknown inputs), with
/// the wrench input they share.

#include "mars/core/math.hpp"
#include "mars/estimation/ekf.hpp"
#include "mars/estimation/state.hpp"
#include "mars/model/dynamics.hpp"
#include "mars/model/wrench.hpp"

namespace mars {

/// Input of the RSE process model: the net wrench and its covariance (6x6, [f; tau]), formed
/// at the earth-frame air velocity airVelocity, with its sensitivity to that velocity
/// (velocityJacobian, d[f; tau]/dv_air, 6x3: the lambda/mu terms of eq. 2 and K_cp of eq. 4),
/// and at the body rate rate with its sensitivity rateJacobian (the body-rate terms of eq. 1;
/// zero for the near-hover model). The paper's model reads u and covariance only.
template <typename Scalar> struct RseInput {
  Wrench<Scalar> u{};
  Eigen::Matrix<Scalar, 6, 6> covariance{Eigen::Matrix<Scalar, 6, 6>::Zero()};
  Eigen::Matrix<Scalar, 6, 3> velocityJacobian{Eigen::Matrix<Scalar, 6, 3>::Zero()};
  Eigen::Matrix<Scalar, 6, 3> rateJacobian{Eigen::Matrix<Scalar, 6, 3>::Zero()};
  Vector3<Scalar> airVelocity{Vector3<Scalar>::Zero()};
  Vector3<Scalar> rate{Vector3<Scalar>::Zero()};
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

namespace detail {
/// F(v, attitude) = s R [f]x, column by column ([f]x e_j = f x e_j), s = -dt/m.
template <typename State, typename Matrix, typename Scalar>
void velocityAttitudeBlock(Matrix& F, const Matrix3<Scalar>& R, const Vector3<Scalar>& f, Scalar s) {
  auto Fva = F.template block<3, 3>(State::kVel, State::kAtt);
  Fva.col(0) = s * (f.z() * R.col(1) - f.y() * R.col(2));
  Fva.col(1) = s * (f.x() * R.col(2) - f.z() * R.col(0));
  Fva.col(2) = s * (f.y() * R.col(0) - f.x() * R.col(1));
}

/// The navigation blocks of Q, shared by both RSE models. Wrench uncertainty enters through
/// dv = dt R df / m and dOmega = dt I^-1 dtau: Q_u = B C B^T with B = diag(dt R / m, dt I^-1),
/// block by block (R C_ff R^T, I^-1 C_tt I^-T, R C_ft I^-T scaled once at the end); then the
/// model-mismatch densities.
template <typename State, typename Matrix, typename Scalar>
void navigationNoise(Matrix& Q, const Matrix3<Scalar>& R, const RseInput<Scalar>& in,
                     const RigidBodyParams<Scalar>& body, const RseProcessNoise<Scalar>& noise, Scalar dt) {
  const Scalar sf = dt / body.mass;
  const Matrix3<Scalar>& Ii = body.inertiaInv;
  const Matrix3<Scalar> RC = R.lazyProduct(in.covariance.template block<3, 3>(0, 0));
  const Matrix3<Scalar> IC = Ii.lazyProduct(in.covariance.template block<3, 3>(3, 3));
  const Matrix3<Scalar> RCft = R.lazyProduct(in.covariance.template block<3, 3>(0, 3));
  Q.template block<3, 3>(State::kVel, State::kVel) = (sf * sf) * RC.lazyProduct(R.transpose());
  Q.template block<3, 3>(State::kRate, State::kRate) = (dt * dt) * IC.lazyProduct(Ii.transpose());
  Q.template block<3, 3>(State::kRate, State::kVel) = (sf * dt) * Ii.lazyProduct(RCft.transpose());
  Q.template block<3, 3>(State::kVel, State::kRate) = Q.template block<3, 3>(State::kRate, State::kVel).transpose();
  Q.template block<3, 3>(State::kVel, State::kVel).diagonal() += dt * noise.acceleration.cwiseAbs2();
  Q.template block<3, 3>(State::kRate, State::kRate).diagonal() += dt * noise.angularAcceleration.cwiseAbs2();
  Q.template block<3, 3>(State::kPos, State::kPos) =
      (noise.position * noise.position * dt) * Matrix3<Scalar>::Identity();
  Q.template block<3, 3>(State::kAtt, State::kAtt) =
      (noise.attitude * noise.attitude * dt) * Matrix3<Scalar>::Identity();
}
}  // namespace detail

/// Discrete RSE process model (explicit Euler of eqs. 8 and 9, exact exponential for q):
///   p+ = p + dt v;  v+ = v + dt ((R f + f_a(v))/m + g);  q+ = q Exp(dt Omega);
///   Omega+ = Omega + dt I^-1 (tau - Omega x I Omega).
/// Templated on Scalar so the Jacobian can be checked with automatic differentiation.
template <typename Scalar> struct RseProcessModel {
  using State = NavState<Scalar>;
  static constexpr bool kDisturbance = false;
  using Input = RseInput<Scalar>;
  using Matrix12 = Eigen::Matrix<Scalar, 12, 12>;

  RigidBodyParams<Scalar> body{};
  RseProcessNoise<Scalar> noise{};

  /// Block structure of F below (rows/columns: p, v, attitude, Omega).
  static constexpr BlockPattern<4> kJacobianBlocks = blockPattern("IS00",   // p
                                                                  "0GG0",   // v
                                                                  "00GG",   // attitude
                                                                  "000G");  // Omega
  /// Q below: block diagonal plus the velocity-rate coupling of the wrench covariance.
  static constexpr BlockPattern<4> kNoiseBlocks = blockPattern("G000", "0G0G", "00G0", "0G0G");

  /// A NaN or Inf anywhere in the input makes the sum non-finite (a finite input whose sum
  /// overflows, beyond any real wrench, is rejected too): one pass instead of 42 tests.
  bool inputFinite(const Input& in) const {
    using std::isfinite;
    return isfinite(in.u.force.sum() + in.u.torque.sum() + in.covariance.sum());
  }

  /// With blocksOnly, F and Q are written only on the blocks kJacobianBlocks declares Scaled or
  /// General and kNoiseBlocks declares non-zero (what the filter reads); the rest is left as is.
  State propagate(const State& x, const Input& in, Scalar dt, Matrix12* F, Matrix12* Q, bool blocksOnly = false) const {
    const Matrix3<Scalar> R = x.q.toRotationMatrix();
    const Vector3<Scalar> IOm = body.inertia * x.Omega;
    const Vector3<Scalar> acc =
        (R * in.u.force + body.drag.force(x.v)) / body.mass + Vector3<Scalar>(0, 0, body.gravity);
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
      detail::velocityAttitudeBlock<State>(*F, R, in.u.force, Scalar(-dt / body.mass));
      F->template block<3, 3>(State::kAtt, State::kAtt) = dq.toRotationMatrix().transpose();
      F->template block<3, 3>(State::kAtt, State::kRate) = dt * rightJacobian(phi);
      F->template block<3, 3>(State::kRate, State::kRate) =
          I3 + dt * body.inertiaInv * (skew(IOm) - skew(x.Omega) * body.inertia);
    }
    if (Q) {
      if (!blocksOnly) Q->setZero();
      detail::navigationNoise<State>(*Q, R, in, body, noise, dt);
    }
    return y;
  }
};

/// The unknown inputs of the disturbance-aware RSE, each a first-order Gauss-Markov process
/// (a random walk of the given density, pulled back to zero with the given time constant, so
/// that what the fixes cannot observe stays bounded instead of growing without limit):
///   d' = -d / T + w,  w white with density sigma (per axis).
/// Each has an initial standard deviation (for a constant offset not known in advance: a
/// centre-of-mass offset, a thrust-coefficient error, the wind at take-off) and a density (for
/// its variation in flight). Zero takes the default from the airframe (withDefaults), with W
/// the weight and l the largest arm:
///   wind: initial 2 m/s, density 0.4 m/s/sqrt(s), time constant 600 s (a steady-state sigma
///   of 7 m/s), horizontal (vertical air motion is not modelled: it acts like the thrust
///   disturbance). The density is that of Dryden turbulence in about 5 m/s of mean wind
///   (MIL-F-8785C low altitude: sigma_u ~ 0.19 W, L_u ~ 36 m at 5 m height, air speed ~ W in
///   hover, sigma_u sqrt(2 W / L_u) ~ 0.045 W^1.5); 0.1 suits calm air (docs/disturbance.md);
///   force: initial 0.02 W horizontal and 0.05 W along the thrust axis, density 0.002 W/sqrt(s)
///   and 0.001 W/sqrt(s) (a horizontal body force looks like tilt to the fixes: kept tight; along
///   the thrust axis 0.01 let the tilt drift further in turbulent wind: RSE tilt error 3.8 deg
///   RMS over 60 hovers in 6 m/s, 3.0 with 0.001, and 7 false alarms in 15 h, none now);
///   torque: initial 0.005 W l, density 0.0002 W l/sqrt(s) per axis (every bit of torque
///   uncertainty is body-rate uncertainty, and that bounds how small a gyro attack the residual
///   sees);
///   force and torque time constants 600 s.
/// stillAir (indoor flight) pins the wind at zero: in hover a tilt error and a wind are one
/// null space of the fixes (docs/disturbance.md), so where there is no wind the wind states may
/// only hide a tilt error.
template <typename Scalar> struct RseDisturbanceNoise {
  Vector3<Scalar> wind{Vector3<Scalar>::Zero()};        ///< m/s/sqrt(s), earth x, y, z
  Vector3<Scalar> force{Vector3<Scalar>::Zero()};       ///< N/sqrt(s), body x, y, z
  Vector3<Scalar> torque{Vector3<Scalar>::Zero()};      ///< N m/sqrt(s), body x, y, z
  Vector3<Scalar> windInit{Vector3<Scalar>::Zero()};    ///< m/s
  Vector3<Scalar> forceInit{Vector3<Scalar>::Zero()};   ///< N
  Vector3<Scalar> torqueInit{Vector3<Scalar>::Zero()};  ///< N m
  Scalar windTimeS{Scalar(600)}, forceTimeS{Scalar(600)}, torqueTimeS{Scalar(600)};
  bool stillAir{false};  ///< no wind (indoors): wind density and initial sigma replaced by ~0

  /// Zero densities replaced by the airframe defaults above (mass m, largest arm l).
  RseDisturbanceNoise withDefaults(Scalar mass, Scalar arm) const {
    RseDisturbanceNoise n = *this;
    const Scalar W = mass * kGravity<Scalar>;
    const Vector3<Scalar> w(Scalar(0.4), Scalar(0.4), Scalar(0.001)), w0(Scalar(2), Scalar(2), Scalar(0.01));
    const Vector3<Scalar> f(Scalar(0.002) * W, Scalar(0.002) * W, Scalar(0.001) * W);
    const Vector3<Scalar> f0(Scalar(0.02) * W, Scalar(0.02) * W, Scalar(0.05) * W);
    const Vector3<Scalar> t = Vector3<Scalar>::Constant(Scalar(0.0002) * W * arm);
    const Vector3<Scalar> t0 = Vector3<Scalar>::Constant(Scalar(0.005) * W * arm);
    const auto fill = [](Vector3<Scalar>& v, const Vector3<Scalar>& d) {
      for (int i = 0; i < 3; ++i)
        if (!(v(i) > Scalar(0))) v(i) = d(i);
    };
    if (stillAir) {  // 1 cm/s, not 0: the covariance stays well conditioned in float
      n.wind = Vector3<Scalar>::Constant(Scalar(0.01));
      n.windInit = Vector3<Scalar>::Constant(Scalar(0.01));
    }
    fill(n.wind, w), fill(n.force, f), fill(n.torque, t);
    fill(n.windInit, w0), fill(n.forceInit, f0), fill(n.torqueInit, t0);
    return n;
  }
  /// Initial standard deviations [wind; force; torque] (9).
  Eigen::Matrix<Scalar, 9, 1> initialSigma() const {
    Eigen::Matrix<Scalar, 9, 1> s;
    s << windInit, forceInit, torqueInit;
    return s;
  }
};

/// Disturbance-aware RSE process model over DisturbedNavState (explicit Euler, exact
/// exponential for q). The rotor model and the body drag act on the air velocity
/// a = v - P w (P keeps the horizontal part of the wind), the wrench linearised about the air
/// velocity and body rate it was formed at: f = u.f + J_f (a - a_u) + K_f (Omega - Omega_u), likewise
/// tau, with J = u.velocityJacobian, K = u.rateJacobian; the force and torque disturbances add:
///   p+ = p + dt v;  v+ = v + dt ((R (f + d_f) + f_a(a)) / m + g);  q+ = q Exp(dt Omega);
///   Omega+ = Omega + dt I^-1 (tau + d_tau - Omega x I Omega);  d+ = (1 - dt/T) d  (wind, d_f, d_tau).
template <typename Scalar> struct RseDisturbanceModel {
  using State = DisturbedNavState<Scalar>;
  using Input = RseInput<Scalar>;
  using Matrix21 = Eigen::Matrix<Scalar, 21, 21>;
  static constexpr bool kDisturbance = true;

  RigidBodyParams<Scalar> body{};
  RseProcessNoise<Scalar> noise{};
  RseDisturbanceNoise<Scalar> disturbance{};

  /// Block structure of F (rows/columns: p, v, attitude, Omega, wind, force, torque).
  static constexpr BlockPattern<7> kJacobianBlocks = blockPattern("IS00000",   // p
                                                                  "0GGGGG0",   // v
                                                                  "00GG000",   // attitude
                                                                  "0G0GG0G",   // Omega
                                                                  "0000S00",   // wind
                                                                  "00000S0",   // force
                                                                  "000000S");  // torque
  /// Q: block diagonal plus the velocity-rate coupling of the wrench covariance.
  static constexpr BlockPattern<7> kNoiseBlocks =
      blockPattern("G000000", "0G0G000", "00G0000", "0G0G000", "0000G00", "00000G0", "000000G");

  bool inputFinite(const Input& in) const {
    using std::isfinite;
    return isfinite(in.u.force.sum() + in.u.torque.sum() + in.covariance.sum() + in.velocityJacobian.sum() +
                    in.rateJacobian.sum() + in.airVelocity.sum() + in.rate.sum());
  }

  /// Air velocity a = v - P wind (earth frame; vertical wind not modelled).
  static Vector3<Scalar> airVelocity(const State& x) {
    return Vector3<Scalar>(x.v.x() - x.wind.x(), x.v.y() - x.wind.y(), x.v.z());
  }

  State propagate(const State& x, const Input& in, Scalar dt, Matrix21* F, Matrix21* Q, bool blocksOnly = false) const {
    const Matrix3<Scalar> R = x.q.toRotationMatrix();
    const Vector3<Scalar> a = airVelocity(x);
    const Vector3<Scalar> da = a - in.airVelocity;
    const auto Jf = in.velocityJacobian.template topRows<3>();
    const auto Jt = in.velocityJacobian.template bottomRows<3>();
    const auto Kf = in.rateJacobian.template topRows<3>();
    const auto Kt = in.rateJacobian.template bottomRows<3>();
    const Vector3<Scalar> dw = x.Omega - in.rate;
    const Vector3<Scalar> f = in.u.force + Jf * da + Kf * dw + x.force;
    const Vector3<Scalar> tau = in.u.torque + Jt * da + Kt * dw + x.torque;
    const Vector3<Scalar> IOm = body.inertia * x.Omega;
    const Vector3<Scalar> acc = (R * f + body.drag.force(a)) / body.mass + Vector3<Scalar>(0, 0, body.gravity);
    const Vector3<Scalar> OmDot = body.inertiaInv * (tau - x.Omega.cross(IOm));
    const Vector3<Scalar> phi = dt * x.Omega;
    const Quaternion<Scalar> dq = quatExp(phi);
    const Scalar cw = Scalar(1) - dt / disturbance.windTimeS, cf = Scalar(1) - dt / disturbance.forceTimeS,
                 ct = Scalar(1) - dt / disturbance.torqueTimeS;
    State y;
    y.p = x.p + dt * x.v;
    y.v = x.v + dt * acc;
    y.q = (x.q * dq).normalized();
    y.Omega = x.Omega + dt * OmDot;
    y.wind = cw * x.wind;
    y.force = cf * x.force;
    y.torque = ct * x.torque;
    if (F) {
      const Matrix3<Scalar> I3 = Matrix3<Scalar>::Identity();
      if (!blocksOnly) F->setIdentity();
      const Scalar sm = dt / body.mass;
      // d acc / d a = (R J_f + D) / m; wind enters through -P (its z column is zero)
      Matrix3<Scalar> Mv = R.lazyProduct(Jf) + body.drag.jacobian(a);
      Mv *= sm;
      Matrix3<Scalar> Mt = body.inertiaInv.lazyProduct(Jt);
      Mt *= dt;
      F->template block<3, 3>(State::kPos, State::kVel) = dt * I3;
      F->template block<3, 3>(State::kVel, State::kVel) = I3 + Mv;
      detail::velocityAttitudeBlock<State>(*F, R, f, Scalar(-sm));
      auto Fvw = F->template block<3, 3>(State::kVel, State::kWind);
      Fvw.col(0) = -Mv.col(0);
      Fvw.col(1) = -Mv.col(1);
      Fvw.col(2).setZero();
      F->template block<3, 3>(State::kVel, State::kForce) = sm * R;
      Matrix3<Scalar> Fvr = R.lazyProduct(Kf);
      F->template block<3, 3>(State::kVel, State::kRate) = sm * Fvr;
      F->template block<3, 3>(State::kAtt, State::kAtt) = dq.toRotationMatrix().transpose();
      F->template block<3, 3>(State::kAtt, State::kRate) = dt * rightJacobian(phi);
      F->template block<3, 3>(State::kRate, State::kVel) = Mt;
      F->template block<3, 3>(State::kRate, State::kRate) =
          I3 + dt * body.inertiaInv * (skew(IOm) - skew(x.Omega) * body.inertia + Kt);
      auto Frw = F->template block<3, 3>(State::kRate, State::kWind);
      Frw.col(0) = -Mt.col(0);
      Frw.col(1) = -Mt.col(1);
      Frw.col(2).setZero();
      F->template block<3, 3>(State::kRate, State::kTorque) = dt * body.inertiaInv;
      F->template block<3, 3>(State::kWind, State::kWind) = cw * I3;
      F->template block<3, 3>(State::kForce, State::kForce) = cf * I3;
      F->template block<3, 3>(State::kTorque, State::kTorque) = ct * I3;
    }
    if (Q) {
      if (!blocksOnly) Q->setZero();
      detail::navigationNoise<State>(*Q, R, in, body, noise, dt);
      Q->template block<3, 3>(State::kWind, State::kWind) = (dt * disturbance.wind.cwiseAbs2()).asDiagonal();
      Q->template block<3, 3>(State::kForce, State::kForce) = (dt * disturbance.force.cwiseAbs2()).asDiagonal();
      Q->template block<3, 3>(State::kTorque, State::kTorque) = (dt * disturbance.torque.cwiseAbs2()).asDiagonal();
    }
    return y;
  }
};

}  // namespace mars
