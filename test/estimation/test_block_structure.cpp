// The declared 3x3 block structure of the process Jacobians matches what they compute, and the
// block-sparse covariance propagation equals the dense F P F^T (float and double), both the
// column form for declared structures and the 3x3 block kernels for blocks classified at run time.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>

#include <mars/estimation/resilient.hpp>
#include <mars/estimation/standard.hpp>
#include <mars/testing.hpp>

#include "../scalar_types.hpp"

namespace {
using namespace mars;

/// A random symmetric positive definite N x N matrix.
template <typename S, int N> Eigen::Matrix<S, N, N> randomSpd(unsigned seed) {
  std::srand(seed);
  const Eigen::Matrix<S, N, N> A = Eigen::Matrix<S, N, N>::Random();
  Eigen::Matrix<S, N, N> P = A.lazyProduct(A.transpose());
  P += Eigen::Matrix<S, N, N>::Identity();
  return P;
}

/// The RSE model without its block declarations: the filter classifies F's blocks at run time.
template <typename S> struct UndeclaredRseModel {
  using State = NavState<S>;
  using Input = RseInput<S>;
  RseProcessModel<S> inner;
  bool inputFinite(const Input& u) const { return inner.inputFinite(u); }
  State propagate(const State& x, const Input& u, S dt, Eigen::Matrix<S, 12, 12>* F,
                  Eigen::Matrix<S, 12, 12>* Q) const {
    return inner.propagate(x, u, dt, F, Q);
  }
};

template <typename T> class BlockStructure : public ::testing::Test {};
TYPED_TEST_SUITE(BlockStructure, test::Scalars);

TYPED_TEST(BlockStructure, RseJacobianHasTheDeclaredBlocksAndPropagationMatchesDense) {
  using S = TypeParam;
  RseProcessModel<S> m;
  m.body.mass = S(2);
  m.body.inertia = Vector3<S>(S(0.02), S(0.02), S(0.04)).asDiagonal();
  m.body.inertiaInv = m.body.inertia.inverse();
  m.body.drag.kdx = m.body.drag.kdy = S(0.1);
  m.body.drag.kh = S(0.01);
  NavState<S> x;
  x.v = Vector3<S>(S(1), S(-2), S(0.5));
  x.q = Quaternion<S>(Eigen::AngleAxis<S>(S(0.3), Vector3<S>(S(1), S(2), S(3)).normalized()));
  x.Omega = Vector3<S>(S(0.4), S(-0.2), S(0.9));
  RseInput<S> u;
  u.u.force = Vector3<S>(S(0.2), S(-0.1), S(-19.6));
  u.u.torque = Vector3<S>(S(0.01), S(0.02), S(-0.003));
  Eigen::Matrix<S, 12, 12> F, Q;
  m.propagate(x, u, S(0.004), &F, &Q);
  EXPECT_TRUE(mars::testing::checkJacobianBlocks(m, x, u, S(0.004)).ok);

  Ekf<NavState<S>> ekf;
  const Eigen::Matrix<S, 12, 12> P0 = randomSpd<S, 12>(3);
  ASSERT_EQ(ekf.reset(x, P0), Status::Ok);
  ASSERT_EQ(ekf.predict(m, u, S(0.004)), Status::Ok);
  Eigen::Matrix<S, 12, 12> dense = F.lazyProduct(P0).eval().lazyProduct(F.transpose());
  dense += Q;
  EXPECT_LT((ekf.covariance() - dense).cwiseAbs().maxCoeff(), test::tol<S>(1e-12, 1e-4) * dense.cwiseAbs().maxCoeff());
  EXPECT_TRUE(ekf.covariance() == ekf.covariance().transpose());

  // the same model with no declared structure: blocks classified at run time, same covariance
  UndeclaredRseModel<S> undeclared;
  undeclared.inner = m;
  Ekf<NavState<S>> generic;
  ASSERT_EQ(generic.reset(x, P0), Status::Ok);
  ASSERT_EQ(generic.predict(undeclared, u, S(0.004)), Status::Ok);
  EXPECT_LT((generic.covariance() - dense).cwiseAbs().maxCoeff(),
            test::tol<S>(1e-12, 1e-4) * dense.cwiseAbs().maxCoeff());
  EXPECT_TRUE(generic.covariance() == generic.covariance().transpose());
  EXPECT_LT((generic.state().minus(ekf.state())).cwiseAbs().maxCoeff(), test::tol<S>(1e-14, 1e-6));
}

TYPED_TEST(BlockStructure, ImuJacobianHasTheDeclaredBlocksAndPropagationMatchesDense) {
  using S = TypeParam;
  ImuProcessModel<S> m;
  ImuNavState<S> x;
  x.v = Vector3<S>(S(1), S(-2), S(0.5));
  x.q = Quaternion<S>(Eigen::AngleAxis<S>(S(-0.7), Vector3<S>(S(3), S(-1), S(2)).normalized()));
  x.bg = Vector3<S>(S(0.01), S(-0.02), S(0.003));
  x.ba = Vector3<S>(S(0.1), S(0.05), S(-0.2));
  ImuSample<S> u;
  u.gyro = Vector3<S>(S(0.5), S(-0.3), S(1.2));
  u.accel = Vector3<S>(S(0.3), S(-0.4), S(-9.7));
  Eigen::Matrix<S, 15, 15> F, Q;
  m.propagate(x, u, S(0.004), &F, &Q);
  EXPECT_TRUE(mars::testing::checkJacobianBlocks(m, x, u, S(0.004)).ok);

  Ekf<ImuNavState<S>> ekf;
  const Eigen::Matrix<S, 15, 15> P0 = randomSpd<S, 15>(5);
  ASSERT_EQ(ekf.reset(x, P0), Status::Ok);
  ASSERT_EQ(ekf.predict(m, u, S(0.004)), Status::Ok);
  Eigen::Matrix<S, 15, 15> dense = F.lazyProduct(P0).eval().lazyProduct(F.transpose());
  dense += Q;
  EXPECT_LT((ekf.covariance() - dense).cwiseAbs().maxCoeff(), test::tol<S>(1e-12, 1e-4) * dense.cwiseAbs().maxCoeff());
  EXPECT_TRUE(ekf.covariance() == ekf.covariance().transpose());
}

TYPED_TEST(BlockStructure, PositionVelocityUpdateEqualsDenseJosephForm) {
  using S = TypeParam;
  using M12 = Eigen::Matrix<S, 12, 12>;
  NavState<S> x;
  x.p = Vector3<S>(S(1), S(2), S(-3));
  x.v = Vector3<S>(S(0.5), S(-0.2), S(0.1));
  x.q = Quaternion<S>(Eigen::AngleAxis<S>(S(0.4), Vector3<S>(S(1), S(-1), S(2)).normalized()));
  const M12 P0 = randomSpd<S, 12>(7);
  Ekf<NavState<S>> ekf;
  ASSERT_EQ(ekf.reset(x, P0), Status::Ok);
  Eigen::Matrix<S, 6, 1> z, sig;
  z << S(1.3), S(1.8), S(-2.9), S(0.4), S(-0.1), S(0.2);
  sig << S(0.5), S(0.5), S(0.8), S(0.2), S(0.2), S(0.3);
  const Eigen::Matrix<S, 6, 6> R = sig.cwiseAbs2().asDiagonal();
  ASSERT_EQ(ekf.update(PositionVelocityMeasurement<NavState<S>>{}, z, R), Status::Ok);
  // dense textbook gain and Joseph form
  Eigen::Matrix<S, 6, 12> H = Eigen::Matrix<S, 6, 12>::Zero();
  H.template block<3, 3>(0, 0).setIdentity();
  H.template block<3, 3>(3, 3).setIdentity();
  const Eigen::Matrix<S, 6, 6> Sm = H * P0 * H.transpose() + R;
  const Eigen::Matrix<S, 12, 6> K = P0 * H.transpose() * Sm.inverse();
  Eigen::Matrix<S, 6, 1> nu;
  nu << z.template head<3>() - x.p, z.template tail<3>() - x.v;
  const M12 IKH = M12::Identity() - K * H;
  const M12 P = IKH * P0 * IKH.transpose() + K * R * K.transpose();
  const Eigen::Matrix<S, 12, 1> dx = K * nu;
  EXPECT_LT((ekf.covariance() - P).cwiseAbs().maxCoeff(), test::tol<S>(1e-12, 2e-4) * P0.cwiseAbs().maxCoeff());
  EXPECT_LT((ekf.state().minus(x) - dx).cwiseAbs().maxCoeff(),
            test::tol<S>(1e-10, 1e-4) * (S(1) + dx.cwiseAbs().maxCoeff()));
  EXPECT_TRUE(ekf.covariance() == ekf.covariance().transpose());
}

// The size-optimised build's propagation kernel (MARS_COMPACT) on every block kind and a zero row
// block of F: it equals the dense F P F^T + Q, is exactly symmetric,
// and reads neither the blocks declared zero or identity nor the undeclared noise blocks (NaN).
TYPED_TEST(BlockStructure, CompactKernelMatchesDenseOnEveryBlockKind) {
  using S = TypeParam;
  using M12 = Eigen::Matrix<S, 12, 12>;
  constexpr BlockPattern<4> kinds = blockPattern("IS00", "0000", "G0GI", "0S0G");
  constexpr BlockPattern<4> noise = blockPattern("G000", "0G0G", "0000", "0G0G");
  static_assert(kinds.valid && noise.valid && noise.symmetric() && !kinds.symmetric());
  static_assert(!blockPattern("I0", "0").valid && !blockPattern("IX", "00").valid && !blockPattern("I00", "00").valid);
  const S nan = std::numeric_limits<S>::quiet_NaN();
  std::srand(11);
  M12 F = M12::Constant(nan), Fd = M12::Zero(), Q = M12::Constant(nan), Qd = M12::Zero();
  for (int I = 0; I < 4; ++I)
    for (int J = 0; J < 4; ++J) {
      const Matrix3<S> G = Matrix3<S>::Random();
      const S s = S(0.5) + S(I + J) * S(0.1);
      if (kinds(I, J) == BlockKind::General)
        F.template block<3, 3>(3 * I, 3 * J) = Fd.template block<3, 3>(3 * I, 3 * J) = G;
      if (kinds(I, J) == BlockKind::Scaled)
        F.template block<3, 3>(3 * I, 3 * J) = Fd.template block<3, 3>(3 * I, 3 * J) = s * Matrix3<S>::Identity();
      if (kinds(I, J) == BlockKind::Identity) Fd.template block<3, 3>(3 * I, 3 * J).setIdentity();
    }
  const Matrix3<S> A = Matrix3<S>::Random(), B = Matrix3<S>::Random();
  const Matrix3<S> blocks[3] = {A * A.transpose() + Matrix3<S>::Identity(), B * B.transpose(), A * B};
  Qd.template block<3, 3>(0, 0) = blocks[0];
  Qd.template block<3, 3>(3, 3) = blocks[1];
  Qd.template block<3, 3>(9, 9) = blocks[0];
  Qd.template block<3, 3>(3, 9) = blocks[2];
  Qd.template block<3, 3>(9, 3) = blocks[2].transpose();
  for (int I = 0; I < 4; ++I)
    for (int K = 0; K < 4; ++K)
      if (!noise.zero(I, K)) Q.template block<3, 3>(3 * I, 3 * K) = Qd.template block<3, 3>(3 * I, 3 * K);
  const M12 P = randomSpd<S, 12>(13);
  M12 V, O;
  const S sum =
      detail::compactSandwich(12, kinds.data(), noise.data(), F.data(), P.data(), Q.data(), V.data(), O.data());
  const M12 dense = Fd * P * Fd.transpose() + Qd;
  EXPECT_TRUE(std::isfinite(sum));
  EXPECT_LT((O - dense).cwiseAbs().maxCoeff(), test::tol<S>(1e-12, 1e-4) * dense.cwiseAbs().maxCoeff());
  EXPECT_TRUE(O == O.transpose());
  // the zero row block leaves Q alone
  EXPECT_LT((O.template block<3, 3>(3, 3) - blocks[1]).cwiseAbs().maxCoeff(),
            test::tol<S>(1e-15, 1e-6) * blocks[1].cwiseAbs().maxCoeff());
  // a non-finite entry in a block that is read shows in the returned sum
  F(7, 1) = nan;
  EXPECT_FALSE(std::isfinite(
      detail::compactSandwich(12, kinds.data(), noise.data(), F.data(), P.data(), Q.data(), V.data(), O.data())));
}

TYPED_TEST(BlockStructure, DisturbanceJacobianHasTheDeclaredBlocksAndPropagationMatchesDense) {
  using S = TypeParam;
  RseDisturbanceModel<S> m;
  m.body.mass = S(2);
  m.body.inertia = Vector3<S>(S(0.02), S(0.02), S(0.04)).asDiagonal();
  m.body.inertiaInv = m.body.inertia.inverse();
  m.body.drag.kdx = m.body.drag.kdy = S(0.1);
  m.disturbance = RseDisturbanceNoise<S>{}.withDefaults(S(2), S(0.25));
  DisturbedNavState<S> x;
  x.v = Vector3<S>(S(1), S(-2), S(0.5));
  x.q = Quaternion<S>(Eigen::AngleAxis<S>(S(0.3), Vector3<S>(S(1), S(2), S(3)).normalized()));
  x.Omega = Vector3<S>(S(0.4), S(-0.2), S(0.9));
  x.wind = Vector3<S>(S(3), S(-1), S(0));
  x.force = Vector3<S>(S(0.1), S(0.2), S(-0.3));
  x.torque = Vector3<S>(S(0.01), S(-0.02), S(0.005));
  RseInput<S> u;
  u.u.force = Vector3<S>(S(0.2), S(-0.1), S(-19.6));
  u.u.torque = Vector3<S>(S(0.01), S(0.02), S(-0.003));
  u.velocityJacobian.setConstant(S(0.05));
  u.rateJacobian.setConstant(S(0.01));
  Eigen::Matrix<S, 21, 21> F, Q;
  m.propagate(x, u, S(0.004), &F, &Q);
  EXPECT_TRUE(mars::testing::checkJacobianBlocks(m, x, u, S(0.004)).ok);

  Ekf<DisturbedNavState<S>> ekf;
  const Eigen::Matrix<S, 21, 21> P0 = randomSpd<S, 21>(5);
  ASSERT_EQ(ekf.reset(x, P0), Status::Ok);
  ASSERT_EQ(ekf.predict(m, u, S(0.004)), Status::Ok);
  Eigen::Matrix<S, 21, 21> dense = F.lazyProduct(P0).eval().lazyProduct(F.transpose());
  dense += Q;
  EXPECT_LT((ekf.covariance() - dense).cwiseAbs().maxCoeff(), test::tol<S>(1e-12, 1e-4) * dense.cwiseAbs().maxCoeff());
  EXPECT_TRUE(ekf.covariance() == ekf.covariance().transpose());
}
}  // namespace
