#pragma once
/// @file Coefficient file (JSON, written by mars-identify) -> the library's rotor, compensation
/// and airframe types. Kept out of mars.hpp: only code that wants files includes it.
///
/// Schema (format "mars-coefficients", version 1):
///   { "format": "mars-coefficients", "version": 1, "model": "near-hover" | "full",
///     "per_unit_mass": false,            // true: every force/moment coefficient is per kg
///     "mass_kg": 2.0, "inertia_kg_m2": [Ixx, Iyy, Izz] or 3x3 rows,
///     "com_offset_m": [x, y, z],          // centre of mass relative to the geometry's origin
///     "rotor": { "a":…, "b":…, "lambda1":…, …, "mu4":… },      // SI, see RotorCoefficients
///     "compensation": { "Kcp": [[…],[…],[…]] or [kx, ky, kz], "tau_b": [x, y, z] },
///     "std_error": { same names as rotor/compensation, optional },
///     "fit": { free-form provenance, optional } }
/// Missing rotor members are zero; unknown members are ignored (forward compatible).

#include <cstdio>
#include <string>
#include <string_view>

#include "mars/io/json.hpp"
#include "mars/model/airframe.hpp"
#include "mars/model/wrench.hpp"

namespace mars::io {

/// Everything a coefficient file holds, in double.
struct CoefficientSet {
  std::string model{"near-hover"};
  bool perUnitMass{false};
  double massKg{0};                                      ///< mass the fit assumed or found (0: unknown)
  Matrix3<double> inertia{Matrix3<double>::Zero()};      ///< inertia the fit assumed or found (0: unknown)
  Vector3<double> comOffset{Vector3<double>::Zero()};    ///< centre of mass from the rotor geometry's origin, m
  RotorCoefficients<double> rotor{};
  TorqueCompensation<double> compensation{};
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
  return nullptr;
}
inline constexpr const char* kRotorNames[] = {"a", "b", "lambda1", "lambda2", "lambda3",
                                              "lambda4", "mu1", "mu2", "mu3", "mu4"};

inline bool fail(std::string* err, const std::string& msg) {
  if (err) *err = msg;
  return false;
}
/// A 3-vector, or a 3x3 matrix given as three rows; a vector fills the diagonal when diag.
inline bool readMatrix3(const JsonValue& v, Matrix3<double>& m, bool& isMatrix) {
  if (!v.isArray() || v.items().size() != 3) return false;
  isMatrix = v.items()[0].isArray();
  m.setZero();
  for (int r = 0; r < 3; ++r) {
    const JsonValue& e = v.items()[std::size_t(r)];
    if (isMatrix) {
      if (!e.isArray() || e.items().size() != 3) return false;
      for (int c = 0; c < 3; ++c) {
        if (!e.items()[std::size_t(c)].isNumber()) return false;
        m(r, c) = e.items()[std::size_t(c)].asNumber();
      }
    } else {
      if (!e.isNumber()) return false;
      m(r, r) = e.asNumber();
    }
  }
  return true;
}
inline bool readVector3(const JsonValue& v, Vector3<double>& out) {
  if (!v.isArray() || v.items().size() != 3) return false;
  for (int i = 0; i < 3; ++i) {
    if (!v.items()[std::size_t(i)].isNumber()) return false;
    out(i) = v.items()[std::size_t(i)].asNumber();
  }
  return true;
}
inline JsonValue matrixJson(const Matrix3<double>& m) {
  JsonValue rows = JsonValue::array();
  for (int r = 0; r < 3; ++r) {
    JsonValue row = JsonValue::array();
    for (int c = 0; c < 3; ++c) row.push(JsonValue::number(m(r, c)));
    rows.push(std::move(row));
  }
  return rows;
}
inline JsonValue vectorJson(const Vector3<double>& v) {
  JsonValue a = JsonValue::array();
  for (int i = 0; i < 3; ++i) a.push(JsonValue::number(v(i)));
  return a;
}
}  // namespace detail

/// Parses a coefficient file's text. On failure returns false with a message naming the problem.
inline bool parseCoefficients(std::string_view text, CoefficientSet& out, std::string* err = nullptr) {
  JsonValue root;
  JsonError je;
  if (!JsonParser::parse(text, root, &je))
    return detail::fail(err, "JSON error at line " + std::to_string(je.line) + ", column " +
                                 std::to_string(je.column) + ": " + je.message);
  if (!root.isObject()) return detail::fail(err, "coefficient file: top level must be an object");
  const JsonValue* fmt = root.find("format");
  if (!fmt || !fmt->isString() || fmt->asString() != "mars-coefficients")
    return detail::fail(err, "coefficient file: \"format\" must be \"mars-coefficients\"");
  const JsonValue* ver = root.find("version");
  if (!ver || !ver->isNumber() || ver->asNumber() != 1)
    return detail::fail(err, "coefficient file: unsupported \"version\" (this reader knows 1)");
  CoefficientSet c;
  if (const JsonValue* m = root.find("model")) {
    if (!m->isString() || (m->asString() != "near-hover" && m->asString() != "full"))
      return detail::fail(err, "coefficient file: \"model\" must be \"near-hover\" or \"full\"");
    c.model = m->asString();
  }
  if (const JsonValue* p = root.find("per_unit_mass")) {
    if (!p->isBool()) return detail::fail(err, "coefficient file: \"per_unit_mass\" must be true or false");
    c.perUnitMass = p->asBool();
  }
  if (const JsonValue* m = root.find("mass_kg")) {
    if (!m->isNumber() || m->asNumber() < 0) return detail::fail(err, "coefficient file: \"mass_kg\" must be >= 0");
    c.massKg = m->asNumber();
  }
  if (const JsonValue* in = root.find("inertia_kg_m2")) {
    bool isMatrix = false;
    if (!detail::readMatrix3(*in, c.inertia, isMatrix))
      return detail::fail(err, "coefficient file: \"inertia_kg_m2\" must be 3 numbers or 3 rows of 3");
  }
  if (const JsonValue* com = root.find("com_offset_m"))
    if (!detail::readVector3(*com, c.comOffset))
      return detail::fail(err, "coefficient file: \"com_offset_m\" must be 3 numbers");
  const JsonValue* rotor = root.find("rotor");
  if (!rotor || !rotor->isObject()) return detail::fail(err, "coefficient file: \"rotor\" object missing");
  for (const auto& m : rotor->members()) {
    double* f = detail::rotorField(c.rotor, m.first);
    if (!f) continue;
    if (!m.second.isNumber()) return detail::fail(err, "coefficient file: rotor." + m.first + " is not a number");
    *f = m.second.asNumber();
  }
  if (!(c.rotor.a > 0)) return detail::fail(err, "coefficient file: rotor.a must be positive");
  if (const JsonValue* comp = root.find("compensation")) {
    if (!comp->isObject()) return detail::fail(err, "coefficient file: \"compensation\" must be an object");
    if (const JsonValue* k = comp->find("Kcp")) {
      bool isMatrix = false;
      if (!detail::readMatrix3(*k, c.compensation.Kcp, isMatrix))
        return detail::fail(err, "coefficient file: compensation.Kcp must be 3 numbers or 3 rows of 3");
    }
    if (const JsonValue* t = comp->find("tau_b"))
      if (!detail::readVector3(*t, c.compensation.tauB))
        return detail::fail(err, "coefficient file: compensation.tau_b must be 3 numbers");
  }
  out = std::move(c);
  return true;
}

/// Reads and parses a coefficient file.
inline bool readCoefficientFile(const char* path, CoefficientSet& out, std::string* err = nullptr) {
  std::FILE* f = std::fopen(path, "rb");
  if (!f) return detail::fail(err, std::string("cannot open ") + path);
  std::string text;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
  std::fclose(f);
  return parseCoefficients(text, out, err);
}

/// The file's JSON tree (extra members such as std_error or fit can be added by the caller).
inline JsonValue coefficientsJson(const CoefficientSet& c) {
  JsonValue root = JsonValue::object();
  root.set("format", JsonValue::string("mars-coefficients"));
  root.set("version", JsonValue::number(1));
  root.set("model", JsonValue::string(c.model));
  root.set("per_unit_mass", JsonValue::boolean(c.perUnitMass));
  root.set("mass_kg", JsonValue::number(c.massKg));
  root.set("inertia_kg_m2", detail::matrixJson(c.inertia));
  root.set("com_offset_m", detail::vectorJson(c.comOffset));
  JsonValue rotor = JsonValue::object();
  RotorCoefficients<double> r = c.rotor;
  for (const char* name : detail::kRotorNames) rotor.set(name, JsonValue::number(*detail::rotorField(r, name)));
  root.set("rotor", std::move(rotor));
  JsonValue comp = JsonValue::object();
  comp.set("Kcp", detail::matrixJson(c.compensation.Kcp));
  comp.set("tau_b", detail::vectorJson(c.compensation.tauB));
  root.set("compensation", std::move(comp));
  return root;
}

/// How applyCoefficients treats the file's mass and inertia.
struct ApplyOptions {
  bool takeMass{false};     ///< replace the airframe's mass by the file's (if known, not per unit mass)
  bool takeInertia{false};  ///< replace the airframe's inertia by the file's (if known)
};

/// Puts the file's rotor coefficients into af (scaled by af.mass when the file is per unit mass),
/// moves the rotor positions by the fitted centre-of-mass offset, and returns the torque
/// compensation (scaled likewise).
template <typename Scalar, int N>
TorqueCompensation<Scalar> applyCoefficients(const CoefficientSet& c, Airframe<Scalar, N>& af,
                                             const ApplyOptions& opt = {}) {
  if (opt.takeMass && !c.perUnitMass && c.massKg > 0) af.mass = Scalar(c.massKg);
  if (opt.takeInertia && c.inertia.norm() > 0) {
    const double s = c.perUnitMass ? double(af.mass) : 1.0;
    af.inertia = (c.inertia * s).cast<Scalar>();
  }
  for (auto& g : af.rotors) g.position -= c.comOffset.cast<Scalar>();  // CA_i from the centre of mass
  const double scale = c.perUnitMass ? double(af.mass) : 1.0;
  RotorCoefficients<double> r = c.rotor;
  for (const char* name : detail::kRotorNames) *detail::rotorField(r, name) *= scale;
  af.rotor = r.cast<Scalar>();
  TorqueCompensation<double> comp = c.compensation;
  comp.Kcp *= scale;
  comp.tauB *= scale;
  return comp.cast<Scalar>();
}

}  // namespace mars::io
