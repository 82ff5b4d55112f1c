#pragma once
// Report section of the attack-shape experiment (shapes.hpp).
#include <algorithm>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "shapes.hpp"

namespace campaign {

inline void shapesSection(const std::vector<Row>& rows, std::ostream& md,
                          const std::function<void(const std::string&, double)>& num) {
  md << "## Attack shapes off the paper's four\n\nEach from 10 s for 20 s of a 60 s flight: hover, the 10 m tracking "
        "mission and 12 random way-points, in still air and in 3 m/s of mean wind with Dryden turbulence (quick: "
        "hover and tracking in wind). Complete: the hover and tracking missions (random way-points take longer than "
        "60 s). Back: the policy returned to the IMU after the attack.\n\n"
     << "| attack | trials | alarmed | worst delay, s | survived | complete | back to the IMU | worst position RMSE "
        "(hover, tracking), m | max tilt, deg |\n"
     << "|---|---|---|---|---|---|---|---|---|\n";
  const std::vector<AttackShape> shapes = attackShapes();
  int trials = 0, crashed = 0, missed = 0, incomplete = 0, notBack = 0;
  double worstDelay = 0, worstSignalDelay = 0;  // the latter: resonance and saturation (a signal on every sample)
  for (std::size_t k = 0; k < shapes.size(); ++k) {
    const std::string prefix = std::to_string(k) + "/";
    int n = 0, alarmed = 0, survived = 0, done = 0, doneOf = 0, back = 0;
    double delay = 0, rmse = 0, tilt = 0;
    for (const Row& r : rows) {
      if (r.experiment != "shapes" || r.label.compare(0, prefix.size(), prefix) != 0) continue;
      ++n;
      const bool det = r.v.at("detected") > 0;
      alarmed += det;
      if (det) delay = std::max(delay, r.v.at("delay_s"));
      survived += r.v.at("survived") > 0;
      back += r.v.at("back_to_nominal") > 0;
      tilt = std::max(tilt, r.v.at("max_tilt_deg"));
      if (r.label.find("/random/") == std::string::npos) {
        ++doneOf;
        done += r.v.at("complete") > 0;
        rmse = std::max(rmse, r.v.at("position_rmse"));
      }
    }
    if (!n) continue;
    trials += n;
    crashed += n - survived;
    missed += n - alarmed;
    incomplete += doneOf - done;
    notBack += n - back;
    worstDelay = std::max(worstDelay, delay);
    const AttackKind kind = shapes[k].attack.kind;
    if (kind != AttackKind::EmiBitFlip && kind != AttackKind::EmiPacketHold)
      worstSignalDelay = std::max(worstSignalDelay, delay);
    md << "| " << shapes[k].name << " | " << n << " | " << alarmed << " | " << sig(delay) << " | " << survived << " | "
       << done << " of " << doneOf << " | " << back << " | " << sig(rmse) << " | " << sig(tilt) << " |\n";
  }
  md << "\nIn all: " << trials << " trials, " << crashed << " crashed, " << missed << " attacks never alarmed, "
     << incomplete << " hover or tracking missions incomplete, " << notBack
     << " flights not back to the IMU; worst alarm delay " << sig(worstDelay) << " s, " << sig(worstSignalDelay)
     << " s for the resonance and saturation shapes (a signal on every sample; rare bit flips are point anomalies "
        "the sliding window has to count, held packets a signal that only drifts away from the truth).\n\n";
  num("shapes_trials", trials);
  num("shapes_crashed", crashed);
  num("shapes_missed", missed);
  num("shapes_incomplete", incomplete);
  num("shapes_not_back", notBack);
  num("shapes_worst_delay_s", worstDelay);
  num("shapes_worst_signal_delay_s", worstSignalDelay);
}

}  // namespace campaign
