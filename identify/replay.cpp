// mars-replay: runs the whole MARS pipeline offline over a real flight log (the readers of
// mars-identify) with the vehicle's coefficient file, and writes report.md and replay.csv: the
// resilient estimate against the log's reference attitude, the residual score, point anomalies,
// alarms, modes and estimator health, per flight phase. `--inject` adds a simulated IMU attack.
//   exit status: 0 replayed, 1 bad input, 2 usage error
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include <mars/io/coefficients.hpp>

#include "csv_reader.hpp"
#include "inputs.hpp"
#include "output_set.hpp"
#include "replay.hpp"

namespace {

using namespace mars;
using namespace mars::identify;

int fail(const std::string& msg) {
  std::fprintf(stderr, "mars-replay: error: %s\n", msg.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> logPaths;
  std::string mappingPath, vehicleArg = "x500", coefficientPath, outDir = "replay", inject = "none";
  ReplayOptions opt;
  ReadOptions read;
  CLI::App app{
      "mars-replay: runs MARS offline over real flight logs (attack-free flights: what to check before trusting "
      "MARS in the air) and reports the resilient estimate, the detector and the policy.\n"
      "exit status: 0 replayed, 1 bad input, 2 usage error",
      "mars-replay"};
  app.add_option("LOG", logPaths, ".ulg (PX4 ULog) or .csv (with --mapping, or a mars simulation log)")->required();
  app.add_option("--coefficients", coefficientPath, "the vehicle's coefficient file (mars-identify --out)")->required();
  app.add_option("--mapping", mappingPath,
                 "column mapping (JSON) for a generic CSV (identify/mappings/); it needs "
                 "\"position\" as well");
  app.add_option("--vehicle", vehicleArg, "x500, iris, hexa-x, octo-x, or a vehicle JSON; the mapping's vehicle wins")
      ->capture_default_str();
  app.add_option("--out", outDir, "report directory (report.md, replay_<n>.csv)")->capture_default_str();
  app.add_option("--aiding-rate", opt.aidingHz, "position/velocity and heading fixes fed per second")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  app.add_option("--inject", inject, "add a simulated IMU attack: none, ar-dos, side-swing, switching, emi")
      ->check(CLI::IsMember({"none", "ar-dos", "side-swing", "switching", "emi"}))
      ->capture_default_str();
  app.add_option("--inject-at", opt.injectAfterS, "the attack starts this long after the replay starts, s")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--inject-for", opt.injectForS, "attack duration, s")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--hover-tilt", opt.nearHoverTiltDeg, "near hover: reference tilt below this, deg")
      ->capture_default_str();
  app.add_option("--landing-height", opt.landingHeightM,
                 "a log that starts on the ground ends at touchdown: back within this height of the take-off "
                 "height, m (0: to the last in-air sample)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  std::string air = "auto";
  app.add_option("--air", air,
                 "still (indoors: the resilient estimator's wind is pinned at zero), moving, or auto: what the "
                 "mapping's \"air\" declares, else moving")
      ->check(CLI::IsMember({"auto", "still", "moving"}))
      ->capture_default_str();
  app.add_flag("--drop-bad-rows,--drop-nonfinite", read.dropBadRows,
               "drop CSV rows and ULog samples holding NaN/Inf or implausible values, and ULog samples stamped "
               "out of order (counted) instead of failing (as mars-identify)");
  bool libraryNoise = false;
  app.add_flag(
      "--no-model-error", libraryNoise,
      "keep the library's process noise instead of raising it to the model error the coefficient file records");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "mars-replay: %s\nrun mars-replay --help for the options\n", e.what());
    return 2;
  }
  opt.attack = inject;
  opt.modelError = !libraryNoise;

  VehicleModel vehicle;
  CsvMapping map;
  if (Error e = loadVehicleAndMapping(vehicleArg, mappingPath, vehicle, map)) return fail(e.message);
  opt.stillAir = air == "still" || (air == "auto" && !mappingPath.empty() && map.air == CsvMapping::Air::Still);
  io::CoefficientSet coefficients;
  std::string err;
  if (!io::readCoefficientFile(coefficientPath.c_str(), coefficients, &err)) return fail(coefficientPath + ": " + err);

  std::vector<ReplayResult> results;
  for (const std::string& path : logPaths) {
    FlightLog log;
    if (Error e = readFlightLog(path, mappingPath.empty() ? nullptr : &map, vehicle, read, log)) return fail(e.message);
    for (const auto& w : log.warnings) std::fprintf(stderr, "mars-replay: warning: %s: %s\n", path.c_str(), w.c_str());
    ReplayResult r;
    if (Error e = replayFlight(log, vehicle, coefficients, opt, r)) return fail(path + ": " + e.message);
    r.log = path;
    results.push_back(std::move(r));
  }
  OutputSet outputs;
  std::vector<std::pair<std::string, std::string>> files{{"report.md", replayReport(results, opt, coefficientPath)}};
  for (std::size_t k = 0; k < results.size(); ++k)
    files.emplace_back("replay_" + std::to_string(k + 1) + ".csv", results[k].csv);
  outputs.directory(outDir, files);
  if (Error e = outputs.commit()) return fail(e.message);
  std::fputs(replayReport(results, opt, coefficientPath).c_str(), stdout);
  std::printf("\nreport: %s/report.md\n", outDir.c_str());
  return 0;
}
