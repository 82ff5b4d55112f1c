// mars-identify: fits rotor (a, b, lambda, mu) and torque-compensation (K_cp, tau_b) coefficients
// from a logged flight. Run without arguments for usage.
#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "csv_reader.hpp"
#include "fit.hpp"
#include "report.hpp"
#include "ulog.hpp"

#ifndef MARS_IDENTIFY_SOURCE_DIR
#define MARS_IDENTIFY_SOURCE_DIR ""
#endif
#ifndef MARS_IDENTIFY_DATA_DIR
#define MARS_IDENTIFY_DATA_DIR ""
#endif

namespace {

const char* kUsage =
    "usage: mars-identify LOG [options]\n"
    "  LOG                     .ulg (PX4 ULog), or .csv (a mars simulation log, or any CSV with --mapping)\n"
    "  --mapping FILE.json     column mapping for a generic CSV (see identify/mappings/)\n"
    "  --vehicle NAME|FILE     x500 (default), iris, hexa-x, octo-x, or a vehicle JSON; the mapping's vehicle wins\n"
    "  --model full|near-hover full: eq. 1, hub velocities and lambda2/4, mu2/4 (default); near-hover: eq. 2\n"
    "  --no-accel-bias         do not fit a constant accelerometer bias\n"
    "  --no-com                do not fit the centre of mass's x/y offset\n"
    "  --accel-bias-prior S    prior standard deviation of that bias (default 0.02 m/s^2)\n"
    "  --fit-inertia           also fit roll and pitch inertia scale factors\n"
    "  --kcp full|diagonal     K_cp as a 3x3 matrix (default) or per axis as in the paper\n"
    "  --t0 S --t1 S           restrict the fit to this time range (log time, s)\n"
    "  --holdout F             fraction held out at the end for validation (default 0.2)\n"
    "  --window S              smoothing/differentiation window (default 0.04 s)\n"
    "  --rotor-delay S         rotor speeds lag the motion by S seconds (telemetry/filter delay)\n"
    "  --drop-nonfinite        drop CSV rows with NaN/Inf instead of failing\n"
    "  --allow-weak            write results even when a key parameter is poorly determined\n"
    "  --out FILE.json         coefficient file (default mars_coefficients.json)\n"
    "  --report DIR            report directory (default: next to --out, <name>_report)\n"
    "  --no-plot               skip fit.png\n"
    "exit status: 0 fitted, 1 bad input or failed fit (nothing written), 2 usage error\n";

bool endsWith(const std::string& s, const char* suffix) {
  const std::size_t n = std::strlen(suffix);
  return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

std::string plotScript() {
  if (const char* env = std::getenv("MARS_IDENTIFY_PLOT")) return env;
  for (const std::string& dir : {std::string(MARS_IDENTIFY_DATA_DIR), std::string(MARS_IDENTIFY_SOURCE_DIR)}) {
    if (dir.empty()) continue;
    const std::string p = dir + "/plot_fit.py";
    struct stat st {};
    if (stat(p.c_str(), &st) == 0) return p;
  }
  return "";
}

/// mkdir -p.
bool makeDirs(const std::string& path) {
  for (std::size_t i = 1; i <= path.size(); ++i) {
    if (i < path.size() && path[i] != '/') continue;
    const std::string p = path.substr(0, i);
    if (mkdir(p.c_str(), 0755) != 0 && errno != EEXIST) return false;
  }
  return true;
}

int fail(const std::string& msg) {
  std::fprintf(stderr, "mars-identify: error: %s\n", msg.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace mars::identify;
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  std::string logPath = argv[1], mappingPath, vehicleArg = "x500", outPath = "mars_coefficients.json", reportDir;
  PrepareOptions prep;
  FitOptions fit;
  ReadOptions read;
  bool plot = true;
  for (int i = 2; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&](const char* what) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "mars-identify: %s needs %s\n%s", k.c_str(), what, kUsage);
        std::exit(2);
      }
      return argv[++i];
    };
    auto number = [&](const char* what) {
      const char* v = value(what);
      char* end = nullptr;
      const double d = std::strtod(v, &end);
      if (end == v || *end) {
        std::fprintf(stderr, "mars-identify: %s: \"%s\" is not a number\n", k.c_str(), v);
        std::exit(2);
      }
      return d;
    };
    if (k == "--mapping") mappingPath = value("a file");
    else if (k == "--vehicle") vehicleArg = value("a name or file");
    else if (k == "--model") {
      const std::string m = value("near-hover or full");
      if (m != "near-hover" && m != "full") return std::fprintf(stderr, "mars-identify: --model near-hover|full\n"), 2;
      fit.fullModel = m == "full";
    } else if (k == "--fit-inertia") fit.fitInertia = true;
    else if (k == "--no-accel-bias") fit.accelBias = false;
    else if (k == "--no-com") fit.fitCenterOfMass = false;
    else if (k == "--accel-bias-prior") fit.accelBiasSigma = number("m/s^2");
    else if (k == "--kcp") {
      const std::string m = value("full or diagonal");
      if (m != "full" && m != "diagonal") return std::fprintf(stderr, "mars-identify: --kcp full|diagonal\n"), 2;
      fit.diagonalKcp = m == "diagonal";
    } else if (k == "--t0") prep.t0 = number("seconds");
    else if (k == "--t1") prep.t1 = number("seconds");
    else if (k == "--holdout") fit.holdOut = number("a fraction");
    else if (k == "--window") prep.windowS = number("seconds");
    else if (k == "--rotor-delay") prep.rotorDelayS = number("seconds");
    else if (k == "--drop-nonfinite") read.dropNonFinite = true;
    else if (k == "--allow-weak") fit.allowWeak = true;
    else if (k == "--out") outPath = value("a file");
    else if (k == "--report") reportDir = value("a directory");
    else if (k == "--no-plot") plot = false;
    else {
      std::fprintf(stderr, "mars-identify: unknown option %s\n%s", k.c_str(), kUsage);
      return 2;
    }
  }
  if (!(fit.holdOut >= 0 && fit.holdOut <= 0.5)) return std::fprintf(stderr, "mars-identify: --holdout must be in [0, 0.5]\n"), 2;
  if (!(fit.accelBiasSigma > 0)) return std::fprintf(stderr, "mars-identify: --accel-bias-prior must be positive\n"), 2;
  if (!(prep.windowS > 0 && prep.windowS < 1)) return std::fprintf(stderr, "mars-identify: --window must be in (0, 1) s\n"), 2;
  if (reportDir.empty()) reportDir = (endsWith(outPath, ".json") ? outPath.substr(0, outPath.size() - 5) : outPath) + "_report";

  // vehicle
  VehicleModel vehicle;
  if (!vehiclePreset(vehicleArg, vehicle)) {
    std::string text;
    if (Error e = readFileText(vehicleArg, text)) return fail("--vehicle: not a preset (x500, iris, hexa-x, octo-x) and " + e.message);
    mars::io::JsonValue v;
    mars::io::JsonError je;
    if (!mars::io::JsonParser::parse(text, v, &je)) return fail(vehicleArg + ": JSON error: " + je.message);
    if (Error e = parseVehicle(v, vehicle)) return fail(vehicleArg + ": " + e.message);
  }

  // log
  FlightLog log;
  if (endsWith(logPath, ".ulg")) {
    ULogFile u;
    if (Error e = u.parseFile(logPath)) return fail(e.message);
    if (Error e = flightLogFromULog(u, int(vehicle.rotors.size()), log)) return fail(logPath + ": " + e.message);
    log.source = logPath + " (ULog)";
  } else {
    CsvMapping map;
    if (!mappingPath.empty()) {
      std::string text;
      if (Error e = readFileText(mappingPath, text)) return fail(e.message);
      if (Error e = parseMapping(text, map)) return fail(mappingPath + ": " + e.message);
      if (map.hasVehicle) vehicle = map.vehicle;
    }
    if (Error e = readCsvFile(logPath, mappingPath.empty() ? nullptr : &map, log, read)) return fail(e.message);
    if (log.rotorSpeed.dim != int(vehicle.rotors.size()))
      return fail("the log has " + std::to_string(log.rotorSpeed.dim) + " rotor speeds, the vehicle " + vehicle.name +
                  " has " + std::to_string(vehicle.rotors.size()) + " rotors");
  }
  for (const auto& w : log.warnings) std::fprintf(stderr, "mars-identify: warning: %s\n", w.c_str());

  Samples samples;
  if (Error e = prepareSamples(log, prep, samples)) return fail(logPath + ": " + e.message);
  FitResult result;
  if (Error e = fitCoefficients(samples, vehicle, fit, result)) return fail(logPath + ": " + e.message);

  // outputs: all text first, then atomic writes
  const std::string json = coefficientJson(result, log.source, vehicle);
  const std::string report = fitReport(result, samples, log.source, vehicle, fit);
  const std::string series = seriesCsv(result);
  if (!makeDirs(reportDir)) return fail("cannot create " + reportDir);
  if (Error e = writeAtomically(reportDir + "/report.md", report)) return fail(e.message);
  if (Error e = writeAtomically(reportDir + "/fit_series.csv", series)) return fail(e.message);
  if (Error e = writeAtomically(outPath, json)) return fail(e.message);
  std::fputs(report.c_str(), stdout);
  if (plot) {
    const std::string script = plotScript();
    if (script.empty()) {
      std::fprintf(stderr, "mars-identify: warning: plot_fit.py not found (set MARS_IDENTIFY_PLOT); no fit.png\n");
    } else {
      const std::string cmd = "/usr/bin/python3 '" + script + "' '" + reportDir + "/fit_series.csv' '" + reportDir +
                              "/fit.png' > /dev/null 2>&1";
      if (std::system(cmd.c_str()) != 0)
        std::fprintf(stderr, "mars-identify: warning: the plot failed (needs /usr/bin/python3 with matplotlib); no fit.png\n");
    }
  }
  std::printf("\ncoefficients: %s\nreport: %s/report.md\n", outPath.c_str(), reportDir.c_str());
  return 0;
}
