#pragma once
// The paper's evaluation protocol as campaign jobs (Sec. IV-V): estimation accuracy, detection
// ROC and response time, hovering under attack, dynamic tracking, and the real-flight cases.
#include <algorithm>
#include <fstream>
#include <mutex>

#include <mars/sim/dae.hpp>

#include "disturbance.hpp"
#include "faults.hpp"
#include "shapes.hpp"
#include "jobs.hpp"

namespace campaign {

/// Truth-controlled flight with MARS as an observer: records, per IMU sample, the MARS residual
/// score and the attack label, and per GPS fix the standard estimator's innovation NIS.
class DetectionRecorder : public TruthComputer<4> {
 public:
  DetectionRecorder() : mars_(marsParams()) {}
  void start(std::int64_t tUs, const RigidBodyState<double>& x0) override {
    TruthComputer<4>::start(tUs, x0);
    mars_.initialize(estimateOf(tUs, x0));
  }
  void onImu(const ImuReading& r, bool delivered) override {
    TruthComputer<4>::onImu(r, delivered);
    if (delivered) mars_.onImu(r.timeUs, r.gyro, r.accel);
    score.push_back(delivered ? mars_.step(r.timeUs).score : 1e9);
    nisIndex.push_back(int(nis.size()) - 1);
    tUs.push_back(r.timeUs);
  }
  void onTachometers(std::int64_t t, const RotorSpeeds<double, 4>& w) override { mars_.onTachometers(t, w); }
  void onGps(const GpsFix& f) override {
    mars_.onPositionVelocity(f.timeUs, f.p, f.v);
    nis.push_back(mars_.standardInnovation().nis);
  }
  void onCompass(std::int64_t t, double psi) override { mars_.onHeading(t, psi); }

  std::vector<double> score, nis;
  std::vector<int> nisIndex;  // latest GPS fix index at each IMU sample
  std::vector<std::int64_t> tUs;

 private:
  Mars<double, 4> mars_;
};

/// Per-threshold confusion counts and first-alarm times of a windowed detector over a series.
template <typename Point, int L>
void sweep(const std::vector<double>& x, const std::vector<int>& sampleOf, const std::vector<bool>& label,
           const std::vector<double>& t, double attackS, double fromS, const std::vector<Point>& points,
           const std::string& prefix, Row& row) {
  for (std::size_t g = 0; g < points.size(); ++g) {
    WindowedDetector<Point, double, L> d(points[g], 0.005);
    std::vector<bool> decision(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) decision[i] = d.update(x[i]);
    double tp = 0, fp = 0, rt = -1;
    for (std::size_t k = 0; k < label.size(); ++k) {
      if (t[k] < fromS) continue;
      const bool alarm = sampleOf[k] >= 0 && decision[std::size_t(sampleOf[k])];
      if (label[k])
        tp += alarm;
      else
        fp += alarm;
      if (alarm && rt < 0 && t[k] >= attackS) rt = t[k] - attackS;
    }
    row.v[prefix + "_tp_" + std::to_string(g)] = tp;
    row.v[prefix + "_fp_" + std::to_string(g)] = fp;
    row.v[prefix + "_rt_" + std::to_string(g)] = rt < 0 ? 20.0 : rt;  // never: the whole window
  }
}

inline Row detectionJob(AttackKind kind, Modulation mod, double k, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = 40;
  cfg.attacks[0] = AttackConfig::paper(kind, 20.0, 20.0);
  cfg.attacks[0].modulation = mod;
  cfg.attacks[0].k = k;
  cfg.attacks[0].rampSeconds = 10.0;
  DetectionRecorder rec;
  Mission m = Mission::hover(cfg.start, 1.0);
  runTrial(x500<double>(), cfg, m, rec);
  AttackInjector probe(cfg.attacks[0], cfg.sensors, 0);
  const std::size_t n = rec.score.size();
  std::vector<bool> label(n);
  std::vector<double> t(n);
  std::vector<int> self(n), gpsOf(n);
  for (std::size_t i = 0; i < n; ++i) {
    label[i] = probe.active(rec.tUs[i]);
    t[i] = double(rec.tUs[i]) * 1e-6;
    self[i] = int(i);
    gpsOf[i] = rec.nisIndex[i];
  }
  std::vector<double> maha(rec.nis.size());
  for (std::size_t i = 0; i < maha.size(); ++i) maha[i] = std::sqrt(rec.nis[i]);
  Row row;
  row.experiment = "detection";
  row.label = std::string(toString(kind)) + "/" +
              (mod == Modulation::Constant ? "full"
               : mod == Modulation::Step   ? "step"
                                           : "ramp") +
              "/" + std::to_string(k);
  double pos = 0, neg = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (t[i] >= 3.0) (label[i] ? pos : neg) += 1;
  row.v["pos"] = pos;
  row.v["neg"] = neg;
  std::vector<Cusum<double>> mc, sc;
  std::vector<ChiSquareDetector<double>> chi;
  for (double l : marsGrid()) mc.emplace_back(Cusum<double>::Params{1.5, l});
  for (double l : stdCusumGrid()) sc.emplace_back(Cusum<double>::Params{3.0, l});
  for (double l : chiGrid()) chi.emplace_back(ChiSquareDetector<double>::Params{l});
  sweep<Cusum<double>, 250>(rec.score, self, label, t, 20.0, 3.0, mc, "mars", row);
  sweep<Cusum<double>, 20>(maha, gpsOf, label, t, 20.0, 3.0, sc, "stdcusum", row);
  sweep<ChiSquareDetector<double>, 20>(rec.nis, gpsOf, label, t, 20.0, 3.0, chi, "stdchi", row);
  return row;
}

inline void writeSeries(const std::string& path, const std::vector<std::array<double, 4>>& s, const char* header) {
  std::ofstream f(path);
  f << header << "\n";
  for (const auto& r : s) f << r[0] << "," << r[1] << "," << r[2] << "," << r[3] << "\n";
}

/// Wraps a flight computer and records its true trajectory (25 Hz) for a figure.
template <typename Base> class Tracked : public Base {
 public:
  using Base::Base;
  void onImu(const ImuReading& r, bool delivered) override {
    Base::onImu(r, delivered);
    t_ = double(r.timeUs) * 1e-6;
  }
  void onTruth(const RigidBodyState<double>& x, const RotorSpeeds<double, 4>& w) override {
    Base::onTruth(x, w);
    if (record && t_ >= nextS_) {
      series.push_back({t_, x.p.x(), x.p.y(), -x.p.z()});
      nextS_ = t_ + 0.04;
    }
  }
  bool record{false};
  std::vector<std::array<double, 4>> series;

 private:
  double t_{0}, nextS_{0};
};

inline std::shared_ptr<const DenoisingAutoencoder<8, 48>> trainedDae(
    DenoisingAutoencoder<8, 48>::Report* rep = nullptr) {
  static std::shared_ptr<DenoisingAutoencoder<8, 48>> dae;
  static DenoisingAutoencoder<8, 48>::Report r;
  static std::once_flag once;
  std::call_once(once, [] {
    std::vector<DaeSample<8>> train, test;
    for (int i = 0; i < 4; ++i) {
      collectDaeData<8>(x500<double>(), kMain[i], 100 + i, 30.0, &train);
      collectDaeData<8>(x500<double>(), kMain[i], 200 + i, 12.0, &test);
    }
    for (int i = 0; i < 12; ++i) collectDaeData<8>(x500<double>(), AttackKind::None, 300 + i, 30.0, &train);
    dae = std::make_shared<DenoisingAutoencoder<8, 48>>();
    r = dae->train(train, test, 12);
  });
  if (rep) *rep = r;
  return dae;
}

inline Row hoverJob(const std::string& method, AttackKind kind, std::uint64_t seed, const std::string& figDir) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = 30;
  cfg.attacks[0] = AttackConfig::paper(kind, 10.0, 20.0);
  Mission m = Mission::hover(cfg.start, 1.0);
  TrialResult r;
  std::vector<std::array<double, 4>> series;
  const bool fig = seed == 1;
  if (method == "LPF") {
    Tracked<LpfComputer<4>> fc;
    fc.record = fig;
    r = runTrial(x500<double>(), cfg, m, fc);
    series = fc.series;
  } else if (method == "CAF") {
    Tracked<CafComputer<4>> fc(marsParams());
    fc.record = fig;
    r = runTrial(x500<double>(), cfg, m, fc);
    series = fc.series;
  } else if (method == "DAE") {
    Tracked<DaeComputer<4>> fc(marsParams(), trainedDae());
    fc.record = fig;
    r = runTrial(x500<double>(), cfg, m, fc);
    series = fc.series;
  } else {
    Tracked<MarsComputer<4>> fc(marsParams());
    fc.record = fig;
    r = runTrial(x500<double>(), cfg, m, fc);
    series = fc.series;
  }
  if (fig) writeSeries(figDir + "/altitude_" + method + "_" + toString(kind) + ".csv", series, "t_s,x_m,y_m,alt_m");
  Row row;
  row.experiment = "hover";
  row.label = method + "/" + toString(kind);
  row.v["crashed"] = r.crashed;
  row.v["survival_s"] = std::min(20.0, r.survivalS);
  row.v["rotor_rms"] = r.rotorFluctuationRms;
  return row;
}

inline Row trackingJob(AttackKind kind, std::uint64_t seed, const std::string& figDir) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = 45;
  if (kind != AttackKind::None) cfg.attacks[0] = AttackConfig::paper(kind, 6.0);
  Mission m = Mission::trackingX(cfg.start);
  Tracked<MarsComputer<4>> fc(marsParams());
  fc.record = seed == 1;
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  if (fc.record)
    writeSeries(figDir + "/tracking_" + std::string(toString(kind)) + ".csv", fc.series, "t_s,x_m,y_m,alt_m");
  Row row;
  row.experiment = "tracking";
  row.label = toString(kind);
  row.v["complete"] = r.missionComplete;
  row.v["completion_s"] = r.completionTimeS;
  row.v["lateral_rmse"] = r.lateralRmse;
  row.v["rotor_rms"] = r.rotorFluctuationRms;
  row.v["crashed"] = r.crashed;
  return row;
}

/// MARS flying, compared against the truth: wrench error of the rotor model and the attitude and
/// rate errors of both estimators.
class EstimationRecorder : public MarsComputer<4> {
 public:
  EstimationRecorder() : MarsComputer<4>(marsParams()), af_(x500<double>()) {}
  void onTruth(const RigidBodyState<double>& x, const RotorSpeeds<double, 4>& w) override {
    x_ = x;
    w_ = w;
    have_ = true;
  }
  void onTachometers(std::int64_t t, const RotorSpeeds<double, 4>& w) override {
    MarsComputer<4>::onTachometers(t, w);
    if (!have_ || t < 3000000) return;
    const Wrench<double> truth = netWrenchFull(af_, w_, Vector3<double>(x_.q.conjugate() * x_.v), x_.Omega);
    const Wrench<double>& est = pipeline().resilient().currentInput().u;
    thrust.push_back(std::abs(est.force.z() - truth.force.z()));
    torqueXY.push_back((est.torque - truth.torque).head<2>().norm());
    torqueZ.push_back(std::abs(est.torque.z() - truth.torque.z()));
    auto tilt = [this](const Quaternion<double>& q) {
      const Vector3<double> e = quatLog(Quaternion<double>(q.conjugate() * x_.q));
      return std::hypot(e.x(), e.y());
    };
    rseTilt.push_back(tilt(pipeline().resilient().state().q));
    stdTilt.push_back(tilt(pipeline().standard().state().q));
    rseRate.push_back((pipeline().resilient().state().Omega - x_.Omega).norm());
    stdRate.push_back((pipeline().standard().estimate().Omega - x_.Omega).norm());
    tS.push_back(double(t) * 1e-6);
  }
  std::vector<double> thrust, torqueXY, torqueZ, rseTilt, stdTilt, rseRate, stdRate, tS;

 private:
  Airframe<double, 4> af_;
  RigidBodyState<double> x_{};
  RotorSpeeds<double, 4> w_{RotorSpeeds<double, 4>::Zero()};
  bool have_{false};
};

inline double rms(const std::vector<double>& x) {
  double s = 0;
  for (double v : x) s += v * v;
  return x.empty() ? 0 : std::sqrt(s / double(x.size()));
}
inline double percentile(std::vector<double> x, double p) {
  if (x.empty()) return 0;
  std::sort(x.begin(), x.end());
  return x[std::min(x.size() - 1, std::size_t(p * double(x.size())))];
}
inline double maxOf(const std::vector<double>& x) { return x.empty() ? 0 : *std::max_element(x.begin(), x.end()); }

inline Row estimationJob(double seconds, AttackKind kind, const std::string& figDir) {
  TrialConfig cfg;
  cfg.durationS = seconds;
  cfg.seed = 42;
  if (kind != AttackKind::None) cfg.attacks[0] = AttackConfig::paper(kind, 5.0);
  EstimationRecorder rec;
  Mission m = Mission::hover(cfg.start, 1.0);
  runTrial(x500<double>(), cfg, m, rec);
  Row row;
  row.experiment = "estimation";
  row.label = toString(kind);
  row.v["thrust_err_max"] = maxOf(rec.thrust);
  row.v["thrust_err_p99"] = percentile(rec.thrust, 0.99);
  row.v["torque_xy_err_max"] = maxOf(rec.torqueXY);
  row.v["torque_xy_err_p99"] = percentile(rec.torqueXY, 0.99);
  row.v["torque_z_err_max"] = maxOf(rec.torqueZ);
  row.v["torque_z_err_p99"] = percentile(rec.torqueZ, 0.99);
  row.v["rse_tilt_rms"] = rms(rec.rseTilt);
  row.v["std_tilt_rms"] = rms(rec.stdTilt);
  row.v["rse_rate_rms"] = rms(rec.rseRate);
  row.v["std_rate_rms"] = rms(rec.stdRate);
  std::ofstream f(figDir + "/estimation_" + std::string(toString(kind)) + ".csv");
  f << "t_s,thrust_err_N,torque_xy_err_Nm,torque_z_err_Nm,rse_tilt_err_rad,std_tilt_err_rad,rse_rate_err,std_rate_"
       "err\n";
  for (std::size_t i = 0; i < rec.tS.size(); i += 25)
    f << rec.tS[i] << "," << rec.thrust[i] << "," << rec.torqueXY[i] << "," << rec.torqueZ[i] << "," << rec.rseTilt[i]
      << "," << rec.stdTilt[i] << "," << rec.rseRate[i] << "," << rec.stdRate[i] << "\n";
  return row;
}

/// The paper's real-flight cases in simulation: repeated 0.5 s EMI bursts, and wind with gusts.
class CountingMars : public MarsComputer<4> {
 public:
  CountingMars() : MarsComputer<4>(marsParams()) {}
  void onTachometers(std::int64_t t, const RotorSpeeds<double, 4>& w) override {
    MarsComputer<4>::onTachometers(t, w);
    const auto ev = lastOutput().policy.events;
    raised += ev.has(RecoveryEvent::AlarmRaised);
    nominal += ev.has(RecoveryEvent::BackToNominal);
  }
  int raised{0}, nominal{0};
};

inline Row realCaseJob(const std::string& which, std::uint64_t seed) {
  TrialConfig cfg;
  cfg.seed = seed;
  cfg.durationS = 40;
  if (which == "emi_bursts") {
    cfg.attacks[0] = AttackConfig::paper(AttackKind::EmiSaturation, 5.0, 30.0);
    cfg.attacks[0].burstPeriodS = 5.0;  // 0.5 s burst every 5 s
    cfg.attacks[0].burstOnS = 0.5;
  } else {
    cfg.wind.mean = Vector3<double>(3.0, 0.0, 0.0);
    cfg.wind.windAt6m = 3.0;
    if (which == "wind_dos") cfg.attacks[0] = AttackConfig::paper(AttackKind::AcousticDoS, 10.0, 20.0);
  }
  CountingMars fc;
  Mission m = Mission::hover(cfg.start, 1.0);
  const TrialResult r = runTrial(x500<double>(), cfg, m, fc);
  Row row;
  row.experiment = "realcase";
  row.label = which;
  row.v["crashed"] = r.crashed;
  row.v["alarms"] = fc.raised;
  row.v["back_to_nominal"] = fc.nominal;
  row.v["position_rmse"] = r.positionRmse;
  return row;
}

/// Every job of the protocol, in a fixed order (so shards are reproducible).
inline std::vector<Job> allJobs(const Size& s) {
  std::vector<Job> jobs;
  const std::string fig = s.outDir + "/figures";
  jobs.push_back(
      {"estimation", "none", [s, fig] { return estimationJob(s.estimationSeconds, AttackKind::None, fig); }});
  jobs.push_back({"estimation", "AR-DoS", [s, fig] {
                    return estimationJob(std::min(60.0, s.estimationSeconds), AttackKind::AcousticDoS, fig);
                  }});
  for (AttackKind k : kMain)
    for (int d = 1; d <= s.detectionSets; ++d)
      jobs.push_back({"detection", toString(k),
                      [k, d] { return detectionJob(k, Modulation::Constant, 1.0, std::uint64_t(1000 + d)); }});
  for (Modulation mod : {Modulation::Step, Modulation::Ramp})
    for (double k : {0.01, 0.03, 0.1, 0.3})
      for (int d = 1; d <= std::max(2, s.detectionSets / 3); ++d)
        jobs.push_back({"detection", "modulated", [mod, k, d] {
                          return detectionJob(AttackKind::AcousticDoS, mod, k, std::uint64_t(2000 + d));
                        }});
  for (const char* method : {"LPF", "DAE", "CAF", "MARS"})
    for (AttackKind k : kMain)
      for (int i = 1; i <= s.hoverMissions; ++i) {
        const std::string mth = method;
        jobs.push_back({"hover", mth, [mth, k, i, fig] { return hoverJob(mth, k, std::uint64_t(i), fig); }});
      }
  for (AttackKind k : {AttackKind::None, kMain[0], kMain[1], kMain[2], kMain[3]})
    for (int i = 1; i <= s.trackingMissions; ++i)
      jobs.push_back({"tracking", toString(k), [k, i, fig] { return trackingJob(k, std::uint64_t(i), fig); }});
  for (const char* c : {"emi_bursts", "wind", "wind_dos"}) {
    const std::string cs = c;
    jobs.push_back({"realcase", cs, [cs] { return realCaseJob(cs, 7); }});
  }
  disturbanceJobs(s, jobs);
  faultJobs(s, jobs);
  shapeJobs(s, jobs);
  return jobs;
}

}  // namespace campaign
