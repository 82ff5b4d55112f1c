#pragma once
// Reproducible random states and inputs for the Jacobian tests (test_jacobians.cpp, the
// mars/testing checkers): positions within 10 m, speeds within 5 m/s, any attitude, rates
// within 3 rad/s, wind within 4 m/s, and a wrench input near the x500's hover.
#include <random>

#include <mars/mars.hpp>

namespace mars::test {
struct RandomDraw {
  explicit RandomDraw(unsigned seed) : g(seed) {}
  std::mt19937 g;
  std::uniform_real_distribution<double> u{-1.0, 1.0};
  Vector3<double> vec(double s) { return s * Vector3<double>(u(g), u(g), u(g)); }
  Quaternion<double> quat() { return quatExp(vec(2.0)); }
  /// p, v, q, Omega drawn in that order.
  NavState<double> navState() {
    NavState<double> x;
    x.p = vec(10);
    x.v = vec(5);
    x.q = quat();
    x.Omega = vec(3);
    return x;
  }
  /// navState() and then the wind, force and torque disturbances.
  DisturbedNavState<double> disturbedState() {
    const NavState<double> n = navState();
    DisturbedNavState<double> x;
    x.p = n.p;
    x.v = n.v;
    x.q = n.q;
    x.Omega = n.Omega;
    x.wind = vec(4);
    x.force = vec(1);
    x.torque = vec(0.05);
    return x;
  }
  /// A wrench near hover with its velocity and rate Jacobians, air velocity and rate.
  RseInput<double> rseInput() {
    RseInput<double> in;
    in.u.force = Vector3<double>(0.5, -0.3, -19.6) + vec(1);
    in.u.torque = vec(0.2);
    for (int c = 0; c < 3; ++c) {
      in.velocityJacobian.col(c) << vec(0.3), vec(0.02);
      in.rateJacobian.col(c) << vec(0.1), vec(0.01);
    }
    in.airVelocity = vec(3);
    in.rate = vec(1);
    return in;
  }
};
}  // namespace mars::test
