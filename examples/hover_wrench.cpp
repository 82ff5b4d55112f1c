// Prints the x500 hover rotor speed and the net wrench of the full rotor model at a few flight
// conditions, beside the near-hover model the resilient estimator uses. Exit status 1 when the
// hover thrust is not the weight or a manoeuvre's wrench has the wrong sign (NED/FRD, PX4 quad-x).
#include <cmath>
#include <cstdio>

#include <mars/mars.hpp>

int main() {
  using namespace mars;
  const Quadrotor<double> af = x500<double>();
  const double hover = af.hoverSpeed();
  std::printf("x500: mass %.2f kg, hover rotor speed %.2f rad/s (%.0f rpm)\n\n", af.mass, hover,
              hover * 60.0 / (2.0 * 3.14159265358979));

  struct Case {
    const char* name;
    double dw[4];          // rotor speed offsets from hover, rad/s (PX4 order 1..4)
    Vector3<double> v;     // body-frame air velocity, m/s
    Vector3<double> rate;  // body rate, rad/s
    int axis;              // wrench component (force x y z, torque x y z) that must be positive, -1 none
  };
  const Case cases[] = {
      {"hover", {0, 0, 0, 0}, {0, 0, 0}, {0, 0, 0}, -1},
      {"roll right (left rotors +20)", {-20, 20, 20, -20}, {0, 0, 0}, {0, 0, 0}, 3},
      {"pitch up (front rotors +20)", {20, -20, 20, -20}, {0, 0, 0}, {0, 0, 0}, 4},
      {"yaw right (CCW rotors +20)", {20, 20, -20, -20}, {0, 0, 0}, {0, 0, 0}, 5},
      {"forward 5 m/s", {0, 0, 0, 0}, {5, 0, 0}, {0, 0, 0}, -1},
      {"forward 5 m/s, yawing 2 rad/s", {0, 0, 0, 0}, {5, 0, 0}, {0, 0, 2}, -1},
  };
  bool ok = true;
  std::printf("%-32s %28s   %30s   %s\n", "condition", "force f^B [N] (full)", "torque tau^B [N m] (full)",
              "|tau_full - tau_near-hover|");
  for (const Case& c : cases) {
    RotorSpeeds<double, 4> w;
    for (int i = 0; i < 4; ++i) w(i) = hover + c.dw[i];
    const Wrench<double> full = netWrenchFull(af, w, c.v, c.rate);
    const Wrench<double> near = netWrenchNearHover(af, w, c.v);
    std::printf("%-32s (%8.4f %8.4f %8.4f)   (%9.5f %9.5f %9.5f)   %.2e\n", c.name, full.force.x(), full.force.y(),
                full.force.z(), full.torque.x(), full.torque.y(), full.torque.z(), (full.torque - near.torque).norm());
    Eigen::Matrix<double, 6, 1> wrench;
    wrench << full.force, full.torque;
    if (c.axis >= 0 && !(wrench(c.axis) > 0)) {
      std::printf("  wrong sign: component %d of the wrench should be positive\n", c.axis);
      ok = false;
    }
    const double weight = af.mass * kGravity<double>;
    if (&c == &cases[0] && /* hover */ !(std::abs(full.force.z() + weight) <= 1e-9 * weight)) {
      std::printf("  hover thrust %.6f N is not the weight %.6f N\n", -full.force.z(), weight);
      ok = false;
    }
    if (c.v.x() > 0 && !(full.force.x() < 0)) {
      std::printf("  wrong sign: rotor drag should oppose forward air velocity\n");
      ok = false;
    }
  }
  return ok ? 0 : 1;
}
