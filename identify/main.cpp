// mars-identify: fits rotor (a, b, lambda, mu) and torque-compensation (K_cp, tau_b) coefficients
// from a logged flight. `mars-identify --help` lists the options.
//   exit status: 0 fitted, 1 bad input or failed fit (nothing written), 2 usage error
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "csv_reader.hpp"
#include "fit.hpp"
#include "inputs.hpp"
#include "output_set.hpp"
#include "report.hpp"

#ifndef MARS_IDENTIFY_SOURCE_DIR
#define MARS_IDENTIFY_SOURCE_DIR ""
#endif
#ifndef MARS_IDENTIFY_DATA_DIR
#define MARS_IDENTIFY_DATA_DIR ""
#endif

extern char** environ;

namespace {

namespace fs = std::filesystem;

std::string plotScript() {
  if (const char* env = std::getenv("MARS_IDENTIFY_PLOT")) return env;
  for (const char* dir : {MARS_IDENTIFY_DATA_DIR, MARS_IDENTIFY_SOURCE_DIR}) {
    if (!*dir) continue;
    std::error_code ec;
    const fs::path p = fs::path(dir) / "plot_fit.py";
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return "";
}

/// Runs `/usr/bin/python3 SCRIPT SERIES PNG` from an argument vector (no shell), output discarded.
/// A script that is not a .py file is run directly (MARS_IDENTIFY_PLOT may name any program).
bool runPlot(const std::string& script, const fs::path& series, const fs::path& png) {
  const bool python = script.size() > 3 && script.compare(script.size() - 3, 3, ".py") == 0;
  std::string prog = python ? "/usr/bin/python3" : script;
  std::string a1 = script, a2 = series.string(), a3 = png.string();
  char* argvPython[] = {prog.data(), a1.data(), a2.data(), a3.data(), nullptr};
  char* argvDirect[] = {prog.data(), a2.data(), a3.data(), nullptr};
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, prog.c_str(), &fa, nullptr, python ? argvPython : argvDirect, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return false;
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

int fail(const std::string& msg) {
  std::fprintf(stderr, "mars-identify: error: %s\n", msg.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace mars::identify;
  std::vector<std::string> logPaths;
  std::string mappingPath, vehicleArg = "x500", outPath = "mars_coefficients.json", reportDir;
  std::string model = "full", kcp = "diagonal";
  PrepareOptions prep;
  FitOptions fit;
  ReadOptions read;
  bool noPlot = false, noAccelBias = false, noCom = false;
  double memoryMiB = double(kDefaultMemoryBudget >> 20);

  CLI::App app{
      "mars-identify: fits the rotor model (eqs. 1-3) and the torque compensation (eq. 4) to a logged flight.\n"
      "exit status: 0 fitted, 1 bad input or failed fit (nothing written), 2 usage error",
      "mars-identify"};
  app.add_option("LOG", logPaths,
                 ".ulg (PX4 ULog), or .csv (a mars simulation log, or any CSV with --mapping); several logs of one "
                 "vehicle are fitted together and validated leave-one-flight-out")
      ->required();
  app.add_option("--mapping", mappingPath, "column mapping (JSON) for a generic CSV (see identify/mappings/)");
  app.add_option("--vehicle", vehicleArg, "x500, iris, hexa-x, octo-x, or a vehicle JSON; the mapping's vehicle wins")
      ->capture_default_str();
  app.add_option("--model", model, "full: eq. 1, hub velocities and lambda2/4, mu2/4; near-hover: eq. 2")
      ->check(CLI::IsMember({"full", "near-hover"}))
      ->capture_default_str();
  app.add_flag("--no-accel-bias", noAccelBias, "do not fit a constant accelerometer bias");
  app.add_flag("--no-com", noCom, "do not fit the centre of mass's x/y offset");
  app.add_flag("--com-from-hover", fit.comFromHoverBalance,
               "take that offset from the rotor-speed balance of the quasi-static samples and hold it");
  app.add_option("--accel-bias-prior", fit.accelBiasSigma, "prior standard deviation of that bias, m/s^2")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--fit-inertia", fit.fitInertia, "also fit roll and pitch inertia scale factors");
  bool noRotorInertia = false;
  app.add_flag("--no-rotor-inertia", noRotorInertia, "do not fit the rotor-inertia reaction torque J_r domega/dt");
  bool noImuPosition = false;
  app.add_flag(
      "--no-imu-position", noImuPosition,
      "do not fit the IMU's position from the centre of mass (its lever arm: Omega_dot x r + Omega x (Omega x r))");
  app.add_option("--kcp", kcp, "K_cp per axis as in the paper, or a full 3x3 matrix")
      ->check(CLI::IsMember({"full", "diagonal"}))
      ->capture_default_str();
  app.add_option("--t0", prep.t0, "fit only from this log time, s");
  app.add_option("--t1", prep.t1, "fit only up to this log time, s");
  app.add_option("--holdout", fit.holdOut,
                 "fraction held out for validation, one second in every 1/FRACTION (default 0.2 for one log, 0 for "
                 "several: they are "
                 "validated leave-one-flight-out)")
      ->check(CLI::Range(0.0, 0.5))
      ->capture_default_str();
  app.add_option("--window", prep.windowS, "smoothing/differentiation window, s")
      ->check(CLI::Range(1e-3, 0.999))
      ->capture_default_str();
  app.add_option("--rotor-delay", prep.rotorDelayS, "rotor speeds lag the motion by this much, s")
      ->check(CLI::Range(-1.0, 1.0));
  app.add_flag("--drop-bad-rows,--drop-nonfinite", read.dropBadRows,
               "drop CSV rows and ULog samples holding NaN/Inf or implausible values, and ULog samples stamped "
               "out of order (counted) instead of failing");
  app.add_option("--max-memory", memoryMiB, "memory for the log's streams, and again for the resampling grid, MiB")
      ->check(CLI::Range(16.0, 1048576.0))
      ->capture_default_str();
  app.add_flag("--allow-weak", fit.allowWeak,
               "keep poorly determined coefficients at their fitted values (default: held at 0, inertia scales at 1) "
               "and write a fit whose held-out thrust error is above the usable limit (15% of the mean thrust)");
  app.add_option("--out", outPath, "coefficient file")->capture_default_str();
  app.add_option("--report", reportDir, "report directory (default: next to --out, <name>_report)");
  app.add_flag("--no-plot", noPlot, "skip fit.png");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "mars-identify: %s\nrun mars-identify --help for the options\n", e.what());
    return 2;
  }
  fit.fullModel = model == "full";
  fit.rotorInertia = !noRotorInertia;
  fit.imuPosition = !noImuPosition;
  if (logPaths.size() > 1 && app.count("--holdout") == 0) fit.holdOut = 0;
  fit.diagonalKcp = kcp == "diagonal";
  fit.accelBias = !noAccelBias;
  fit.fitCenterOfMass = !noCom;
  read.maxBytes = prep.maxGridBytes = std::size_t(memoryMiB) << 20;
  const fs::path out(outPath);
  const fs::path report =
      reportDir.empty() ? out.parent_path() / (out.stem().string() + "_report") : fs::path(reportDir);

  // vehicle, mapping
  VehicleModel vehicle;
  CsvMapping map;
  if (Error e = loadVehicleAndMapping(vehicleArg, mappingPath, vehicle, map)) return fail(e.message);
  // logs: each read, resampled and cut on its own, then appended as one more flight
  Samples samples;
  std::vector<std::string> sources;
  for (const std::string& logPath : logPaths) {
    FlightLog log;
    if (Error e = readFlightLog(logPath, mappingPath.empty() ? nullptr : &map, vehicle, read, log))
      return fail(e.message);
    for (const auto& w : log.warnings)
      std::fprintf(stderr, "mars-identify: warning: %s: %s\n", logPath.c_str(), w.c_str());
    Samples one;
    if (Error e = prepareSamples(log, prep, one)) return fail(logPath + ": " + e.message);
    if (Error e = appendSamples(samples, one)) return fail(logPath + ": " + e.message);
    sources.push_back(log.source);
  }
  std::string source = sources[0];
  for (std::size_t k = 1; k < sources.size(); ++k) source += ", " + sources[k];

  // leave one flight out: the test of a coefficient set is a flight it was not fitted on
  std::vector<FlightScore> crossFlight;
  if (samples.flights > 1) {
    FitOptions lofo = fit;
    lofo.holdOut = 0;
    for (int k = 0; k < samples.flights; ++k) {
      FitResult part;
      if (Error e = fitCoefficients(selectFlights(samples, k, true), vehicle, lofo, part))
        return fail("the fit without " + logPaths[std::size_t(k)] + ": " + e.message);
      for (const auto& w : part.warnings)
        std::fprintf(stderr, "mars-identify: warning: fit without %s: %s\n", logPaths[std::size_t(k)].c_str(),
                     w.c_str());
      FlightScore fsc;
      fsc.log = logPaths[std::size_t(k)];
      const Samples mine = selectFlights(samples, k, false);
      fsc.samples = mine.size();
      fsc.channels = scoreFit(part, mine, vehicle, lofo);
      for (std::size_t c = 0; c < fsc.channels.size() && c < part.channels.size(); ++c)
        fsc.channels[c].r2Train = part.channels[c].r2Train;
      crossFlight.push_back(std::move(fsc));
    }
  }
  FitResult result;
  if (Error e = fitCoefficients(samples, vehicle, fit, result)) return fail(source + ": " + e.message);
  for (const auto& w : result.warnings) std::fprintf(stderr, "mars-identify: warning: %s\n", w.c_str());
  result.coefficients.rotorDelayS = prep.rotorDelayS;  // the RSE extrapolates the tachometers by it
  // the model error the file records: what a flight the fit did not see shows (the cross-flight RMS per
  // axis, relative to the final fit's own), never less than in-sample
  for (int k = 0; k < 6 && !crossFlight.empty(); ++k) {
    double ratio = 1;
    for (const auto& f : crossFlight)
      if (std::size_t(k) < f.channels.size() && std::size_t(k) < result.channels.size() &&
          result.channels[std::size_t(k)].rmsTrain > 0)
        ratio = std::max(ratio, f.channels[std::size_t(k)].rmsTest / result.channels[std::size_t(k)].rmsTrain);
    if (k < 3) {
      result.coefficients.accelerationDensity(k) *= ratio;
      result.coefficients.specificForceRms(k) *= ratio;
    } else
      result.coefficients.angularAccelerationDensity(k - 3) *= ratio;
  }

  // outputs: the report directory and the coefficient file, all or nothing
  const std::string text = fitReport(result, samples, source, vehicle, fit, crossFlight);
  OutputSet outputs;
  outputs.directory(report, {{"report.md", text}, {"fit_series.csv", seriesCsv(result)}});
  outputs.file(out, coefficientJson(result, source, vehicle, crossFlight));
  bool plotted = false;
  const std::string script = noPlot ? std::string() : plotScript();
  if (!noPlot)
    outputs.beforeCommit([&](const std::vector<fs::path>& dirs) {
      plotted = !script.empty() && runPlot(script, dirs[0] / "fit_series.csv", dirs[0] / "fit.png");
    });
  if (Error e = outputs.commit()) return fail(e.message);
  if (!noPlot && script.empty())
    std::fprintf(stderr, "mars-identify: warning: plot_fit.py not found (set MARS_IDENTIFY_PLOT); no fit.png\n");
  else if (!noPlot && !plotted)
    std::fprintf(stderr,
                 "mars-identify: warning: the plot failed (needs /usr/bin/python3 with matplotlib); no fit.png\n");
  std::fputs(text.c_str(), stdout);
  std::printf("\ncoefficients: %s\nreport: %s/report.md\n", out.c_str(), report.c_str());
  return 0;
}
