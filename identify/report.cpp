#include "report.hpp"

#include <cmath>
#include <cstdio>

namespace mars::identify {

std::string coefficientJson(const FitResult& r, const std::string& source, const VehicleModel& veh,
                            const std::vector<FlightScore>& crossFlight) {
  io::Json root = io::coefficientsJson(r.coefficients);
  io::Json se = io::Json::object();
  for (const auto& p : r.parameters) se[p.name] = p.stdError;
  root["std_error"] = std::move(se);
  io::Json r2 = io::Json::object();  // empty without held-out samples: no score, not a score of 0
  if (r.testSamples > 0)
    for (const auto& c : r.channels) r2[c.name] = c.r2Test;
  io::Json r2Train = io::Json::object(), held = io::Json::array(), cross = io::Json::array();
  for (const auto& c : r.channels) r2Train[c.name] = c.r2Train;
  for (const auto& p : r.parameters)
    if (!p.fitted) held.push_back(p.name);
  for (const auto& f : crossFlight) {
    io::Json ch = io::Json::object();
    for (const auto& c : f.channels) ch[c.name] = c.r2Test;
    cross.push_back({{"log", f.log}, {"samples", f.samples}, {"r2", std::move(ch)}});
  }
  root["fit"] = {{"tool", "mars-identify"},
                 {"log", source},
                 {"vehicle", veh.name},
                 {"train_samples", r.trainSamples},
                 {"test_samples", r.testSamples},
                 {"covariance_inflation", r.inflation},
                 {"r2_train", std::move(r2Train)},
                 {"r2_test", std::move(r2)},
                 {"held", std::move(held)},
                 {"r2_leave_one_flight_out", std::move(cross)}};
  return io::dumpJson(root) + "\n";
}

std::string fitReport(const FitResult& r, const Samples& s, const std::string& source, const VehicleModel& veh,
                      const FitOptions& opt, const std::vector<FlightScore>& crossFlight) {
  std::string o;
  char buf[512];
  o += "# mars-identify fit report\n\n";
  o += "Log: `" + source + "`  \nVehicle: " + veh.name + " (" + std::to_string(veh.rotors.size()) + " rotors, ";
  if (veh.perUnitMass)
    o += "mass unknown: every force and moment coefficient is per kg";
  else {
    std::snprintf(buf, sizeof buf, "mass %.4g kg", veh.massKg);
    o += buf;
  }
  std::snprintf(buf, sizeof buf, ", inertia diag %.4g %.4g %.4g kg m^2%s)\n\n", veh.inertia(0, 0), veh.inertia(1, 1),
                veh.inertia(2, 2), veh.perUnitMass ? " per kg" : "");
  o += buf;
  std::snprintf(buf, sizeof buf,
                "Model: %s rotor model%s; K_cp %s. %d flight%s. Grid %.0f Hz, Savitzky-Golay window %d samples, one "
                "fit sample every "
                "%d grid samples; %.1f s in the air; %zu training samples, %zu held out (one second in every %.0f, "
                "spread over the flight).\n\n",
                opt.fullModel ? "full (eq. 1)" : "near-hover (eq. 2)",
                opt.rotorInertia ? " with the rotor-inertia reaction torque" : "",
                opt.diagonalKcp ? "per axis (paper)" : "full 3x3", s.flights, s.flights == 1 ? "" : "s", s.gridHz,
                2 * s.decimation + 1, s.decimation, s.airSeconds, r.trainSamples, r.testSamples,
                opt.holdOut > 0 ? std::round(1.0 / opt.holdOut) : 0.0);
  o += buf;
  o += "## Parameters\n\n| parameter | value | standard error | relative | unit |\n|---|---|---|---|---|\n";
  for (const auto& p : r.parameters) {
    const double rel = std::fabs(p.value) > 0 ? p.stdError / std::fabs(p.value) : 0;
    if (!p.fitted)
      std::snprintf(buf, sizeof buf, "| %s | %.6g | held (%s) | | %s |\n", p.name.c_str(), p.value,
                    p.name.rfind("com_offset", 0) == 0 ? "hover balance"
                    : p.unit == "1"                    ? "weak: weighted with the nominal 1"
                                                       : "too little excitation",
                    p.unit.c_str());
    else
      std::snprintf(buf, sizeof buf, "| %s | %.6g | %.3g | %.1f%% | %s |\n", p.name.c_str(), p.value, p.stdError,
                    100 * rel, p.unit.c_str());
    o += buf;
  }
  std::snprintf(buf, sizeof buf,
                "\nStandard errors: ceres::Covariance of the weighted, Huber-robust problem, multiplied by %.2f (the "
                "largest integrated autocorrelation time of the residuals, because neighbouring samples are not "
                "independent).\n\n",
                r.inflation);
  o += buf;
  o += "## Residuals\n\nRotor-model wrench against the wrench inferred from the motion (m * specific force; "
       "I dOmega/dt + Omega x I Omega). '+comp' is the near-hover torque with the fitted compensation, evaluated as "
       "the resilient estimator uses it (heading-frame velocity).\n\n";
  o += "| channel | RMS train | R^2 train | RMS held-out | std of held-out signal | R^2 held-out | unit |\n"
       "|---|---|---|---|---|---|---|\n";
  for (const auto& c : r.channels) {
    if (r.testSamples == 0)
      std::snprintf(buf, sizeof buf, "| %s | %.4g | %.3f | none | none | none | %s |\n", c.name.c_str(), c.rmsTrain,
                    c.r2Train, c.unit.c_str());
    else
      std::snprintf(buf, sizeof buf, "| %s | %.4g | %.3f | %.4g | %.4g | %.3f | %s |\n", c.name.c_str(), c.rmsTrain,
                    c.r2Train, c.rmsTest, c.stdTest, c.r2Test, c.unit.c_str());
    o += buf;
  }
  if (!crossFlight.empty()) {
    o += "\n## Cross-flight validation (leave one flight out)\n\nEach flight scored with the coefficients fitted on "
         "all the others (training R^2 of that fit in brackets). The x/y accelerometer bias of the scored flight is a "
         "nuisance: its mean force residual is removed.\n\n| flight | samples |";
    for (const auto& c : crossFlight[0].channels) o += " " + c.name + " |";
    o += "\n|---|---|";
    for (std::size_t k = 0; k < crossFlight[0].channels.size(); ++k) o += "---|";
    o += "\n";
    for (const auto& f : crossFlight) {
      o += "| `" + f.log + "` | " + std::to_string(f.samples) + " |";
      for (const auto& c : f.channels) {
        std::snprintf(buf, sizeof buf, " %.3f (%.3f) |", c.r2Test, c.r2Train);
        o += buf;
      }
      o += "\n";
    }
  }
  if (!r.notes.empty()) {
    o += "\n## Notes\n\n";
    for (const auto& w : r.notes) o += "- " + w + "\n";
  }
  if (!r.warnings.empty()) {
    o += "\n## Warnings\n\n";
    for (const auto& w : r.warnings) o += "- " + w + "\n";
  }
  o += "\n## Solver\n\n```\n" + r.solverReport + "```\n\nPlot: `fit.png` (from `fit_series.csv`).\n";
  return o;
}

std::string seriesCsv(const FitResult& r) {
  std::string o =
      "t_s,test,thrust_meas,thrust_fit,tau_x_meas,tau_y_meas,tau_z_meas,tau_x_fit,tau_y_fit,tau_z_fit,"
      "tau_x_comp,tau_y_comp,tau_z_comp\n";
  char buf[400];
  for (const auto& s : r.series) {
    std::snprintf(buf, sizeof buf, "%.6f,%d,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", s.t, int(s.test),
                  s.thrustMeas, s.thrustFit, s.torqueMeas.x(), s.torqueMeas.y(), s.torqueMeas.z(), s.torqueFit.x(),
                  s.torqueFit.y(), s.torqueFit.z(), s.torqueComp.x(), s.torqueComp.y(), s.torqueComp.z());
    o += buf;
  }
  return o;
}

}  // namespace mars::identify
