#include <gtest/gtest.h>

#include <mars/model.hpp>

#include "../scalar_types.hpp"

namespace {
using namespace mars;

template <typename S> class Dynamics : public ::testing::Test {};
TYPED_TEST_SUITE(Dynamics, mars::test::Scalars);

TYPED_TEST(Dynamics, HoverIsAnEquilibrium) {
  using S = TypeParam;
  const auto af = x500<S>();
  const auto par = RigidBodyParams<S>::fromAirframe(af);
  RigidBodyState<S> x;
  x.q = quatFromEuler(S(0), S(0), S(1.0));  // any heading
  const RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(af.hoverSpeed());
  const auto d = derivative(par, x, netWrenchNearHover(af, w, Vector3<S>::Zero()));
  EXPECT_LT(d.vDot.norm(), mars::test::tol<S>(1e-12, 1e-5));
  EXPECT_LT(d.OmegaDot.norm(), mars::test::tol<S>(1e-12, 1e-5));
}

TYPED_TEST(Dynamics, FreeFallAndDrag) {
  using S = TypeParam;
  RigidBodyParams<S> par;
  par.mass = S(2);
  par.drag = {S(0.4), S(0.4), S(0.2), S(0)};
  RigidBodyState<S> x;
  x.v = Vector3<S>(1, 0, 0);
  const auto d = derivative(par, x, Wrench<S>{});
  EXPECT_NEAR(d.vDot.z(), kGravity<S>, S(1e-5));  // NED: gravity is +z
  EXPECT_NEAR(d.vDot.x(), S(-0.2), S(1e-6));      // -k_dx v_x / m
  // Drag acts on the air-relative velocity: flying with the wind has none.
  const auto dw = derivative(par, x, Wrench<S>{}, Vector3<S>(1, 0, 0));
  EXPECT_NEAR(dw.vDot.x(), S(0), S(1e-6));
}

TYPED_TEST(Dynamics, ThrustRotatesWithAttitude) {
  using S = TypeParam;
  RigidBodyParams<S> par;
  RigidBodyState<S> x;
  x.q = quatFromEuler(S(0), S(-0.2), S(0));  // nose down
  Wrench<S> u;
  u.force = Vector3<S>(0, 0, -10);  // thrust up in the body
  const auto d = derivative(par, x, u);
  EXPECT_GT(d.vDot.x(), S(0));  // accelerates forward (north)
}

TYPED_TEST(Dynamics, RK4MatchesConstantAcceleration) {
  using S = TypeParam;
  RigidBodyParams<S> par;
  RigidBodyState<S> x;
  for (int i = 0; i < 1000; ++i) x = rk4Step(par, x, S(1e-3), Wrench<S>{});
  EXPECT_NEAR(x.p.z(), S(0.5) * kGravity<S>, mars::test::tol<S>(1e-9, 1e-4));
  EXPECT_NEAR(x.v.z(), kGravity<S>, mars::test::tol<S>(1e-9, 1e-4));
}

// Torque-free tumbling: rotational energy and earth-frame angular momentum are invariants.
TEST(DynamicsDouble, TorqueFreeTumblingConservesEnergyAndMomentum) {
  RigidBodyParams<double> par;
  par.inertia = Vector3<double>(0.02167, 0.03, 0.04).asDiagonal();
  par.inertiaInv = par.inertia.inverse();
  par.gravity = 0;
  RigidBodyState<double> x;
  x.q = quatFromEuler(0.3, -0.2, 0.7);
  x.Omega = Vector3<double>(2.0, 0.3, -1.0);  // near the unstable intermediate axis: a hard case
  auto energy = [&](const RigidBodyState<double>& s) { return 0.5 * s.Omega.dot(par.inertia * s.Omega); };
  auto momentum = [&](const RigidBodyState<double>& s) -> Vector3<double> { return s.q * (par.inertia * s.Omega); };
  const double E0 = energy(x);
  const Vector3<double> L0 = momentum(x);
  double maxQErr = 0;
  for (int i = 0; i < 10000; ++i) {
    x = rk4Step(par, x, 1e-3, Wrench<double>{});
    maxQErr = std::max(maxQErr, std::abs(x.q.norm() - 1.0));
  }
  EXPECT_LT(std::abs(energy(x) - E0) / E0, 1e-6);
  EXPECT_LT((momentum(x) - L0).norm() / L0.norm(), 1e-6);
  EXPECT_LT(maxQErr, 1e-12);
  EXPECT_GT((x.Omega - Vector3<double>(2.0, 0.3, -1.0)).norm(), 0.1);  // it really tumbled
}

TYPED_TEST(Dynamics, StateDependentWrenchIsEvaluatedPerStage) {
  using S = TypeParam;
  // A linear damper tau = -c Omega integrates to Omega(t) = Omega0 exp(-c t / I).
  RigidBodyParams<S> par;
  par.gravity = S(0);
  RigidBodyState<S> x;
  x.Omega = Vector3<S>(1, 0, 0);
  const S c = S(2);
  auto damper = [c](const RigidBodyState<S>& s) {
    Wrench<S> u;
    u.torque = -c * s.Omega;
    return u;
  };
  for (int i = 0; i < 100; ++i) x = rk4Step(par, x, S(0.01), damper);
  EXPECT_NEAR(x.Omega.x(), std::exp(S(-2)), mars::test::tol<S>(1e-8, 1e-5));
}

TYPED_TEST(Dynamics, FullRotorModelHoverWithRotationIsSteady) {
  using S = TypeParam;
  const auto af = x500<S>();
  const auto par = RigidBodyParams<S>::fromAirframe(af);
  const RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(af.hoverSpeed());
  RigidBodyState<S> x;
  auto fullModel = [&](const RigidBodyState<S>& s) { return netWrenchFull(af, w, s.q.conjugate() * s.v, s.Omega); };
  for (int i = 0; i < 1000; ++i) x = rk4Step(par, x, S(1e-3), fullModel);
  EXPECT_LT(x.p.norm(), S(1e-3));
  EXPECT_NEAR(x.q.norm(), S(1), S(1e-6));
}
}  // namespace
