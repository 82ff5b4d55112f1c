#pragma once
// A straightforward reference implementation of the same RSE predict and GPS update, written as
// one would first prototype it: dynamic-size Eigen matrices (heap), generic products and LLT.
// It exists only so the benchmarks measure the fixed-size library side by side.
#include <Eigen/Dense>

#include <mars/mars.hpp>

namespace mars::bench {

class ReferenceRse {
 public:
  explicit ReferenceRse(const Quadrotor<double>& af) : af_(af), body_(RigidBodyParams<double>::fromAirframe(af)) {
    x_ = Eigen::VectorXd::Zero(13);
    x_(6) = 1.0;  // q = (w, x, y, z) at 6..9
    P_ = Eigen::MatrixXd::Identity(12, 12) * 0.01;
  }

  void predict(const RotorSpeeds<double, 4>& w, double dt) {
    Eigen::Quaterniond q(x_(6), x_(7), x_(8), x_(9));
    const Eigen::Vector3d v = x_.segment<3>(3), Om = x_.segment<3>(10);
    const Wrench<double> u = netWrenchNearHover(af_, w, earthToHeading(v, yawOf(q)));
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
    Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(12, 12) * (1e-4 * dt);
    P_ = F * P_ * F.transpose() + Q;
    P_ = 0.5 * (P_ + P_.transpose()).eval();
    x_.segment<3>(0) += dt * v;
    x_.segment<3>(3) += dt * acc;
    q = (q * quatExp(phi)).normalized();
    x_.segment<4>(6) << q.w(), q.x(), q.y(), q.z();
    x_.segment<3>(10) += dt * OmDot;
  }

  void updateGps(const Eigen::Vector3d& p, const Eigen::Vector3d& v) {
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(6, 12);
    H.block(0, 0, 6, 6).setIdentity();
    Eigen::VectorXd z(6), zh(6);
    z << p, v;
    zh = x_.segment(0, 6);
    const Eigen::MatrixXd R = Eigen::MatrixXd::Identity(6, 6) * 0.0025;
    const Eigen::MatrixXd S = H * P_ * H.transpose() + R;
    const Eigen::MatrixXd K = P_ * H.transpose() * S.llt().solve(Eigen::MatrixXd::Identity(6, 6));
    const Eigen::VectorXd dx = K * (z - zh);
    const Eigen::MatrixXd IKH = Eigen::MatrixXd::Identity(12, 12) - K * H;
    P_ = IKH * P_ * IKH.transpose() + K * R * K.transpose();
    P_ = 0.5 * (P_ + P_.transpose()).eval();
    x_.segment(0, 6) += dx.segment(0, 6);
    Eigen::Quaterniond q(x_(6), x_(7), x_(8), x_(9));
    q = (q * quatExp(Eigen::Vector3d(dx.segment<3>(6)))).normalized();
    x_.segment<4>(6) << q.w(), q.x(), q.y(), q.z();
    x_.segment<3>(10) += dx.segment<3>(9);
  }

  const Eigen::VectorXd& state() const { return x_; }

 private:
  Quadrotor<double> af_;
  RigidBodyParams<double> body_;
  Eigen::VectorXd x_;
  Eigen::MatrixXd P_;
};

}  // namespace mars::bench
