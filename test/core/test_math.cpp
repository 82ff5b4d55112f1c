#include <gtest/gtest.h>

#include <mars/core.hpp>

#include "../scalar_types.hpp"

namespace {
using namespace mars;

template <typename S> class CoreMath : public ::testing::Test {};
TYPED_TEST_SUITE(CoreMath, mars::test::Scalars);

TYPED_TEST(CoreMath, SkewIsCrossProduct) {
  using S = TypeParam;
  const Vector3<S> a(1, -2, 3), b(0.5, 4, -1);
  EXPECT_LT((skew(a) * b - a.cross(b)).norm(), S(1e-5));
}

TYPED_TEST(CoreMath, ExpLogRoundTrip) {
  using S = TypeParam;
  for (const Vector3<S>& phi : {Vector3<S>(0.3, -0.2, 1.1), Vector3<S>(1e-6, 2e-6, -1e-6), Vector3<S>(0, 0, 3.0)}) {
    const Quaternion<S> q = quatExp(phi);
    EXPECT_NEAR(q.norm(), S(1), S(1e-6));
    EXPECT_LT((quatLog(q) - phi).norm(), mars::test::tol<S>(1e-12, 1e-5));
    // exp agrees with Eigen's angle-axis
    if (phi.norm() > S(1e-3)) {
      const Quaternion<S> ref(Eigen::AngleAxis<S>(phi.norm(), phi.normalized()));
      EXPECT_LT((q.coeffs() - ref.coeffs()).norm(), mars::test::tol<S>(1e-12, 1e-6));
    }
  }
}

TYPED_TEST(CoreMath, EulerRoundTripAndYaw) {
  using S = TypeParam;
  const Quaternion<S> q = quatFromEuler(S(0.1), S(-0.2), S(2.5));
  const Vector3<S> e = eulerOf(q);
  EXPECT_NEAR(e(0), S(0.1), S(1e-5));
  EXPECT_NEAR(e(1), S(-0.2), S(1e-5));
  EXPECT_NEAR(e(2), S(2.5), S(1e-5));
  EXPECT_NEAR(yawOf(q), S(2.5), S(1e-5));
}

TYPED_TEST(CoreMath, QuaternionRotatesBodyToEarth) {
  using S = TypeParam;
  // Yaw +90 deg (nose east): the body x axis points along earth +y (east) in NED.
  const Quaternion<S> q = quatFromEuler(S(0), S(0), S(EIGEN_PI / 2));
  EXPECT_LT((q * Vector3<S>::UnitX() - Vector3<S>::UnitY()).norm(), S(1e-6));
  // Pitch up +10 deg: the nose rises, i.e. the body x axis gets a negative (up) z in NED.
  const Quaternion<S> qp = quatFromEuler(S(0), S(0.17), S(0));
  EXPECT_LT((qp * Vector3<S>::UnitX()).z(), S(0));
}

TYPED_TEST(CoreMath, WrapAndHeadingProjection) {
  using S = TypeParam;
  EXPECT_NEAR(wrapPi(S(3 * EIGEN_PI / 2)), S(-EIGEN_PI / 2), S(1e-5));
  EXPECT_NEAR(wrapPi(S(-3 * EIGEN_PI / 2)), S(EIGEN_PI / 2), S(1e-5));
  // Flying east with nose east: the heading-frame velocity is straight ahead.
  const Vector3<S> vH = earthToHeading(Vector3<S>(0, 2, 0.5), S(EIGEN_PI / 2));
  EXPECT_LT((vH - Vector3<S>(2, 0, 0.5)).norm(), S(1e-5));
  // cos and sin of the heading without trigonometry, for headings all round and any tilt
  for (int k = -7; k <= 7; ++k) {
    const S psi = S(0.45) * S(k);
    const Quaternion<S> q = quatFromEuler(S(0.3), S(-0.5), psi);
    S c = 0, s = 0;
    headingCosSin(q, c, s);
    EXPECT_NEAR(c, std::cos(psi), S(1e-5)) << k;
    EXPECT_NEAR(s, std::sin(psi), S(1e-5)) << k;
  }
  S c = 0, s = 1;  // nose straight down: heading undefined, yawOf gives 0
  headingCosSin(quatFromEuler(S(0), S(EIGEN_PI / 2), S(0)), c, s);
  EXPECT_NEAR(c * c + s * s, S(1), S(1e-5));
}

TEST(Status, NamesAreDistinct) {
  EXPECT_STREQ(toString(Status::Ok), "ok");
  EXPECT_STRNE(toString(Status::NonFinite), toString(Status::BadTimeStep));
}
}  // namespace
