// Consumer smoke test: the x500 preset hovers at thrust m*g through the installed headers.
#include <cmath>
#include <cstdio>
#include <mars/mars.hpp>

int main() {
  const auto af = mars::x500<double>();
  const double w = af.hoverSpeed();
  const mars::RotorSpeeds<double, 4> omega = mars::RotorSpeeds<double, 4>::Constant(w);
  const auto wrench = mars::netWrenchNearHover(af, omega, mars::Vector3<double>::Zero());
  const double err = std::abs(-wrench.force.z() - af.mass * mars::kGravity<double>);
  std::printf("hover speed %.3f rad/s, thrust error %.3g N\n", w, err);
  return err < 1e-9 ? 0 : 1;
}
