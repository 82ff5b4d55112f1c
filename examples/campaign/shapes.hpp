#pragma once
// Campaign jobs: attack shapes off the paper's four profiles (one IMU sensor only, weak or
// low-frequency resonance, bursts, a rare bit flip, held packets), in still air and in wind,
// hovering, tracking and flying random way-points. Each is judged as a user would: alarmed, how
// fast, survived, mission complete, back to the IMU after the attack.
#include <string>
#include <vector>

#include "disturbance.hpp"

namespace campaign {

struct AttackShape {
  std::string name;
  AttackConfig attack;
};

/// The shapes, each from 10 s for 20 s.
inline std::vector<AttackShape> attackShapes() {
  std::vector<AttackShape> s;
  const auto dos = [] { return AttackConfig::paper(AttackKind::AcousticDoS, 10.0, 20.0); };
  AttackConfig a = dos();
  a.onAccel = false;
  s.push_back({"AR-DoS, gyroscope only", a});
  a = dos();
  a.onGyro = false;
  s.push_back({"AR-DoS, accelerometer only", a});
  for (double hz : {0.5, 2.0, 8.0, 30.0}) {  // aliased close to the vehicle's own motion, 1 rad/s and 5 m/s^2
    a = dos();
    a.aliasedHz = hz;
    a.gyroAmplitude = 1.0;
    a.accelAmplitude = 5.0;
    s.push_back({"AR-DoS at " + sig(hz) + " Hz, 1 rad/s, 5 m/s^2", a});
  }
  for (double g : {0.2, 0.5}) {  // weak: a fiftieth and a twentieth of the paper's amplitudes
    a = dos();
    a.gyroAmplitude = g;
    a.accelAmplitude = 10.0 * g;
    s.push_back({"AR-DoS, " + sig(g) + " rad/s, " + sig(10.0 * g) + " m/s^2", a});
  }
  const double bursts[][2] = {{0.5, 0.1}, {2.0, 0.3}, {4.0, 2.0}};  // period, on (s)
  for (const auto& b : bursts) {
    a = dos();
    a.burstPeriodS = b[0];
    a.burstOnS = b[1];
    s.push_back({"AR-DoS bursts, " + sig(b[1]) + " s of every " + sig(b[0]) + " s", a});
  }
  a = AttackConfig::paper(AttackKind::AcousticSideSwing, 10.0, 20.0);
  a.onAccel = false;
  a.gyroAmplitude = 1.0;
  s.push_back({"AR-Side-Swing, gyroscope only, 1 rad/s", a});
  a = AttackConfig::paper(AttackKind::AcousticSwitch, 10.0, 20.0);
  a.onGyro = false;
  a.accelAmplitude = 5.0;
  s.push_back({"AR-Switch, accelerometer only, 5 m/s^2", a});
  a = AttackConfig::paper(AttackKind::EmiSaturation, 10.0, 20.0);
  a.onAccel = false;
  s.push_back({"EMI-Saturation, gyroscope only", a});
  a = AttackConfig::paper(AttackKind::EmiBitFlip, 10.0, 20.0);
  a.bitFlipProbability = 0.002;
  s.push_back({"EMI bit flips, 0.2% of samples", a});
  s.push_back({"EMI packet hold", AttackConfig::paper(AttackKind::EmiPacketHold, 10.0, 20.0)});
  return s;
}

inline const char* const kShapeMissions[] = {"hover", "tracking", "random"};
inline const double kShapeWinds[] = {0.0, 3.0};

/// One shape on one mission and wind (Dryden turbulence), 60 s.
inline Row shapeJob(int shape, const std::string& mission, double wind, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = 60;
  cfg.wind = windOf(wind, seed);
  cfg.attacks[0] = attackShapes()[std::size_t(shape)].attack;
  Mission m = missionOf(mission, cfg.start, seed);
  WatchedMars fc(cfg.attacks[0].startS);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  Row row;
  row.experiment = "shapes";
  row.label = std::to_string(shape) + "/" + mission + "/" + std::to_string(int(wind));
  row.v["survived"] = !r.crashed;
  row.v["complete"] = r.missionComplete;
  row.v["detected"] = fc.firstAlarmS >= 0;
  row.v["delay_s"] = fc.firstAlarmS >= 0 ? fc.firstAlarmS - cfg.attacks[0].startS : -1;
  row.v["back_to_nominal"] = fc.nominal > 0;
  row.v["position_rmse"] = r.positionRmse;
  row.v["max_tilt_deg"] = fc.maxTilt * 180.0 / kPi;
  return row;
}

inline void shapeJobs(const Size& s, std::vector<Job>& jobs) {
  const int shapes = int(attackShapes().size());
  for (int k = 0; k < shapes; ++k)
    for (const char* mission : kShapeMissions)
      for (double wind : kShapeWinds) {
        if (s.quick && (wind == 0.0 || std::string(mission) == "random")) continue;  // quick: hover, tracking, 3 m/s
        for (int i = 1; i <= s.shapeSeeds; ++i) {
          const std::string ms = mission;
          jobs.push_back({"shapes", ms, [k, ms, wind, i] { return shapeJob(k, ms, wind, std::uint64_t(800 + i)); }});
        }
      }
}

}  // namespace campaign
