#pragma once
/// @file
/// The identification tool's view of a flight: time-stamped streams as read from a log
/// (before alignment), the vehicle description it needs, and the error type of every reader.

#include <string>
#include <vector>

#include <mars/model/airframe.hpp>

namespace mars::identify {

/// Sizes and values a reader accepts: anything beyond is an error that names the limit (or, where
/// a reader documents it, a dropped row), never an allocation or a fit on nonsense.
inline constexpr std::size_t kMaxRotors = 16;                                  ///< rotor-speed columns or topics
inline constexpr std::size_t kMaxColumns = 4096;                               ///< CSV header fields
inline constexpr std::size_t kMaxLineBytes = 1 << 20;                          ///< one CSV line
inline constexpr double kMaxMassKg = 1000, kMaxInertia = 1000, kMaxArmM = 10;  ///< vehicle files
/// Physically plausible magnitudes of the logged signals (far beyond any sensor's range).
struct Plausible {
  static constexpr double rotorSpeed = 2e4;      ///< rad/s (190,000 rpm)
  static constexpr double bodyRate = 100;        ///< rad/s (5,700 deg/s; gyros saturate near 35)
  static constexpr double specificForce = 2000;  ///< m/s^2 (200 g; accelerometers saturate near 32 g)
  static constexpr double velocity = 300;        ///< m/s
  static constexpr double position = 1e7;        ///< m (beyond any local frame)
};
/// Memory a run may use for a log's streams and for the resampling grid, each (bytes).
inline constexpr std::size_t kDefaultMemoryBudget = std::size_t(384) << 20;

/// One time series: t strictly increasing (s), values row-major (t.size() x dim).
struct Stream {
  int dim{0};
  std::vector<double> t;
  std::vector<double> v;
  bool empty() const { return t.empty(); }
  std::size_t size() const { return t.size(); }
  double at(std::size_t row, int col) const { return v[row * std::size_t(dim) + std::size_t(col)]; }
  void push(double time, const double* values) {
    t.push_back(time);
    v.insert(v.end(), values, values + dim);
  }
};

/// Rotor layout and inertial data used by the fit (dynamic rotor count).
struct VehicleModel {
  std::string name{"x500"};
  double massKg{2.0};                                    ///< 1 with perUnitMass
  bool perUnitMass{false};                               ///< mass unknown: fit coefficients per kg
  Matrix3<double> inertia{Matrix3<double>::Identity()};  ///< kg m^2 (per kg with perUnitMass)
  std::vector<RotorGeometry<double>> rotors;

  template <int N> static VehicleModel from(const Airframe<double, N>& af, std::string name) {
    VehicleModel m;
    m.name = std::move(name);
    m.massKg = af.mass;
    m.inertia = af.inertia;
    m.rotors.assign(af.rotors.begin(), af.rotors.end());
    return m;
  }
};

/// Everything read from one log, in SI units and the library's frames (earth NED, body FRD,
/// Hamilton quaternion body -> earth, rotor speeds in rad/s in the vehicle's rotor order).
struct FlightLog {
  std::string source;  ///< file name and format
  Stream rotorSpeed;   ///< dim = number of rotors, rad/s
  Stream gyro;         ///< body rate, rad/s
  Stream accel;        ///< specific force, m/s^2 (may be empty: velocity is differentiated)
  Stream velocity;     ///< earth-frame velocity, m/s
  Stream attitude;     ///< quaternion w, x, y, z
  Stream position;     ///< earth-frame position, m (optional: mars-replay needs it, the fit does not)
  std::vector<std::string> warnings;
};

/// A reader's or the fit's failure: what went wrong, in words a user can act on.
struct Error {
  std::string message;
  explicit operator bool() const { return !message.empty(); }
};

/// Checks that a stream's time is strictly increasing and its values finite; names the stream
/// and the first offending sample.
Error validateStream(const Stream& s, const char* name);

/// The plausible magnitude of a stream's values (Plausible), by the stream's name in FlightLog:
/// "rotor_speed", "gyro", "accel", "velocity"; 0 for streams with their own check (attitude, time).
double plausibleLimit(const char* stream);

}  // namespace mars::identify
