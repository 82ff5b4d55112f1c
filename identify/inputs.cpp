#include "inputs.hpp"

#include <filesystem>

#include "ulog.hpp"

namespace mars::identify {

Error loadVehicleAndMapping(const std::string& vehicleArg, const std::string& mappingPath, VehicleModel& vehicle,
                            CsvMapping& map) {
  if (!vehiclePreset(vehicleArg, vehicle)) {
    std::string text;
    if (Error e = readFileText(vehicleArg, text))
      return {"--vehicle: not a preset (x500, iris, hexa-x, octo-x) and " + e.message};
    io::Json v;
    std::string je;
    if (!io::parseJson(text, v, &je)) return {vehicleArg + ": JSON error: " + je};
    if (Error e = parseVehicle(v, vehicle)) return {vehicleArg + ": " + e.message};
  }
  if (mappingPath.empty()) return {};
  std::string text;
  if (Error e = readFileText(mappingPath, text)) return e;
  if (Error e = parseMapping(text, map)) return {mappingPath + ": " + e.message};
  if (map.hasVehicle) vehicle = map.vehicle;
  return {};
}

Error readFlightLog(const std::string& path, const CsvMapping* map, const VehicleModel& vehicle,
                    const ReadOptions& read, FlightLog& log) {
  const int rotors = int(vehicle.rotors.size());
  if (std::filesystem::path(path).extension() == ".ulg") {
    ULogFile u;
    if (Error e = u.parseFile(path, read.maxBytes)) return e;
    if (Error e = flightLogFromULog(u, rotors, log, read.dropBadRows)) return {path + ": " + e.message};
    log.source = path + " (ULog)";
  } else if (Error e = readCsvFile(path, map, log, read)) {
    return e;
  }
  if (log.rotorSpeed.dim != rotors)
    return {path + ": the log has " + std::to_string(log.rotorSpeed.dim) + " rotor speeds, the vehicle " +
            vehicle.name + " has " + std::to_string(rotors) + " rotors"};
  return {};
}

}  // namespace mars::identify
