#pragma once
/// @file
/// Generic CSV flight logs with a mapping file (column names, unit scales, frames, motor
/// order and spin), and the simulation's own CSV schema (include/mars/sim/log.hpp).
///
/// Mapping file (JSON, format "mars-csv-mapping", version 1):
///   { "format": "mars-csv-mapping", "version": 1,
///     "time":        { "column": "t_s", "unit": "s" },
///     "rotor_speed": { "columns": ["m1", "m2", "m3", "m4"], "unit": "rpm" },   // vehicle order
///     "gyro":        { "columns": [...], "unit": "rad/s" },
///     "accel":       { "columns": [...], "unit": "m/s^2" },     // optional
///     "velocity":    { "columns": [...], "unit": "m/s" },
///     "position":    { "columns": [...], "unit": "m" },          // optional (mars-replay)
///     "attitude":    { "columns": [w, x, y, z] },               // or "order": "xyzw"
///     "body_frame": "FRD" | "FLU", "earth_frame": "NED" | "ENU",
///     "air": "still" | "moving",                                   // optional (mars-replay --air auto)
///     "vehicle": { see parseVehicle() } }                     // optional
/// Units: "scale" (a number multiplying the column) or "unit", one of s, ms, us, rad/s, rpm, deg/s,
/// m/s^2, g, m/s, cm/s, mm/s, m, cm, mm.

#include <string>
#include <string_view>

#include <mars/io/json.hpp>

#include "flight_log.hpp"

namespace mars::identify {

struct ColumnGroup {
  std::vector<std::string> columns;
  double scale{1};
};

struct CsvMapping {
  ColumnGroup time, rotorSpeed, gyro, accel, velocity, attitude, position;  ///< position optional
  bool attitudeXyzw{false};
  bool bodyFlu{false};   ///< body axes forward-left-up (ROS) instead of FRD
  bool earthEnu{false};  ///< earth axes east-north-up instead of NED
  bool hasVehicle{false};
  VehicleModel vehicle;
  /// "air": "still" (indoors, e.g. under motion capture) or "moving"; absent: not declared
  enum class Air { Unspecified, Still, Moving } air{Air::Unspecified};
};

struct ReadOptions {
  bool dropBadRows{
      false};  ///< drop rows holding NaN/Inf or implausible values (counted in warnings) instead of failing
  std::size_t maxBytes{kDefaultMemoryBudget};  ///< memory for the streams read; more is an error
};

/// Parses a mapping file's text.
Error parseMapping(std::string_view json, CsvMapping& out);

/// Vehicle description: { "name": "…", "mass_kg": 0.6 | null (unknown: per unit mass),
///   "inertia_kg_m2": [Ixx, Iyy, Izz] (per kg when the mass is unknown),
///   "rotors": [ { "position": [x, y, z], "spin": "cw" | "ccw", "normal": [0, 0, 1] }, … ] }
/// in body FRD, m; spin seen from above. Alternatively { "preset": "x500" | "iris" }.
Error parseVehicle(const io::Json& v, VehicleModel& out);

/// Built-in vehicles: x500, iris, hexa-x, octo-x.
bool vehiclePreset(std::string_view name, VehicleModel& out);

/// The mapping for the simulator's CSV log with the given rotor count (tachometers, IMU, the
/// flight computer's velocity and attitude estimates).
CsvMapping simulationMapping(int rotors);

/// True when a CSV header is the simulator's schema; sets the rotor count.
bool isSimulationHeader(std::string_view headerLine, int* rotors);

/// Reads CSV text through a mapping into a log (streams in SI, NED/FRD).
Error readMappedCsvText(std::string_view text, const CsvMapping& map, FlightLog& out, const ReadOptions& opt = {});

/// Reads CSV text; the mapping may be null for a simulation log (detected from its header).
Error readCsvText(std::string_view text, const CsvMapping* map, FlightLog& out, const ReadOptions& opt = {});

/// Reads a file line by line (never whole in memory); the mapping may be null as above.
/// Every cell is checked: finite, and within the Plausible magnitude of its stream.
Error readCsvFile(const std::string& path, const CsvMapping* map, FlightLog& out, const ReadOptions& opt = {});

/// A whole (small) file into a string: mappings, vehicle and coefficient files.
Error readFileText(const std::string& path, std::string& out, std::size_t maxBytes = std::size_t(16) << 20);

}  // namespace mars::identify
