#pragma once
/// @file
/// What mars-identify and mars-replay read alike: the vehicle and the CSV mapping named on
/// the command line, and one flight log by its extension.

#include <string>

#include "csv_reader.hpp"
#include "flight_log.hpp"

namespace mars::identify {

/// The vehicle (a preset name or a vehicle JSON file) and, for a non-empty mappingPath, the CSV
/// mapping; a mapping that describes its vehicle replaces vehicleArg's.
Error loadVehicleAndMapping(const std::string& vehicleArg, const std::string& mappingPath, VehicleModel& vehicle,
                            CsvMapping& map);

/// One log: .ulg through the ULog reader, anything else as CSV (through map when given, else a
/// mars::sim log). Refuses a log whose rotor count is not the vehicle's.
Error readFlightLog(const std::string& path, const CsvMapping* map, const VehicleModel& vehicle,
                    const ReadOptions& read, FlightLog& log);

}  // namespace mars::identify
