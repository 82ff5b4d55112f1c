// The per-step functions of every component must not touch the heap: Eigen asserts on any allocation while
// set_is_malloc_allowed(false) is in force.
#undef NDEBUG  // eigen_assert (and so the malloc guard) must be live in every build type
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <mars/mars.hpp>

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

template <typename S> void exerciseEstimators() {
  RseParams<S, 4> p;
  p.airframe = x500<S>();
  p.aiding.positionVelocityGate = S(30);
  ResilientEstimator<S, 4> rse(p);
  StandardEstimator<S> std_;
  ASSERT_EQ(rse.initializeStationary(0, Vector3<S>(0, 0, -5), S(0.1)), Status::Ok);
  StationaryInitializer<S> init;
  ImuSample<S> imu;
  imu.accel = Vector3<S>(0, 0, -kGravity<S>);
  init.add(imu);
  ASSERT_EQ(std_.initializeStationary(0, init, Vector3<S>(0, 0, -5), S(0.1)), Status::Ok);
  const RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(p.airframe.hoverSpeed());
  Innovation<S, 6> gps;
  Innovation<S, 1> mag;
  int bad = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 1; k <= 100; ++k) {
    const std::int64_t t = k * 4000;
    bad += rse.predict(t, w) != Status::Ok;
    bad += std_.predict(t, imu) != Status::Ok;
    if (k % 12 == 0) {
      bad += rse.updatePositionVelocity(t, Vector3<S>(0, 0, -5), Vector3<S>::Zero(), &gps) != Status::Ok;
      bad += rse.updateHeading(t, S(0.1), &mag) != Status::Ok;
      bad += std_.updatePositionVelocity(t, Vector3<S>(0, 0, -5), Vector3<S>::Zero(), &gps) != Status::Ok;
      bad += std_.updateHeading(t, S(0.1), &mag) != Status::Ok;
    }
  }
  const Estimate<S> e = rse.estimate();
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(bad, 0);
  EXPECT_TRUE(e.valid);
}

/// Delay > 0: the resilient estimator's delayed horizon (fixes stamped 30 ms before they arrive).
template <typename S, typename Standard = StandardEstimator<S>, int Delay = 0> void exercisePipeline() {
  MarsParams<S, 4> p;
  p.resilient.airframe = x500<S>();
  p.armDelayS = S(0);
  p.resilient.aiding.fixDelayS = p.standard.aiding.fixDelayS = S(Delay > 0 ? 0.05 : 0);
  MarsPipeline<S, 4, MarsConfig<S, 4, Cusum<S>, 250, Standard, kCompactDefault, Delay>> mars(p);
  const std::int64_t lateUs = Delay > 0 ? 30000 : 0;
  Estimate<S> e;
  e.p = Vector3<S>(0, 0, -5);
  ASSERT_EQ(mars.initialize(e), Status::Ok);
  const RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(p.resilient.airframe.hoverSpeed());
  int modes = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 1; k <= 500; ++k) {
    const std::int64_t t = k * 4000;
    // an attack-sized gyro oscillation from step 250 drives the detector and the policy
    const Vector3<S> gyro = Vector3<S>::Constant(k > 250 ? S(10) * S(k % 2 ? 1 : -1) : S(0));
    mars.onImu(t, gyro, Vector3<S>(0, 0, -kGravity<S>));
    mars.onTachometers(t, w);
    if (k % 12 == 0) {
      mars.onPositionVelocity(t - lateUs, Vector3<S>(0, 0, -5), Vector3<S>::Zero());
      mars.onHeading(t, S(0));
      mars.onMagneticField(t + 1, Vector3<S>(S(0.45), S(0), S(0.89)));
    }
    if constexpr (std::is_same_v<Standard, ExternalEstimator<S>>) {
      e.timeUs = t;
      mars.standard().set(e);  // the autopilot's estimate
    }
    modes += int(mars.step(t).policy.mode);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_GT(modes, 0);  // the attack was detected and the policy left Nominal
}

TEST(NoMalloc, PipelineFloat) { exercisePipeline<float>(); }
TEST(NoMalloc, PipelineDouble) { exercisePipeline<double>(); }
TEST(NoMalloc, PipelineWithDelayedHorizonFloat) {
  exercisePipeline<float, StandardEstimator<float, kCompactDefault, 16>, 16>();
}
TEST(NoMalloc, PipelineWithDelayedHorizonDouble) {
  exercisePipeline<double, StandardEstimator<double, kCompactDefault, 16>, 16>();
}
TEST(NoMalloc, PipelineWithExternalEkfFloat) { exercisePipeline<float, ExternalEstimator<float>>(); }
TEST(NoMalloc, ModelFloat) { exerciseModel<float>(); }
TEST(NoMalloc, ModelDouble) { exerciseModel<double>(); }
TEST(NoMalloc, EstimatorsFloat) { exerciseEstimators<float>(); }
TEST(NoMalloc, EstimatorsDouble) { exerciseEstimators<double>(); }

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
