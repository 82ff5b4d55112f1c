// The generic EKF on a linear toy problem, where it must equal the textbook Kalman filter.
#include <gtest/gtest.h>

#include <mars/estimation/ekf.hpp>
#include <mars/estimation/measurements.hpp>
#include <mars/estimation/state.hpp>

#include "../scalar_types.hpp"

namespace {
using namespace mars;

/// D flat states (a vector space as the manifold).
template <typename S, int D> struct Flat {
  using Scalar = S;
  static constexpr int DoF = D;
  Eigen::Matrix<S, D, 1> x{Eigen::Matrix<S, D, 1>::Zero()};
  Flat plus(const Eigen::Matrix<S, D, 1>& d) const { return Flat{x + d}; }
  Eigen::Matrix<S, D, 1> minus(const Flat& o) const { return x - o.x; }
  bool allFinite() const { return x.allFinite(); }
};
/// 1-D constant-velocity state [position, velocity].
template <typename S> using Cv = Flat<S, 2>;

template <typename S> struct CvProcess {
  using Input = S;  // acceleration
  S q = S(0.1);
  bool inputFinite(const Input& a) const { return std::isfinite(a); }
  Cv<S> propagate(const Cv<S>& s, const Input& a, S dt, Eigen::Matrix<S, 2, 2>* F, Eigen::Matrix<S, 2, 2>* Q) const {
    Eigen::Matrix<S, 2, 2> A;
    A << 1, dt, 0, 1;
    if (F) *F = A;
    if (Q) *Q << q * dt * dt * dt / 3, q * dt * dt / 2, q * dt * dt / 2, q * dt;
    return Cv<S>{A * s.x + Eigen::Matrix<S, 2, 1>(S(0.5) * dt * dt * a, dt * a)};
  }
};

template <typename S> struct PosMeas {
  static constexpr int Dim = 1;
  using Measurement = Eigen::Matrix<S, 1, 1>;
  Measurement predict(const Cv<S>& s, Eigen::Matrix<S, 1, 2>* H) const {
    if (H) *H << 1, 0;
    return Measurement(s.x(0));
  }
  Measurement residual(const Measurement& z, const Measurement& zh) const { return z - zh; }
  bool finite(const Measurement& z) const { return z.allFinite(); }
};

template <typename S> class GenericEkf : public ::testing::Test {};
TYPED_TEST_SUITE(GenericEkf, mars::test::Scalars);

TYPED_TEST(GenericEkf, EqualsTextbookKalmanFilter) {
  using S = TypeParam;
  using M2 = Eigen::Matrix<S, 2, 2>;
  using V2 = Eigen::Matrix<S, 2, 1>;
  Ekf<Cv<S>> ekf;
  ASSERT_EQ(ekf.reset(Cv<S>{V2(1, 0)}, M2::Identity()), Status::Ok);
  CvProcess<S> f;
  V2 x(1, 0);
  M2 P = M2::Identity();
  const S R = S(0.04);
  for (int k = 0; k < 50; ++k) {
    const S dt = S(0.1), a = S(0.3);
    ASSERT_EQ(ekf.predict(f, a, dt), Status::Ok);
    M2 F, Q;
    x = f.propagate(Cv<S>{x}, a, dt, &F, &Q).x;
    P = F * P * F.transpose() + Q;
    const S z = S(0.01) * S(k * k) + S(1);
    Innovation<S, 1> info;
    ASSERT_EQ(ekf.update(PosMeas<S>{}, Eigen::Matrix<S, 1, 1>(z), Eigen::Matrix<S, 1, 1>(R), &info), Status::Ok);
    const S s = P(0, 0) + R;
    const V2 K = P.col(0) / s;
    const S nu = z - x(0);
    x += K * nu;
    P = P - K * P.row(0);
    EXPECT_NEAR(info.nu(0), nu, mars::test::tol<S>(1e-12, 1e-4));
    EXPECT_NEAR(info.S(0, 0), s, mars::test::tol<S>(1e-12, 1e-5));
    EXPECT_NEAR(info.nis, nu * nu / s, mars::test::tol<S>(1e-9, 1e-3));
  }
  EXPECT_LT((ekf.state().x - x).norm(), mars::test::tol<S>(1e-10, 1e-4));
  EXPECT_LT((ekf.covariance() - P).norm(), mars::test::tol<S>(1e-10, 1e-5));
  EXPECT_EQ(ekf.covariance(), ekf.covariance().transpose());  // symmetrised exactly
}

TYPED_TEST(GenericEkf, GateRejectsOutlierButReportsInnovation) {
  using S = TypeParam;
  using V2 = Eigen::Matrix<S, 2, 1>;
  Ekf<Cv<S>> ekf;
  ASSERT_EQ(ekf.reset(Cv<S>{V2(0, 0)}, Eigen::Matrix<S, 2, 2>::Identity() * S(0.01)), Status::Ok);
  const auto before = ekf.state().x;
  Innovation<S, 1> info;
  const Eigen::Matrix<S, 1, 1> R(S(0.01));
  EXPECT_EQ(ekf.update(PosMeas<S>{}, Eigen::Matrix<S, 1, 1>(S(5)), R, &info, S(9)), Status::Rejected);
  EXPECT_TRUE(info.gated);
  EXPECT_NEAR(info.nis, S(25) / S(0.02), S(1e-2));
  EXPECT_EQ(ekf.state().x, before);
  EXPECT_EQ(ekf.update(PosMeas<S>{}, Eigen::Matrix<S, 1, 1>(S(0.1)), R, &info, S(9)), Status::Ok);
  EXPECT_FALSE(info.gated);
}

TYPED_TEST(GenericEkf, BadInputLeavesFilterUntouched) {
  using S = TypeParam;
  using V2 = Eigen::Matrix<S, 2, 1>;
  using M2 = Eigen::Matrix<S, 2, 2>;
  Ekf<Cv<S>> ekf;
  CvProcess<S> f;
  EXPECT_EQ(ekf.predict(f, S(0), S(0.1)), Status::NotInitialized);
  EXPECT_EQ(ekf.reset(Cv<S>{V2(0, 0)}, -M2::Identity()), Status::Singular);
  EXPECT_EQ(ekf.reset(Cv<S>{V2(NAN, 0)}, M2::Identity()), Status::NonFinite);
  ASSERT_EQ(ekf.reset(Cv<S>{V2(1, 2)}, M2::Identity()), Status::Ok);
  const auto x0 = ekf.state().x;
  const M2 P0 = ekf.covariance();
  const S inf = std::numeric_limits<S>::infinity();
  EXPECT_EQ(ekf.predict(f, S(NAN), S(0.1)), Status::NonFinite);
  EXPECT_EQ(ekf.predict(f, inf, S(0.1)), Status::NonFinite);
  EXPECT_EQ(ekf.predict(f, S(0), S(NAN)), Status::NonFinite);
  EXPECT_EQ(ekf.predict(f, S(0), S(0)), Status::BadTimeStep);
  EXPECT_EQ(ekf.predict(f, S(0), S(-0.01)), Status::BadTimeStep);
  EXPECT_EQ(ekf.predict(f, S(0), S(0.2)), Status::BadTimeStep);
  const Eigen::Matrix<S, 1, 1> R(S(0.1));
  EXPECT_EQ(ekf.update(PosMeas<S>{}, Eigen::Matrix<S, 1, 1>(S(NAN)), R), Status::NonFinite);
  EXPECT_EQ(ekf.update(PosMeas<S>{}, Eigen::Matrix<S, 1, 1>(S(1)), Eigen::Matrix<S, 1, 1>(inf)), Status::NonFinite);
  EXPECT_EQ(ekf.update(PosMeas<S>{}, Eigen::Matrix<S, 1, 1>(S(1)), Eigen::Matrix<S, 1, 1>(S(-5))), Status::Singular);
  EXPECT_EQ(ekf.state().x, x0);
  EXPECT_EQ(ekf.covariance(), P0);
}
TYPED_TEST(GenericEkf, UpdateThatWouldLeaveANonPositiveVarianceIsRejected) {
  using S = TypeParam;
  using V2 = Eigen::Matrix<S, 2, 1>;
  using M2 = Eigen::Matrix<S, 2, 2>;
  Ekf<Cv<S>> ekf;
  const M2 P0 = V2(S(4), S(1)).asDiagonal();
  ASSERT_EQ(ekf.reset(Cv<S>{V2(1, 2)}, P0), Status::Ok);
  // a noiseless position fix would set the position variance to exactly 4 - (4 / 2)^2 = 0
  Innovation<S, 1> info;
  EXPECT_EQ(ekf.update(PosMeas<S>{}, Eigen::Matrix<S, 1, 1>(S(1.5)), Eigen::Matrix<S, 1, 1>(S(0)), &info),
            Status::Singular);
  EXPECT_EQ(ekf.state().x, V2(1, 2));
  EXPECT_EQ(ekf.covariance(), P0);
  EXPECT_NEAR(info.nis, S(0.25) / S(4), S(1e-6));  // the innovation is still reported
  EXPECT_EQ(ekf.update(PosMeas<S>{}, Eigen::Matrix<S, 1, 1>(S(1.5)), Eigen::Matrix<S, 1, 1>(S(1e-2))), Status::Ok);
}
// The variance ceiling (what keeps a filter without aiding finite): only the variances above
// their block's ceiling change, each lands on it, every correlation coefficient is kept, and the
// result is still positive definite.
// A velocity fix on a filter whose attitude and velocity are strongly correlated: the update
// would turn the attitude by about 0.9 rad. Beyond maxAttitudeStep it is refused as Nonlinear
// with state and covariance untouched and the innovation reported; within it, fused. Both the
// fixed-size and the compact kernels.
template <typename S, bool Compact> void attitudeStepLimit() {
  using State = NavState<S>;
  Ekf<State, Compact> ekf;
  typename Ekf<State, Compact>::Covariance P = Ekf<State, Compact>::Covariance::Identity() * S(0.01);
  const int a = State::kAtt, v = State::kVel;
  P(a, a) = S(1);                       // 1 rad of roll uncertainty
  P(v + 1, v + 1) = S(1);               // 1 m/s of east velocity uncertainty
  P(a, v + 1) = P(v + 1, a) = S(-0.9);  // correlated: roll error shows as east velocity error
  ASSERT_EQ(ekf.reset(State{}, P), Status::Ok);
  typename PositionVelocityMeasurement<State>::Measurement z = PositionVelocityMeasurement<State>::Measurement::Zero();
  z(4) = S(1);  // 1 m/s east
  const Eigen::Matrix<S, 6, 6> R = Eigen::Matrix<S, 6, 6>::Identity() * S(0.0025);
  Innovation<S, 6> inn;
  EXPECT_EQ(ekf.update(PositionVelocityMeasurement<State>{}, z, R, &inn, S(0), S(0.35)), Status::Nonlinear);
  EXPECT_TRUE(inn.gated);
  EXPECT_NEAR(inn.nu(4), S(1), S(1e-6));
  EXPECT_EQ(ekf.state().v, Vector3<S>::Zero());
  EXPECT_EQ(ekf.state().q.coeffs(), Quaternion<S>::Identity().coeffs());
  EXPECT_EQ(ekf.covariance(), P);
  EXPECT_EQ(ekf.update(PositionVelocityMeasurement<State>{}, z, R, &inn, S(0), S(1.2)), Status::Ok);
  const S turned = ekf.state().q.angularDistance(Quaternion<S>::Identity());
  EXPECT_GT(turned, S(0.35));
  EXPECT_LT(turned, S(1.2));
}

TYPED_TEST(GenericEkf, AnUpdateBeyondTheAttitudeStepLimitIsRefusedAsNonlinear) {
  attitudeStepLimit<TypeParam, false>();
  attitudeStepLimit<TypeParam, true>();
}

TYPED_TEST(GenericEkf, VarianceCeilingScalesOnlyTheEntriesAboveItAndKeepsCorrelations) {
  using S = TypeParam;
  using M6 = Eigen::Matrix<S, 6, 6>;
  Eigen::Matrix<S, 6, 6> A;
  A << 1, 2, 0, 1, 0, 3, 0, 1, 4, 0, 2, 0, 5, 0, 1, 0, 0, 1, 0, 3, 0, 2, 1, 0, 1, 0, 0, 1, 3, 1, 2, 1, 0, 0, 0, 4;
  M6 P0 = A * A.transpose() + M6::Identity();
  P0.row(1) *= S(300);  // variance 9e4 x the rest
  P0.col(1) *= S(300);
  P0.row(4) *= S(40);
  P0.col(4) *= S(40);
  Ekf<Flat<S, 6>> f;  // two 3-blocks
  ASSERT_EQ(f.reset(Flat<S, 6>{}, P0), Status::Ok);
  const S maxVariance[6] = {S(1e4), S(1e4), S(1e4), S(400), S(400), S(400)};
  EXPECT_TRUE(f.capVariances(maxVariance));
  const M6& P = f.covariance();
  for (int i = 0; i < 6; ++i) {
    const S cap = maxVariance[i];
    if (P0(i, i) > cap)
      EXPECT_NEAR(P(i, i), cap, test::tol<S>(1e-12, 1e-6) * cap) << i;
    else
      EXPECT_EQ(P(i, i), P0(i, i)) << i;
    for (int j = 0; j < 6; ++j) {
      const S r0 = P0(i, j) / std::sqrt(P0(i, i) * P0(j, j)), r = P(i, j) / std::sqrt(P(i, i) * P(j, j));
      EXPECT_NEAR(r, r0, test::tol<S>(1e-12, 1e-5)) << i << "," << j;
    }
  }
  EXPECT_TRUE((SmallCholesky<S, 6>().compute(P)));
  EXPECT_FALSE(f.capVariances(maxVariance));  // nothing above the ceiling any more
}

/// F = [1 u; 0 1] with the state held: a finite input that makes the covariance overflow.
template <typename S> struct ShearProcess {
  using Input = S;
  bool inputFinite(const Input& u) const { return std::isfinite(u); }
  Cv<S> propagate(const Cv<S>& s, const Input& u, S, Eigen::Matrix<S, 2, 2>* F, Eigen::Matrix<S, 2, 2>* Q) const {
    if (F) *F << 1, u, 0, 1;
    if (Q) *Q = Eigen::Matrix<S, 2, 2>::Identity() * S(1e-4);
    return s;
  }
};

// A propagation interval k: the state is predicted every call, the covariance every k-th from
// the summed steps. For this F (F - I nilpotent) the sum is the product; what differs is the
// noise's own propagation within the interval (the summed Q enters at its end: for the
// position-velocity covariance (k-1) k / 2 dt q dt per interval, 6e-5 here); an update
// propagates what is pending first.
TYPED_TEST(GenericEkf, DecimatedPropagationMatchesEveryStepAndUpdatesCompleteIt) {
  using S = TypeParam;
  using M2 = Eigen::Matrix<S, 2, 2>;
  using V2 = Eigen::Matrix<S, 2, 1>;
  Ekf<Cv<S>> every, decimated;
  CvProcess<S> f;
  EXPECT_EQ(decimated.setPropagationInterval(0), Status::InvalidArgument);
  EXPECT_EQ(decimated.setPropagationInterval(Ekf<Cv<S>>::kMaxPropagationInterval + 1), Status::InvalidArgument);
  EXPECT_EQ(decimated.propagationInterval(), 1);
  ASSERT_EQ(decimated.setPropagationInterval(4), Status::Ok);
  ASSERT_EQ(every.reset(Cv<S>{V2(1, 0.5)}, M2::Identity()), Status::Ok);
  ASSERT_EQ(decimated.reset(Cv<S>{V2(1, 0.5)}, M2::Identity()), Status::Ok);
  const S dt = S(0.01), a = S(0.3);
  for (int k = 1; k <= 40; ++k) {
    const M2 before = decimated.covariance();
    ASSERT_EQ(every.predict(f, a, dt), Status::Ok);
    ASSERT_EQ(decimated.predict(f, a, dt), Status::Ok);
    EXPECT_EQ(decimated.state().x, every.state().x) << k;  // the mean every step, bit for bit
    EXPECT_EQ(decimated.pendingPredictions(), k % 4) << k;
    if (k % 4 != 0) {
      EXPECT_EQ(decimated.covariance(), before) << k;  // held until the interval completes
    } else {
      EXPECT_LT((decimated.covariance() - every.covariance()).norm(), S(1e-3) * every.covariance().norm()) << k;
      EXPECT_NE(decimated.covariance(), before) << k;
    }
  }
  // two pending predictions, then an update: propagated first, the same posterior
  for (int k = 0; k < 2; ++k) {
    ASSERT_EQ(every.predict(f, a, dt), Status::Ok);
    ASSERT_EQ(decimated.predict(f, a, dt), Status::Ok);
  }
  ASSERT_EQ(decimated.pendingPredictions(), 2);
  const Eigen::Matrix<S, 1, 1> z(S(1.2)), R(S(0.04));
  ASSERT_EQ(every.update(PosMeas<S>{}, z, R), Status::Ok);
  ASSERT_EQ(decimated.update(PosMeas<S>{}, z, R), Status::Ok);
  EXPECT_EQ(decimated.pendingPredictions(), 0);
  EXPECT_LT((decimated.covariance() - every.covariance()).norm(), S(1e-3) * every.covariance().norm());
  EXPECT_LT((decimated.state().x - every.state().x).norm(), S(1e-4));
  // completePrediction with one pending; reset drops what is pending
  ASSERT_EQ(decimated.predict(f, a, dt), Status::Ok);
  ASSERT_EQ(decimated.completePrediction(), Status::Ok);
  EXPECT_EQ(decimated.pendingPredictions(), 0);
  EXPECT_EQ(decimated.completePrediction(), Status::Ok);  // nothing pending
  ASSERT_EQ(decimated.predict(f, a, dt), Status::Ok);
  ASSERT_EQ(decimated.reset(Cv<S>{V2(0, 0)}, M2::Identity()), Status::Ok);
  EXPECT_EQ(decimated.pendingPredictions(), 0);
  EXPECT_EQ(decimated.covariance(), M2::Identity());
  EXPECT_EQ(decimated.propagationInterval(), 4);  // a reset keeps the interval
}

// A propagation that overflows (finite input, F P F^T not finite) is refused when the interval
// completes: NonFinite, the covariance and the state as before that call, nothing left pending;
// the next predictions go on (no lock-out).
TYPED_TEST(GenericEkf, DecimatedPropagationThatOverflowsIsDroppedAndTheFilterGoesOn) {
  using S = TypeParam;
  using M2 = Eigen::Matrix<S, 2, 2>;
  using V2 = Eigen::Matrix<S, 2, 1>;
  Ekf<Cv<S>> ekf;
  ShearProcess<S> f;
  ASSERT_EQ(ekf.setPropagationInterval(3), Status::Ok);
  ASSERT_EQ(ekf.reset(Cv<S>{V2(1, 2)}, M2::Identity()), Status::Ok);
  const S huge = std::numeric_limits<S>::max() / S(4);
  EXPECT_EQ(ekf.predict(f, huge, S(0.01)), Status::Ok);
  EXPECT_EQ(ekf.predict(f, huge, S(0.01)), Status::Ok);
  const V2 x0 = ekf.state().x;
  EXPECT_EQ(ekf.predict(f, huge, S(0.01)), Status::NonFinite);
  EXPECT_EQ(ekf.pendingPredictions(), 0);
  EXPECT_EQ(ekf.covariance(), M2::Identity());
  EXPECT_EQ(ekf.state().x, x0);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(ekf.predict(f, S(0.01), S(0.01)), Status::Ok);
  EXPECT_EQ(ekf.pendingPredictions(), 0);
  EXPECT_TRUE(ekf.covariance().allFinite());
  EXPECT_GT(ekf.covariance()(0, 0), S(1));
  // an update that completes an overflowing interval is refused the same way, then works
  EXPECT_EQ(ekf.predict(f, huge, S(0.01)), Status::Ok);
  EXPECT_EQ(ekf.predict(f, huge, S(0.01)), Status::Ok);
  const M2 P1 = ekf.covariance();
  const Eigen::Matrix<S, 1, 1> z(S(1)), R(S(0.04));
  EXPECT_EQ(ekf.update(PosMeas<S>{}, z, R), Status::NonFinite);
  EXPECT_EQ(ekf.covariance(), P1);
  EXPECT_EQ(ekf.update(PosMeas<S>{}, z, R), Status::Ok);
}

// Steps of two process models are never summed together: a prediction with another model
// propagates what the first left pending, then starts an interval of its own.
TYPED_TEST(GenericEkf, DecimatedPropagationOfAnotherModelCompletesThePendingStepsFirst) {
  using S = TypeParam;
  using M2 = Eigen::Matrix<S, 2, 2>;
  using V2 = Eigen::Matrix<S, 2, 1>;
  Ekf<Cv<S>> ekf, every;
  ASSERT_EQ(ekf.setPropagationInterval(4), Status::Ok);
  ASSERT_EQ(ekf.reset(Cv<S>{V2(1, 2)}, M2::Identity()), Status::Ok);
  ASSERT_EQ(every.reset(Cv<S>{V2(1, 2)}, M2::Identity()), Status::Ok);
  CvProcess<S> cv;
  ShearProcess<S> shear;
  for (int k = 0; k < 2; ++k) {
    ASSERT_EQ(ekf.predict(cv, S(0.1), S(0.01)), Status::Ok);
    ASSERT_EQ(every.predict(cv, S(0.1), S(0.01)), Status::Ok);
  }
  ASSERT_EQ(ekf.pendingPredictions(), 2);
  const M2 afterCv = [&] {
    Ekf<Cv<S>> copy = ekf;
    EXPECT_EQ(copy.completePrediction(), Status::Ok);
    return copy.covariance();
  }();
  ASSERT_EQ(ekf.predict(shear, S(0.5), S(0.01)), Status::Ok);
  EXPECT_EQ(ekf.pendingPredictions(), 1);
  EXPECT_EQ(ekf.covariance(), afterCv);  // the constant-velocity steps, propagated alone
  ASSERT_EQ(every.predict(shear, S(0.5), S(0.01)), Status::Ok);
  ASSERT_EQ(ekf.completePrediction(), Status::Ok);
  EXPECT_LT((ekf.covariance() - every.covariance()).norm(), S(1e-3) * every.covariance().norm());
}

}  // namespace
