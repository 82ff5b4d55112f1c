#pragma once
// Report sections of the disturbance experiments (disturbance.hpp): false alarms, stealth, wind.
#include <functional>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "disturbance.hpp"

namespace campaign {

using Num = std::function<void(const std::string&, double)>;

inline void falseAlarmSection(const std::vector<Row>& rows, std::ostream& md, const Num& num) {
  md << "## False alarms in clean flight\n\nSystem alarms raised per flight hour without any attack (every one is a "
        "false "
        "alarm), by mission and mean wind speed (Dryden turbulence of the same reference speed, direction drawn per "
        "seed). "
        "random: 12 random way-points within +-10 m (+-2 m in height) at 2 m/s with a random heading at each.\n\n"
     << "| mission | wind 0 m/s | wind 3 m/s | wind 6 m/s |\n|---|---|---|---|\n";
  double alarms = 0, hours = 0, crashed = 0;
  for (const char* mission : kMissionMix) {
    md << "| " << mission;
    for (double w : kWinds) {
      double a = 0, h = 0;
      for (const Row& r : rows)
        if (r.experiment == "falsealarm" && r.label == std::string(mission) + "/" + std::to_string(int(w))) {
          a += r.v.at("alarms");
          h += r.v.at("hours");
          crashed += r.v.at("crashed");
        }
      alarms += a;
      hours += h;
      md << " | " << a << " in " << sig(h) << " h";
    }
    md << " |\n";
  }
  md << "\nIn all: " << alarms << " system alarms in " << sig(hours) << " simulated hours ("
     << sig(hours > 0 ? alarms / hours : 0) << " per hour); " << crashed << " crashes.\n\n";
  // the 6 m/s flights again with a 3-axis magnetometer in place of the compass heading
  double magAlarms = 0, magHours = 0;
  for (const Row& r : rows)
    if (r.experiment == "falsealarm" && r.label.size() > 4 && r.label.compare(r.label.size() - 4, 4, "/mag") == 0) {
      magAlarms += r.v.at("alarms");
      magHours += r.v.at("hours");
      crashed += r.v.at("crashed");
    }
  if (magHours > 0)
    md << "The 6 m/s flights again with a 3-axis magnetometer in place of the compass heading (onMagneticField; it "
          "observes the tilt, which steady wind otherwise leaves ambiguous): "
       << magAlarms << " system alarms in " << sig(magHours) << " h.\n\n";
  num("falsealarm_magnetometer_alarms", magHours > 0 ? magAlarms : -1);
  num("falsealarm_magnetometer_hours", magHours);
  num("falsealarm_alarms", alarms);
  num("falsealarm_hours", hours);
  num("falsealarm_per_hour", hours > 0 ? alarms / hours : 0);
  num("falsealarm_crashed", crashed);
}

inline void stealthSection(const std::vector<Row>& rows, std::ostream& md, const Num& num) {
  md << "## Stealthy attacks: slow bias ramps\n\nAn additive offset on one IMU axis growing linearly from 10 s, the "
        "vehicle "
        "hovering for 90 s after. Harmless means: the true position stays within 1 m of the start and the tilt under 5 "
        "deg "
        "for all 90 s. Caught means: the system alarm rose before the vehicle deviated 1 m.\n\n"
     << "| axis | slope | detected | delay, s | bias at alarm | deviation at alarm, m | max deviation, m | max tilt, "
        "deg | verdict |\n"
     << "|---|---|---|---|---|---|---|---|---|\n";
  const char* axes[] = {"gyro x", "gyro y", "gyro z", "accel x", "accel y", "accel z"};
  int failures = 0, crashed = 0, n = 0;
  double worstUndetectedHarm = 0;
  std::map<int, double> largestUndetected;
  for (const Row& r : rows) {
    if (r.experiment != "stealth") continue;
    const int axis = std::stoi(r.label.substr(0, r.label.find('/')));
    const std::string slope = r.label.substr(r.label.find('/') + 1);
    const bool det = r.v.at("detected") > 0;
    const double devAlarm = r.v.at("deviation_at_alarm_m"), dev = r.v.at("max_deviation_m"),
                 tilt = r.v.at("max_tilt_deg");
    const bool caught = det && devAlarm <= 1.0;
    const bool harmless = !det && dev <= 1.0 && tilt <= 5.0;
    const bool ok = caught || harmless || (det && dev <= 1.0 && tilt <= 5.0);
    failures += !ok;
    crashed += r.v.at("crashed") > 0 && !det;
    ++n;
    if (!det) {
      largestUndetected[axis] = std::max(largestUndetected[axis], r.v.at("bias_at_alarm"));
      worstUndetectedHarm = std::max(worstUndetectedHarm, dev);
    }
    md << "| " << axes[axis] << " | " << slope << " | " << (det ? "yes" : "no") << " | "
       << (det ? sig(r.v.at("delay_s")) : "-") << " | " << sig(r.v.at("bias_at_alarm")) << " | "
       << (det ? sig(devAlarm) : "-") << " | " << sig(dev) << " | " << sig(tilt) << " | "
       << (caught     ? "caught"
           : harmless ? "harmless"
           : ok       ? "caught late, harmless"
                      : "FAILED")
       << " |\n";
  }
  md << "\nThe stealthy-attack bound: the largest offset that stayed undetected for the whole 90 s (gyro rad/s, "
        "accelerometer "
        "m/s^2) and the worst deviation any undetected ramp caused: ";
  if (largestUndetected.empty()) md << "every ramp was detected.";
  for (const auto& [axis, b] : largestUndetected) md << axes[axis] << " " << sig(b) << "; ";
  md << " worst undetected deviation " << sig(worstUndetectedHarm) << " m.\n\n";
  num("stealth_trials", n);
  num("stealth_failures", failures);
  num("stealth_undetected_crashes", crashed);
  num("stealth_worst_undetected_deviation_m", worstUndetectedHarm);
}

inline void windSection(const std::vector<Row>& rows, std::ostream& md, const Num& num) {
  md << "## The paper's attacks in wind\n\n3 m/s mean wind with Dryden turbulence (direction per seed). Hover: attack "
        "from 10 "
        "to 30 s of 45 s; tracking: the 10 m mission, attack from 6 s for 20 s.\n\n"
     << "| mission | attack | trials | survived | mission complete | back to the IMU | position RMSE, m | max tilt, "
        "deg |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (const char* mission : {"hover", "tracking"})
    for (AttackKind k : kMain) {
      const std::string l = std::string(mission) + "/" + toString(k);
      int n = 0;
      const double surv = meanOf(rows, "wind", l, "survived", &n);
      if (!n) continue;
      const double done = meanOf(rows, "wind", l, "complete"), back = meanOf(rows, "wind", l, "back_to_nominal");
      const double rmse = meanOf(rows, "wind", l, "position_rmse");
      md << "| " << mission << " | " << toString(k) << " | " << n << " | " << sig(surv) << " | " << sig(done) << " | "
         << sig(back) << " | " << sig(rmse) << " | " << sig(meanOf(rows, "wind", l, "max_tilt_deg")) << " |\n";
      const std::string key = std::string(mission) + "_" + toString(k);
      num("wind_survived_" + key, surv);
      num("wind_complete_" + key, done);
      num("wind_back_to_nominal_" + key, back);
      num("wind_position_rmse_" + key, rmse);
    }
  md << "\nThe paper's real X500 in 3 m/s wind under AR-DoS: position RMSE 0.473 m.\n\n";
}

}  // namespace campaign
