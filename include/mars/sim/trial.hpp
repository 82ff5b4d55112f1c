#pragma once
/// @file
/// One closed-loop trial: plant, sensors, attacks, flight computer, PX4-style controller and
/// mission, stepped at the plant's base rate. Deterministic from the seed.

#include <array>
#include <cmath>
#include <cstdint>

#include "mars/sim/attacks.hpp"
#include "mars/sim/computer.hpp"
#include "mars/sim/controller.hpp"
#include "mars/sim/log.hpp"
#include "mars/sim/mission.hpp"
#include "mars/sim/plant.hpp"
#include "mars/sim/sensors.hpp"

namespace mars::sim {

/// A window without GPS and/or compass samples at the flight computer (jamming, occlusion).
struct AidingOutage {
  double startS{0};
  double durationS{0};  ///< 0: none
  bool gps{true}, compass{true};
  bool active(std::int64_t tUs) const {
    const double t = double(tUs) * 1e-6;
    return durationS > 0 && t >= startS && t < startS + durationS;
  }
};

struct TrialConfig {
  static constexpr int kMaxAttacks = 4;
  SensorProfile sensors{SensorProfile::sitl()};
  WindConfig wind{};
  CrashRule crash{};
  ControllerGains gains{};
  std::array<AttackConfig, kMaxAttacks> attacks{};  ///< kind None = unused slot
  TachometerFault tachometerFault{};                ///< kind None = healthy tachometers
  AidingOutage outage{};                            ///< durationS 0 = none
  double durationS{60};
  std::uint64_t seed{1};
  Vector3<double> start{0, 0, -10};  ///< initial hover point (NED)
  double startYaw{0};
  double stopAfterCrashS{0.5};  ///< keep logging this long after a crash, then stop
};

struct TrialResult {
  bool crashed{false};
  CrashCause cause{CrashCause::None};
  double crashTimeS{-1};
  double firstAttackS{-1};        ///< earliest attack start, s (-1 without attack)
  double survivalS{0};            ///< time in the air after the first attack start (or whole trial)
  double positionRmse{0};         ///< 3-D position error to the set-point, m
  double lateralRmse{0};          ///< error perpendicular to the leg, horizontal, m
  double rotorFluctuationRms{0};  ///< mean over rotors of the rotor speed's standard deviation, rad/s
  bool missionComplete{false};
  double completionTimeS{-1};
  double simulatedS{0};
  long steps{0};
};

template <int N>
TrialResult runTrial(const Airframe<double, N>& af, const TrialConfig& cfg, Mission& mission, FlightComputer<N>& fc,
                     CsvLog<N>* log = nullptr) {
  const SensorProfile& sp = cfg.sensors;
  Plant<N> plant(af, cfg.wind, substream(cfg.seed, 1), cfg.crash);
  ImuSensor imu(sp, substream(cfg.seed, 2));
  Tachometers<N> tach(sp, substream(cfg.seed, 3));
  Gps gps(sp, substream(cfg.seed, 4));
  Compass compass(sp, substream(cfg.seed, 5));
  Magnetometer magnetometer(sp, substream(cfg.seed, 7));
  std::array<AttackInjector, TrialConfig::kMaxAttacks> attacks{
      AttackInjector(cfg.attacks[0], sp, substream(cfg.seed, 10)),
      AttackInjector(cfg.attacks[1], sp, substream(cfg.seed, 11)),
      AttackInjector(cfg.attacks[2], sp, substream(cfg.seed, 12)),
      AttackInjector(cfg.attacks[3], sp, substream(cfg.seed, 13))};
  CascadeController<N> ctrl(af, cfg.gains);
  TachometerFault tachFault = cfg.tachometerFault;
  Rng tachFaultRng(substream(cfg.seed, 6));

  RigidBodyState<double> x0;
  x0.p = cfg.start;
  x0.q = quatFromEuler(0.0, 0.0, cfg.startYaw);
  plant.reset(x0, RotorSpeeds<double, N>::Constant(af.hoverSpeed()));
  fc.start(0, x0);

  TrialResult res;
  for (const auto& a : cfg.attacks)
    if (a.kind != AttackKind::None && (res.firstAttackS < 0 || a.startS < res.firstAttackS))
      res.firstAttackS = a.startS;

  const std::int64_t dtUs = sp.basePeriodUs();
  const long steps = long(std::llround(cfg.durationS * sp.baseHz));
  const int imuDiv = sp.divisor(sp.imuHz), tachDiv = sp.divisor(sp.tachHz), gpsDiv = sp.divisor(sp.gpsHz),
            magDiv = sp.divisor(sp.compassHz), posDiv = sp.divisor(50);
  LogRow<N> row;
  double errSq = 0, latSq = 0;
  long errN = 0;
  // rotor fluctuation over the evaluation window (after the first attack, or all)
  RotorSpeeds<double, N> wSum = RotorSpeeds<double, N>::Zero(), wSq = RotorSpeeds<double, N>::Zero();
  long wN = 0;
  Setpoint setp;
  setp.p = cfg.start;
  setp.yaw = cfg.startYaw;
  long k = 0;
  for (; k < steps; ++k) {
    const std::int64_t t = k * dtUs;
    const double ts = double(t) * 1e-6;
    if (k % imuDiv == 0) {
      ImuReading r = imu.sample(t, plant.state().Omega, plant.specificForce());
      bool delivered = true, active = false;
      for (auto& a : attacks) {
        active = a.active(t) || active;
        delivered = a.apply(r) && delivered;
      }
      imu.saturate(r);
      fc.onImu(r, delivered);
      if (delivered) {
        row.imu = r;
        row.imuFresh = true;
      }
      row.attackActive = active;
    }
    if (k % tachDiv == 0) {
      row.tach = tach.sample(plant.rotorSpeeds());
      tachFault.apply(t, row.tach, tachFaultRng);
      fc.onTachometers(t, row.tach);
    }
    if (k % gpsDiv == 0) gps.measure(t, plant.state().p, plant.state().v);
    GpsFix fix;
    while (gps.poll(t, &fix)) {
      if (cfg.outage.gps && cfg.outage.active(t)) continue;
      fc.onGps(fix);
      row.gps = fix;
      row.gpsFresh = true;
    }
    if (k % magDiv == 0) {
      row.compass = compass.sample(plant.state().q);
      if (!(cfg.outage.compass && cfg.outage.active(t))) {
        row.compassFresh = true;
        if (sp.magnetometer)
          fc.onMagnetometer(t, magnetometer.sample(plant.state().q));
        else
          fc.onCompass(t, row.compass);
      }
    }
    const int rateDiv = sp.divisor(fc.rateLoopHz());
    if (k % posDiv == 0 || k % rateDiv == 0) fc.onTruth(plant.state(), plant.rotorSpeeds());
    if (k % posDiv == 0) {
      const Estimate<double> e = fc.estimate();
      mission.setOverride(fc.missionOverride(), e.p);
      setp = mission.setpoint(ts, e.p);
      ctrl.positionStep(e, setp, 1.0 / 50.0);
    }
    if (k % rateDiv == 0) {
      const Estimate<double> e = fc.estimate();
      plant.command(ctrl.attitudeRateStep(e, double(rateDiv) / sp.baseHz));
      fc.onMotorCommands(t, plant.commandedSpeeds());
      if (!plant.crashed()) {
        const Vector3<double> err = plant.state().p - setp.p;
        errSq += err.squaredNorm();
        // lateral: horizontal error perpendicular to the current leg direction (y for tracking X)
        const int wi = std::min(mission.currentWaypoint(), mission.waypointCount() - 1);
        Vector3<double> dir = mission.waypoint(wi) - mission.start();
        dir.z() = 0;
        Vector3<double> eh = err;
        eh.z() = 0;
        if (dir.norm() > 1e-6) eh -= eh.dot(dir.normalized()) * dir.normalized();
        latSq += eh.squaredNorm();
        ++errN;
        if (res.firstAttackS < 0 || ts >= res.firstAttackS) {
          wSum += plant.rotorSpeeds();
          wSq += plant.rotorSpeeds().cwiseAbs2();
          ++wN;
        }
      }
      if (log) {
        row.t = ts;
        row.truth = plant.state();
        row.specificForce = plant.specificForce();
        row.omega = plant.rotorSpeeds();
        row.cmd = plant.commandedSpeeds();
        row.est = e;
        row.rse = fc.resilientEstimate();
        row.score = fc.detectorScore();
        row.alarm = fc.alarm();
        row.mode = fc.mode();
        log->add(row);
        row.imuFresh = row.gpsFresh = row.compassFresh = false;
      }
    }
    plant.step(dtUs);
    if (plant.crashed() && ts > plant.crashTimeUs() * 1e-6 + cfg.stopAfterCrashS) break;
  }
  res.steps = k;
  res.simulatedS = double(k) / sp.baseHz;
  res.crashed = plant.crashed();
  res.cause = plant.crashCause();
  res.crashTimeS = plant.crashed() ? plant.crashTimeUs() * 1e-6 : -1;
  const double from = res.firstAttackS >= 0 ? res.firstAttackS : 0.0;
  res.survivalS = (res.crashed ? res.crashTimeS : std::min(cfg.durationS, res.simulatedS)) - from;
  res.positionRmse = errN ? std::sqrt(errSq / errN) : 0;
  res.lateralRmse = errN ? std::sqrt(latSq / errN) : 0;
  if (wN > 1) {
    double acc = 0;
    for (int i = 0; i < N; ++i) acc += std::sqrt(std::max(0.0, wSq(i) / wN - (wSum(i) / wN) * (wSum(i) / wN)));
    res.rotorFluctuationRms = acc / N;
  }
  res.missionComplete = mission.complete() && !res.crashed;
  res.completionTimeS = mission.completionTime();
  return res;
}

}  // namespace mars::sim
