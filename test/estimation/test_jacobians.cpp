// Analytic Jacobians of the process and measurement models against Eigen's forward-mode
// automatic differentiation, at random states: F = d/d(dx) [ f(x [+] dx) [-] f(x) ] at dx = 0.
#include <gtest/gtest.h>

#include <random>

#include <mars/mars.hpp>
#include "../support/random_states.hpp"
#include <unsupported/Eigen/AutoDiff>  // after Eigen/Core

namespace {
using namespace mars;

template <int N> using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, N, 1>>;

template <typename T, int N> Eigen::Matrix<AD<N>, N, 1> seeds() {
  Eigen::Matrix<AD<N>, N, 1> d;
  for (int i = 0; i < N; ++i) d(i) = AD<N>(0.0, N, i);
  return d;
}

template <typename Out, int M, int N> Eigen::Matrix<double, M, N> jacobianOf(const Out& y) {
  Eigen::Matrix<double, M, N> J;
  for (int i = 0; i < M; ++i) J.row(i) = y(i).derivatives().transpose();
  return J;
}

template <typename T> RigidBodyParams<T> castBody(const RigidBodyParams<double>& b) {
  RigidBodyParams<T> o;
  o.mass = T(b.mass);
  o.inertia = b.inertia.cast<T>();
  o.inertiaInv = b.inertiaInv.cast<T>();
  o.drag = b.drag.cast<T>();
  o.gravity = T(b.gravity);
  return o;
}

template <typename T> NavState<T> castNav(const NavState<double>& x) {
  NavState<T> y;
  y.p = x.p.cast<T>();
  y.v = x.v.cast<T>();
  y.q = x.q.cast<T>();
  y.Omega = x.Omega.cast<T>();
  return y;
}

template <typename T> ImuNavState<T> castImu(const ImuNavState<double>& x) {
  ImuNavState<T> y;
  y.p = x.p.cast<T>();
  y.v = x.v.cast<T>();
  y.q = x.q.cast<T>();
  y.bg = x.bg.cast<T>();
  y.ba = x.ba.cast<T>();
  return y;
}

struct Random : test::RandomDraw {
  Random() : RandomDraw(42) {}
};

TEST(Jacobians, RseProcessModelMatchesAutoDiff) {
  Random rnd;
  auto af = x500<double>();
  af.drag = {0.3, 0.25, 0.4, 0.05};  // exercise the drag Jacobian too
  RseProcessModel<double> model;
  model.body = RigidBodyParams<double>::fromAirframe(af);
  RseProcessModel<AD<12>> modelAD;
  modelAD.body = castBody<AD<12>>(model.body);
  for (int trial = 0; trial < 20; ++trial) {
    const NavState<double> x = rnd.navState();
    RseInput<double> in;
    in.u.force = Vector3<double>(0.5, -0.3, -19.6) + rnd.vec(1);
    in.u.torque = rnd.vec(0.2);
    const double dt = 0.004 + 0.01 * std::abs(rnd.u(rnd.g));
    Eigen::Matrix<double, 12, 12> F, Q;
    model.propagate(x, in, dt, &F, &Q);

    RseInput<AD<12>> inAD;
    inAD.u.force = in.u.force.cast<AD<12>>();
    inAD.u.torque = in.u.torque.cast<AD<12>>();
    inAD.covariance.setZero();
    const NavState<AD<12>> xAD = castNav<AD<12>>(x);
    const NavState<AD<12>> y0 = modelAD.propagate(xAD, inAD, AD<12>(dt), nullptr, nullptr);
    const NavState<AD<12>> y1 = modelAD.propagate(xAD.plus(seeds<double, 12>()), inAD, AD<12>(dt), nullptr, nullptr);
    const Eigen::Matrix<double, 12, 12> Fad = jacobianOf<decltype(y1.minus(y0)), 12, 12>(y1.minus(y0));
    EXPECT_LT((F - Fad).cwiseAbs().maxCoeff(), 1e-6) << "trial " << trial << "\n" << (F - Fad);
  }
}

template <typename T> DisturbedNavState<T> castDisturbed(const DisturbedNavState<double>& x) {
  DisturbedNavState<T> y;
  y.p = x.p.cast<T>();
  y.v = x.v.cast<T>();
  y.q = x.q.cast<T>();
  y.Omega = x.Omega.cast<T>();
  y.wind = x.wind.cast<T>();
  y.force = x.force.cast<T>();
  y.torque = x.torque.cast<T>();
  return y;
}

// The disturbance-aware model, with every input term non-zero: the wrench's air-velocity and
// body-rate sensitivities, body drag, wind, force and torque disturbances.
TEST(Jacobians, RseDisturbanceModelMatchesAutoDiff) {
  Random rnd;
  auto af = x500<double>();
  af.drag = {0.3, 0.25, 0.4, 0.05};
  RseDisturbanceModel<double> model;
  model.body = RigidBodyParams<double>::fromAirframe(af);
  model.disturbance = RseDisturbanceNoise<double>{}.withDefaults(af.mass, 0.25);
  RseDisturbanceModel<AD<21>> modelAD;
  modelAD.body = castBody<AD<21>>(model.body);
  modelAD.disturbance.windTimeS = AD<21>(model.disturbance.windTimeS);
  modelAD.disturbance.forceTimeS = AD<21>(model.disturbance.forceTimeS);
  modelAD.disturbance.torqueTimeS = AD<21>(model.disturbance.torqueTimeS);
  for (int trial = 0; trial < 20; ++trial) {
    const DisturbedNavState<double> x = rnd.disturbedState();
    const RseInput<double> in = rnd.rseInput();
    const double dt = 0.004 + 0.01 * std::abs(rnd.u(rnd.g));
    Eigen::Matrix<double, 21, 21> F, Q;
    model.propagate(x, in, dt, &F, &Q);

    RseInput<AD<21>> inAD;
    inAD.u.force = in.u.force.cast<AD<21>>();
    inAD.u.torque = in.u.torque.cast<AD<21>>();
    inAD.covariance.setZero();
    inAD.velocityJacobian = in.velocityJacobian.cast<AD<21>>();
    inAD.rateJacobian = in.rateJacobian.cast<AD<21>>();
    inAD.airVelocity = in.airVelocity.cast<AD<21>>();
    inAD.rate = in.rate.cast<AD<21>>();
    const DisturbedNavState<AD<21>> xAD = castDisturbed<AD<21>>(x);
    const DisturbedNavState<AD<21>> y0 = modelAD.propagate(xAD, inAD, AD<21>(dt), nullptr, nullptr);
    const DisturbedNavState<AD<21>> y1 =
        modelAD.propagate(xAD.plus(seeds<double, 21>()), inAD, AD<21>(dt), nullptr, nullptr);
    const Eigen::Matrix<double, 21, 21> Fad = jacobianOf<decltype(y1.minus(y0)), 21, 21>(y1.minus(y0));
    EXPECT_LT((F - Fad).cwiseAbs().maxCoeff(), 1e-6) << "trial " << trial << "\n" << (F - Fad);
  }
}

TEST(Jacobians, ImuProcessModelMatchesAutoDiff) {
  Random rnd;
  ImuProcessModel<double> model;
  ImuProcessModel<AD<15>> modelAD;
  for (int trial = 0; trial < 20; ++trial) {
    ImuNavState<double> x;
    x.p = rnd.vec(10);
    x.v = rnd.vec(5);
    x.q = rnd.quat();
    x.bg = rnd.vec(0.05);
    x.ba = rnd.vec(0.3);
    ImuSample<double> u;
    u.gyro = rnd.vec(3);
    u.accel = Vector3<double>(0, 0, -9.8) + rnd.vec(3);
    const double dt = 0.004;
    Eigen::Matrix<double, 15, 15> F, Q;
    model.propagate(x, u, dt, &F, &Q);
    ImuSample<AD<15>> uAD;
    uAD.gyro = u.gyro.cast<AD<15>>();
    uAD.accel = u.accel.cast<AD<15>>();
    const ImuNavState<AD<15>> xAD = castImu<AD<15>>(x);
    const auto y0 = modelAD.propagate(xAD, uAD, AD<15>(dt), nullptr, nullptr);
    const auto y1 = modelAD.propagate(xAD.plus(seeds<double, 15>()), uAD, AD<15>(dt), nullptr, nullptr);
    const Eigen::Matrix<double, 15, 15> Fad = jacobianOf<decltype(y1.minus(y0)), 15, 15>(y1.minus(y0));
    EXPECT_LT((F - Fad).cwiseAbs().maxCoeff(), 1e-6) << "trial " << trial;
  }
}

TEST(Jacobians, MeasurementModelsMatchAutoDiff) {
  Random rnd;
  for (int trial = 0; trial < 50; ++trial) {
    const NavState<double> x = rnd.navState();
    const NavState<AD<12>> xAD = castNav<AD<12>>(x).plus(seeds<double, 12>());

    Eigen::Matrix<double, 1, 12> Hh;
    HeadingMeasurement<NavState<double>>{}.predict(x, &Hh);
    const auto zh = HeadingMeasurement<NavState<AD<12>>>{}.predict(xAD, nullptr);
    EXPECT_LT((Hh - jacobianOf<decltype(zh), 1, 12>(zh)).cwiseAbs().maxCoeff(), 1e-6) << "trial " << trial;

    Eigen::Matrix<double, 3, 12> Hp, Hv;
    EXPECT_EQ(PositionMeasurement<NavState<double>>{}.predict(x, &Hp), x.p);
    EXPECT_EQ(VelocityMeasurement<NavState<double>>{}.predict(x, &Hv), x.v);
    const auto zp = PositionMeasurement<NavState<AD<12>>>{}.predict(xAD, nullptr);
    const auto zv = VelocityMeasurement<NavState<AD<12>>>{}.predict(xAD, nullptr);
    EXPECT_LT((Hp - jacobianOf<decltype(zp), 3, 12>(zp)).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((Hv - jacobianOf<decltype(zv), 3, 12>(zv)).cwiseAbs().maxCoeff(), 1e-9);

    // a field direction at a random dip and declination
    MagneticFieldMeasurement<NavState<double>> mag;
    mag.earthField = earthMagneticField(rnd.vec(1.5).x(), rnd.vec(3).y());
    MagneticFieldMeasurement<NavState<AD<12>>> magAD;
    magAD.earthField = mag.earthField.cast<AD<12>>();
    Eigen::Matrix<double, 3, 12> Hm;
    mag.predict(x, &Hm);
    const auto zm = magAD.predict(xAD, nullptr);
    EXPECT_LT((Hm - jacobianOf<decltype(zm), 3, 12>(zm)).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
    EXPECT_NEAR(mag.predict(x, nullptr).norm(), 1.0, 1e-12);

    Eigen::Matrix<double, 6, 12> Hg;
    PositionVelocityMeasurement<NavState<double>>{}.predict(x, &Hg);
    const auto zg = PositionVelocityMeasurement<NavState<AD<12>>>{}.predict(xAD, nullptr);
    EXPECT_LT((Hg - jacobianOf<decltype(zg), 6, 12>(zg)).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(Jacobians, WrenchSpeedJacobianMatchesAutoDiff) {
  auto af = x500<double>();
  af.rotor.lambda3 = 2e-5;
  af.rotor.mu3 = 3e-6;
  RotorSpeeds<double, 4> w;
  w << 700, 760, 720, 790;
  const Vector3<double> v(2, -1, 0.3);
  const Eigen::Matrix<double, 6, 4> G = nearHoverSpeedJacobian(af, w, v);
  const Airframe<AD<4>, 4> afAD = af.cast<AD<4>>();
  RotorSpeeds<AD<4>, 4> wAD;
  for (int i = 0; i < 4; ++i) wAD(i) = AD<4>(w(i), 4, i);
  const Wrench<AD<4>> u = netWrenchNearHover(afAD, wAD, v.cast<AD<4>>());
  Eigen::Matrix<AD<4>, 6, 1> y;
  y << u.force, u.torque;
  EXPECT_LT((G - jacobianOf<decltype(y), 6, 4>(y)).cwiseAbs().maxCoeff(), 1e-9);
  // the one-pass wrench-and-Jacobian gives both, for every rotor direction and spin
  af.rotors[1].normal = Vector3<double>(0.1, -0.2, -1).normalized();
  Eigen::Matrix<double, 6, 4> G1;
  const Wrench<double> u1 = netWrenchNearHover(af, w, v, G1);
  const Wrench<double> u0 = netWrenchNearHover(af, w, v);
  EXPECT_LT((u1.force - u0.force).norm(), 1e-12 * u0.force.norm());
  EXPECT_LT((u1.torque - u0.torque).norm(), 1e-12 * u0.force.norm());
  EXPECT_LT((G1 - nearHoverSpeedJacobian(af, w, v)).cwiseAbs().maxCoeff(), 1e-12 * G.cwiseAbs().maxCoeff());
}
}  // namespace
