#include "csv_reader.hpp"

#include <charconv>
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
      {"s", 1.0},          {"ms", 1e-3},        {"us", 1e-6},        {"rad/s", 1.0},      {"rpm", 2 * kPi / 60},
      {"deg/s", kPi / 180}, {"m/s^2", 1.0}, {"g", 9.80665},   {"m/s", 1.0},        {"cm/s", 1e-2},
      {"mm/s", 1e-3},      {"1", 1.0}};
  for (const auto& u : kUnits)
    if (unit == u.first) {
      scale = u.second;
      return true;
    }
  return false;
}

Error parseGroup(const io::JsonValue& root, const char* key, std::size_t count, bool required, ColumnGroup& g) {
  const io::JsonValue* v = root.find(key);
  if (!v) return required ? Error{std::string("mapping: \"") + key + "\" missing"} : Error{};
  if (!v->isObject()) return {std::string("mapping: \"") + key + "\" must be an object"};
  g = ColumnGroup{};
  if (const io::JsonValue* c = v->find("column")) {
    if (!c->isString()) return {std::string("mapping: ") + key + ".column must be a string"};
    g.columns.push_back(c->asString());
  } else if (const io::JsonValue* cs = v->find("columns")) {
    if (!cs->isArray()) return {std::string("mapping: ") + key + ".columns must be an array of names"};
    for (const auto& e : cs->items()) {
      if (!e.isString()) return {std::string("mapping: ") + key + ".columns must be an array of names"};
      g.columns.push_back(e.asString());
    }
  } else {
    return {std::string("mapping: ") + key + " needs \"column\" or \"columns\""};
  }
  if (count && g.columns.size() != count)
    return {std::string("mapping: ") + key + " needs " + std::to_string(count) + " columns, has " +
            std::to_string(g.columns.size())};
  if (const io::JsonValue* s = v->find("scale")) {
    if (!s->isNumber() || s->asNumber() == 0) return {std::string("mapping: ") + key + ".scale must be a non-zero number"};
    g.scale = s->asNumber();
  }
  if (const io::JsonValue* u = v->find("unit")) {
    double k = 1;
    if (!u->isString() || !unitScale(u->asString(), k))
      return {std::string("mapping: ") + key + ".unit is not one of s, ms, us, rad/s, rpm, deg/s, m/s^2, g, m/s, cm/s, mm/s"};
    g.scale *= k;
  }
  return {};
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
  if (name == "x500") out = VehicleModel::from(x500<double>(), "x500");
  else if (name == "iris") out = VehicleModel::from(iris<double>(), "iris");
  else if (name == "hexa-x") out = VehicleModel::from(hexaX<double>(), "hexa-x");
  else if (name == "octo-x") out = VehicleModel::from(octoX<double>(), "octo-x");
  else return false;
  return true;
}

Error parseVehicle(const io::JsonValue& v, VehicleModel& out) {
  if (!v.isObject()) return {"vehicle: must be an object"};
  if (const io::JsonValue* p = v.find("preset")) {
    if (!p->isString() || !vehiclePreset(p->asString(), out))
      return {"vehicle: unknown preset (known: x500, iris, hexa-x, octo-x)"};
    return {};
  }
  VehicleModel m;
  m.rotors.clear();
  if (const io::JsonValue* n = v.find("name"); n && n->isString()) m.name = n->asString();
  const io::JsonValue* mass = v.find("mass_kg");
  if (!mass || mass->isNull()) {
    m.perUnitMass = true;
    m.massKg = 1.0;
  } else if (mass->isNumber() && mass->asNumber() > 0) {
    m.massKg = mass->asNumber();
  } else {
    return {"vehicle: mass_kg must be a positive number or null (unknown)"};
  }
  const io::JsonValue* in = v.find("inertia_kg_m2");
  if (!in || !in->isArray() || in->items().size() != 3) return {"vehicle: inertia_kg_m2 must be [Ixx, Iyy, Izz]"};
  m.inertia.setZero();
  for (int i = 0; i < 3; ++i) {
    const io::JsonValue& e = in->items()[std::size_t(i)];
    if (!e.isNumber() || !(e.asNumber() > 0)) return {"vehicle: inertia_kg_m2 entries must be positive"};
    m.inertia(i, i) = e.asNumber();
  }
  const io::JsonValue* rotors = v.find("rotors");
  if (!rotors || !rotors->isArray() || rotors->items().empty()) return {"vehicle: rotors must be a non-empty array"};
  for (const auto& r : rotors->items()) {
    RotorGeometry<double> g;
    const io::JsonValue* pos = r.isObject() ? r.find("position") : nullptr;
    const io::JsonValue* spin = r.isObject() ? r.find("spin") : nullptr;
    if (!pos || !pos->isArray() || pos->items().size() != 3) return {"vehicle: every rotor needs position [x, y, z]"};
    for (int i = 0; i < 3; ++i) {
      if (!pos->items()[std::size_t(i)].isNumber()) return {"vehicle: rotor position entries must be numbers"};
      g.position(i) = pos->items()[std::size_t(i)].asNumber();
    }
    if (!spin || !spin->isString() || (spin->asString() != "cw" && spin->asString() != "ccw"))
      return {"vehicle: every rotor needs \"spin\": \"cw\" or \"ccw\" (seen from above)"};
    g.epsilon = spinSign<double>(spin->asString() == "cw" ? Spin::Clockwise : Spin::CounterClockwise);
    if (const io::JsonValue* nrm = r.find("normal")) {
      if (!nrm->isArray() || nrm->items().size() != 3) return {"vehicle: rotor normal must be [x, y, z]"};
      for (int i = 0; i < 3; ++i) g.normal(i) = nrm->items()[std::size_t(i)].asNumber();
      if (!(g.normal.norm() > 0.5)) return {"vehicle: rotor normal must be a unit vector"};
      g.normal.normalize();
    }
    m.rotors.push_back(g);
  }
  out = std::move(m);
  return {};
}

Error parseMapping(std::string_view json, CsvMapping& out) {
  io::JsonValue root;
  io::JsonError je;
  if (!io::JsonParser::parse(json, root, &je))
    return {"mapping: JSON error at line " + std::to_string(je.line) + ", column " + std::to_string(je.column) + ": " +
            je.message};
  if (!root.isObject()) return {"mapping: top level must be an object"};
  const io::JsonValue* fmt = root.find("format");
  if (!fmt || !fmt->isString() || fmt->asString() != "mars-csv-mapping")
    return {"mapping: \"format\" must be \"mars-csv-mapping\""};
  CsvMapping m;
  Error e;
  if ((e = parseGroup(root, "time", 1, true, m.time))) return e;
  if ((e = parseGroup(root, "rotor_speed", 0, true, m.rotorSpeed))) return e;
  if (m.rotorSpeed.columns.empty() || m.rotorSpeed.columns.size() > 16) return {"mapping: rotor_speed needs 1 to 16 columns"};
  if ((e = parseGroup(root, "gyro", 3, true, m.gyro))) return e;
  if ((e = parseGroup(root, "accel", 3, false, m.accel))) return e;
  if ((e = parseGroup(root, "velocity", 3, true, m.velocity))) return e;
  if ((e = parseGroup(root, "attitude", 4, true, m.attitude))) return e;
  if (const io::JsonValue* a = root.find("attitude"); a && a->find("order")) {
    const io::JsonValue* o = a->find("order");
    if (!o->isString() || (o->asString() != "wxyz" && o->asString() != "xyzw"))
      return {"mapping: attitude.order must be \"wxyz\" or \"xyzw\""};
    m.attitudeXyzw = o->asString() == "xyzw";
  }
  if (const io::JsonValue* b = root.find("body_frame")) {
    if (!b->isString() || (b->asString() != "FRD" && b->asString() != "FLU")) return {"mapping: body_frame must be FRD or FLU"};
    m.bodyFlu = b->asString() == "FLU";
  }
  if (const io::JsonValue* b = root.find("earth_frame")) {
    if (!b->isString() || (b->asString() != "NED" && b->asString() != "ENU")) return {"mapping: earth_frame must be NED or ENU"};
    m.earthEnu = b->asString() == "ENU";
  }
  if (const io::JsonValue* v = root.find("vehicle")) {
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
  return m;
}

bool isSimulationHeader(std::string_view header, int* rotors) {
  if (header.substr(0, 12) != "t_s,true_px,") return false;
  int n = 0;
  while (header.find(",tach" + std::to_string(n + 1) + ",") != std::string_view::npos) ++n;
  if (rotors) *rotors = n;
  return n > 0;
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
  return r.ec == std::errc() && r.ptr == f.data() + f.size();
}

}  // namespace

Error readMappedCsvText(std::string_view text, const CsvMapping& map, FlightLog& out, const ReadOptions& opt) {
  std::size_t pos = 0, lineNo = 0;
  auto nextLine = [&](std::string_view& line) {
    while (pos < text.size()) {
      const std::size_t nl = text.find('\n', pos);
      line = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
      pos = nl == std::string_view::npos ? text.size() : nl + 1;
      ++lineNo;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (!line.empty()) return true;
    }
    return false;
  };
  std::string_view line;
  if (!nextLine(line)) return {"CSV: the file is empty"};
  std::vector<std::string_view> fields;
  splitLine(line, fields);
  std::unordered_map<std::string, int> index;
  for (std::size_t i = 0; i < fields.size(); ++i) index.emplace(std::string(fields[i]), int(i));
  const std::size_t width = fields.size();

  struct Bound {
    const ColumnGroup* g;
    const char* name;
    std::vector<int> cols;
  };
  std::vector<Bound> groups = {{&map.time, "time", {}},     {&map.rotorSpeed, "rotor_speed", {}},
                               {&map.gyro, "gyro", {}},     {&map.accel, "accel", {}},
                               {&map.velocity, "velocity", {}}, {&map.attitude, "attitude", {}}};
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
  log.gyro.dim = log.accel.dim = log.velocity.dim = 3;
  log.attitude.dim = 4;
  const Matrix3<double> Rb = map.bodyFlu ? fluToFrd() : Matrix3<double>::Identity();
  const Matrix3<double> Re = map.earthEnu ? enuToNed() : Matrix3<double>::Identity();
  std::vector<double> vals;
  long dropped = 0;
  while (nextLine(line)) {
    splitLine(line, fields);
    if (fields.size() != width)
      return {"CSV: line " + std::to_string(lineNo) + " has " + std::to_string(fields.size()) + " fields, the header has " +
              std::to_string(width) + " (truncated or corrupt row)"};
    bool finite = true;
    double g[6][16];
    for (std::size_t gi = 0; gi < groups.size(); ++gi) {
      const Bound& b = groups[gi];
      for (std::size_t k = 0; k < b.cols.size(); ++k) {
        double v = 0;
        const std::string_view f = fields[std::size_t(b.cols[k])];
        if (!parseNumber(f, v))
          return {"CSV: line " + std::to_string(lineNo) + ", column \"" + b.g->columns[k] + "\": \"" + std::string(f) +
                  "\" is not a number"};
        if (!std::isfinite(v)) finite = false;
        g[gi][k] = v * b.g->scale;
      }
    }
    if (!finite) {
      if (!opt.dropNonFinite)
        return {"CSV: line " + std::to_string(lineNo) +
                " holds NaN or Inf in a mapped column (use --drop-nonfinite to skip such rows)"};
      ++dropped;
      continue;
    }
    const double t = g[0][0];
    if (!log.rotorSpeed.empty() && !(t > log.rotorSpeed.t.back())) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "CSV: line %zu: time %.6f s is not after the previous row's %.6f s (non-monotonic time)",
                    lineNo, t, log.rotorSpeed.t.back());
      return {buf};
    }
    log.rotorSpeed.push(t, g[1]);
    const Vector3<double> gyro = Rb * Vector3<double>(g[2][0], g[2][1], g[2][2]);
    log.gyro.push(t, gyro.data());
    if (!map.accel.columns.empty()) {
      const Vector3<double> acc = Rb * Vector3<double>(g[3][0], g[3][1], g[3][2]);
      log.accel.push(t, acc.data());
    }
    const Vector3<double> vel = Re * Vector3<double>(g[4][0], g[4][1], g[4][2]);
    log.velocity.push(t, vel.data());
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
  if (dropped) log.warnings.push_back("dropped " + std::to_string(dropped) + " rows holding NaN or Inf");
  out = std::move(log);
  return {};
}

Error readFileText(const std::string& path, std::string& out) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return {"cannot open " + path};
  out.clear();
  char buf[1 << 16];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) return {"read error on " + path};
  return {};
}

Error readCsvFile(const std::string& path, const CsvMapping* map, FlightLog& out, const ReadOptions& opt) {
  std::string text;
  if (Error e = readFileText(path, text)) return e;
  Error e;
  if (map) {
    e = readMappedCsvText(text, *map, out, opt);
    out.source = path + " (CSV with mapping)";
  } else {
    const std::string_view header(text.data(), std::min(text.find('\n'), text.size()));
    int rotors = 0;
    if (!isSimulationHeader(header, &rotors))
      return {path + ": not a mars simulation log (header differs); pass a mapping file with --mapping"};
    e = readMappedCsvText(text, simulationMapping(rotors), out, opt);
    out.source = path + " (mars simulation CSV)";
  }
  if (e) e.message = path + ": " + e.message;
  return e;
}

}  // namespace mars::identify
