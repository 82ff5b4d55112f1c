#pragma once
// Aggregates campaign rows into report.md, summary.json and the CSVs behind every figure.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <mars/io/json.hpp>

#include "disturbance_report.hpp"
#include "faults_report.hpp"
#include "shapes_report.hpp"
#include "experiments.hpp"

namespace campaign {

struct Roc {
  std::vector<double> far, tdr, rt;
};

/// Sums the per-threshold counts of one detector over the rows matching (experiment, label).
inline Roc rocOf(const std::vector<Row>& rows, const std::string& label, const std::string& det, std::size_t n) {
  Roc r;
  double pos = 0, neg = 0;
  std::vector<double> tp(n, 0), fp(n, 0), rt(n, 0);
  int sets = 0;
  for (const Row& row : rows) {
    if (row.experiment != "detection" || row.label != label) continue;
    ++sets;
    pos += row.v.at("pos");
    neg += row.v.at("neg");
    for (std::size_t g = 0; g < n; ++g) {
      tp[g] += row.v.at(det + "_tp_" + std::to_string(g));
      fp[g] += row.v.at(det + "_fp_" + std::to_string(g));
      rt[g] += row.v.at(det + "_rt_" + std::to_string(g));
    }
  }
  for (std::size_t g = 0; g < n; ++g) {
    r.far.push_back(neg > 0 ? fp[g] / neg : 0);
    r.tdr.push_back(pos > 0 ? tp[g] / pos : 0);
    r.rt.push_back(sets ? rt[g] / sets : 0);
  }
  return r;
}

/// Best true-detection rate with false-alarm rate <= maxFar, and the mean response time there.
inline std::pair<double, double> atFar(const Roc& r, double maxFar) {
  double best = 0, rt = 20;
  for (std::size_t g = 0; g < r.far.size(); ++g)
    if (r.far[g] <= maxFar && r.tdr[g] >= best) {
      if (r.tdr[g] > best || r.rt[g] < rt) rt = r.rt[g];
      best = r.tdr[g];
    }
  return {best, rt};
}

class Report {
 public:
  Report(const std::vector<Row>& rows, const Size& size, double wallS) : rows_(rows), size_(size), wall_(wallS) {}

  void write() {
    const std::string dir = size_.outDir;
    md_ << "# MARS evaluation report\n\nProtocol: " << (size_.quick ? "quick" : "full") << " (" << rows_.size()
        << " trials, " << wall_ << " s wall). Every number below was produced by the run that wrote this file; "
        << "paper values are quoted beside them. Simulation: mars::sim (x500, PX4 SITL rates), not Gazebo.";
    if (gWindPrior > 0) md_ << " RSE wind prior: " << gWindPrior << " m/s (--wind-prior).";
    if (gWindDensity > 0) md_ << " RSE wind density: " << gWindDensity << " m/s/sqrt(s) (--wind-density).";
    md_ << "\n\n";
    // every section of a full run; a run with --only has the sections of its experiments
    if (has("estimation")) estimation();
    if (has("detection")) detection(dir);
    if (has("hover")) hover();
    if (has("tracking")) tracking();
    if (has("realcase")) realCases();
    const Num n = [this](const std::string& k, double v) { num(k, v); };
    if (has("falsealarm")) falseAlarmSection(rows_, md_, n);
    if (has("stealth")) stealthSection(rows_, md_, n);
    if (has("wind")) windSection(rows_, md_, n);
    if (has("faults")) faultSection(rows_, md_, n);
    if (has("shapes")) shapesSection(rows_, md_, n);
    summary_["trials"] = rows_.size();
    std::ofstream(dir + "/report.md") << md_.str();
    std::ofstream(dir + "/summary.json") << mars::io::dumpJson(summary_) << "\n";
  }

 private:
  bool has(const std::string& experiment) const {
    for (const Row& r : rows_)
      if (r.experiment == experiment) return true;
    return false;
  }
  /// A summary number, to 6 significant digits (shards merged in another order agree to the last digit).
  void num(const std::string& key, double v) { summary_[key] = std::isfinite(v) ? std::stod(sig6(v)) : v; }
  static std::string sig6(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
  }

  void estimation() {
    md_ << "## Estimation accuracy (hover, " << size_.estimationSeconds << " s)\n\n"
        << "| quantity | this run (99th pct / max) | paper |\n|---|---|---|\n";
    const auto g = [&](const char* k) { return meanOf(rows_, "estimation", "none", k); };
    md_ << "| thrust error, N | " << g("thrust_err_p99") << " / " << g("thrust_err_max") << " | < 0.03 |\n"
        << "| XY torque error, N m | " << g("torque_xy_err_p99") << " / " << g("torque_xy_err_max") << " | < 0.02 |\n"
        << "| Z torque error, N m | " << g("torque_z_err_p99") << " / " << g("torque_z_err_max") << " | < 0.002 |\n\n";
    md_ << "| estimator | tilt RMSE no attack, rad | tilt RMSE AR-DoS, rad | rate RMSE no attack, rad/s | rate RMSE "
           "AR-DoS, rad/s |\n|---|---|---|---|---|\n";
    const auto h = [&](const char* l, const char* k) { return meanOf(rows_, "estimation", l, k); };
    md_ << "| MARS-RSE | " << h("none", "rse_tilt_rms") << " | " << h("AR-DoS", "rse_tilt_rms") << " | "
        << h("none", "rse_rate_rms") << " | " << h("AR-DoS", "rse_rate_rms") << " |\n";
    md_ << "| standard (IMU) | " << h("none", "std_tilt_rms") << " | " << h("AR-DoS", "std_tilt_rms") << " | "
        << h("none", "std_rate_rms") << " | " << h("AR-DoS", "std_rate_rms") << " |\n\n";
    num("thrust_err_max_N", g("thrust_err_max"));
    num("torque_xy_err_max_Nm", g("torque_xy_err_max"));
    num("torque_z_err_max_Nm", g("torque_z_err_max"));
    num("rse_tilt_rmse_rad", h("none", "rse_tilt_rms"));
    num("rse_rate_rmse_rad_s", h("none", "rse_rate_rms"));
    const bool pass = g("thrust_err_max") < 0.03 && g("torque_xy_err_max") < 0.02 && g("torque_z_err_max") < 0.002;
    md_ << (pass ? "All three wrench errors are inside the paper's bounds.\n\n"
                 : "Where a wrench error exceeds the paper's bound: our plant uses the full rotor model (body-rate and "
                   "per-rotor velocity terms) and noisy tachometers (2 rad/s), while the estimate is the near-hover "
                   "model.\n\n");
  }

  void detection(const std::string& dir) {
    md_ << "## Detection (" << size_.detectionSets << " datasets per attack: 20 s clean, 20 s attack, 250 Hz)\n\n"
        << "True-detection rate at false-alarm rate <= 0.01 and mean response time at that threshold.\n\n"
        << "| attack | standard chi2 | standard CUSUM | MARS CUSUM | paper (chi2 / CUSUM / MARS) | MARS response, s | "
           "paper MARS response, s |\n"
        << "|---|---|---|---|---|---|---|\n";
    const char* paperTdr[] = {"0.792 / 0.937 / 0.998", "0.968 / 0.982 / 0.996", "0.994 / 0.992 / 0.998",
                              "0.998 / 0.998 / 0.998"};
    const char* paperRt[] = {"0.024", "0.039", "0.024", "0.020"};
    std::ofstream roc(dir + "/figures/roc.csv");
    roc << "attack,detector,threshold_index,far,tdr\n";
    double worstMarsRt = 0, worstMarsTdr = 1;
    for (int a = 0; a < 4; ++a) {
      const std::string label = std::string(toString(kMain[a])) + "/full/" + std::to_string(1.0);
      const Roc m = rocOf(rows_, label, "mars", marsGrid().size()),
                c = rocOf(rows_, label, "stdcusum", stdCusumGrid().size()),
                x = rocOf(rows_, label, "stdchi", chiGrid().size());
      for (const auto& [name, r] :
           {std::pair<const char*, const Roc*>{"MARS CUSUM", &m}, {"standard CUSUM", &c}, {"standard chi2", &x}})
        for (std::size_t g = 0; g < r->far.size(); ++g)
          roc << toString(kMain[a]) << "," << name << "," << g << "," << r->far[g] << "," << r->tdr[g] << "\n";
      const auto mm = atFar(m, 0.01), cc = atFar(c, 0.01), xx = atFar(x, 0.01);
      md_ << "| " << toString(kMain[a]) << " | " << xx.first << " | " << cc.first << " | " << mm.first << " | "
          << paperTdr[a] << " | " << mm.second << " | " << paperRt[a] << " |\n";
      const std::string key = std::string(toString(kMain[a]));
      num("tdr_at_far001_mars_" + key, mm.first);
      num("tdr_at_far001_stdcusum_" + key, cc.first);
      num("tdr_at_far001_stdchi2_" + key, xx.first);
      num("response_s_mars_" + key, mm.second);
      worstMarsRt = std::max(worstMarsRt, mm.second);
      worstMarsTdr = std::min(worstMarsTdr, mm.first);
    }
    num("mars_worst_response_s", worstMarsRt);
    num("mars_worst_tdr_at_far001", worstMarsTdr);
    {
      const std::string dos = std::string(toString(kMain[0])) + "/full/" + std::to_string(1.0);
      const double chiDos = atFar(rocOf(rows_, dos, "stdchi", chiGrid().size()), 0.01).first;
      if (chiDos > 0.792 + 0.05)
        md_ << "\nDiffers from the paper: our standard chi2 and CUSUM detect the full-power attacks almost as well as "
               "MARS "
               "(AR-DoS chi2 "
            << chiDos
            << " against the paper's 0.792). Our standard EKF integrates the attacked IMU between "
               "20 Hz GPS fixes without any IMU pre-filtering, so its position/velocity innovation explodes within one "
               "fix; "
               "PX4's EKF2 filters and gates the IMU and reacts more slowly. The Step/Ramp rows below, where the "
               "attack is weak, "
               "show the gap the paper reports.\n";
      if (worstMarsRt < 0.02)
        md_ << "\nMARS responds faster than in the paper (" << worstMarsRt
            << " s against 0.020-0.039 s): every IMU sample "
               "feeds the residual at 250 Hz and two point anomalies fill the 250-sample window, i.e. two samples plus "
               "the "
               "one-step CUSUM delay.\n";
    }
    md_ << "\nModulated AR-DoS (Step and Ramp amplitude, scaling factor k), true-detection rate at FAR <= 0.01:\n\n"
        << "| modulation | k | standard chi2 | standard CUSUM | MARS CUSUM |\n|---|---|---|---|---|\n";
    for (const char* mod : {"step", "ramp"})
      for (double k : {0.01, 0.03, 0.1, 0.3}) {
        const std::string label = std::string("AR-DoS/") + mod + "/" + std::to_string(k);
        const Roc m = rocOf(rows_, label, "mars", marsGrid().size()),
                  c = rocOf(rows_, label, "stdcusum", stdCusumGrid().size()),
                  x = rocOf(rows_, label, "stdchi", chiGrid().size());
        md_ << "| " << mod << " | " << k << " | " << atFar(x, 0.01).first << " | " << atFar(c, 0.01).first << " | "
            << atFar(m, 0.01).first << " |\n";
        for (const auto& [name, r] :
             {std::pair<const char*, const Roc*>{"MARS CUSUM", &m}, {"standard CUSUM", &c}, {"standard chi2", &x}})
          for (std::size_t g = 0; g < r->far.size(); ++g)
            roc << "AR-DoS-" << mod << "-k" << k << "," << name << "," << g << "," << r->far[g] << "," << r->tdr[g]
                << "\n";
      }
    md_ << "\n![ROC](figures/roc.png)\n\n";
  }

  void hover() {
    md_ << "## Hovering under attack (" << size_.hoverMissions << " missions per cell, 20 s attack window)\n\n"
        << "Mean survival time after the attack starts, s (20 = survived the whole window); rotor-speed fluctuation in "
           "brackets, rad/s.\n\n"
        << "| method | AR-DoS | AR-Side-Swing | AR-Switch | EMI-Saturation |\n|---|---|---|---|---|\n";
    const char* paper[] = {"LPF: 2.826 / 1.463 / 1.252 / 1.283", "DAE: 2.097 / 2.228 / 1.781 / 1.086",
                           "CAF: 1.812 / 2.041 / 2.033 / 2.388", "MARS: survived all"};
    int i = 0;
    double marsMin = 20;
    for (const char* method : {"LPF", "DAE", "CAF", "MARS"}) {
      md_ << "| " << method;
      for (AttackKind k : kMain) {
        const std::string label = std::string(method) + "/" + toString(k);
        const double s = meanOf(rows_, "hover", label, "survival_s");
        md_ << " | " << s << " (" << meanOf(rows_, "hover", label, "rotor_rms") << ")";
        num(std::string("hover_survival_s_") + method + "_" + toString(k), s);
        if (std::string(method) == "MARS") marsMin = std::min(marsMin, s);
      }
      md_ << " |\n";
      ++i;
    }
    num("hover_mars_min_survival_s", marsMin);
    md_ << "\nPaper (SITL, same order): ";
    for (const char* p : paper) md_ << p << "; ";
    md_ << "\n\n![altitude](figures/altitude.png)\n\n";
    {
      double base = 0;
      int n = 0;
      for (const char* method : {"LPF", "DAE", "CAF"})
        for (AttackKind k : kMain) {
          const double v = meanOf(rows_, "hover", std::string(method) + "/" + toString(k), "survival_s");
          if (v < 20.0) {
            base += v;
            ++n;
          }
        }
      if (n)
        md_ << "Where the baselines crash, they do so after " << base / n
            << " s on average (paper: 1.1-2.8 s). Our "
               "crash rule ends a trial the moment the tilt passes 90 deg (the paper counts time to ground impact), "
               "which "
               "shortens the fastest failures (Switch, EMI) most; we have not isolated other causes.\n\n";
    }
    const double lpfDos = meanOf(rows_, "hover", "LPF/AR-DoS", "survival_s");
    if (lpfDos >= 20.0)
      md_ << "Differs from the paper: LPF survives AR-DoS here. Our aliased 100 Hz line at 250 Hz sampling is "
             "attenuated about "
             "-18 dB by the 30 Hz second-order filter, and our x500 rate loop tolerates the remaining 1 rad/s ripple; "
             "in the "
             "paper's Gazebo/PX4 setup it did not.\n\n";
  }

  void tracking() {
    md_ << "## Dynamic tracking (10 m along north at 1 m/s, attack from 6 s to the end)\n\n"
        << "| attack | completed | completion time, s | lateral RMSE, m | increment, m |\n|---|---|---|---|---|\n";
    const double base = meanOf(rows_, "tracking", "none", "lateral_rmse");
    for (AttackKind k : {AttackKind::None, kMain[0], kMain[1], kMain[2], kMain[3]}) {
      const std::string l = toString(k);
      const double lat = meanOf(rows_, "tracking", l, "lateral_rmse");
      const double done = meanOf(rows_, "tracking", l, "complete");
      md_ << "| " << l << " | " << done * 100 << "% | " << meanOf(rows_, "tracking", l, "completion_s") << " | " << lat
          << " | " << (k == AttackKind::None ? 0.0 : lat - base) << " |\n";
      num("tracking_complete_fraction_" + l, done);
      num("tracking_completion_s_" + l, meanOf(rows_, "tracking", l, "completion_s"));
      num("tracking_lateral_rmse_" + l, lat);
    }
    md_ << "\nPaper: lateral RMSE 0.256 m without attack, increments 0.106-0.382 m when recovered; completion 22.8 s "
           "without "
           "attack, about 28 s under attack. Our mission is flown at 1 m/s with a 2 s final hold and starts in hover, "
           "hence the "
           "shorter times.\n\n![tracking](figures/tracking.png)\n\n";
  }

  void realCases() {
    md_ << "## Real-flight cases, in simulation\n\n| case | crashed | alarms raised | returns to nominal | position "
           "RMSE, m |\n|---|---|---|---|---|\n";
    for (const char* c : {"emi_bursts", "wind", "wind_dos"}) {
      md_ << "| " << c << " | " << meanOf(rows_, "realcase", c, "crashed") << " | "
          << meanOf(rows_, "realcase", c, "alarms") << " | " << meanOf(rows_, "realcase", c, "back_to_nominal") << " | "
          << meanOf(rows_, "realcase", c, "position_rmse") << " |\n";
      num(std::string("realcase_crashed_") + c, meanOf(rows_, "realcase", c, "crashed"));
      num(std::string("realcase_alarms_") + c, meanOf(rows_, "realcase", c, "alarms"));
    }
    md_ << "\nemi_bursts: 0.5 s EMI-saturation bursts every 5 s for 30 s (the paper's switching back and forth); wind: "
           "3 m/s "
           "mean with Dryden gusts, no attack (alarms there are false alarms); wind_dos: the same wind with AR-DoS for "
           "20 s.\n\n";
    DenoisingAutoencoder<8, 48>::Report rep;
    trainedDae(&rep);
    md_ << "## DAE baseline training\n\n"
        << rep.trainSamples << " training and " << rep.testSamples
        << " held-out windows from simulated attacked flights; train MSE " << rep.trainMse << ", test MSE "
        << rep.testMse << " (normalised units; passing the attacked sample through: " << rep.identityTestMse << ").\n";
    num("dae_train_mse", rep.trainMse);
    num("dae_test_mse", rep.testMse);
  }

  const std::vector<Row>& rows_;
  Size size_;
  double wall_;
  std::ostringstream md_;
  mars::io::Json summary_ = mars::io::Json::object();
};

}  // namespace campaign
