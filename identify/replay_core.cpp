#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include <mars/mars.hpp>
#include <mars/sim/attacks.hpp>

#include "replay.hpp"

namespace mars::identify {

namespace {

constexpr double kRad2Deg = 180.0 / kPi;

/// Linear interpolation of stream s at time t from row hint on (hint advanced; t non-decreasing).
void sampleAt(const Stream& s, double t, std::size_t& hint, double* out) {
  while (hint + 1 < s.size() && s.t[hint + 1] <= t) ++hint;
  const std::size_t a = hint, b = std::min(hint + 1, s.size() - 1);
  const double w = (b == a || s.t[b] <= s.t[a]) ? 0.0 : std::clamp((t - s.t[a]) / (s.t[b] - s.t[a]), 0.0, 1.0);
  for (int k = 0; k < s.dim; ++k) out[k] = (1 - w) * s.at(a, k) + w * s.at(b, k);
}

std::int64_t toUs(double t) { return std::int64_t(std::llround(t * 1e6)); }

double tiltOf(const Quaternion<double>& q) {
  const Vector3<double> z = q * Vector3<double>::UnitZ();
  return std::acos(std::clamp(z.z(), -1.0, 1.0)) * kRad2Deg;
}
/// Angle between the body z axes of two attitudes (deg): the tilt error, heading aside.
double tiltError(const Quaternion<double>& a, const Quaternion<double>& b) {
  const Vector3<double> za = a * Vector3<double>::UnitZ(), zb = b * Vector3<double>::UnitZ();
  return std::acos(std::clamp(za.dot(zb), -1.0, 1.0)) * kRad2Deg;
}

sim::AttackKind attackKind(const std::string& name) {
  if (name == "ar-dos") return sim::AttackKind::AcousticDoS;
  if (name == "side-swing") return sim::AttackKind::AcousticSideSwing;
  if (name == "switching") return sim::AttackKind::AcousticSwitch;
  if (name == "emi") return sim::AttackKind::EmiPacketDrop;
  return sim::AttackKind::None;
}

template <int N>
Error run(const FlightLog& log, const VehicleModel& veh, const io::CoefficientSet& c, const ReplayOptions& opt,
          ReplayResult& out) {
  // the airframe: the vehicle description, the file's coefficients and geometry on top
  Airframe<double, N> af;
  af.mass = veh.perUnitMass ? 1.0 : veh.massKg;  // per-kg coefficients: a 1 kg vehicle has the same dynamics
  af.inertia = veh.inertia;
  for (int i = 0; i < N; ++i) af.rotors[std::size_t(i)] = veh.rotors[std::size_t(i)];
  double maxSpeed = 0;
  for (double w : log.rotorSpeed.v) maxSpeed = std::max(maxSpeed, w);
  af.motor.maxSpeed = std::max(1.0, 1.1 * maxSpeed);
  MarsParams<double, N> p;
  io::ApplyOptions ao;
  ao.takeInertia = true;
  std::string err;
  if (!io::applyCoefficients(c, af, p.resilient.compensation, &err, ao)) return {err};
  p.resilient.airframe = af;
  p.resilient.tachometerDelayS = c.rotorDelayS;  // the delay the fit aligned the rotor speeds by
  // the vehicle's own model error, not the simulator-grade defaults (io::applyModelError)
  out.modelError = opt.modelError && io::applyModelError(c, p.resilient.processNoise);
  // ... and the IMU residual's floors to the vehicle's IMU noise and force-model error (io::applyResidualFloor)
  out.residualFloor = opt.modelError && io::applyResidualFloor(c, p.residualScale);
  p.resilient.disturbance.stillAir = opt.stillAir;

  // the first in-air segment
  const Stream& W = log.rotorSpeed;
  std::vector<double> mean(W.size(), 0.0);
  for (std::size_t i = 0; i < W.size(); ++i) {
    for (int r = 0; r < N; ++r) mean[i] += W.at(i, r) / N;
  }
  std::vector<double> sorted = mean;
  std::sort(sorted.begin(), sorted.end());
  const double p95 =
      sorted.empty() ? 0 : sorted[std::min(sorted.size() - 1, std::size_t(0.95 * double(sorted.size())))];
  std::size_t i0 = 0;
  while (i0 < W.size() && !(mean[i0] > 0.3 * p95)) ++i0;
  // to the last in-air sample: dips below the threshold in between are manoeuvres (flips, drops), not landings
  std::size_t i1 = W.size();
  while (i1 > i0 && !(mean[i1 - 1] > 0.3 * p95)) --i1;
  if (i0 >= W.size() || i1 - i0 < 10 || !(p95 > 1))
    return {"no in-air segment (the rotors never reach 30% of their 95th percentile)"};
  // leave 0.3 s after take-off for the rotors and the on-board estimate to settle
  const double tStart = W.t[i0] + 0.3;
  double tEnd = W.t[i1 - 1];
  // A log that starts on the ground (rotors below the in-air threshold first) ends its replay at
  // touchdown: the first return within landingHeightM of the take-off height after climbing
  // minClimbM above it. Ground contact is outside the rotor model, and an autopilot stops
  // detection there (its land detector): on the shared 5-inch flights both alarms under 30 deg of
  // tilt were the touchdown impact (acc_z -25 and -37 m/s^2).
  if (i0 > 0 && opt.landingHeightM > 0 && !log.position.empty()) {
    std::size_t h = 0;
    double p3[3];
    sampleAt(log.position, W.t[i0], h, p3);
    const double ground = p3[2];  // NED: height above the take-off point is ground - z
    bool climbed = false;
    for (std::size_t k = 0; k < log.position.size(); ++k) {
      const double tk = log.position.t[k];
      if (tk < tStart) continue;
      if (tk > tEnd) break;
      const double height = ground - log.position.at(k, 2);
      climbed = climbed || height >= opt.minClimbM;
      if (climbed && height < opt.landingHeightM) {
        tEnd = tk;
        out.touchdownS = tk;
        break;
      }
    }
  }
  if (!(tEnd > tStart + 1.0)) return {"the in-air segment is shorter than 1.3 s"};
  out.startS = tStart;
  out.endS = tEnd;

  Mars<double, N> mars(p);
  std::size_t hv = 0, hp = 0, hq = 0, ha = 0;
  auto stateAt = [&](double t, Vector3<double>& pos, Vector3<double>& vel, Quaternion<double>& q) {
    double v3[3], p3[3], q4[4];
    sampleAt(log.velocity, t, hv, v3);
    sampleAt(log.position, t, hp, p3);
    sampleAt(log.attitude, t, hq, q4);
    pos = Vector3<double>(p3[0], p3[1], p3[2]);
    vel = Vector3<double>(v3[0], v3[1], v3[2]);
    q = Quaternion<double>(q4[0], q4[1], q4[2], q4[3]).normalized();
  };
  // start
  std::size_t ig = 0;
  while (ig < log.gyro.size() && log.gyro.t[ig] < tStart) ++ig;
  if (ig >= log.gyro.size()) return {"no gyro samples in the air"};
  {
    Estimate<double> e0;
    Quaternion<double> q;
    stateAt(log.gyro.t[ig], e0.p, e0.v, q);
    e0.q = q;
    e0.Omega = Vector3<double>(log.gyro.at(ig, 0), log.gyro.at(ig, 1), log.gyro.at(ig, 2));
    e0.timeUs = toUs(log.gyro.t[ig]);
    e0.valid = true;
    const Status s = mars.initialize(e0);
    if (s != Status::Ok) return {std::string("the pipeline refused the initial state: ") + toString(s)};
  }
  std::size_t iw = 0;
  while (iw < W.size() && W.t[iw] <= log.gyro.t[ig]) ++iw;
  double lastFix = -1e300;
  const double fixPeriod = 1.0 / opt.aidingHz;
  const sim::AttackKind kind = attackKind(opt.attack);
  sim::AttackConfig ac = sim::AttackConfig::paper(kind, tStart + opt.injectAfterS, opt.injectForS);
  sim::AttackInjector attack(ac, sim::SensorProfile::sitl(), 11);
  if (kind != sim::AttackKind::None) out.attackStartS = opt.injectAfterS;

  std::string& csv = out.csv;
  csv =
      "t_s,ref_tilt_deg,rse_tilt_err_deg,std_tilt_err_deg,rse_rate_err_rad_s,score,anomaly,detection_rate,alarm,mode,"
      "rse_health,std_health,attack,wind_n,wind_e,dtau_x,dtau_y,dtau_z,detecting,dforce_x,dforce_y,dforce_z,"
      "z_gyro_x,z_gyro_y,z_gyro_z,z_acc_x,z_acc_y,z_acc_z,rse_rate_x,rse_rate_y,rse_rate_z,rse_tilt_sigma_deg,"
      "fix_noise_scale\n";
  std::vector<double> errAll, errHover;
  // the tilt error over the RSE's own tilt sigma (consistency of its attitude covariance)
  double zSqHover = 0, zSqElse = 0;
  std::size_t nElse = 0, beyond3 = 0;
  double rateSq = 0;
  bool prevAlarm = false, above30 = false, wasAttacked = false;
  double above30Since = 0;
  bool flaggedThisEpisode = false, missedThisEpisode = false;
  std::int64_t index = 0;
  double prevT = log.gyro.t[ig];
  for (; ig < log.gyro.size() && log.gyro.t[ig] <= tEnd; ++ig) {
    const double t = log.gyro.t[ig];
    const std::int64_t tu = toUs(t);
    for (; iw < W.size() && W.t[iw] <= t; ++iw) {
      RotorSpeeds<double, N> w;
      for (int r = 0; r < N; ++r) w(r) = W.at(iw, r);
      (void)mars.onTachometers(toUs(W.t[iw]), w);  // a refused sample is the pipeline's business: counted in health
    }
    Vector3<double> pos, vel;
    Quaternion<double> qRef;
    stateAt(t, pos, vel, qRef);
    if (t >= lastFix + fixPeriod) {
      const std::uint32_t jumps = mars.resilient().fixJumps();
      const Status fs = mars.onPositionVelocity(tu, pos, vel).resilient;
      const bool jumped = mars.resilient().fixJumps() != jumps;
      out.fixJumps += jumped;
      out.reacquisitions += fs == Status::Reanchored && !jumped;
      out.nonlinearFixes += fs == Status::Nonlinear;
      (void)mars.onHeading(tu, yawOf(qRef));
      lastFix = t;
    }
    sim::ImuReading imu;
    imu.timeUs = tu;
    imu.index = index++;
    imu.gyro = Vector3<double>(log.gyro.at(ig, 0), log.gyro.at(ig, 1), log.gyro.at(ig, 2));
    if (!log.accel.empty()) {
      double a3[3];
      sampleAt(log.accel, t, ha, a3);
      imu.accel = Vector3<double>(a3[0], a3[1], a3[2]);
    } else {
      imu.accel = qRef.conjugate() * Vector3<double>(0, 0, -kGravity<double>);
    }
    const bool attacked = attack.active(tu);
    if (attacked && !wasAttacked && prevAlarm) out.alarmBeforeAttack = true;
    wasAttacked = wasAttacked || attacked;
    const bool delivered = attacked ? attack.apply(imu) : true;
    if (delivered) (void)mars.onImu(tu, imu.gyro, imu.accel);
    const MarsOutput<double> o = mars.step(tu);
    // each IMU axis's residual against the prediction this sample was judged by, over its own
    // predicted standard deviation (which axis tripped an alarm); 0 while there is none
    Eigen::Matrix<double, 6, 1> z = Eigen::Matrix<double, 6, 1>::Zero();
    if (delivered && mars.residual().ready()) {
      const auto& res = mars.residual();
      const ImuResidual<double> r = res.compute(imu.gyro, imu.accel);
      const Eigen::Matrix<double, 6, 6>& S = res.prediction().covariance;
      for (int k = 0; k < 3; ++k) {
        z(k) = r.gyro(k) / std::sqrt(S(k, k) + res.scale().gyro(k) * res.scale().gyro(k));
        z(3 + k) = r.accel(k) / std::sqrt(S(3 + k, 3 + k) + res.scale().accel(k) * res.scale().accel(k));
      }
    }

    const double rel = t - tStart;
    const Estimate<double> rse = mars.resilient().estimate();
    const Estimate<double> stdE = mars.standard().estimate();
    const double refTilt = tiltOf(qRef);
    const double err = tiltError(rse.q, qRef), errStd = tiltError(stdE.q, qRef);
    const Vector3<double> gyroTrue(log.gyro.at(ig, 0), log.gyro.at(ig, 1), log.gyro.at(ig, 2));
    const double rateErr = (rse.Omega - gyroTrue).norm();
    errAll.push_back(err);
    if (refTilt < opt.nearHoverTiltDeg) errHover.push_back(err);
    // the body x and y components of the attitude error tilt the body z axis: E|tilt|^2 = P_xx + P_yy
    const auto& P = mars.resilient().covariance();
    constexpr int a = DisturbedNavState<double>::kAtt;
    const double tiltSigma = std::sqrt(std::max(P(a, a) + P(a + 1, a + 1), 0.0)) * 180.0 / kPi;
    const double zt = tiltSigma > 0 ? err / tiltSigma : 0.0;
    (refTilt < opt.nearHoverTiltDeg ? zSqHover : zSqElse) += zt * zt;
    nElse += refTilt < opt.nearHoverTiltDeg ? 0 : 1;
    beyond3 += zt > 3 ? 1 : 0;
    rateSq += rateErr * rateErr;
    if (err > 10 && out.firstTiltErr10S < 0) out.firstTiltErr10S = rel;
    if (err > 30 && out.firstTiltErr30S < 0) out.firstTiltErr30S = rel;
    const bool diverged = o.health.resilient == Health::Diverged;
    if (err > opt.divergedTiltDeg && !above30) {
      above30 = true;
      above30Since = rel;
      flaggedThisEpisode = false;
      missedThisEpisode = false;
      ++out.divergenceEpisodes;
    }
    if (above30 && diverged && !flaggedThisEpisode) {
      flaggedThisEpisode = true;
      if (rel - above30Since <= opt.flagWithinS) ++out.divergenceFlagged;
      out.worstFlagDelayS = std::max(out.worstFlagDelayS, rel - above30Since);
    }
    if (above30 && !flaggedThisEpisode && rel - above30Since > opt.flagWithinS) {
      if (!missedThisEpisode) ++out.divergenceMissed;
      missedThisEpisode = true;
      out.worstFlagDelayS = std::max(out.worstFlagDelayS, rel - above30Since);
    }
    if (err < opt.divergedTiltDeg) above30 = false;
    if (o.alarm && !prevAlarm) {
      ++out.alarmsTotal;
      if (refTilt < opt.alarmTiltDeg) ++out.alarmsUnderTilt;
      if (out.firstAlarmS < 0) out.firstAlarmS = rel;
      if (out.attackStartS >= 0 && !out.alarmBeforeAttack && out.alarmLatencyS < 0 && rel >= out.attackStartS - 1e-9)
        out.alarmLatencyS = rel - out.attackStartS;
    }
    prevAlarm = o.alarm;
    out.modeSeconds[int(o.policy.mode) & 3] += t - prevT;
    out.detectingS += o.health.detecting ? t - prevT : 0.0;
    if (o.alarm && refTilt < opt.alarmTiltDeg) out.alarmSecondsUnderTilt += t - prevT;
    prevT = t;
    const Vector3<double> wind = mars.resilient().wind(), dtau = mars.resilient().torqueDisturbance(),
                          dforce = mars.resilient().forceDisturbance();
    char buf[520];
    std::snprintf(buf, sizeof buf,
                  "%.4f,%.3f,%.3f,%.3f,%.4f,%.4g,%d,%.4f,%d,%d,%d,%d,%d,%.3f,%.3f,%.4g,%.4g,%.4g,%d,%.4g,%.4g,%.4g,"
                  "%.3g,%.3g,%.3g,%.3g,%.3g,%.3g,%.4g,%.4g,%.4g,%.3f,%.3g\n",
                  t, refTilt, err, errStd, rateErr, o.score, int(o.pointAnomaly), o.detectionRate, int(o.alarm),
                  int(o.policy.mode), int(o.health.resilient), int(o.health.standard), int(attacked), wind.x(),
                  wind.y(), dtau.x(), dtau.y(), dtau.z(), int(o.health.detecting), dforce.x(), dforce.y(), dforce.z(),
                  z(0), z(1), z(2), z(3), z(4), z(5), rse.Omega.x(), rse.Omega.y(), rse.Omega.z(), tiltSigma,
                  double(o.health.fixNoiseScale));
    csv += buf;
  }
  out.ticks = errAll.size();
  if (out.ticks == 0) return {"nothing replayed"};
  auto rms = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x * x;
    return v.empty() ? 0.0 : std::sqrt(s / double(v.size()));
  };
  out.tiltErrRmsNearHover = rms(errHover);
  out.nearHoverFraction = double(errHover.size()) / double(out.ticks);
  out.tiltErrOverSigmaNearHover = errHover.empty() ? 0.0 : std::sqrt(zSqHover / double(errHover.size()));
  out.tiltErrOverSigmaElsewhere = nElse == 0 ? 0.0 : std::sqrt(zSqElse / double(nElse));
  out.beyond3SigmaFraction = double(beyond3) / double(out.ticks);
  std::vector<double> e = errAll;
  std::sort(e.begin(), e.end());
  out.tiltErrP95 = e[std::min(e.size() - 1, std::size_t(0.95 * double(e.size())))];
  out.tiltErrMax = e.back();
  out.rateErrRms = std::sqrt(rateSq / double(out.ticks));
  return {};
}

}  // namespace

Error replayFlight(const FlightLog& log, const VehicleModel& vehicle, const io::CoefficientSet& c,
                   const ReplayOptions& opt, ReplayResult& out) {
  if (log.position.empty())
    return {"the log has no position stream (a mapping needs \"position\"; a ULog vehicle_local_position x, y, z)"};
  if (log.gyro.empty() || log.velocity.empty() || log.attitude.empty())
    return {"the log lacks gyro, velocity or attitude"};
  if (int(vehicle.rotors.size()) != log.rotorSpeed.dim)
    return {"the vehicle has " + std::to_string(vehicle.rotors.size()) + " rotors, the log " +
            std::to_string(log.rotorSpeed.dim)};
  out = ReplayResult{};
  switch (log.rotorSpeed.dim) {
    case 4:
      return run<4>(log, vehicle, c, opt, out);
    case 6:
      return run<6>(log, vehicle, c, opt, out);
    case 8:
      return run<8>(log, vehicle, c, opt, out);
    default:
      return {"mars-replay runs 4, 6 or 8 rotors; the log has " + std::to_string(log.rotorSpeed.dim)};
  }
}

std::string replayReport(const std::vector<ReplayResult>& rs, const ReplayOptions& opt,
                         const std::string& coefficientFile) {
  std::string o = "# mars-replay report\n\n";
  char buf[600];
  std::snprintf(
      buf, sizeof buf,
      "Coefficients: `%s`. Aiding (position, velocity, heading) at %.0f Hz; attack: %s. Tilt error: the angle "
      "between the resilient estimate's body z axis and the log's attitude; near hover: reference tilt under "
      "%.0f deg. Air: %s. Process noise: %s. IMU residual floors: %s.\n\n",
      coefficientFile.c_str(), opt.aidingHz, opt.attack.c_str(), opt.nearHoverTiltDeg,
      opt.stillAir ? "still (the wind is pinned at zero)" : "moving (the wind is estimated)",
      !opt.modelError ? "the library defaults (--no-model-error)"
      : std::all_of(rs.begin(), rs.end(), [](const ReplayResult& r) { return r.modelError; })
          ? "raised to the file's model error"
          : "the library defaults (the file records no model error)",
      !opt.modelError ? "the library defaults"
      : std::all_of(rs.begin(), rs.end(), [](const ReplayResult& r) { return r.residualFloor; })
          ? "raised to the file's IMU noise and specific-force RMS"
          : "the library defaults (the file records neither IMU noise nor specific-force RMS)");
  o += buf;
  o += "| log | replayed s | tilt err RMS near hover (share) | p95 | max | rate err RMS rad/s | first >10 deg | first "
       ">30 deg "
       "| >30 deg episodes: flagged Diverged within 0.5 s, missed | alarms: all (while tilt < 30 deg) | ";
  o += opt.attack == "none" ? "first alarm s |\n" : "alarm latency s |\n";
  o += "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : rs) {
    std::snprintf(
        buf, sizeof buf,
        "| `%s` | %.2f-%.2f | %.2f (%.0f%%) | %.2f | %.1f | %.3f | %s | %s | %d of %d, %d missed (worst %.2f s) | %d "
        "(%d) | %s |\n",
        r.log.c_str(), r.startS, r.endS, r.tiltErrRmsNearHover, 100 * r.nearHoverFraction, r.tiltErrP95, r.tiltErrMax,
        r.rateErrRms, r.firstTiltErr10S < 0 ? "never" : std::to_string(r.firstTiltErr10S).substr(0, 5).c_str(),
        r.firstTiltErr30S < 0 ? "never" : std::to_string(r.firstTiltErr30S).substr(0, 5).c_str(), r.divergenceFlagged,
        r.divergenceEpisodes, r.divergenceMissed, r.worstFlagDelayS, r.alarmsTotal, r.alarmsUnderTilt,
        opt.attack == "none" ? (r.firstAlarmS < 0 ? "none" : std::to_string(r.firstAlarmS).substr(0, 5).c_str())
        : r.alarmBeforeAttack
            ? "alarm already raised"
            : (r.alarmLatencyS < 0 ? "not detected" : std::to_string(r.alarmLatencyS).substr(0, 5).c_str()));
    o += buf;
  }
  for (const auto& r : rs)
    if (r.touchdownS >= 0) {
      std::snprintf(buf, sizeof buf,
                    "\n`%s`: the replay ends at touchdown, %.2f s (the first return within %.2f m of the take-off "
                    "height after climbing %.2f m above it).\n",
                    r.log.c_str(), r.touchdownS, opt.landingHeightM, opt.minClimbM);
      o += buf;
    }
  o += "\nConsistency of the resilient estimator's attitude covariance: the tilt error over its own tilt sigma "
       "(sqrt(P_roll + P_pitch), column rse_tilt_sigma_deg), RMS near hover / elsewhere (1 for an honest "
       "covariance; below 1 it is cautious, above 1 overconfident), and the share of ticks beyond 3 sigma\n\n";
  for (const auto& r : rs) {
    std::snprintf(buf, sizeof buf, "- `%s`: %.2f / %.2f, %.1f%%\n", r.log.c_str(), r.tiltErrOverSigmaNearHover,
                  r.tiltErrOverSigmaElsewhere, 100 * r.beyond3SigmaFraction);
    o += buf;
  }
  o += "\nTime per mode (s): nominal / braking / near-hover restore / recovered flight\n\n";
  for (const auto& r : rs) {
    std::snprintf(buf, sizeof buf, "- `%s`: %.2f / %.2f / %.2f / %.2f\n", r.log.c_str(), r.modeSeconds[0],
                  r.modeSeconds[1], r.modeSeconds[2], r.modeSeconds[3]);
    o += buf;
  }
  o += "\nDetection and the resilient estimator: seconds the residual detector ran (it pauses while the "
       "resilient attitude is lost, and for the re-arming delay after a re-acquisition, the alarm state held "
       "meanwhile; unaided, a gap in the logged fixes, it runs with a widened band), seconds the alarm was raised "
       "while the tilt was under 30 deg, "
       "re-acquisitions, fixes refused as beyond the linearisation (Nonlinear), jumps of the logged position "
       "(AidingParams::fixJumpM: position and velocity reset to the fixes, detection not paused)\n\n";
  for (const auto& r : rs) {
    std::snprintf(buf, sizeof buf, "- `%s`: %.2f of %.2f s / %.2f s / %d / %d / %d\n", r.log.c_str(), r.detectingS,
                  r.endS - r.startS, r.alarmSecondsUnderTilt, r.reacquisitions, r.nonlinearFixes, r.fixJumps);
    o += buf;
  }
  o += "\nPer tick: `replay_<n>.csv` (t, reference tilt, tilt errors of both estimators, rate error, score, anomaly, "
       "detection rate, alarm, mode, health codes 0 Ok / 1 Degraded / 2 Diverged, attack, wind, torque disturbance, "
       "detecting, force disturbance, each IMU axis's residual over its predicted sigma, the RSE's body rate, its tilt "
       "sigma).\n";
  return o;
}

}  // namespace mars::identify
