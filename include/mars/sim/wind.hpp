#pragma once
/// @file
/// Wind: a constant mean plus turbulence (MIL-F-8785C low-altitude Dryden intensities and
/// length scales; each axis a first-order Gauss-Markov process, the Dryden longitudinal form).

#include <algorithm>
#include <cmath>

#include "mars/core/math.hpp"
#include "mars/sim/random.hpp"

namespace mars::sim {

struct WindConfig {
  Vector3<double> mean{Vector3<double>::Zero()};  ///< earth-frame mean wind (NED, m/s)
  double windAt6m{0};  ///< W20-style reference speed for the turbulence intensity, m/s (0 = no turbulence)
};

class Wind {
 public:
  explicit Wind(const WindConfig& c = {}, std::uint64_t seed = 7) : cfg_(c), rng_(seed) {}

  /// Advances the turbulence by dt at altitude h (m, positive up) and airspeed va (m/s).
  void step(double dt, double h, double va) {
    if (cfg_.windAt6m <= 0) return;
    h = std::max(h, 1.0);
    const double hf = h * 3.28084;  // the standard's formulas are in feet
    const double Lu = hf / std::pow(0.177 + 0.000823 * hf, 1.2) / 3.28084;
    const double Lw = h;
    const double sw = 0.1 * cfg_.windAt6m;
    const double su = sw / std::pow(0.177 + 0.000823 * hf, 0.4);
    const double V = std::max(va, 1.0);
    const double L[3] = {Lu, Lu, Lw};
    const double s[3] = {su, su, sw};
    for (int i = 0; i < 3; ++i) {
      const double a = std::exp(-V * dt / L[i]);
      gust_(i) = a * gust_(i) + s[i] * std::sqrt(1.0 - a * a) * rng_.gauss();
    }
  }
  /// Current wind velocity, earth frame (m/s).
  Vector3<double> velocity() const { return cfg_.mean + gust_; }

 private:
  WindConfig cfg_;
  Rng rng_;
  Vector3<double> gust_{Vector3<double>::Zero()};
};

}  // namespace mars::sim
