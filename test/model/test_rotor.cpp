// Pins the rotor model's signs and the near-hover/full consistency (paper eqs. 1-4).
#include <gtest/gtest.h>

#include <mars/model.hpp>

#include "../scalar_types.hpp"

namespace {
using namespace mars;

template <typename S> class Rotor : public ::testing::Test {};
TYPED_TEST_SUITE(Rotor, mars::test::Scalars);

template <typename S> RotorCoefficients<S> allCoefficients() {
  RotorCoefficients<S> c;
  c.a = S(8e-6);
  c.b = S(1.3e-7);
  c.lambda1 = S(8e-5);
  c.lambda2 = S(3e-5);
  c.lambda3 = S(2e-5);
  c.lambda4 = S(1e-5);
  c.mu1 = S(1e-6);
  c.mu2 = S(2e-6);
  c.mu3 = S(3e-6);
  c.mu4 = S(4e-6);
  c.mu5 = S(5e-6);
  return c;
}

TYPED_TEST(Rotor, X500HoverThrustEqualsWeight) {
  using S = TypeParam;
  const auto af = x500<S>();
  const RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(af.hoverSpeed());
  const Wrench<S> u = netWrenchNearHover(af, w, Vector3<S>::Zero());
  const S weight = af.mass * kGravity<S>;
  EXPECT_LT(std::abs(-u.force.z() - weight) / weight, mars::test::tol<S>(1e-9, 1e-6));
  EXPECT_LT(u.force.template head<2>().norm(), S(1e-6));
  EXPECT_LT(u.torque.norm(), mars::test::tol<S>(1e-12, 1e-6));
  EXPECT_NEAR(af.hoverSpeed(), S(757.35), S(0.05));  // sqrt(2*9.80665/(4*8.54858e-6))
}

TYPED_TEST(Rotor, YawTorqueSignPerSpinDirection) {
  using S = TypeParam;
  const auto c = x500<S>().rotor;
  RotorGeometry<S> g;
  g.epsilon = spinSign<S>(Spin::CounterClockwise);
  // CCW seen from above: the reaction yaws the body nose-right, +z in FRD.
  EXPECT_GT(rotorNearHover(c, g, S(700), Vector3<S>::Zero()).torque.z(), S(0));
  g.epsilon = spinSign<S>(Spin::Clockwise);
  EXPECT_LT(rotorNearHover(c, g, S(700), Vector3<S>::Zero()).torque.z(), S(0));
  EXPECT_NEAR(rotorNearHover(c, g, S(700), Vector3<S>::Zero()).torque.z(), -c.b * S(700 * 700), S(1e-6));
  // Thrust points up (-z) whatever the spin.
  EXPECT_LT(rotorNearHover(c, g, S(700), Vector3<S>::Zero()).force.z(), S(0));
}

TYPED_TEST(Rotor, QuadXDifferentialTorqueSigns) {
  using S = TypeParam;
  const auto af = x500<S>();
  const S h = af.hoverSpeed();
  const S d = S(20);
  auto torque = [&](S w1, S w2, S w3, S w4) {
    RotorSpeeds<S, 4> w;
    w << w1, w2, w3, w4;
    return netWrenchNearHover(af, w, Vector3<S>::Zero()).torque;
  };
  // PX4 quad-x: 1 front-right, 2 rear-left, 3 front-left, 4 rear-right.
  const Vector3<S> rollRight = torque(h - d, h + d, h + d, h - d);  // left rotors faster
  EXPECT_GT(rollRight.x(), S(0));
  EXPECT_NEAR(rollRight.y(), S(0), S(1e-5));
  const Vector3<S> pitchUp = torque(h + d, h - d, h + d, h - d);  // front rotors faster
  EXPECT_GT(pitchUp.y(), S(0));
  EXPECT_NEAR(pitchUp.x(), S(0), S(1e-5));
  const Vector3<S> yawRight = torque(h + d, h + d, h - d, h - d);  // CCW rotors faster
  EXPECT_GT(yawRight.z(), S(0));
  EXPECT_NEAR(yawRight.x(), S(0), S(1e-5));
  EXPECT_NEAR(yawRight.y(), S(0), S(1e-5));
}

TYPED_TEST(Rotor, RotorDragOpposesVelocity) {
  using S = TypeParam;
  const auto c = x500<S>().rotor;
  const RotorGeometry<S> g;
  const Wrench<S> w = rotorNearHover(c, g, S(700), Vector3<S>(3, 0, 0));
  EXPECT_NEAR(w.force.x(), -S(700) * c.lambda1 * S(3), S(1e-6));
  EXPECT_LT(w.torque.x(), S(0));  // rolling moment -omega*mu1*V_perp
  // Axial velocity has no in-plane component: no drag from pure climb.
  EXPECT_NEAR(rotorNearHover(c, g, S(700), Vector3<S>(0, 0, -2)).force.x(), S(0), S(1e-9));
}

TYPED_TEST(Rotor, FullModelEqualsNearHoverAtZeroRate) {
  using S = TypeParam;
  auto af = x500<S>();
  af.rotor = allCoefficients<S>();
  af.rotors[2].normal = Vector3<S>(0.05, -0.03, 1).normalized();  // a tilted rotor too
  RotorSpeeds<S, 4> w;
  w << 700, 720, 690, 710;
  const Vector3<S> v(2.0, -1.0, 0.5);
  const Wrench<S> full = netWrenchFull(af, w, v, Vector3<S>::Zero());
  const Wrench<S> hover = netWrenchNearHover(af, w, v);
  EXPECT_LT((full.force - hover.force).norm(), mars::test::tol<S>(1e-12, 1e-5));
  EXPECT_LT((full.torque - hover.torque).norm(), mars::test::tol<S>(1e-12, 1e-5));
  // ...and differs once the body rotates (the body-rate terms matter).
  const Wrench<S> spinning = netWrenchFull(af, w, v, Vector3<S>(1.0, -0.5, 0.3));
  EXPECT_GT((spinning.torque - hover.torque).norm(), S(1e-4));
}

TYPED_TEST(Rotor, FullModelBodyRateTermsMatchTheirDefinition) {
  using S = TypeParam;
  RotorCoefficients<S> c;
  c.lambda2 = S(1e-4);
  c.mu4 = S(2e-5);
  RotorGeometry<S> g;
  g.epsilon = S(1);
  const Vector3<S> Om(0.4, -0.2, 0.7);
  const Wrench<S> w = rotorFull(c, g, S(500), Vector3<S>::Zero(), Om);
  const Vector3<S> k = Vector3<S>::UnitZ();
  EXPECT_LT((w.force - S(500) * c.lambda2 * Om.cross(k)).norm(), S(1e-6));
  EXPECT_LT((w.torque + S(500) * c.mu4 * Vector3<S>(Om.x(), Om.y(), 0)).norm(), S(1e-6));
}

// mu5 (beyond the paper): the flapping moment -omega mu5 (V x k_b), the same for both spins.
TYPED_TEST(Rotor, Mu5IsASpinIndependentFlappingMoment) {
  using S = TypeParam;
  RotorCoefficients<S> c;
  c.mu5 = S(5e-6);
  RotorGeometry<S> g;
  const Vector3<S> v(2, -1, 0.5), expected = -S(600) * c.mu5 * v.cross(Vector3<S>::UnitZ());
  for (const Spin spin : {Spin::Clockwise, Spin::CounterClockwise}) {
    g.epsilon = spinSign<S>(spin);
    EXPECT_LT((rotorNearHover(c, g, S(600), v).torque - expected).norm(), S(1e-9));
    EXPECT_LT((rotorFull(c, g, S(600), v, Vector3<S>::Zero()).torque - expected).norm(), S(1e-9));
  }
  // air from ahead (+x) gives a nose-up (+y) moment for positive mu5, as the disc flapping back does
  EXPECT_GT(expected.y(), S(0));
}

// The rotors' angular momentum h = J_r sum eps_i omega_i k_b,i acts on the body as
// -(dh/dt + Omega x h): a CCW rotor (eps = -1) spinning up yaws the body nose-right, as its drag
// reaction does; the gyroscopic term is -Omega x h.
TYPED_TEST(Rotor, RotorMomentTorqueIsMinusTheRateOfTheRotorsAngularMomentum) {
  using S = TypeParam;
  auto af = x500<S>();
  af.rotor.rotorInertia = S(6e-5);
  RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(S(700)), wd = RotorSpeeds<S, 4>::Zero();
  wd(0) = S(1000);  // rotor 1: CCW
  const Vector3<S> tauUp = rotorMomentTorque(af.rotor, af.rotors, w, wd, Vector3<S>::Zero());
  EXPECT_NEAR(tauUp.z(), S(6e-5 * 1000), S(1e-9));
  EXPECT_LT(tauUp.template head<2>().norm(), S(1e-9));
  EXPECT_GT(tauUp.z() * rotorNearHover(af.rotor, af.rotors[0], S(700), Vector3<S>::Zero()).torque.z(), S(0));
  // balanced speeds carry no net momentum: no gyroscopic torque at any rate
  const Vector3<S> Om(1.0, -0.5, 0.3);
  EXPECT_LT(rotorMomentTorque(af.rotor, af.rotors, w, RotorSpeeds<S, 4>::Zero(), Om).norm(), S(1e-9));
  // an imbalance: h = J_r (-100) z, torque -Omega x h
  w(0) += S(100);
  const Vector3<S> h(0, 0, S(6e-5 * -100));
  EXPECT_LT((rotorMomentTorque(af.rotor, af.rotors, w, RotorSpeeds<S, 4>::Zero(), Om) + Om.cross(h)).norm(),
            mars::test::tol<S>(1e-12, 1e-7));
  // J_r = 0: nothing
  af.rotor.rotorInertia = S(0);
  EXPECT_EQ(rotorMomentTorque(af.rotor, af.rotors, w, wd, Om).norm(), S(0));
}

TYPED_TEST(Rotor, TorqueCompensation) {
  using S = TypeParam;
  const auto comp = TorqueCompensation<S>::diagonal(Vector3<S>(0.01, 0.02, 0), Vector3<S>(0.001, -0.002, 0.0005));
  const Vector3<S> tau(0.1, 0.2, 0.3), vH(1, -2, 0.5);
  const Vector3<S> expected(0.1 + 0.01 * 1 + 0.001, 0.2 + 0.02 * -2 - 0.002, 0.3 + 0.0005);
  EXPECT_LT((comp.apply(tau, vH) - expected).norm(), S(1e-6));
  // compensatedWrench projects the earth velocity by yaw only (psi = 90 deg: east is ahead).
  const auto af = x500<S>();
  const RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(af.hoverSpeed());
  const Wrench<S> u = compensatedWrench(af, comp, w, Vector3<S>(0, 1, 0), S(EIGEN_PI / 2));
  const Wrench<S> ref = netWrenchNearHover(af, w, Vector3<S>(1, 0, 0));
  EXPECT_LT((u.torque - comp.apply(ref.torque, Vector3<S>(1, 0, 0))).norm(), S(1e-5));
  EXPECT_LT((u.force - ref.force).norm(), S(1e-4));
}

// The precomputed map gives eqs. 2-3 and the speed Jacobian of netWrenchNearHover: a quad with
// all ten coefficients, a tilted rotor and off-plane hubs, and a hexarotor, over velocities.
template <typename S, int N> void expectMapMatchesDirect(const Airframe<S, N>& af, const RotorSpeeds<S, N>& w) {
  const NearHoverWrenchMap<S, N> map(af);
  const S tl = mars::test::tol<S>(1e-12, 2e-6);
  const Vector3<S> vs[] = {Vector3<S>(0, 0, 0), Vector3<S>(2.0, -1.0, 0.5), Vector3<S>(-7.0, 3.0, -2.5)};
  for (const Vector3<S>& v : vs) {
    Eigen::Matrix<S, 6, N> G, Gd;
    const Wrench<S> m = map(w, v, G);
    const Wrench<S> d = netWrenchNearHover(af, w, v, Gd);
    const Wrench<S> plain = netWrenchNearHover(af, w, v);
    // torques cancel between rotors: their rounding scales with arm (0.1-0.3 m) times force
    const S fs = d.force.norm(), ts = d.torque.norm() + S(0.3) * fs;
    EXPECT_LT((m.force - d.force).norm(), tl * fs);
    EXPECT_LT((m.torque - d.torque).norm(), tl * ts);
    EXPECT_LT((m.force - plain.force).norm(), tl * fs);
    EXPECT_LT((G - Gd).norm(), tl * Gd.norm());
    EXPECT_LT((G - nearHoverSpeedJacobian(af, w, v)).norm(), tl * Gd.norm());
  }
}

TYPED_TEST(Rotor, PrecomputedNearHoverMapMatchesDirectModel) {
  using S = TypeParam;
  auto af = x500<S>();
  af.rotor = allCoefficients<S>();
  af.rotors[2].normal = Vector3<S>(0.05, -0.03, 1).normalized();
  af.rotors[1].position.z() = S(-0.04);
  RotorSpeeds<S, 4> w;
  w << 700, 720, 690, 710;
  expectMapMatchesDirect(af, w);

  Hexarotor<S> hex;
  hex.rotor = allCoefficients<S>();
  hex.rotors = radialGeometry<S, 6>(S(0.3), {0, 60, 120, 180, 240, 300},
                                    {Spin::Clockwise, Spin::CounterClockwise, Spin::Clockwise, Spin::CounterClockwise,
                                     Spin::Clockwise, Spin::CounterClockwise});
  hex.rotors[4].normal = Vector3<S>(-0.1, 0.02, 1).normalized();
  RotorSpeeds<S, 6> w6;
  w6 << 500, 520, 480, 510, 530, 490;
  expectMapMatchesDirect(hex, w6);

  // a default-constructed map is the zero model until set()
  Eigen::Matrix<S, 6, 4> G;
  const Wrench<S> z = NearHoverWrenchMap<S, 4>()(w, Vector3<S>(1, 2, 3), G);
  EXPECT_EQ(z.force.norm() + z.torque.norm() + G.norm(), S(0));
}
}  // namespace
