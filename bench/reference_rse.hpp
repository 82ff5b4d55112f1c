#pragma once
// Straightforward reference implementations of the RSE's predict and GPS update, written as one
// would first prototype them: dynamic-size Eigen matrices (heap), generic dense products and LLT.
//   ReferenceRse          the paper's 12-state filter, with its own near-hover wrench input
//   ReferenceDisturbedRse the disturbance-aware 21-state filter (the default), input given
// Same model, same process noise (the wrench covariance mapped into velocity and rate, plus the
// model-mismatch and disturbance densities), same Joseph-equivalent GPS update:
// test/estimation/test_reference_rse.cpp checks that each matches ResilientEstimator to rounding,
// so the benchmarks compare the same computation.
#include <algorithm>

#include <Eigen/Dense>

#include <mars/mars.hpp>

namespace mars::bench {

/// The prototype's GPS update of either reference: H selects p and v (the first six tangent
/// entries), K = P H^T S^-1 by LLT, Joseph covariance; the state x is (p, v, q (w, x, y, z),
/// then the vector states), corrected on the manifold.
inline void josephGpsUpdate(const AidingParams<double>& a, const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                            Eigen::VectorXd& x, Eigen::MatrixXd& P) {
  const Eigen::Index n = P.rows();
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(6, n);
  H.block(0, 0, 6, 6).setIdentity();
  Eigen::VectorXd z(6);
  z << p, v;
  Eigen::VectorXd sig(6);
  sig << Eigen::Vector3d::Constant(a.positionSigma), Eigen::Vector3d::Constant(a.velocitySigma);
  const Eigen::MatrixXd R = sig.cwiseAbs2().asDiagonal();
  const Eigen::MatrixXd S = H * P * H.transpose() + R;
  const Eigen::MatrixXd K = P * H.transpose() * S.llt().solve(Eigen::MatrixXd::Identity(6, 6));
  const Eigen::VectorXd dx = K * (z - x.segment(0, 6));
  const Eigen::MatrixXd IKH = Eigen::MatrixXd::Identity(n, n) - K * H;
  P = IKH * P * IKH.transpose() + K * R * K.transpose();
  P = 0.5 * (P + P.transpose()).eval();
  x.segment(0, 6) += dx.segment(0, 6);
  Eigen::Quaterniond q(x(6), x(7), x(8), x(9));
  q = (q * quatExp(Eigen::Vector3d(dx.segment<3>(6)))).normalized();
  x.segment<4>(6) << q.w(), q.x(), q.y(), q.z();
  x.segment(10, n - 9) += dx.segment(9, n - 9);
}

class ReferenceRse {
 public:
  explicit ReferenceRse(const RseParams<double, 4>& params)
      : prm_(params), body_(RigidBodyParams<double>::fromAirframe(params.airframe)) {
    x_ = Eigen::VectorXd::Zero(13);
    x_(6) = 1.0;  // q = (w, x, y, z) at 6..9
    P_ = PaperResilientEstimator<double, 4>(params).covarianceFrom(InitSigmas<double>{});
  }
  explicit ReferenceRse(const Quadrotor<double>& af) : ReferenceRse(withAirframe(af)) {}

  /// Sets the state (p, v, q (w, x, y, z), Omega) and the covariance.
  void reset(const Eigen::VectorXd& x, const Eigen::MatrixXd& P) { x_ = x, P_ = P; }

  /// Tachometer step of length dt with rotor speeds w, zero-order hold as in
  /// ResilientEstimator::predict(tUs, omega): predicts with the wrench formed from the previous sample,
  /// then forms the wrench (and its covariance) for the next interval at the new estimate.
  void predict(const RotorSpeeds<double, 4>& w, double dt) {
    if (!held_) formInput(w);
    Eigen::Quaterniond q(x_(6), x_(7), x_(8), x_(9));
    const Eigen::Vector3d v = x_.segment<3>(3), Om = x_.segment<3>(10);
    const Wrench<double>& u = u_;
    const Eigen::MatrixXd& C = C_;
    const Eigen::MatrixXd R = q.toRotationMatrix();
    Eigen::VectorXd acc = (R * u.force + body_.drag.force(v)) / body_.mass;
    acc(2) += body_.gravity;
    const Eigen::Vector3d IOm = body_.inertia * Om;
    const Eigen::Vector3d OmDot = body_.inertiaInv * (u.torque - Om.cross(IOm));
    Eigen::MatrixXd F = Eigen::MatrixXd::Identity(12, 12);
    F.block(0, 3, 3, 3) = dt * Eigen::MatrixXd::Identity(3, 3);
    F.block(3, 3, 3, 3) += (dt / body_.mass) * body_.drag.jacobian(v);
    F.block(3, 6, 3, 3) = -(dt / body_.mass) * R * skew(u.force);
    const Eigen::Vector3d phi = dt * Om;
    F.block(6, 6, 3, 3) = quatExp(phi).toRotationMatrix().transpose();
    F.block(6, 9, 3, 3) = dt * rightJacobian(phi);
    F.block(9, 9, 3, 3) += dt * body_.inertiaInv * (skew(IOm) - skew(Om) * body_.inertia);
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(12, 6);  // wrench -> (dv, dOmega)
    B.block(3, 0, 3, 3) = (dt / body_.mass) * R;
    B.block(9, 3, 3, 3) = dt * body_.inertiaInv;
    const RseProcessNoise<double>& n = prm_.processNoise;
    Eigen::VectorXd qc(12);
    qc << Eigen::Vector3d::Constant(n.position * n.position), n.acceleration.cwiseAbs2(),
        Eigen::Vector3d::Constant(n.attitude * n.attitude), n.angularAcceleration.cwiseAbs2();
    const Eigen::MatrixXd Q = B * C * B.transpose() + Eigen::MatrixXd((dt * qc).asDiagonal());
    P_ = F * P_ * F.transpose() + Q;
    P_ = 0.5 * (P_ + P_.transpose()).eval();
    x_.segment<3>(0) += dt * v;
    x_.segment<3>(3) += dt * acc;
    q = (q * quatExp(phi)).normalized();
    x_.segment<4>(6) << q.w(), q.x(), q.y(), q.z();
    x_.segment<3>(10) += dt * OmDot;
    formInput(w);
  }

  void updateGps(const Eigen::Vector3d& p, const Eigen::Vector3d& v) { josephGpsUpdate(prm_.aiding, p, v, x_, P_); }

  const Eigen::VectorXd& state() const { return x_; }
  const Eigen::MatrixXd& covariance() const { return P_; }

 private:
  static RseParams<double, 4> withAirframe(const Quadrotor<double>& af) {
    RseParams<double, 4> p;
    p.airframe = af;
    return p;
  }
  void formInput(const RotorSpeeds<double, 4>& w) {
    const Eigen::Quaterniond q(x_(6), x_(7), x_(8), x_(9));
    const Eigen::Vector3d vH = earthToHeading(Eigen::Vector3d(x_.segment<3>(3)), yawOf(q));
    u_ = netWrenchNearHover(prm_.airframe, w, vH);
    u_.torque = prm_.compensation.apply(u_.torque, vH);
    const Eigen::MatrixXd G = nearHoverSpeedJacobian(prm_.airframe, w, vH);
    C_ = prm_.tachometerSigma * prm_.tachometerSigma * G * G.transpose();
    held_ = true;
  }
  RseParams<double, 4> prm_;
  RigidBodyParams<double> body_;
  Eigen::VectorXd x_;
  Eigen::MatrixXd P_;
  Wrench<double> u_;
  Eigen::MatrixXd C_;
  bool held_{false};
};

/// The disturbance-aware 21-state filter (RseDisturbanceModel: p, v, q, Omega, wind, force,
/// torque; ResilientEstimator's default) prototyped the same way: one VectorXd state (q as
/// w, x, y, z at 6..9, wind at 13, force at 16, torque at 19), dense dynamic 21 x 21 Jacobian,
/// noise and covariance, P = F P F^T + Q and a Joseph GPS update. It takes the wrench input
/// (RseInput: wrench, covariance, air-velocity and rate sensitivities) as given, as
/// ResilientEstimator::predict(tUs, in) does: what is compared is the filter, not the rotor model.
class ReferenceDisturbedRse {
 public:
  explicit ReferenceDisturbedRse(const RseParams<double, 4>& params)
      : prm_(params), body_(RigidBodyParams<double>::fromAirframe(params.airframe)) {
    double arm = 0;
    for (const auto& r : params.airframe.rotors) arm = std::max(arm, r.position.norm());
    dist_ = params.disturbance.withDefaults(params.airframe.mass, arm);
    x_ = Eigen::VectorXd::Zero(22);
    x_(6) = 1.0;
    P_ = Eigen::MatrixXd::Identity(21, 21);
  }

  /// Sets the state (p, v, q (w, x, y, z), Omega, wind, force, torque) and the covariance.
  void reset(const Eigen::VectorXd& x, const Eigen::MatrixXd& P) { x_ = x, P_ = P; }

  /// One prediction of length dt with the wrench input in.
  void predict(const RseInput<double>& in, double dt) {
    const Eigen::Quaterniond q(x_(6), x_(7), x_(8), x_(9));
    const Eigen::MatrixXd R = q.toRotationMatrix();
    const Eigen::Vector3d v = x_.segment<3>(3), Om = x_.segment<3>(10), wind = x_.segment<3>(13);
    const Eigen::Vector3d a(v.x() - wind.x(), v.y() - wind.y(), v.z());  // air velocity
    const Eigen::MatrixXd Jf = in.velocityJacobian.topRows<3>(), Jt = in.velocityJacobian.bottomRows<3>();
    const Eigen::MatrixXd Kf = in.rateJacobian.topRows<3>(), Kt = in.rateJacobian.bottomRows<3>();
    const Eigen::VectorXd f = in.u.force + Jf * (a - in.airVelocity) + Kf * (Om - in.rate) + x_.segment<3>(16);
    const Eigen::VectorXd tau = in.u.torque + Jt * (a - in.airVelocity) + Kt * (Om - in.rate) + x_.segment<3>(19);
    Eigen::VectorXd acc = (R * f + body_.drag.force(a)) / body_.mass;
    acc(2) += body_.gravity;
    const Eigen::Vector3d IOm = body_.inertia * Om;
    const Eigen::Vector3d OmDot = body_.inertiaInv * (Eigen::Vector3d(tau) - Om.cross(IOm));
    const Eigen::Vector3d phi = dt * Om;
    const double cw = 1 - dt / dist_.windTimeS, cf = 1 - dt / dist_.forceTimeS, ct = 1 - dt / dist_.torqueTimeS;
    // F: rows and columns p 0, v 3, attitude 6, Omega 9, wind 12, force 15, torque 18
    Eigen::MatrixXd P = Eigen::MatrixXd::Zero(3, 3);  // keeps the wind's horizontal part
    P(0, 0) = P(1, 1) = 1;
    const Eigen::MatrixXd Mv = (dt / body_.mass) * (R * Jf + body_.drag.jacobian(a));
    const Eigen::MatrixXd Mt = dt * body_.inertiaInv * Jt;
    Eigen::MatrixXd F = Eigen::MatrixXd::Identity(21, 21);
    F.block(0, 3, 3, 3) = dt * Eigen::MatrixXd::Identity(3, 3);
    F.block(3, 3, 3, 3) += Mv;
    F.block(3, 6, 3, 3) = -(dt / body_.mass) * R * skew(Eigen::Vector3d(f));
    F.block(3, 9, 3, 3) = (dt / body_.mass) * R * Kf;
    F.block(3, 12, 3, 3) = -Mv * P;
    F.block(3, 15, 3, 3) = (dt / body_.mass) * R;
    F.block(6, 6, 3, 3) = quatExp(phi).toRotationMatrix().transpose();
    F.block(6, 9, 3, 3) = dt * rightJacobian(phi);
    F.block(9, 3, 3, 3) = Mt;
    F.block(9, 9, 3, 3) += dt * body_.inertiaInv * (skew(IOm) - skew(Om) * body_.inertia + Kt);
    F.block(9, 12, 3, 3) = -Mt * P;
    F.block(9, 18, 3, 3) = dt * body_.inertiaInv;
    F.block(12, 12, 3, 3) *= cw;
    F.block(15, 15, 3, 3) *= cf;
    F.block(18, 18, 3, 3) *= ct;
    // Q: the wrench covariance through B = d(v, Omega)/d(f, tau), then the white-noise densities
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(21, 6);
    B.block(3, 0, 3, 3) = (dt / body_.mass) * R;
    B.block(9, 3, 3, 3) = dt * body_.inertiaInv;
    const RseProcessNoise<double>& n = prm_.processNoise;
    Eigen::VectorXd qc(21);
    qc << Eigen::Vector3d::Constant(n.position * n.position), n.acceleration.cwiseAbs2(),
        Eigen::Vector3d::Constant(n.attitude * n.attitude), n.angularAcceleration.cwiseAbs2(), dist_.wind.cwiseAbs2(),
        dist_.force.cwiseAbs2(), dist_.torque.cwiseAbs2();
    const Eigen::MatrixXd Q = B * in.covariance * B.transpose() + Eigen::MatrixXd((dt * qc).asDiagonal());
    P_ = F * P_ * F.transpose() + Q;
    P_ = 0.5 * (P_ + P_.transpose()).eval();
    x_.segment<3>(0) += dt * v;
    x_.segment<3>(3) += dt * acc;
    const Eigen::Quaterniond qn = (q * quatExp(phi)).normalized();
    x_.segment<4>(6) << qn.w(), qn.x(), qn.y(), qn.z();
    x_.segment<3>(10) += dt * OmDot;
    x_.segment<3>(13) *= cw;
    x_.segment<3>(16) *= cf;
    x_.segment<3>(19) *= ct;
  }

  /// Joseph-form position/velocity update (no gate, no fix-jump handling).
  void updateGps(const Eigen::Vector3d& p, const Eigen::Vector3d& v) { josephGpsUpdate(prm_.aiding, p, v, x_, P_); }

  const Eigen::VectorXd& state() const { return x_; }
  const Eigen::MatrixXd& covariance() const { return P_; }

 private:
  RseParams<double, 4> prm_;
  RigidBodyParams<double> body_;
  RseDisturbanceNoise<double> dist_;
  Eigen::VectorXd x_;
  Eigen::MatrixXd P_;
};

}  // namespace mars::bench
