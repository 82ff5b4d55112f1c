#pragma once
// Campaign jobs of sensor faults (issue 19): IMU gaps and periodic losses, a failed tachometer
// per rotor (quadrotor and hexarotor, healthy IMU and under attack), GPS/compass outages during
// resilient flight (how long the resilient attitude holds, with a heading or a 3-axis
// magnetometer), compass loss, and a compass that jumps or drifts off.
#include <algorithm>
#include <cmath>
#include <string>

#include "disturbance.hpp"

namespace campaign {

/// MARS with the truth beside it for the fault trials: first alarm after fromS, whether a
/// tachometer was flagged, and the resilient estimator's tilt error (max after fromS, and the
/// first time after `errorFromS` it exceeds 5 deg). Config: the pipeline's parts.
template <int N, typename Config = MarsConfig<double, N>>
class FaultWatch : public MarsComputer<N, Cusum<double>, 250, Config> {
  using Base = MarsComputer<N, Cusum<double>, 250, Config>;

 public:
  FaultWatch(const MarsParams<double, N>& p, double fromS, double errorFromS)
      : Base(p), fromS_(fromS), errorFromS_(errorFromS) {}
  void onTruth(const RigidBodyState<double>& x, const RotorSpeeds<double, N>&) override { x_ = x; }
  void onTachometers(std::int64_t t, const RotorSpeeds<double, N>& w) override {
    Base::onTachometers(t, w);
    const MarsOutput<double>& out = this->lastOutput();
    const double ts = double(t) * 1e-6;
    nominal += out.policy.events.has(RecoveryEvent::BackToNominal) && ts > fromS_;
    alarms += out.policy.events.has(RecoveryEvent::AlarmRaised) && ts >= fromS_;
    if (ts < fromS_) return;
    if (out.alarm && firstAlarmS < 0) firstAlarmS = ts;
    if (out.health.tachometerFaults && flaggedS < 0) flaggedS = ts;
    failsafe = failsafe || out.health.failsafe;
    const Vector3<double> zr = this->pipeline().resilient().estimate().q * Vector3<double>::UnitZ();
    const Vector3<double> zt = x_.q * Vector3<double>::UnitZ();
    const double err = std::acos(std::clamp(zr.dot(zt), -1.0, 1.0)) * 180.0 / kPi;
    maxTiltErrDeg = std::max(maxTiltErrDeg, err);
    if (ts >= errorFromS_ && err > 5.0 && tiltErrAbove5S < 0) tiltErrAbove5S = ts - errorFromS_;
  }
  int nominal{0}, alarms{0};
  bool failsafe{false};
  double firstAlarmS{-1}, flaggedS{-1}, maxTiltErrDeg{0}, tiltErrAbove5S{-1};

 private:
  double fromS_, errorFromS_;
  RigidBodyState<double> x_{};
};

template <int N> MarsParams<double, N> marsParamsFor(const Airframe<double, N>& af) {
  MarsParams<double, N> p;
  p.resilient.airframe = af;
  return p;
}

template <int N, typename Config>
Row faultRow(const std::string& label, const TrialResult& r, const FaultWatch<N, Config>& fc, double faultS) {
  Row row;
  row.experiment = "faults";
  row.label = label;
  row.v["survived"] = !r.crashed;
  row.v["complete"] = r.missionComplete;
  row.v["alarm"] = fc.firstAlarmS >= 0;
  row.v["alarm_delay_s"] = fc.firstAlarmS >= 0 ? fc.firstAlarmS - faultS : -1;
  row.v["flagged"] = fc.flaggedS >= 0;
  row.v["flag_delay_s"] = fc.flaggedS >= 0 ? fc.flaggedS - faultS : -1;
  row.v["back_to_nominal"] = fc.nominal > 0;
  row.v["failsafe"] = fc.failsafe;
  row.v["max_rse_tilt_err_deg"] = fc.maxTiltErrDeg;
  row.v["rse_tilt_ok_s"] = fc.tiltErrAbove5S;  // -1: never above 5 deg
  row.v["alarms"] = fc.alarms;
  return row;
}

/// IMU packet loss from 10 s: a single gap (periodS 0) or onS of every periodS for 8 s.
inline Row imuGapJob(const std::string& mission, double gapS, double periodS, double onS, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = mission == "hover" ? 30 : 40;
  cfg.attacks[0] = periodS > 0 ? AttackConfig::imuLoss(10.0, 8.0, periodS, onS) : AttackConfig::imuLoss(10.0, gapS);
  Mission m = missionOf(mission, cfg.start, seed);
  FaultWatch<4> fc(marsParams(), 10.0, 1e9);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  const std::string what = periodS > 0 ? "loss " + sig(onS / periodS * 100) + "%" : "gap " + sig(gapS) + " s";
  return faultRow(mission + "/imu " + what, r, fc, 10.0);
}

inline const char* faultName(TachometerFaultKind k) {
  switch (k) {
    case TachometerFaultKind::Zero:
      return "zero";
    case TachometerFaultKind::Stuck:
      return "stuck";
    case TachometerFaultKind::Noisy:
      return "noisy";
    case TachometerFaultKind::Lost:
      return "lost";
    case TachometerFaultKind::None:
      break;
  }
  return "none";
}

/// One tachometer failing at 6 s (20 s flight), optionally with AR-DoS on the IMU from 5 s to 15 s.
template <int N>
Row tachometerJob(const Airframe<double, N>& af, const std::string& vehicle, const std::string& mission,
                  TachometerFaultKind kind, int rotor, bool attack, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = 20;
  cfg.tachometerFault = TachometerFault::at(kind, rotor, 6.0);
  if (attack) cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, 5.0, 10.0);
  Mission m = missionOf(mission, cfg.start, seed);
  FaultWatch<N> fc(marsParamsFor(af), attack ? 5.0 : 6.0, 6.0);
  const TrialResult r = runTrial(af, cfg, m, fc);
  return faultRow(vehicle + " " + mission + (attack ? " AR-DoS" : "") + "/tachometer " + faultName(kind), r, fc, 6.0);
}

/// What an outage in resilient flight takes away: GPS and compass, the compass alone, or GPS
/// alone with the heading kept or with a 3-axis magnetometer in place of the compass.
enum class OutageKind { GpsCompass, Compass, GpsHeading, GpsMagnetometer };

/// Resilient flight without aiding: AR-DoS from 10 s for 40 s (hover), the aiding of `kind`
/// lost from 12 s for outageS.
inline Row outageJob(double outageS, OutageKind kind, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = 12.0 + outageS + 10.0;
  cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, 10.0, 40.0);
  cfg.outage.startS = 12.0;
  cfg.outage.durationS = outageS;
  cfg.outage.gps = kind != OutageKind::Compass;
  cfg.outage.compass = kind == OutageKind::GpsCompass || kind == OutageKind::Compass;
  MarsParams<double, 4> p = marsParams();
  if (kind == OutageKind::GpsMagnetometer) withMagnetometer(cfg, p);
  Mission m = Mission::hover(cfg.start, 1.0);
  FaultWatch<4> fc(p, 12.0, 12.0);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  const char* what = kind == OutageKind::GpsCompass   ? "gps+compass"
                     : kind == OutageKind::Compass    ? "compass"
                     : kind == OutageKind::GpsHeading ? "gps"
                                                      : "magnetometer/gps";
  return faultRow(std::string(what) + " out " + sig(outageS) + " s", r, fc, 12.0);
}

/// The GPS jammed first (the heading kept), AR-DoS 0.5 s later for 20 s (from 10 s in hover, 6 s
/// in the tracking mission), the fixes back outageS after the jamming began: the residual runs
/// unaided with its band widened (MarsParams::maxUnaidedS), so the attack must still be alarmed
/// at once and the vehicle fly on the unaided resilient estimate until the fixes return.
inline Row jammedJob(const std::string& mission, double outageS, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  const double attackS = mission == "hover" ? 10.0 : 6.0;
  cfg.durationS = 45;
  cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, attackS, 20.0);
  cfg.outage.startS = attackS - 0.5;
  cfg.outage.durationS = outageS;
  cfg.outage.compass = false;
  Mission m = missionOf(mission, cfg.start, seed);
  FaultWatch<4> fc(marsParams(), attackS, attackS - 0.5);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  return faultRow("jammed " + mission + "/gps out " + sig(outageS) + " s (AR-DoS 0.5 s in)", r, fc, attackS);
}

/// Normal flight (healthy IMU) without aiding: GPS (and the compass, or not) lost for outageS
/// from 12 s in hover, 6 s in the tracking mission; what counts is that nothing alarms and the
/// vehicle flies on (the resilient estimate is unaided: the residual's band widens,
/// MarsParams::maxUnaidedS).
inline Row cleanOutageJob(const std::string& mission, double outageS, bool compassToo, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  const double startS = mission == "hover" ? 12.0 : 6.0;
  cfg.durationS = std::max(startS + outageS + 10.0, mission == "hover" ? 0.0 : 45.0);
  cfg.outage.startS = startS;
  cfg.outage.durationS = outageS;
  cfg.outage.compass = compassToo;
  Mission m = missionOf(mission, cfg.start, seed);
  FaultWatch<4> fc(marsParams(), startS, startS);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  return faultRow("normal " + mission + "/" + (compassToo ? "gps+compass" : "gps") + " out " + sig(outageS) + " s", r,
                  fc, startS);
}

/// MARS whose resilient estimator fuses late fixes at a delayed horizon (a delay line of 64
/// tachometer samples: 256 ms at 250 Hz).
using DelayedMars = DelayedMarsConfig<double, 4>;

/// A position source latencyMs late (the fixes stamped when measured): fused on arrival as if
/// current, or at the resilient estimator's delayed horizon (AidingParams::fixDelayS = the latency).
/// "random": clean random way-points with yaw steps, 90 s in 3 m/s of wind (alarms are false);
/// "random+magnetometer": the same with a 3-axis magnetometer (readings of now) in place of the
/// compass; hover and tracking: AR-DoS from 10 s (6 s in the tracking mission) for 15 s.
inline Row lateFixJob(const std::string& mission, int latencyMs, bool horizon, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.sensors.gpsLatencyUs = latencyMs * 1000;
  const bool clean = mission.rfind("random", 0) == 0;
  const double attackS = clean ? 3.0 : mission == "hover" ? 10.0 : 6.0;
  cfg.durationS = clean ? 90 : 40;
  if (clean) {
    cfg.wind = windOf(3.0, seed);
  } else {
    cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, attackS, 15.0);
  }
  Mission m =
      clean ? Mission::randomWaypoints(cfg.start, seed, 12, 10.0, 3.0, true) : missionOf(mission, cfg.start, seed);
  MarsParams<double, 4> p = marsParams();
  if (mission == "random+magnetometer") withMagnetometer(cfg, p);
  const std::string label = "late fixes " + mission + "/" + std::to_string(latencyMs) + " ms " +
                            (horizon ? "(delayed horizon)" : "(on arrival)");
  if (horizon) {
    p.resilient.aiding.fixDelayS = p.standard.aiding.fixDelayS = latencyMs * 1e-3;
    FaultWatch<4, DelayedMars> fc(p, attackS, attackS);
    const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
    return faultRow(label, r, fc, attackS);
  }
  FaultWatch<4> fc(p, attackS, attackS);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  return faultRow(label, r, fc, attackS);
}

/// A GNSS-grade position source in place of motion capture, MARS left at its motion-capture
/// sigmas (0.05 m, 0.05 m/s; AidingParams::maxFixNoiseScale learns the fixes' noise):
/// "gnss10" 10 Hz with 0.3 m and 0.1 m/s of white noise, "gnss5" 5 Hz with 0.7 m and 0.15 m/s,
/// "gnss10-velocity" 10 Hz with 0.05 m and 0.3 m/s (PX4's EKF2_GPS_V_NOISE). Clean (alarms are
/// false) or AR-DoS from 10 s (tracking and random way-points: 6 s) for 20 s, 3 m/s of wind.
inline Row gnssJob(const std::string& profile, const std::string& mission, bool attack, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.wind = windOf(3.0, seed);
  cfg.durationS = mission == "random" ? 90 : 60;
  SensorProfile& sp = cfg.sensors;
  sp.gpsHz = sp.compassHz = profile == "gnss5" ? 5 : 10;
  sp.gpsPosNoise = profile == "gnss5" ? 0.7 : profile == "gnss10" ? 0.3 : 0.05;
  sp.gpsVelNoise = profile == "gnss5" ? 0.15 : profile == "gnss10" ? 0.1 : 0.3;
  const double attackS = mission == "hover" ? 10.0 : 6.0;
  if (attack) cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, attackS, 20.0);
  Mission m = missionOf(mission, cfg.start, seed);
  FaultWatch<4> fc(marsParams(), attack ? attackS : 0.0, attackS);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  return faultRow(profile + (attack ? " AR-DoS/" : "/") + mission, r, fc, attack ? attackS : 0.0);
}

/// How a heading sensor is wrong from 20 s to 30 s: off by the angle given ("jump"), by an error
/// growing to it over the 10 s ("drift"), off by it and right again every 1.5 s ("switching"), or
/// off by half of it from 20 s and by all of it from 25 s ("jump again": a second jump on the first).
enum class HeadingFault { Jump, Drift, Switching, JumpAgain };
inline const char* headingFaultName(HeadingFault f) {
  switch (f) {
    case HeadingFault::Drift:
      return "drift";
    case HeadingFault::Switching:
      return "switching";
    case HeadingFault::JumpAgain:
      return "jump again";
    default:
      return "jump";
  }
}
/// The error (rad) of a heading sensor wrong by rad at time ts (s), as fault f.
inline double headingFaultError(HeadingFault f, double rad, double ts) {
  if (ts < 20.0 || ts >= 30.0) return 0.0;
  const double s = ts - 20.0;
  switch (f) {
    case HeadingFault::Drift:
      return rad * s / 10.0;
    case HeadingFault::Switching:
      return int(s / 1.5) % 2 == 0 ? rad : 0.0;
    case HeadingFault::JumpAgain:
      return s < 5.0 ? rad / 2 : rad;
    default:
      return rad;
  }
}

/// A compass wrong from 20 s to 30 s by deg, as fault f. Alarms are counted from 2 s (armed),
/// the fault's delay from 20 s.
class CompassFaultWatch : public FaultWatch<4> {
 public:
  CompassFaultWatch(const MarsParams<double, 4>& p, double fromS, double deg, HeadingFault f)
      : FaultWatch<4>(p, fromS, 1e9), offset_(deg * kPi / 180.0), fault_(f) {}
  void onCompass(std::int64_t t, double psi) override {
    FaultWatch<4>::onCompass(t, wrapPi(psi + headingFaultError(fault_, offset_, double(t) * 1e-6)));
  }

 private:
  double offset_;
  HeadingFault fault_;
};

/// The flights of the heading-sensor faults, in 3 m/s of wind: hover 45 s, or random way-points
/// at 3 m/s with yaw steps for 60 s; "AR-DoS": the IMU attacked from 15 s to 35 s as well.
inline TrialConfig headingFaultTrial(const std::string& mission, bool attack, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = mission == "hover" ? 45 : 60;
  cfg.wind = windOf(3.0, seed);
  if (attack) cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, 15.0, 20.0);
  return cfg;
}
inline Mission headingFaultMission(const std::string& mission, const TrialConfig& cfg) {
  return mission == "hover" ? Mission::hover(cfg.start, 1.0)
                            : Mission::randomWaypoints(cfg.start, cfg.seed, 12, 10.0, 3.0, true);
}

/// A compass fault (CompassFaultWatch) on headingFaultTrial's flights.
inline Row compassFaultJob(const std::string& mission, double deg, HeadingFault f, bool attack, std::uint64_t seed) {
  const TrialConfig cfg = headingFaultTrial(mission, attack, seed);
  Mission m = headingFaultMission(mission, cfg);
  CompassFaultWatch fc(marsParams(), attack ? 15.0 : 2.0, deg, f);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  return faultRow(
      "compass " + std::string(headingFaultName(f)) + " " + sig(deg) + " deg/" + mission + (attack ? " AR-DoS" : ""), r,
      fc, attack ? 15.0 : 20.0);
}

/// A 3-axis magnetometer's field disturbed from 20 s to 30 s: turned by deg about the vertical
/// as fault f ("turned"), or a horizontal field of deg / 90 times the earth's added ("added").
class FieldFaultWatch : public FaultWatch<4> {
 public:
  FieldFaultWatch(const MarsParams<double, 4>& p, double fromS, double deg, bool added, HeadingFault f)
      : FaultWatch<4>(p, fromS, 1e9), deg_(deg), added_(added), fault_(f) {}
  void onTruth(const RigidBodyState<double>& x, const RotorSpeeds<double, 4>& w) override {
    FaultWatch<4>::onTruth(x, w);
    q_ = x.q;
  }
  void onMagnetometer(std::int64_t t, const Vector3<double>& b) override {
    const double ts = double(t) * 1e-6;
    Vector3<double> z = b;
    if (ts >= 20.0 && ts < 30.0)
      z = added_ ? Vector3<double>(b + q_.conjugate() * Vector3<double>(0, deg_ / 90.0 * b.norm(), 0))
                 : Vector3<double>(
                       q_.conjugate() *
                       (quatExp(Vector3<double>(0, 0, headingFaultError(fault_, deg_ * kPi / 180.0, ts))) * (q_ * b)));
    FaultWatch<4>::onMagnetometer(t, z);
  }

 private:
  double deg_;
  bool added_;
  HeadingFault fault_;
  Quaternion<double> q_{Quaternion<double>::Identity()};
};

/// A magnetometer fault (FieldFaultWatch), as compassFaultJob's flights with a 3-axis
/// magnetometer in place of the compass.
inline Row fieldFaultJob(const std::string& mission, double deg, bool added, HeadingFault f, bool attack,
                         std::uint64_t seed) {
  TrialConfig cfg = headingFaultTrial(mission, attack, seed);
  MarsParams<double, 4> p = marsParams();
  withMagnetometer(cfg, p);
  Mission m = headingFaultMission(mission, cfg);
  FieldFaultWatch fc(p, attack ? 15.0 : 2.0, deg, added, f);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  const std::string how = f == HeadingFault::Jump ? "" : std::string(headingFaultName(f)) + " ";
  const std::string what = added ? "field " + sig(deg / 90.0) + " added" : "field turned " + how + sig(deg) + " deg";
  return faultRow("magnetometer " + what + "/" + mission + (attack ? " AR-DoS" : ""), r, fc, attack ? 15.0 : 20.0);
}

inline const double kImuGaps[] = {0.05, 0.1, 0.3, 1.0, 5.0};
inline const double kImuDuty[] = {0.1, 0.3, 0.5};
inline const TachometerFaultKind kTachFaults[] = {TachometerFaultKind::Zero, TachometerFaultKind::Stuck,
                                                  TachometerFaultKind::Noisy, TachometerFaultKind::Lost};
inline const double kOutages[] = {1, 2, 3, 5, 10, 20, 30};

inline void faultJobs(const Size& s, std::vector<Job>& jobs) {
  const int seeds = s.quick ? 1 : 10;
  for (const char* mission : {"hover", "tracking"}) {
    const std::string ms = mission;
    for (double g : kImuGaps)
      for (int i = 1; i <= seeds; ++i)
        jobs.push_back({"faults", ms, [ms, g, i] { return imuGapJob(ms, g, 0, 0, std::uint64_t(800 + i)); }});
    for (double d : kImuDuty)
      for (int i = 1; i <= seeds; ++i)
        jobs.push_back({"faults", ms, [ms, d, i] { return imuGapJob(ms, 0, 1.0, d, std::uint64_t(800 + i)); }});
  }
  // every rotor in turn: seed i fails rotor (i - 1) mod N
  const int quadSeeds = s.quick ? 4 : 12;
  for (const char* mission : {"hover", "tracking"})
    for (TachometerFaultKind k : kTachFaults)
      for (int i = 1; i <= quadSeeds; ++i) {
        const std::string ms = mission;
        jobs.push_back({"faults", "tach", [ms, k, i] {
                          return tachometerJob(x500<double>(), "quad", ms, k, (i - 1) % 4, false,
                                               std::uint64_t(900 + i));
                        }});
      }
  for (TachometerFaultKind k : {TachometerFaultKind::Zero, TachometerFaultKind::Lost})
    for (int i = 1; i <= quadSeeds; ++i)
      jobs.push_back({"faults", "tach", [k, i] {
                        return tachometerJob(x500<double>(), "quad", "hover", k, (i - 1) % 4, true,
                                             std::uint64_t(900 + i));
                      }});
  for (TachometerFaultKind k : kTachFaults)
    for (int i = 1; i <= (s.quick ? 6 : 12); ++i)
      jobs.push_back({"faults", "tach", [k, i] {
                        return tachometerJob(hexaX<double>(), "hexa", "hover", k, (i - 1) % 6, false,
                                             std::uint64_t(950 + i));
                      }});
  for (double d : kOutages) {
    if (s.quick && d > 5) continue;
    for (int i = 1; i <= (s.quick ? 1 : 5); ++i) {
      for (OutageKind k :
           {OutageKind::GpsCompass, OutageKind::Compass, OutageKind::GpsHeading, OutageKind::GpsMagnetometer})
        jobs.push_back({"faults", "outage", [d, k, i] { return outageJob(d, k, std::uint64_t(990 + i)); }});
    }
  }
  for (const char* mission : {"hover", "tracking"})
    for (double d : {1.0, 2.0, 3.0, 5.0}) {
      if (s.quick && d != 2) continue;
      for (int i = 1; i <= (s.quick ? 1 : 5); ++i) {
        const std::string ms = mission;
        jobs.push_back({"faults", "jammed", [ms, d, i] { return jammedJob(ms, d, std::uint64_t(2990 + i)); }});
      }
    }
  for (const char* mission : {"random", "random+magnetometer", "hover", "tracking"})
    for (const int ms : {20, 50, 100, 200})
      for (const bool horizon : {false, true}) {
        if (s.quick && ms != 100) continue;
        for (int i = 1; i <= (s.quick ? 1 : 6); ++i) {
          const std::string mi = mission;
          jobs.push_back({"faults", "late-fixes",
                          [mi, ms, horizon, i] { return lateFixJob(mi, ms, horizon, std::uint64_t(3990 + i)); }});
        }
      }
  // a jump of 30-180 deg (with and without AR-DoS); a drift to 90 deg; 90 deg on and off every
  // 1.5 s; 90 deg, then 180 deg (healthy IMU)
  const HeadingFault kFaults[] = {HeadingFault::Jump, HeadingFault::Drift, HeadingFault::Switching,
                                  HeadingFault::JumpAgain};
  for (const char* mission : {"hover", "random"})
    for (const double deg : {30.0, 90.0, 180.0})
      for (const HeadingFault f : kFaults)
        for (const bool attack : {false, true}) {
          const double only = f == HeadingFault::JumpAgain ? 180.0 : 90.0;  // the size of the other faults
          if ((f != HeadingFault::Jump && (attack || deg != only)) || (s.quick && deg != only)) continue;
          for (int i = 1; i <= (s.quick ? 1 : 6); ++i) {
            const std::string ms = mission;
            jobs.push_back({"faults", "compass", [ms, deg, f, attack, i] {
                              return compassFaultJob(ms, deg, f, attack, std::uint64_t(4990 + i));
                            }});
          }
        }
  for (const char* mission : {"hover", "random"})
    for (const double deg : {45.0, 90.0, 180.0})
      for (const bool added : {false, true})
        for (const HeadingFault f : {HeadingFault::Jump, HeadingFault::Switching, HeadingFault::JumpAgain})
          for (const bool attack : {false, true}) {
            const double only = f == HeadingFault::JumpAgain ? 180.0 : 90.0;
            if ((added && (attack || f != HeadingFault::Jump || deg == 180.0)) ||
                (f != HeadingFault::Jump && (attack || deg != only)) || (f == HeadingFault::Jump && deg == 180.0) ||
                (s.quick && (deg != only || added)))
              continue;
            for (int i = 1; i <= (s.quick ? 1 : 6); ++i) {
              const std::string ms = mission;
              jobs.push_back({"faults", "magnetometer-jump", [ms, deg, added, f, attack, i] {
                                return fieldFaultJob(ms, deg, added, f, attack, std::uint64_t(5990 + i));
                              }});
            }
          }
  for (const char* profile : {"gnss10", "gnss5", "gnss10-velocity"})
    for (const char* mission : {"hover", "tracking", "random"})
      for (const bool attack : {false, true}) {
        if (s.quick && (std::string(profile) == "gnss10-velocity" || std::string(mission) == "random")) continue;
        for (int i = 1; i <= (s.quick ? 1 : 5); ++i) {
          const std::string pr = profile, ms = mission;
          jobs.push_back(
              {"faults", "gnss", [pr, ms, attack, i] { return gnssJob(pr, ms, attack, std::uint64_t(6990 + i)); }});
        }
      }
  for (const char* mission : {"hover", "tracking"})
    for (double d : kOutages) {
      if (s.quick && d != 5 && d != 20) continue;
      for (const bool compassToo : {false, true})
        for (int i = 1; i <= (s.quick ? 1 : 3); ++i) {
          const std::string ms = mission;
          jobs.push_back({"faults", "clean-outage", [ms, d, compassToo, i] {
                            return cleanOutageJob(ms, d, compassToo, std::uint64_t(1990 + i));
                          }});
        }
    }
}

}  // namespace campaign
