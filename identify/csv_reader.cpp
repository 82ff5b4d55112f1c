#include "csv_reader.hpp"

#include <array>
#include <charconv>
#include <cstring>
#include <cmath>
#include <cstdio>
#include <unordered_map>

#include <mars/model/airframe.hpp>

namespace mars::identify {

Error validateStream(const Stream& s, const char* name) {
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!std::isfinite(s.t[i])) return {std::string(name) + ": non-finite time stamp at sample " + std::to_string(i)};
    if (i > 0 && !(s.t[i] > s.t[i - 1])) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%s: time is not strictly increasing at sample %zu (%.6f s after %.6f s)", name, i,
                    s.t[i], s.t[i - 1]);
      return {buf};
    }
    for (int c = 0; c < s.dim; ++c)
      if (!std::isfinite(s.at(i, c)))
        return {std::string(name) + ": non-finite value at sample " + std::to_string(i) + ", component " +
                std::to_string(c)};
  }
  return {};
}

namespace {

bool unitScale(std::string_view unit, double& scale) {
  static const std::pair<const char*, double> kUnits[] = {
      {"s", 1.0},           {"ms", 1e-3},   {"us", 1e-6},   {"rad/s", 1.0}, {"rpm", 2 * kPi / 60},
      {"deg/s", kPi / 180}, {"m/s^2", 1.0}, {"g", 9.80665}, {"m/s", 1.0},   {"cm/s", 1e-2},
      {"mm/s", 1e-3},       {"m", 1.0},     {"cm", 1e-2},   {"mm", 1e-3},   {"1", 1.0}};
  for (const auto& u : kUnits)
    if (unit == u.first) {
      scale = u.second;
      return true;
    }
  return false;
}

const io::Json* member(const io::Json& o, const char* key) {
  const auto it = o.find(key);
  return it == o.end() ? nullptr : &*it;
}
bool isString(const io::Json* v, const char* a, const char* b = nullptr) {
  return v && v->is_string() && (*v == a || (b && *v == b));
}

Error parseGroup(const io::Json& root, const char* key, std::size_t count, bool required, ColumnGroup& g) {
  const io::Json* v = member(root, key);
  if (!v) return required ? Error{std::string("mapping: \"") + key + "\" missing"} : Error{};
  if (!v->is_object()) return {std::string("mapping: \"") + key + "\" must be an object"};
  g = ColumnGroup{};
  if (const io::Json* c = member(*v, "column")) {
    if (!c->is_string()) return {std::string("mapping: ") + key + ".column must be a string"};
    g.columns.push_back(c->get<std::string>());
  } else if (const io::Json* cs = member(*v, "columns")) {
    if (!cs->is_array()) return {std::string("mapping: ") + key + ".columns must be an array of names"};
    if (cs->size() > kMaxRotors)
      return {std::string("mapping: ") + key + " lists " + std::to_string(cs->size()) +
              " columns, more than the limit of " + std::to_string(kMaxRotors)};
    for (const auto& e : *cs) {
      if (!e.is_string()) return {std::string("mapping: ") + key + ".columns must be an array of names"};
      g.columns.push_back(e.get<std::string>());
    }
  } else {
    return {std::string("mapping: ") + key + " needs \"column\" or \"columns\""};
  }
  if (count && g.columns.size() != count)
    return {std::string("mapping: ") + key + " needs " + std::to_string(count) + " columns, has " +
            std::to_string(g.columns.size())};
  if (const io::Json* s = member(*v, "scale")) {
    if (!io::finiteNumber(*s, g.scale) || g.scale == 0)
      return {std::string("mapping: ") + key + ".scale must be a finite non-zero number"};
  }
  if (const io::Json* u = member(*v, "unit")) {
    double k = 1;
    if (!u->is_string() || !unitScale(u->get<std::string>(), k))
      return {std::string("mapping: ") + key +
              ".unit is not one of s, ms, us, rad/s, rpm, deg/s, m/s^2, g, m/s, cm/s, mm/s"};
    g.scale *= k;
  }
  return {};
}

/// A finite 3-vector whose entries are at most limit in magnitude.
bool readVector3(const io::Json* v, Vector3<double>& out, double limit) {
  if (!v || !v->is_array() || v->size() != 3) return false;
  for (std::size_t i = 0; i < 3; ++i)
    if (!io::finiteNumber((*v)[i], out(int(i))) || std::fabs(out(int(i))) > limit) return false;
  return true;
}

/// Rotation taking FLU/ENU vectors to FRD/NED.
const Matrix3<double>& fluToFrd() {
  static const Matrix3<double> m = Vector3<double>(1, -1, -1).asDiagonal();
  return m;
}
const Matrix3<double>& enuToNed() {
  static const Matrix3<double> m = (Matrix3<double>() << 0, 1, 0, 1, 0, 0, 0, 0, -1).finished();
  return m;
}

}  // namespace

bool vehiclePreset(std::string_view name, VehicleModel& out) {
  if (name == "x500")
    out = VehicleModel::from(x500<double>(), "x500");
  else if (name == "iris")
    out = VehicleModel::from(iris<double>(), "iris");
  else if (name == "hexa-x")
    out = VehicleModel::from(hexaX<double>(), "hexa-x");
  else if (name == "octo-x")
    out = VehicleModel::from(octoX<double>(), "octo-x");
  else
    return false;
  return true;
}

Error parseVehicle(const io::Json& v, VehicleModel& out) {
  if (!v.is_object()) return {"vehicle: must be an object"};
  if (const io::Json* p = member(v, "preset")) {
    if (!p->is_string() || !vehiclePreset(p->get<std::string>(), out))
      return {"vehicle: unknown preset (known: x500, iris, hexa-x, octo-x)"};
    return {};
  }
  VehicleModel m;
  m.rotors.clear();
  if (const io::Json* n = member(v, "name"); n && n->is_string()) m.name = n->get<std::string>();
  const io::Json* mass = member(v, "mass_kg");
  if (!mass || mass->is_null()) {
    m.perUnitMass = true;
    m.massKg = 1.0;
  } else if (!io::finiteNumber(*mass, m.massKg) || !(m.massKg > 0) || m.massKg > kMaxMassKg) {
    return {"vehicle: mass_kg must be a number in (0, " + std::to_string(int(kMaxMassKg)) + "] kg or null (unknown)"};
  }
  Vector3<double> inertia;
  if (!readVector3(member(v, "inertia_kg_m2"), inertia, kMaxInertia) || !(inertia.minCoeff() > 0))
    return {"vehicle: inertia_kg_m2 must be [Ixx, Iyy, Izz], each positive and at most " +
            std::to_string(int(kMaxInertia)) + " kg m^2"};
  m.inertia = inertia.asDiagonal();
  const io::Json* rotors = member(v, "rotors");
  if (!rotors || !rotors->is_array() || rotors->empty()) return {"vehicle: rotors must be a non-empty array"};
  if (rotors->size() > kMaxRotors)
    return {"vehicle: " + std::to_string(rotors->size()) + " rotors, more than the limit of " +
            std::to_string(kMaxRotors)};
  for (const auto& r : *rotors) {
    RotorGeometry<double> g;
    if (!r.is_object() || !readVector3(member(r, "position"), g.position, kMaxArmM))
      return {"vehicle: every rotor needs position [x, y, z] in m, each within +-" + std::to_string(int(kMaxArmM)) +
              " m"};
    const io::Json* spin = member(r, "spin");
    if (!isString(spin, "cw", "ccw"))
      return {"vehicle: every rotor needs \"spin\": \"cw\" or \"ccw\" (seen from above)"};
    g.epsilon = spinSign<double>(*spin == "cw" ? Spin::Clockwise : Spin::CounterClockwise);
    if (const io::Json* nrm = member(r, "normal")) {
      // a unit vector as written, give or take rounding: not one that only normalises to one
      if (!readVector3(nrm, g.normal, 2.0) || std::fabs(g.normal.norm() - 1) > 0.05)
        return {"vehicle: rotor normal must be a unit vector [x, y, z]"};
      g.normal.normalize();
    }
    m.rotors.push_back(g);
  }
  out = std::move(m);
  return {};
}

Error parseMapping(std::string_view json, CsvMapping& out) {
  io::Json root;
  std::string je;
  if (!io::parseJson(json, root, &je)) return {"mapping: JSON error: " + je};
  if (!root.is_object()) return {"mapping: top level must be an object"};
  if (!isString(member(root, "format"), "mars-csv-mapping"))
    return {"mapping: \"format\" must be \"mars-csv-mapping\""};
  CsvMapping m;
  Error e;
  if ((e = parseGroup(root, "time", 1, true, m.time))) return e;
  if ((e = parseGroup(root, "rotor_speed", 0, true, m.rotorSpeed))) return e;
  if (m.rotorSpeed.columns.empty())
    return {"mapping: rotor_speed needs 1 to " + std::to_string(kMaxRotors) + " columns"};
  if ((e = parseGroup(root, "gyro", 3, true, m.gyro))) return e;
  if ((e = parseGroup(root, "accel", 3, false, m.accel))) return e;
  if ((e = parseGroup(root, "velocity", 3, true, m.velocity))) return e;
  if ((e = parseGroup(root, "attitude", 4, true, m.attitude))) return e;
  if ((e = parseGroup(root, "position", 3, false, m.position))) return e;
  if (const io::Json* o = member(*member(root, "attitude"), "order")) {
    if (!isString(o, "wxyz", "xyzw")) return {"mapping: attitude.order must be \"wxyz\" or \"xyzw\""};
    m.attitudeXyzw = *o == "xyzw";
  }
  if (const io::Json* b = member(root, "body_frame")) {
    if (!isString(b, "FRD", "FLU")) return {"mapping: body_frame must be FRD or FLU"};
    m.bodyFlu = *b == "FLU";
  }
  if (const io::Json* b = member(root, "earth_frame")) {
    if (!isString(b, "NED", "ENU")) return {"mapping: earth_frame must be NED or ENU"};
    m.earthEnu = *b == "ENU";
  }
  if (const io::Json* a = member(root, "air")) {
    if (!isString(a, "still", "moving")) return {"mapping: air must be \"still\" (indoors) or \"moving\""};
    m.air = *a == "still" ? CsvMapping::Air::Still : CsvMapping::Air::Moving;
  }
  if (const io::Json* v = member(root, "vehicle")) {
    if ((e = parseVehicle(*v, m.vehicle))) return e;
    if (m.vehicle.rotors.size() != m.rotorSpeed.columns.size())
      return {"mapping: vehicle has " + std::to_string(m.vehicle.rotors.size()) + " rotors but rotor_speed has " +
              std::to_string(m.rotorSpeed.columns.size()) + " columns"};
    m.hasVehicle = true;
  }
  out = std::move(m);
  return {};
}

CsvMapping simulationMapping(int rotors) {
  CsvMapping m;
  m.time.columns = {"t_s"};
  for (int i = 1; i <= rotors; ++i) m.rotorSpeed.columns.push_back("tach" + std::to_string(i));
  m.gyro.columns = {"gyro_x", "gyro_y", "gyro_z"};
  m.accel.columns = {"acc_x", "acc_y", "acc_z"};
  m.velocity.columns = {"est_vx", "est_vy", "est_vz"};
  m.attitude.columns = {"est_qw", "est_qx", "est_qy", "est_qz"};
  m.position.columns = {"est_px", "est_py", "est_pz"};
  return m;
}

bool isSimulationHeader(std::string_view header, int* rotors) {
  if (header.substr(0, 12) != "t_s,true_px,") return false;
  int n = 0;
  while (n <= int(kMaxColumns) && header.find(",tach" + std::to_string(n + 1) + ",") != std::string_view::npos) ++n;
  if (rotors) *rotors = n;
  return n > 0;
}

double plausibleLimit(const char* stream) {
  const std::string_view s(stream);
  if (s == "rotor_speed") return Plausible::rotorSpeed;
  if (s == "gyro") return Plausible::bodyRate;
  if (s == "accel") return Plausible::specificForce;
  if (s == "velocity") return Plausible::velocity;
  return 0;
}

namespace {

/// Splits one CSV line (no embedded newlines; double quotes around a field are removed).
void splitLine(std::string_view line, std::vector<std::string_view>& fields) {
  fields.clear();
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    std::string_view f = line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    while (!f.empty() && (f.front() == ' ' || f.front() == '\t')) f.remove_prefix(1);
    while (!f.empty() && (f.back() == ' ' || f.back() == '\t' || f.back() == '\r')) f.remove_suffix(1);
    if (f.size() >= 2 && f.front() == '"' && f.back() == '"') f = f.substr(1, f.size() - 2);
    fields.push_back(f);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
}

bool parseNumber(std::string_view f, double& v) {
  if (f.empty()) return false;
  if (f == "nan" || f == "NaN" || f == "-nan" || f == "NAN") {
    v = std::nan("");
    return true;
  }
  if (f == "inf" || f == "Inf" || f == "-inf" || f == "-Inf") {
    v = f.front() == '-' ? -HUGE_VAL : HUGE_VAL;
    return true;
  }
  if (f.front() == '+') f.remove_prefix(1);
  const auto r = std::from_chars(f.data(), f.data() + f.size(), v);
  if (r.ec == std::errc::result_out_of_range && r.ptr == f.data() + f.size()) {  // 1e999: out of any range
    v = HUGE_VAL;
    return true;
  }
  return r.ec == std::errc() && r.ptr == f.data() + f.size();
}

/// Lines of a text held in memory (empty lines skipped, CR removed).
class TextLines {
 public:
  explicit TextLines(std::string_view t) : text_(t) {}
  Error next(std::string_view& line, bool& got) {
    got = false;
    while (pos_ < text_.size()) {
      const std::size_t nl = text_.find('\n', pos_);
      line = text_.substr(pos_, nl == std::string_view::npos ? std::string_view::npos : nl - pos_);
      pos_ = nl == std::string_view::npos ? text_.size() : nl + 1;
      ++lineNo;
      if (line.size() > kMaxLineBytes)
        return {"CSV: line " + std::to_string(lineNo) + " is longer than the limit of " +
                std::to_string(kMaxLineBytes) + " bytes"};
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (!line.empty()) return got = true, Error{};
    }
    return {};
  }
  std::size_t lineNo{0};

 private:
  std::string_view text_;
  std::size_t pos_{0};
};

/// Lines of a file, read one at a time (the file is never held whole in memory).
class FileLines {
 public:
  explicit FileLines(std::FILE* f) : f_(f), buf_(kMaxLineBytes + 2) {}
  Error next(std::string_view& line, bool& got) {
    got = false;
    while (std::fgets(buf_.data(), int(buf_.size()), f_)) {
      ++lineNo;
      std::size_t n = std::strlen(buf_.data());
      const bool complete = n > 0 && buf_[n - 1] == '\n';
      if (!complete && n > kMaxLineBytes)
        return {"CSV: line " + std::to_string(lineNo) + " is longer than the limit of " +
                std::to_string(kMaxLineBytes) + " bytes"};
      while (n > 0 && (buf_[n - 1] == '\n' || buf_[n - 1] == '\r')) --n;
      if (n == 0) continue;
      line = std::string_view(buf_.data(), n);
      return got = true, Error{};
    }
    if (std::ferror(f_)) return {"CSV: read error after line " + std::to_string(lineNo)};
    return {};
  }
  std::size_t lineNo{0};

 private:
  std::FILE* f_;
  std::vector<char> buf_;
};

template <typename Lines>
Error readMapped(Lines& lines, std::string_view header, const CsvMapping& map, FlightLog& out, const ReadOptions& opt) {
  std::vector<std::string_view> fields;
  splitLine(header, fields);
  if (fields.size() > kMaxColumns)
    return {"CSV: the header has " + std::to_string(fields.size()) + " columns, more than the limit of " +
            std::to_string(kMaxColumns)};
  if (map.rotorSpeed.columns.empty() || map.rotorSpeed.columns.size() > kMaxRotors)
    return {"CSV: " + std::to_string(map.rotorSpeed.columns.size()) + " rotor-speed columns; the limit is 1 to " +
            std::to_string(kMaxRotors)};
  std::unordered_map<std::string, int> index;
  for (std::size_t i = 0; i < fields.size(); ++i) index.emplace(std::string(fields[i]), int(i));
  const std::size_t width = fields.size();

  struct Bound {
    const ColumnGroup* g;
    const char* name;
    double limit;  // plausible magnitude, 0: none
    std::vector<int> cols;
  };
  std::vector<Bound> groups = {{&map.time, "time", 0, {}},
                               {&map.rotorSpeed, "rotor_speed", Plausible::rotorSpeed, {}},
                               {&map.gyro, "gyro", Plausible::bodyRate, {}},
                               {&map.accel, "accel", Plausible::specificForce, {}},
                               {&map.velocity, "velocity", Plausible::velocity, {}},
                               {&map.attitude, "attitude", 0, {}},
                               {&map.position, "position", Plausible::position, {}}};
  for (auto& b : groups) {
    for (const auto& c : b.g->columns) {
      const auto it = index.find(c);
      if (it == index.end()) return {"CSV: column \"" + c + "\" (" + b.name + ") is not in the header"};
      b.cols.push_back(it->second);
    }
  }
  const int nRot = int(map.rotorSpeed.columns.size());
  FlightLog log;
  log.rotorSpeed.dim = nRot;
  log.gyro.dim = log.accel.dim = log.velocity.dim = log.position.dim = 3;
  log.attitude.dim = 4;
  const std::size_t rowBytes = sizeof(double) * std::size_t(5 + nRot + 3 + 3 + 3 + 4 + 3);
  const Matrix3<double> Rb = map.bodyFlu ? fluToFrd() : Matrix3<double>::Identity();
  const Matrix3<double> Re = map.earthEnu ? enuToNed() : Matrix3<double>::Identity();
  std::array<std::array<double, kMaxRotors>, 7> g{};
  long nonFinite = 0, implausible = 0;
  std::string firstDropped;
  std::string_view line;
  bool got = false;
  for (;;) {
    if (Error e = lines.next(line, got)) return e;
    if (!got) break;
    const std::size_t lineNo = lines.lineNo;
    splitLine(line, fields);
    if (fields.size() != width)
      return {"CSV: line " + std::to_string(lineNo) + " has " + std::to_string(fields.size()) +
              " fields, the header has " + std::to_string(width) + " (truncated or corrupt row)"};
    bool finite = true;
    std::string bad;  // the first implausible cell
    for (std::size_t gi = 0; gi < groups.size(); ++gi) {
      const Bound& b = groups[gi];
      for (std::size_t k = 0; k < b.cols.size(); ++k) {
        double v = 0;
        const std::string_view f = fields[std::size_t(b.cols[k])];
        if (!parseNumber(f, v))
          return {"CSV: line " + std::to_string(lineNo) + ", column \"" + b.g->columns[k] + "\": \"" + std::string(f) +
                  "\" is not a number"};
        v *= b.g->scale;
        if (!std::isfinite(v))
          finite = false;
        else if (b.limit > 0 && std::fabs(v) > b.limit && bad.empty()) {
          char buf[160];
          std::snprintf(buf, sizeof buf, "%g (%s) is beyond the plausible magnitude %g", v, b.name, b.limit);
          bad = "CSV: line " + std::to_string(lineNo) + ", column \"" + b.g->columns[k] + "\": " + buf;
        }
        g[gi][k] = v;
      }
    }
    if (!finite || !bad.empty()) {
      if (!opt.dropBadRows) {
        if (!finite)
          return {"CSV: line " + std::to_string(lineNo) +
                  " holds NaN or Inf in a mapped column (use --drop-bad-rows to skip such rows)"};
        return {bad + " (use --drop-bad-rows to skip such rows)"};
      }
      ++(finite ? implausible : nonFinite);
      if (firstDropped.empty()) firstDropped = std::to_string(lineNo);
      continue;
    }
    const double t = g[0][0];
    if (!log.rotorSpeed.empty() && !(t > log.rotorSpeed.t.back())) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "CSV: line %zu: time %.6f s is not after the previous row's %.6f s (non-monotonic time)", lineNo, t,
                    log.rotorSpeed.t.back());
      return {buf};
    }
    if ((log.rotorSpeed.size() + 1) * rowBytes > opt.maxBytes)
      return {"CSV: line " + std::to_string(lineNo) + ": the log's streams would need more than the memory limit of " +
              std::to_string(opt.maxBytes >> 20) + " MiB (--max-memory)"};
    log.rotorSpeed.push(t, g[1].data());
    const Vector3<double> gyro = Rb * Vector3<double>(g[2][0], g[2][1], g[2][2]);
    log.gyro.push(t, gyro.data());
    if (!map.accel.columns.empty()) {
      const Vector3<double> acc = Rb * Vector3<double>(g[3][0], g[3][1], g[3][2]);
      log.accel.push(t, acc.data());
    }
    const Vector3<double> vel = Re * Vector3<double>(g[4][0], g[4][1], g[4][2]);
    log.velocity.push(t, vel.data());
    if (!map.position.columns.empty()) {
      const Vector3<double> pos = Re * Vector3<double>(g[6][0], g[6][1], g[6][2]);
      log.position.push(t, pos.data());
    }
    Quaternion<double> q = map.attitudeXyzw ? Quaternion<double>(g[5][3], g[5][0], g[5][1], g[5][2])
                                            : Quaternion<double>(g[5][0], g[5][1], g[5][2], g[5][3]);
    if (!(q.norm() > 0.5 && q.norm() < 1.5))
      return {"CSV: line " + std::to_string(lineNo) + ": attitude quaternion is not a unit quaternion"};
    q.normalize();
    if (map.bodyFlu || map.earthEnu) q = Quaternion<double>(Re * q.toRotationMatrix() * Rb.transpose());
    const double qv[4] = {q.w(), q.x(), q.y(), q.z()};
    log.attitude.push(t, qv);
  }
  if (log.rotorSpeed.size() < 2) return {"CSV: fewer than two data rows"};
  if (nonFinite || implausible)
    log.warnings.push_back("dropped " + std::to_string(nonFinite) + " rows holding NaN or Inf and " +
                           std::to_string(implausible) + " rows with implausible values (first at line " +
                           firstDropped + ")");
  out = std::move(log);
  return {};
}

/// The mapping to read with: the given one, or the simulator's schema detected from the header.
Error chooseMapping(std::string_view header, const CsvMapping* map, CsvMapping& sim, const CsvMapping*& use) {
  use = map;
  if (map) return {};
  int rotors = 0;
  if (!isSimulationHeader(header, &rotors))
    return {"not a mars simulation log (header differs); pass a mapping file with --mapping"};
  if (rotors > int(kMaxRotors))
    return {"the simulation log has " + std::to_string(rotors) + " tachometer columns, more than the limit of " +
            std::to_string(kMaxRotors) + " rotors"};
  sim = simulationMapping(rotors);
  use = &sim;
  return {};
}

}  // namespace

Error readMappedCsvText(std::string_view text, const CsvMapping& map, FlightLog& out, const ReadOptions& opt) {
  return readCsvText(text, &map, out, opt);
}

Error readCsvText(std::string_view text, const CsvMapping* map, FlightLog& out, const ReadOptions& opt) {
  TextLines lines(text);
  std::string_view header;
  bool got = false;
  if (Error e = lines.next(header, got)) return e;
  if (!got) return {"CSV: the file is empty"};
  CsvMapping sim;
  const CsvMapping* use = nullptr;
  if (Error e = chooseMapping(header, map, sim, use)) return e;
  return readMapped(lines, header, *use, out, opt);
}

Error readFileText(const std::string& path, std::string& out, std::size_t maxBytes) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return {"cannot open " + path};
  out.clear();
  char buf[1 << 16];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0 && out.size() <= maxBytes) out.append(buf, n);
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) return {"read error on " + path};
  if (out.size() > maxBytes)
    return {path + ": larger than the limit of " + std::to_string(maxBytes >> 20) + " MiB for this kind of file"};
  return {};
}

Error readCsvFile(const std::string& path, const CsvMapping* map, FlightLog& out, const ReadOptions& opt) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return {"cannot open " + path};
  FileLines lines(f);
  std::string_view header;
  bool got = false;
  Error e = lines.next(header, got);
  if (!e && !got) e = {"CSV: the file is empty"};
  CsvMapping sim;
  const CsvMapping* use = nullptr;
  std::string headerCopy;
  if (!e) {
    headerCopy = std::string(header);  // the line buffer is reused for the rows
    e = chooseMapping(headerCopy, map, sim, use);
  }
  if (!e) e = readMapped(lines, headerCopy, *use, out, opt);
  std::fclose(f);
  if (e)
    e.message = path + ": " + e.message;
  else
    out.source = path + (map ? " (CSV with mapping)" : " (mars simulation CSV)");
  return e;
}

}  // namespace mars::identify
