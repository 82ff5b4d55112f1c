// The model functions must not touch the heap: Eigen asserts on any allocation while
// set_is_malloc_allowed(false) is in force.
#undef NDEBUG  // eigen_assert (and so the malloc guard) must be live in every build type
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <mars/model.hpp>

namespace {
using namespace mars;

template <typename S> void exerciseModel() {
  const auto af = x500<S>();
  const auto par = RigidBodyParams<S>::fromAirframe(af);
  const auto comp = TorqueCompensation<S>::diagonal(Vector3<S>(0.01, 0.01, 0), Vector3<S>::Zero());
  const RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(af.hoverSpeed());
  RigidBodyState<S> x;
  Eigen::internal::set_is_malloc_allowed(false);
  S sink = 0;
  for (int i = 0; i < 10; ++i) {
    const Wrench<S> a = netWrenchFull(af, w, Vector3<S>(1, 0, 0), Vector3<S>(0.1, 0, 0));
    const Wrench<S> b = compensatedWrench(af, comp, w, Vector3<S>(1, 0, 0), S(0.2));
    x = rk4Step(par, x, S(1e-3), [&](const RigidBodyState<S>& s) { return netWrenchFull(af, w, s.v, s.Omega); });
    sink += a.force.z() + b.torque.x() + x.p.z();
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_TRUE(std::isfinite(sink));
}

TEST(NoMalloc, ModelFloat) { exerciseModel<float>(); }
TEST(NoMalloc, ModelDouble) { exerciseModel<double>(); }

TEST(NoMalloc, GuardIsActive) {
  // Proves the hook works: a dynamic-size allocation aborts while disallowed.
  EXPECT_DEATH(
      {
        Eigen::internal::set_is_malloc_allowed(false);
        Eigen::VectorXd v(100);
        v.setZero();
      },
      "");
}
}  // namespace
