#pragma once
/// @file
/// Coefficient file (JSON, written by mars-identify) -> the library's rotor, compensation
/// and airframe types. Kept out of mars.hpp: only code that wants files includes it.
///
/// Schema (format "mars-coefficients", version 1):
///   { "format": "mars-coefficients", "version": 1, "model": "near-hover" | "full",
///     "per_unit_mass": false,            // true: every force/moment coefficient is per kg
///     "mass_kg": 2.0, "inertia_kg_m2": [Ixx, Iyy, Izz] or 3x3 rows,
///     "com_offset_m": [x, y, z],          // centre of mass relative to the geometry's origin
///     "imu_position_m": [x, y, z],        // the IMU relative to the centre of mass (optional)
///     "rotor_delay_s": d,                 // the rotor speeds lag the motion by d (optional, 0)
///     "rotor": { "a":…, "b":…, "lambda1":…, …, "mu4":…,        // SI, see RotorCoefficients
///                "rotor_inertia": J_r,    // kg m^2: reaction torque -eps_i J_r domega_i/dt k_i (optional, 0)
///                "mu5": mu5 },            // spin-independent flapping moment -omega mu5 (v_A x k_i) (optional, 0)
///     "rotors": [ { "position": [x, y, z], "epsilon": 1 | -1, "normal": [0, 0, 1] }, … ],
///                                          // the geometry the fit used, in motor order (optional)
///     "compensation": { "Kcp": [[…],[…],[…]] or [kx, ky, kz], "tau_b": [x, y, z] },
///     "model_error": { "acceleration_density": [x, y, z],          // m/s^2/sqrt(Hz) (optional)
///                      "angular_acceleration_density": [x, y, z],  // rad/s^2/sqrt(Hz) (optional)
///                      "specific_force_rms": [x, y, z] },          // m/s^2, body axes (optional)
///     "imu_noise": { "gyro": [x, y, z], "accel": [x, y, z] },   // rad/s, m/s^2 per sample (optional)
///     "std_error": { same names as rotor/compensation, optional },
///     "fit": { free-form provenance, optional } }
/// Missing rotor members are zero; unknown members are ignored (forward compatible).

#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "mars/io/json.hpp"
#include "mars/model/airframe.hpp"
#include "mars/model/wrench.hpp"

namespace mars::io {

/// Everything a coefficient file holds, in double.
struct CoefficientSet {
  std::string model{"near-hover"};
  bool perUnitMass{false};
  double massKg{0};                                    ///< mass the fit assumed or found (0: unknown)
  Matrix3<double> inertia{Matrix3<double>::Zero()};    ///< inertia the fit assumed or found (0: unknown)
  Vector3<double> comOffset{Vector3<double>::Zero()};  ///< centre of mass from the rotor geometry's origin, m
  double rotorDelayS{0};  ///< the logged rotor speeds lag the motion by this much (RseParams::tachometerDelayS)
  /// The IMU's position from the centre of mass, body FRD, m (Airframe::imuPosition), when the
  /// file records it (hasImuPosition).
  Vector3<double> imuPosition{Vector3<double>::Zero()};
  bool hasImuPosition{false};
  /// eq. 1's coefficients, mu5 and J_r (rotor.rotor_inertia; per kg when perUnitMass)
  RotorCoefficients<double> rotor{};
  TorqueCompensation<double> compensation{};
  /// Rotor geometry the fit used (positions from the geometry's origin, spin, normal), motor order;
  /// empty in files that do not record it.
  std::vector<RotorGeometry<double>> rotors;
  /// The model error the fit left, as white-noise densities (RMS x sqrt(correlation time)):
  /// specific force, m/s^2/sqrt(Hz), and angular acceleration, rad/s^2/sqrt(Hz), per body axis.
  /// Zero: not recorded. See applyModelError().
  Vector3<double> accelerationDensity{Vector3<double>::Zero()};
  Vector3<double> angularAccelerationDensity{Vector3<double>::Zero()};
  /// RMS of the specific force the rotor model left unexplained, m/s^2 per body axis (what the
  /// accelerometer residual shows with no attack; see applyResidualFloor). Zero: not recorded.
  Vector3<double> specificForceRms{Vector3<double>::Zero()};
  /// The IMU's noise per sample in the air on the logs the fit used (raw about smoothed, at the
  /// log's rate), rad/s and m/s^2 per body axis: vibration included. Zero: not recorded.
  Vector3<double> gyroNoise{Vector3<double>::Zero()}, accelNoise{Vector3<double>::Zero()};
};

namespace detail {
inline double* rotorField(RotorCoefficients<double>& c, std::string_view name) {
  if (name == "a") return &c.a;
  if (name == "b") return &c.b;
  if (name == "lambda1") return &c.lambda1;
  if (name == "lambda2") return &c.lambda2;
  if (name == "lambda3") return &c.lambda3;
  if (name == "lambda4") return &c.lambda4;
  if (name == "mu1") return &c.mu1;
  if (name == "mu2") return &c.mu2;
  if (name == "mu3") return &c.mu3;
  if (name == "mu4") return &c.mu4;
  if (name == "mu5") return &c.mu5;
  if (name == "rotor_inertia") return &c.rotorInertia;
  return nullptr;
}
inline constexpr const char* kRotorNames[] = {"a",   "b",   "lambda1", "lambda2", "lambda3", "lambda4",
                                              "mu1", "mu2", "mu3",     "mu4",     "mu5",     "rotor_inertia"};

inline bool fail(std::string* err, const std::string& msg) {
  if (err) *err = msg;
  return false;
}
/// A 3-vector, or a 3x3 matrix given as three rows; a vector fills the diagonal.
inline bool readMatrix3(const Json& v, Matrix3<double>& m) {
  if (!v.is_array() || v.size() != 3) return false;
  const bool isMatrix = v[0].is_array();
  m.setZero();
  for (std::size_t r = 0; r < 3; ++r) {
    const Json& e = v[r];
    if (isMatrix) {
      if (!e.is_array() || e.size() != 3) return false;
      for (std::size_t c = 0; c < 3; ++c)
        if (!finiteNumber(e[c], m(int(r), int(c)))) return false;
    } else if (!finiteNumber(e, m(int(r), int(r)))) {
      return false;
    }
  }
  return true;
}
inline bool readVector3(const Json& v, Vector3<double>& out) {
  if (!v.is_array() || v.size() != 3) return false;
  for (std::size_t i = 0; i < 3; ++i)
    if (!finiteNumber(v[i], out(int(i)))) return false;
  return true;
}
inline Json matrixJson(const Matrix3<double>& m) {
  Json rows = Json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return rows;
}
inline Json vectorJson(const Vector3<double>& v) { return Json::array({v(0), v(1), v(2)}); }
/// The member key of object o, or nullptr.
inline const Json* member(const Json& o, const char* key) {
  const auto it = o.find(key);
  return it == o.end() ? nullptr : &*it;
}
}  // namespace detail

/// Parses a coefficient file's text. On failure returns false with a message naming the problem.
inline bool parseCoefficients(std::string_view text, CoefficientSet& out, std::string* err = nullptr) {
  using detail::member;
  Json root;
  std::string je;
  if (!parseJson(text, root, &je)) return detail::fail(err, "coefficient file: JSON error: " + je);
  if (!root.is_object()) return detail::fail(err, "coefficient file: top level must be an object");
  const Json* fmt = member(root, "format");
  if (!fmt || !fmt->is_string() || fmt->get_ref<const std::string&>() != "mars-coefficients")
    return detail::fail(err, "coefficient file: \"format\" must be \"mars-coefficients\"");
  const Json* ver = member(root, "version");
  if (!ver || !ver->is_number() || ver->get<double>() != 1)
    return detail::fail(err, "coefficient file: unsupported \"version\" (this reader knows 1)");
  CoefficientSet c;
  if (const Json* m = member(root, "model")) {
    if (!m->is_string() || (*m != "near-hover" && *m != "full"))
      return detail::fail(err, "coefficient file: \"model\" must be \"near-hover\" or \"full\"");
    c.model = m->get<std::string>();
  }
  if (const Json* p = member(root, "per_unit_mass")) {
    if (!p->is_boolean()) return detail::fail(err, "coefficient file: \"per_unit_mass\" must be true or false");
    c.perUnitMass = p->get<bool>();
  }
  if (const Json* m = member(root, "mass_kg"))
    if (!finiteNumber(*m, c.massKg) || c.massKg < 0)
      return detail::fail(err, "coefficient file: \"mass_kg\" must be a number >= 0");
  if (const Json* in = member(root, "inertia_kg_m2"))
    if (!detail::readMatrix3(*in, c.inertia))
      return detail::fail(err, "coefficient file: \"inertia_kg_m2\" must be 3 numbers or 3 rows of 3");
  if (const Json* d = member(root, "rotor_delay_s"))
    if (!finiteNumber(*d, c.rotorDelayS) || c.rotorDelayS < 0 || c.rotorDelayS > 1)
      return detail::fail(err, "coefficient file: \"rotor_delay_s\" must be a number in [0, 1]");
  if (const Json* com = member(root, "com_offset_m"))
    if (!detail::readVector3(*com, c.comOffset))
      return detail::fail(err, "coefficient file: \"com_offset_m\" must be 3 numbers");
  if (const Json* imu = member(root, "imu_position_m")) {
    if (!detail::readVector3(*imu, c.imuPosition) || !(c.imuPosition.cwiseAbs().maxCoeff() <= 10))
      return detail::fail(err, "coefficient file: \"imu_position_m\" must be 3 numbers within 10 m");
    c.hasImuPosition = true;
  }
  const Json* rotor = member(root, "rotor");
  if (!rotor || !rotor->is_object()) return detail::fail(err, "coefficient file: \"rotor\" object missing");
  for (const auto& m : rotor->items()) {
    double* f = detail::rotorField(c.rotor, m.key());
    if (!f) continue;
    if (!finiteNumber(m.value(), *f))
      return detail::fail(err, "coefficient file: rotor." + m.key() + " is not a finite number");
  }
  if (!(c.rotor.a > 0)) return detail::fail(err, "coefficient file: rotor.a must be positive");
  if (c.rotor.rotorInertia < 0) return detail::fail(err, "coefficient file: rotor.rotor_inertia must be >= 0");
  if (const Json* rs = member(root, "rotors")) {
    if (!rs->is_array() || rs->empty() || rs->size() > 16)
      return detail::fail(err, "coefficient file: \"rotors\" must be an array of 1 to 16 rotors");
    for (std::size_t i = 0; i < rs->size(); ++i) {
      const Json& r = (*rs)[i];
      const std::string at = "coefficient file: rotors[" + std::to_string(i) + "]";
      RotorGeometry<double> g;
      const Json* pos = r.is_object() ? member(r, "position") : nullptr;
      if (!pos || !detail::readVector3(*pos, g.position)) return detail::fail(err, at + ".position must be 3 numbers");
      const Json* eps = member(r, "epsilon");
      if (!eps || !finiteNumber(*eps, g.epsilon) || (g.epsilon != 1 && g.epsilon != -1))
        return detail::fail(err, at + ".epsilon must be 1 or -1");
      if (const Json* n = member(r, "normal"))
        if (!detail::readVector3(*n, g.normal) || std::fabs(g.normal.norm() - 1) > 1e-3)
          return detail::fail(err, at + ".normal must be a unit vector");
      c.rotors.push_back(g);
    }
  }
  if (const Json* comp = member(root, "compensation")) {
    if (!comp->is_object()) return detail::fail(err, "coefficient file: \"compensation\" must be an object");
    if (const Json* k = member(*comp, "Kcp"))
      if (!detail::readMatrix3(*k, c.compensation.Kcp))
        return detail::fail(err, "coefficient file: compensation.Kcp must be 3 numbers or 3 rows of 3");
    if (const Json* t = member(*comp, "tau_b"))
      if (!detail::readVector3(*t, c.compensation.tauB))
        return detail::fail(err, "coefficient file: compensation.tau_b must be 3 numbers");
  }
  if (const Json* me = member(root, "model_error")) {
    if (!me->is_object()) return detail::fail(err, "coefficient file: \"model_error\" must be an object");
    const std::pair<const char*, Vector3<double>*> fields[] = {
        {"acceleration_density", &c.accelerationDensity},
        {"angular_acceleration_density", &c.angularAccelerationDensity},
        {"specific_force_rms", &c.specificForceRms}};
    for (const auto& [name, v] : fields)
      if (const Json* d = member(*me, name))
        if (!detail::readVector3(*d, *v) || !(v->minCoeff() >= 0))
          return detail::fail(err, std::string("coefficient file: model_error.") + name + " must be 3 numbers >= 0");
  }
  if (const Json* in = member(root, "imu_noise")) {
    if (!in->is_object()) return detail::fail(err, "coefficient file: \"imu_noise\" must be an object");
    const std::pair<const char*, Vector3<double>*> fields[] = {{"gyro", &c.gyroNoise}, {"accel", &c.accelNoise}};
    for (const auto& [name, v] : fields)
      if (const Json* d = member(*in, name))
        if (!detail::readVector3(*d, *v) || !(v->minCoeff() >= 0))
          return detail::fail(err, std::string("coefficient file: imu_noise.") + name + " must be 3 numbers >= 0");
  }
  out = std::move(c);
  return true;
}

/// Raises the resilient estimator's model-mismatch densities (RseProcessNoise's acceleration and
/// angularAcceleration, or any Noise with those Vector3 members) to the model error the file
/// records, axis by axis; never lowers them. The library's defaults suit a model as exact as the
/// simulator's; a real vehicle's torque model leaves tens of rad/s^2 unexplained, and a filter
/// that trusts its body rate more than that spins away (measured on the shared 5-inch flights).
/// The specific-force densities' body axes are taken as RseProcessNoise's earth axes (x, y
/// horizontal, z vertical: the same near hover). Returns whether the file records a model error.
template <typename Noise> bool applyModelError(const CoefficientSet& c, Noise& n) {
  using Scalar = typename std::decay_t<decltype(n.acceleration)>::Scalar;
  const bool any = c.accelerationDensity.maxCoeff() > 0 || c.angularAccelerationDensity.maxCoeff() > 0;
  n.acceleration = n.acceleration.cwiseMax(c.accelerationDensity.cast<Scalar>());
  n.angularAcceleration = n.angularAcceleration.cwiseMax(c.angularAccelerationDensity.cast<Scalar>());
  return any;
}

/// Raises the IMU residual's noise floors (ResidualScale's gyro and accel, or any Scale with
/// those Vector3 members) to what the file records of the vehicle, axis by axis; never lowers
/// them: the gyro floor to the IMU's gyro noise, the accelerometer floor to the root sum square
/// of its noise and the specific-force RMS the rotor model left (the accelerometer is predicted
/// from that model, so its residual carries the model's error on every attack-free sample). A
/// band narrower than these alarms on the vehicle's own flights; the floors are also the
/// stealthy-attack bound (docs/disturbance.md): an offset below them hides in the vehicle's own
/// noise and model error. Returns whether the file records any of them.
template <typename Scale> bool applyResidualFloor(const CoefficientSet& c, Scale& scale) {
  using Scalar = typename std::decay_t<decltype(scale.accel)>::Scalar;
  const Vector3<double> accel =
      (c.specificForceRms.cwiseProduct(c.specificForceRms) + c.accelNoise.cwiseProduct(c.accelNoise)).cwiseSqrt();
  scale.accel = scale.accel.cwiseMax(accel.cast<Scalar>());
  scale.gyro = scale.gyro.cwiseMax(c.gyroNoise.cast<Scalar>());
  return accel.maxCoeff() > 0 || c.gyroNoise.maxCoeff() > 0;
}

/// Reads and parses a coefficient file (at most 16 MiB).
inline bool readCoefficientFile(const char* path, CoefficientSet& out, std::string* err = nullptr) {
  constexpr std::size_t kMaxBytes = std::size_t(16) << 20;
  std::FILE* f = std::fopen(path, "rb");
  if (!f) return detail::fail(err, std::string("cannot open ") + path);
  std::string text;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0 && text.size() <= kMaxBytes) text.append(buf, n);
  std::fclose(f);
  if (text.size() > kMaxBytes)
    return detail::fail(err, std::string(path) + ": larger than the 16 MiB limit of a coefficient file");
  return parseCoefficients(text, out, err);
}

/// The file's JSON tree (extra members such as std_error or fit can be added by the caller).
inline Json coefficientsJson(const CoefficientSet& c) {
  Json root = Json::object();
  root["format"] = "mars-coefficients";
  root["version"] = 1;
  root["model"] = c.model;
  root["per_unit_mass"] = c.perUnitMass;
  root["mass_kg"] = c.massKg;
  root["inertia_kg_m2"] = detail::matrixJson(c.inertia);
  root["com_offset_m"] = detail::vectorJson(c.comOffset);
  if (c.rotorDelayS > 0) root["rotor_delay_s"] = c.rotorDelayS;
  if (c.hasImuPosition) root["imu_position_m"] = detail::vectorJson(c.imuPosition);
  Json rotor = Json::object();
  RotorCoefficients<double> r = c.rotor;
  for (const char* name : detail::kRotorNames) rotor[name] = *detail::rotorField(r, name);
  root["rotor"] = std::move(rotor);
  if (!c.rotors.empty()) {
    Json rs = Json::array();
    for (const auto& g : c.rotors)
      rs.push_back({{"position", detail::vectorJson(g.position)},
                    {"epsilon", g.epsilon},
                    {"normal", detail::vectorJson(g.normal)}});
    root["rotors"] = std::move(rs);
  }
  root["compensation"] = {{"Kcp", detail::matrixJson(c.compensation.Kcp)},
                          {"tau_b", detail::vectorJson(c.compensation.tauB)}};
  if (c.accelerationDensity.maxCoeff() > 0 || c.angularAccelerationDensity.maxCoeff() > 0 ||
      c.specificForceRms.maxCoeff() > 0) {
    root["model_error"] = {{"acceleration_density", detail::vectorJson(c.accelerationDensity)},
                           {"angular_acceleration_density", detail::vectorJson(c.angularAccelerationDensity)}};
    if (c.specificForceRms.maxCoeff() > 0)
      root["model_error"]["specific_force_rms"] = detail::vectorJson(c.specificForceRms);
  }
  if (c.gyroNoise.maxCoeff() > 0 || c.accelNoise.maxCoeff() > 0)
    root["imu_noise"] = {{"gyro", detail::vectorJson(c.gyroNoise)}, {"accel", detail::vectorJson(c.accelNoise)}};
  return root;
}

/// How applyCoefficients treats the file's mass and inertia.
struct ApplyOptions {
  bool takeMass{false};     ///< replace the airframe's mass by the file's (if known, not per unit mass)
  bool takeInertia{false};  ///< replace the airframe's inertia by the file's (if known)
};

/// Puts the file's rotor coefficients into af (scaled by af.mass when the file is per unit mass),
/// takes the file's rotor geometry when it records one, moves the rotor positions by the fitted
/// centre-of-mass offset, and sets comp to the torque compensation (scaled likewise). Refuses, with
/// a message and af and comp unchanged, a file whose recorded rotors do not match the airframe:
/// another rotor count, or a rotor spinning the other way (another vehicle or motor order).
template <typename Scalar, int N>
bool applyCoefficients(const CoefficientSet& c, Airframe<Scalar, N>& af, TorqueCompensation<Scalar>& comp,
                       std::string* err = nullptr, const ApplyOptions& opt = {}) {
  if (!c.rotors.empty()) {
    if (c.rotors.size() != std::size_t(N))
      return detail::fail(err, "the coefficient file is for a vehicle with " + std::to_string(c.rotors.size()) +
                                   " rotors, the airframe has " + std::to_string(N));
    for (int i = 0; i < N; ++i)
      if (c.rotors[std::size_t(i)].epsilon != double(af.rotors[std::size_t(i)].epsilon))
        return detail::fail(err, "rotor " + std::to_string(i + 1) +
                                     " spins the other way in the coefficient file: another vehicle or motor order");
  }
  Airframe<Scalar, N> out = af;
  if (opt.takeMass && !c.perUnitMass && c.massKg > 0) out.mass = Scalar(c.massKg);
  if (opt.takeInertia && c.inertia.norm() > 0) {
    const double s = c.perUnitMass ? double(out.mass) : 1.0;
    out.inertia = (c.inertia * s).cast<Scalar>();
  }
  if (!c.rotors.empty())
    for (int i = 0; i < N; ++i) {
      out.rotors[std::size_t(i)].position = c.rotors[std::size_t(i)].position.cast<Scalar>();
      out.rotors[std::size_t(i)].normal = c.rotors[std::size_t(i)].normal.cast<Scalar>();
    }
  for (auto& g : out.rotors) g.position -= c.comOffset.cast<Scalar>();  // CA_i from the centre of mass
  if (c.hasImuPosition) out.imuPosition = c.imuPosition.cast<Scalar>();
  const double scale = c.perUnitMass ? double(out.mass) : 1.0;
  RotorCoefficients<double> r = c.rotor;
  for (const char* name : detail::kRotorNames) *detail::rotorField(r, name) *= scale;
  out.rotor = r.cast<Scalar>();
  TorqueCompensation<double> k = c.compensation;
  k.Kcp *= scale;
  k.tauB *= scale;
  af = out;
  comp = k.cast<Scalar>();
  return true;
}

}  // namespace mars::io
