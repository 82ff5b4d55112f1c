#pragma once
// Campaign jobs off the happy path (issue 18): false alarms in clean flight over a mission mix
// and winds, stealthy bias ramps, and the paper's attacks in wind with turbulence.
#include <algorithm>
#include <cmath>
#include <string>

#include "jobs.hpp"

namespace campaign {

inline std::string sig(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

/// A 3-axis magnetometer in place of the compass heading, at a site other than MarsParams'
/// default, told to MARS as a user would from a world magnetic model.
inline void withMagnetometer(TrialConfig& cfg, MarsParams<double, 4>& p) {
  cfg.sensors.magnetometer = true;
  cfg.sensors.magInclinationDeg = 66.9;
  cfg.sensors.magDeclinationDeg = 2.4;
  p.magnetometer.earthField = earthMagneticField(66.9 * kPi / 180.0, 2.4 * kPi / 180.0);
}

/// MARS with the truth beside it: counts alarms, and records the true deviation from the
/// start point, the true tilt and the first alarm after a given time.
class WatchedMars : public MarsComputer<4> {
 public:
  explicit WatchedMars(double watchFromS = 0, const MarsParams<double, 4>& p = marsParams())
      : MarsComputer<4>(p), fromS_(watchFromS) {}
  void onTruth(const RigidBodyState<double>& x, const RotorSpeeds<double, 4>&) override { x_ = x; }
  void onTachometers(std::int64_t t, const RotorSpeeds<double, 4>& w) override {
    MarsComputer<4>::onTachometers(t, w);
    const auto& out = lastOutput();
    raised += out.policy.events.has(RecoveryEvent::AlarmRaised);
    nominal += out.policy.events.has(RecoveryEvent::BackToNominal);
    const double ts = double(t) * 1e-6;
    if (ts < fromS_) {
      start_ = x_.p;
      return;
    }
    const Vector3<double> zb = x_.q * Vector3<double>::UnitZ();
    const double tilt = std::acos(std::clamp(zb.z(), -1.0, 1.0));
    const double dev = (x_.p - start_).norm();
    maxTilt = std::max(maxTilt, tilt);
    maxDeviation = std::max(maxDeviation, dev);
    if (out.alarm && firstAlarmS < 0) {
      firstAlarmS = ts;
      deviationAtAlarm = maxDeviation;
    }
  }
  int raised{0}, nominal{0};
  double firstAlarmS{-1}, maxTilt{0}, maxDeviation{0}, deviationAtAlarm{-1};

 private:
  double fromS_;
  RigidBodyState<double> x_{};
  Vector3<double> start_{Vector3<double>::Zero()};
};

/// Mean wind of the given speed from a direction drawn from the seed, with Dryden turbulence.
inline WindConfig windOf(double speed, std::uint64_t seed) {
  WindConfig w;
  const double dir = 2.0 * kPi * std::fmod(double(seed) * 0.6180339887498949, 1.0);
  w.mean = Vector3<double>(speed * std::cos(dir), speed * std::sin(dir), 0.0);
  w.windAt6m = speed;
  return w;
}

inline Mission missionOf(const std::string& name, const Vector3<double>& p0, std::uint64_t seed) {
  if (name == "tracking") return Mission::trackingX(p0);
  if (name == "square") return Mission::square(p0);
  if (name == "random") return Mission::randomWaypoints(p0, seed);
  return Mission::hover(p0, 1.0);
}

/// Clean flight: system alarms of one mission in wind (all of them are false alarms); with the
/// magnetometer, a 3-axis magnetometer replaces the compass heading (label suffix "/mag").
inline Row falseAlarmJob(const std::string& mission, double windSpeed, std::uint64_t seed, double seconds,
                         bool magnetometer = false) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = seconds;
  cfg.wind = windOf(windSpeed, seed);
  MarsParams<double, 4> p = marsParams();
  if (magnetometer) withMagnetometer(cfg, p);
  Mission m = missionOf(mission, cfg.start, seed);
  WatchedMars fc(0, p);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  Row row;
  row.experiment = "falsealarm";
  row.label = mission + "/" + std::to_string(int(windSpeed)) + (magnetometer ? "/mag" : "");
  row.v["alarms"] = fc.raised;
  row.v["hours"] = r.simulatedS / 3600.0;
  row.v["crashed"] = r.crashed;
  row.v["max_tilt_deg"] = fc.maxTilt * 180.0 / kPi;
  return row;
}

/// A bias ramp on one IMU axis from 10 s, hovering for 90 s after it starts.
inline Row stealthJob(int axis, double slope, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = 100;
  cfg.attacks[0] = AttackConfig::biasRamp(axis, slope, 10.0);
  Mission m = Mission::hover(cfg.start, 1.0);
  WatchedMars fc(10.0);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  Row row;
  row.experiment = "stealth";
  row.label = std::to_string(axis) + "/" + sig(slope);
  row.v["detected"] = fc.firstAlarmS >= 0;
  row.v["delay_s"] = fc.firstAlarmS >= 0 ? fc.firstAlarmS - 10.0 : -1;
  row.v["deviation_at_alarm_m"] = fc.deviationAtAlarm;
  row.v["max_deviation_m"] = fc.maxDeviation;
  row.v["max_tilt_deg"] = fc.maxTilt * 180.0 / kPi;
  row.v["crashed"] = r.crashed;
  row.v["bias_at_alarm"] = fc.firstAlarmS >= 0 ? slope * (fc.firstAlarmS - 10.0) : slope * 90.0;
  return row;
}

/// The paper's attacks in 3 m/s wind with turbulence: hover (attack 10-30 s, 45 s) or the
/// 10 m tracking mission (attack from 6 s for 20 s, 60 s).
inline Row windAttackJob(const std::string& mission, AttackKind kind, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.wind = windOf(3.0, seed);
  const bool hover = mission == "hover";
  cfg.durationS = hover ? 45 : 60;
  cfg.attacks[0] = AttackConfig::paper(kind, hover ? 10.0 : 6.0, 20.0);
  Mission m = missionOf(mission, cfg.start, seed);
  WatchedMars fc;
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  Row row;
  row.experiment = "wind";
  row.label = mission + "/" + toString(kind);
  row.v["crashed"] = r.crashed;
  row.v["survived"] = !r.crashed;
  row.v["complete"] = r.missionComplete;
  row.v["position_rmse"] = r.positionRmse;
  row.v["back_to_nominal"] = fc.nominal > 0;
  row.v["max_tilt_deg"] = fc.maxTilt * 180.0 / kPi;
  return row;
}

inline const char* const kMissionMix[] = {"hover", "tracking", "square", "random"};
inline const double kWinds[] = {0.0, 3.0, 6.0};
/// Bias-ramp slopes per axis kind: gyro rad/s per s, accelerometer m/s^2 per s (three decades).
inline const double kGyroSlopes[] = {1e-4, 1e-3, 1e-2, 1e-1};
inline const double kAccelSlopes[] = {1e-3, 1e-2, 1e-1, 1.0};

inline void disturbanceJobs(const Size& s, std::vector<Job>& jobs) {
  for (const char* mission : kMissionMix)
    for (double wind : kWinds)
      for (int i = 1; i <= s.falseAlarmSeeds; ++i) {
        const std::string ms = mission;
        const double secs = s.falseAlarmSeconds;
        jobs.push_back(
            {"falsealarm", ms, [ms, wind, i, secs] { return falseAlarmJob(ms, wind, std::uint64_t(500 + i), secs); }});
        if (wind == 6.0)  // the same flights with a 3-axis magnetometer for the heading (it observes the tilt)
          jobs.push_back({"falsealarm", ms + "/mag",
                          [ms, wind, i, secs] { return falseAlarmJob(ms, wind, std::uint64_t(500 + i), secs, true); }});
      }
  for (int axis = 0; axis < 6; ++axis)
    for (int j = 0; j < 4; ++j) {
      if (s.quick && (j == 1 || j == 2)) continue;  // quick: the ends of the sweep
      const double slope = axis < 3 ? kGyroSlopes[j] : kAccelSlopes[j];
      for (int i = 1; i <= s.stealthSeeds; ++i)
        jobs.push_back(
            {"stealth", "ramp", [axis, slope, i] { return stealthJob(axis, slope, std::uint64_t(600 + i)); }});
    }
  for (const char* mission : {"hover", "tracking"})
    for (AttackKind k : kMain)
      for (int i = 1; i <= s.windSeeds; ++i) {
        if (s.quick && k != AttackKind::AcousticDoS && i > 1) continue;
        const std::string ms = mission;
        jobs.push_back({"wind", ms, [ms, k, i] { return windAttackJob(ms, k, std::uint64_t(700 + i)); }});
      }
}

}  // namespace campaign
