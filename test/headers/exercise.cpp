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
  return x.p.norm() + e.norm() + wrapPi(S(4)) + (skew(x.v) * x.v).norm() +
         S(toString(Status::Ok)[0] == 'o' ? 0 : 1);
}
}  // namespace

int main() {
  const double r = exercise(mars::x500<double>()) + exercise(mars::hexaX<double>()) +
                   double(exercise(mars::x500<float>())) + double(exercise(mars::octoX<float>()));
  std::printf("core exercised without exceptions/RTTI: %g\n", r);
  return r == r ? 0 : 1;  // NaN check without <cmath> exceptions
}
