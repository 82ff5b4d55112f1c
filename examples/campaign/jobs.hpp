#pragma once
// Campaign jobs: each experiment is split into independent trials ("jobs") that return one
// row of named numbers; aggregation only reads rows, so shards can run anywhere and be merged.
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <mars/mars.hpp>
#include <mars/sim.hpp>

namespace campaign {
using namespace mars;
using namespace mars::sim;

struct Row {
  std::string experiment, label;  // e.g. "hover", "MARS/AR-DoS"
  std::map<std::string, double> v;
};

struct Job {
  std::string experiment, label;
  std::function<Row()> run;
};

struct Size {
  bool quick{true};
  int detectionSets{10}, hoverMissions{10}, trackingMissions{3};
  double estimationSeconds{1000};
  int falseAlarmSeeds{15};        ///< per mission and wind speed
  double falseAlarmSeconds{300};  ///< per trial (full: 4 missions x 3 winds x 15 x 300 s = 15 h)
  int stealthSeeds{3}, windSeeds{10};
  int shapeSeeds{5};  ///< per attack shape, mission and wind (shapes.hpp)
  std::string outDir{"report"};
};

inline const AttackKind kMain[] = {AttackKind::AcousticDoS, AttackKind::AcousticSideSwing, AttackKind::AcousticSwitch,
                                   AttackKind::EmiSaturation};

/// --wind-prior: the RSE's initial horizontal wind sigma, m/s (0: the library default).
inline double gWindPrior = 0;
/// --wind-density: the RSE's horizontal wind density, m/s/sqrt(s) (0: the library default).
inline double gWindDensity = 0;

inline MarsParams<double, 4> marsParams() {
  MarsParams<double, 4> p;
  p.resilient.airframe = x500<double>();
  if (gWindPrior > 0) p.resilient.disturbance.windInit = Vector3<double>(gWindPrior, gWindPrior, 0);
  if (gWindDensity > 0) p.resilient.disturbance.wind.template head<2>().setConstant(gWindDensity);
  return p;
}

inline double meanOf(const std::vector<Row>& rows, const std::string& exp, const std::string& label,
                     const std::string& key, int* count = nullptr) {
  double s = 0;
  int n = 0;
  for (const Row& r : rows)
    if (r.experiment == exp && r.label == label && r.v.count(key)) {
      s += r.v.at(key);
      ++n;
    }
  if (count) *count = n;
  return n ? s / n : 0;
}

/// Threshold grids of the three detectors for the ROC sweep (log-spaced).
inline std::vector<double> grid(double lo, double hi, int n) {
  std::vector<double> g;
  for (int i = 0; i < n; ++i) g.push_back(lo * std::pow(hi / lo, double(i) / (n - 1)));
  return g;
}
inline const std::vector<double>& marsGrid() {
  static const auto g = grid(0.5, 5000.0, 40);
  return g;
}
inline const std::vector<double>& stdCusumGrid() {
  static const auto g = grid(0.5, 5000.0, 40);
  return g;
}
inline const std::vector<double>& chiGrid() {
  static const auto g = grid(5.0, 1e6, 40);
  return g;
}

}  // namespace campaign
