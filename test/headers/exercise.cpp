// Built with -Wall -Wextra -Wpedantic -Werror -fno-exceptions -fno-rtti: instantiates the core
// templates for float and double and runs them once, so the core provably needs neither
// exceptions nor RTTI. Every public header is also compiled alone in a generated TU.
#include <cstdio>

#include <mars/mars.hpp>

namespace {
template <typename S, int N> S exercise(const mars::Airframe<S, N>& af) {
  using namespace mars;
  const auto par = RigidBodyParams<S>::fromAirframe(af);
  const auto comp = TorqueCompensation<S>::diagonal(Vector3<S>(S(0.01), S(0.01), S(0)), Vector3<S>::Zero());
  const RotorSpeeds<S, N> w = RotorSpeeds<S, N>::Constant(af.hoverSpeed());
  RigidBodyState<S> x;
  x = rk4Step(par, x, S(1e-3), [&](const RigidBodyState<S>& s) { return netWrenchFull(af, w, s.v, s.Omega); });
  x = rk4Step(par, x, S(1e-3), compensatedWrench(af, comp, w, x.v, yawOf(x.q)));
  const Vector3<S> e = eulerOf(quatExp(quatLog(x.q)));
  return x.p.norm() + e.norm() + wrapPi(S(4)) + (skew(x.v) * x.v).norm() + S(toString(Status::Ok)[0] == 'o' ? 0 : 1);
}
template <typename S> S exerciseEstimation() {
  using namespace mars;
  RseParams<S, 4> p;
  p.airframe = x500<S>();
  ResilientEstimator<S, 4> rse(p);
  StandardEstimator<S> std_;
  StationaryInitializer<S> init;
  ImuSample<S> imu;
  imu.accel = Vector3<S>(S(0), S(0), -kGravity<S>);
  init.add(imu);
  S acc = S(0);
  acc += S(int(rse.initializeStationary(0, Vector3<S>::Zero(), S(0))));
  acc += S(int(std_.initializeStationary(0, init, Vector3<S>::Zero(), S(0))));
  const RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(p.airframe.hoverSpeed());
  for (int k = 1; k <= 25; ++k) {
    acc += S(int(rse.predict(k * 4000, w)));
    acc += S(int(std_.predict(k * 4000, imu)));
  }
  acc += S(int(rse.updatePositionVelocity(100000, Vector3<S>::Zero(), Vector3<S>::Zero())));
  acc += S(int(rse.updateHeading(100000, S(0))));
  acc += S(int(std_.updatePositionVelocity(100000, Vector3<S>::Zero(), Vector3<S>::Zero())));
  acc += S(int(std_.updateHeading(100000, S(0))));
  // the delayed horizon (a delay line of 8 samples): a fix stamped after the horizon is held
  p.aiding.fixDelayS = S(0.02);
  ResilientEstimator<S, 4, RseDisturbanceModel<S>, kCompactDefault, 8> late(p);
  acc += S(int(late.initializeStationary(0, Vector3<S>::Zero(), S(0))));
  for (int k = 1; k <= 25; ++k) acc += S(int(late.predict(k * 4000, w)));
  acc += late.updatePositionVelocity(95000, Vector3<S>::Zero(), Vector3<S>::Zero()) == Status::Deferred ? S(0) : S(1);
  for (int k = 26; k <= 30; ++k) acc += S(int(late.predict(k * 4000, w)));
  acc += S(int(late.deferredStatus())) + late.estimate().p.norm();
  return acc + rse.estimate().p.norm() + std_.estimate().p.norm();  // 0 when every call returned Ok
}
template <typename S> int exercisePipeline() {
  using namespace mars;
  MarsParams<S, 4> p;
  p.resilient.airframe = x500<S>();
  Mars<S, 4> m(p);
  Mars<S, 4, ChiSquareDetector<S>, 100> chi(p, ChiSquareDetector<S>{});
  static_assert(!isImuResidualDetector<TwoSidedCusum<S>, S> && isPointDetector<TwoSidedCusum<S>, S>);
  Mars<S, 4, ChiSquareDetector<S>, 64> two(p, ChiSquareDetector<S>{});
  Mars<S, 4, Cusum<S>, 250, ExternalEstimator<S>> ext(p);
  Estimate<S> e;
  int bad = int(m.initialize(e)) + int(chi.initialize(e)) + int(two.initialize(e)) + int(ext.initialize(e));
  const RotorSpeeds<S, 4> w = RotorSpeeds<S, 4>::Constant(p.resilient.airframe.hoverSpeed());
  for (int k = 1; k <= 10; ++k) {
    bad += int(m.onImu(k * 4000, Vector3<S>::Zero(), Vector3<S>(S(0), S(0), -kGravity<S>)));
    bad += int(m.onTachometers(k * 4000, w));
    bad += int(m.step(k * 4000).policy.mode);
    chi.onTachometers(k * 4000, w);
    two.onTachometers(k * 4000, w);
    bad += int(ext.onImu(k * 4000, Vector3<S>::Zero(), Vector3<S>(S(0), S(0), -kGravity<S>)));
    bad += int(ext.onTachometers(k * 4000, w));
    e.timeUs = k * 4000;
    bad += int(ext.standard().set(e));
    bad += int(ext.step(k * 4000).policy.mode);
  }
  return bad;
}
}  // namespace

int main() {
  const double r = exercise(mars::x500<double>()) + exercise(mars::hexaX<double>()) +
                   double(exercise(mars::x500<float>())) + double(exercise(mars::octoX<float>()));
  const double est = exerciseEstimation<double>() + double(exerciseEstimation<float>());
  std::printf("estimators exercised: status sum %g (0 expected)\n", est);
  if (est > 1e-3) return 1;
  const int pipe = exercisePipeline<double>() + exercisePipeline<float>();
  std::printf("pipeline exercised: %d non-ok statuses (0 expected)\n", pipe);
  if (pipe != 0) return 1;
  std::printf("core exercised without exceptions/RTTI: %g\n", r);
  return r == r ? 0 : 1;  // NaN check without <cmath> exceptions
}
