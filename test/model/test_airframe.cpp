#include <gtest/gtest.h>

#include <mars/model.hpp>

#include "../scalar_types.hpp"

namespace {
using namespace mars;

template <typename S> class AirframeT : public ::testing::Test {};
TYPED_TEST_SUITE(AirframeT, mars::test::Scalars);

template <typename S, int N> void expectHoverBalances(const Airframe<S, N>& af) {
  const RotorSpeeds<S, N> w = RotorSpeeds<S, N>::Constant(af.hoverSpeed());
  const Wrench<S> u = netWrenchNearHover(af, w, Vector3<S>::Zero());
  const S weight = af.mass * kGravity<S>;
  EXPECT_LT(std::abs(-u.force.z() - weight) / weight, mars::test::tol<S>(1e-12, 1e-6));
  EXPECT_LT(u.torque.norm(), mars::test::tol<S>(1e-12, 1e-6)) << u.torque.transpose();
  S spin = 0;
  for (const auto& r : af.rotors) {
    spin += r.epsilon;
    EXPECT_NEAR(r.normal.norm(), S(1), S(1e-6));
  }
  EXPECT_EQ(spin, S(0));  // as many CW as CCW rotors
}

TYPED_TEST(AirframeT, PresetsHoverBalanced) {
  using S = TypeParam;
  expectHoverBalances(x500<S>());
  expectHoverBalances(iris<S>());
  expectHoverBalances(hexaX<S>());
  expectHoverBalances(octoX<S>());
}

TYPED_TEST(AirframeT, X500AndIrisMatchGazebo) {
  using S = TypeParam;
  const auto x = x500<S>();
  EXPECT_EQ(x.mass, S(2.0));
  EXPECT_EQ(x.inertia(0, 0), S(0.02167));
  EXPECT_EQ(x.inertia(2, 2), S(0.04));
  EXPECT_EQ(x.rotor.a, S(8.54858e-6));
  EXPECT_NEAR(x.rotor.b, S(8.54858e-6 * 0.016), S(1e-6 * 8.54858e-6 * 0.016));
  EXPECT_EQ(x.rotor.lambda1, S(8.06428e-5));
  EXPECT_EQ(x.rotor.mu1, S(1e-6));
  EXPECT_EQ(x.motor.maxSpeed, S(1000));
  EXPECT_EQ(x.motor.timeConstantUp, S(0.0125));
  EXPECT_EQ(x.motor.timeConstantDown, S(0.025));
  // PX4 quad-x: motor 1 front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW.
  EXPECT_EQ(x.rotors[0].position, Vector3<S>(0.174, 0.174, 0));
  EXPECT_EQ(x.rotors[1].position, Vector3<S>(-0.174, -0.174, 0));
  EXPECT_EQ(x.rotors[2].position, Vector3<S>(0.174, -0.174, 0));
  EXPECT_EQ(x.rotors[3].position, Vector3<S>(-0.174, 0.174, 0));
  EXPECT_EQ(x.rotors[0].epsilon, spinSign<S>(Spin::CounterClockwise));
  EXPECT_EQ(x.rotors[2].epsilon, spinSign<S>(Spin::Clockwise));

  const auto i = iris<S>();
  EXPECT_EQ(i.mass, S(1.5));
  EXPECT_EQ(i.inertia(2, 2), S(0.055225));
  EXPECT_EQ(i.rotor.a, S(5.84e-6));
  EXPECT_NEAR(i.rotor.b, S(5.84e-6 * 0.06), S(1e-6 * 5.84e-6 * 0.06));
  EXPECT_EQ(i.rotor.lambda1, S(1.75e-4));
  EXPECT_EQ(i.motor.maxSpeed, S(1100));
  EXPECT_EQ(i.rotors[0].position, Vector3<S>(0.13, 0.22, 0));
  EXPECT_EQ(i.rotors[1].position, Vector3<S>(-0.13, -0.20, 0));
}

TYPED_TEST(AirframeT, HexaYawsWithItsCcwRotors) {
  using S = TypeParam;
  const auto af = hexaX<S>();
  RotorSpeeds<S, 6> w = RotorSpeeds<S, 6>::Constant(af.hoverSpeed());
  for (int i = 0; i < 6; ++i)
    if (af.rotors[i].epsilon < 0) w(i) += S(10);
  const Vector3<S> tau = netWrenchNearHover(af, w, Vector3<S>::Zero()).torque;
  EXPECT_GT(tau.z(), S(0));
  EXPECT_LT(tau.template head<2>().norm(), S(1e-4));
}

TEST(Airframe, CastKeepsValues) {
  const auto d = x500<double>();
  const auto f = d.cast<float>();
  EXPECT_FLOAT_EQ(f.rotor.a, float(d.rotor.a));
  EXPECT_FLOAT_EQ(f.rotors[3].position.y(), 0.174f);
}

TEST(BodyDrag, ForceAndJacobian) {
  BodyDrag<double> drag{0.1, 0.2, 0.3, 0.05};
  const Vector3<double> v(1.0, -2.0, 0.5);
  const Vector3<double> f = drag.force(v);
  EXPECT_DOUBLE_EQ(f.x(), -0.1);
  EXPECT_DOUBLE_EQ(f.y(), 0.4);
  EXPECT_DOUBLE_EQ(f.z(), -0.15 + 0.05 * 5.0);
  const Matrix3<double> J = drag.jacobian(v);
  for (int j = 0; j < 3; ++j) {
    Vector3<double> dv = Vector3<double>::Zero();
    dv(j) = 1e-6;
    EXPECT_LT(((drag.force(v + dv) - drag.force(v - dv)) / 2e-6 - J.col(j)).norm(), 1e-8);
  }
}
}  // namespace
