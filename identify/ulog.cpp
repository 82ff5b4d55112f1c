#include "ulog.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <initializer_list>

namespace mars::identify {

namespace {

constexpr std::uint8_t kMagic[7] = {0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35};

std::uint64_t le(const std::uint8_t* p, int n) {
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

int basicSize(std::string_view t) {
  if (t == "int8_t" || t == "uint8_t" || t == "bool" || t == "char") return 1;
  if (t == "int16_t" || t == "uint16_t") return 2;
  if (t == "int32_t" || t == "uint32_t" || t == "float") return 4;
  if (t == "int64_t" || t == "uint64_t" || t == "double") return 8;
  return 0;
}

std::string at(std::size_t offset) {
  char buf[48];
  std::snprintf(buf, sizeof buf, " (file offset %zu)", offset);
  return buf;
}

/// "name:type f;type[3] g;" -> format. Returns an error message or "".
std::string parseFormat(std::string_view text, ULogFormat& f) {
  const std::size_t colon = text.find(':');
  if (colon == std::string_view::npos || colon == 0) return "format definition without \"name:\"";
  f.name = std::string(text.substr(0, colon));
  std::string_view rest = text.substr(colon + 1);
  while (!rest.empty()) {
    const std::size_t semi = rest.find(';');
    std::string_view item = rest.substr(0, semi);
    rest = semi == std::string_view::npos ? std::string_view() : rest.substr(semi + 1);
    if (item.empty()) continue;
    const std::size_t sp = item.find(' ');
    if (sp == std::string_view::npos || sp == 0 || sp + 1 >= item.size())
      return "format " + f.name + ": field \"" + std::string(item) + "\" is not \"type name\"";
    ULogField fld;
    std::string_view type = item.substr(0, sp);
    fld.name = std::string(item.substr(sp + 1));
    if (fld.name.find_first_of("[] ") != std::string::npos)
      return "format " + f.name + ": field name \"" + fld.name +
             "\" is not an identifier (arrays are \"type[n] name\")";
    const std::size_t br = type.find('[');
    if (br != std::string_view::npos) {
      const std::size_t close = type.find(']', br);
      if (close == std::string_view::npos || close != type.size() - 1)
        return "format " + f.name + ": bad array type \"" + std::string(type) + "\"";
      int n = 0;
      for (std::size_t i = br + 1; i < close; ++i) {
        if (type[i] < '0' || type[i] > '9' || n > 100000) return "format " + f.name + ": bad array length";
        n = n * 10 + (type[i] - '0');
      }
      if (n <= 0) return "format " + f.name + ": array length must be positive";
      fld.arrayLength = n;
      type = type.substr(0, br);
    }
    fld.type = std::string(type);
    fld.elementSize = basicSize(type);
    fld.nested = fld.elementSize == 0;
    f.fields.push_back(std::move(fld));
  }
  if (f.fields.empty()) return "format " + f.name + " has no fields";
  return "";
}

}  // namespace

int ULogFile::layoutFormat(ULogFormat& f, int depth) {
  if (f.size >= 0) return f.size;
  if (depth > 16) return -1;  // recursive or absurdly deep nesting
  int off = 0, minSize = 0;
  for (auto& fld : f.fields) {
    if (fld.nested) {
      auto it = formats_.find(fld.type);
      if (it == formats_.end() || &it->second == &f) return -1;
      const int s = layoutFormat(it->second, depth + 1);
      if (s < 0) return -1;
      fld.elementSize = s;
    }
    fld.offset = off;
    off += fld.elementSize * (fld.arrayLength ? fld.arrayLength : 1);
    if (off > 65535) return -1;
    if (fld.name.rfind("_padding", 0) != 0) minSize = off;
  }
  f.size = off;
  f.minSize = minSize;
  return off;
}

Error ULogFile::layout() {
  for (auto& [name, f] : formats_) {
    if (layoutFormat(f, 0) < 0) {
      std::string missing;
      for (const auto& fld : f.fields)
        if (fld.nested && !formats_.count(fld.type)) missing = fld.type;
      if (!missing.empty()) return {"ULog: format " + name + " uses undefined type \"" + missing + "\""};
      return {"ULog: format " + name + " is recursive or too large"};
    }
  }
  return {};
}

Error ULogFile::parseFile(const std::string& path, std::size_t maxBytes) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return {"cannot open " + path};
  if (size > maxBytes)
    return {path + ": " + std::to_string(size >> 20) + " MiB, larger than the memory limit of " +
            std::to_string(maxBytes >> 20) + " MiB for a ULog file (--max-memory)"};
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return {"cannot open " + path};
  std::vector<std::uint8_t> bytes;
  bytes.reserve(std::size_t(size));
  std::uint8_t buf[1 << 16];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0 && bytes.size() <= maxBytes)
    bytes.insert(bytes.end(), buf, buf + n);
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) return {"read error on " + path};
  if (bytes.size() > maxBytes) return {path + ": the file grew beyond the memory limit while it was read"};
  Error e = parse(bytes.data(), bytes.size());
  if (e) e.message = path + ": " + e.message;
  return e;
}

Error ULogFile::parse(const std::uint8_t* b, std::size_t n) {
  *this = ULogFile();
  if (n < 16) return {"ULog: file too short for the 16-byte header (truncated)"};
  if (std::memcmp(b, kMagic, 7) != 0) return {"ULog: bad magic bytes: not a ULog file"};
  version_ = b[7];
  start_ = le(b + 8, 8);
  std::size_t pos = 16;
  bool inData = false, first = true, layedOut = false;
  std::map<std::uint16_t, std::size_t> byId;
  std::vector<std::size_t> appended;        // appended-data offsets still ahead, ascending
  std::map<unsigned, std::size_t> unknown;  // skipped messages by type
  while (pos < n) {
    while (!appended.empty() && appended.front() <= pos) appended.erase(appended.begin());
    // the end of the data before an appended part, or of the file: a message cut there is dropped
    const std::size_t end = appended.empty() ? n : appended.front();
    const std::size_t size = end - pos >= 3 ? std::size_t(le(b + pos, 2)) : 0;
    if (end - pos < 3 || end - (pos + 3) < size) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "the log ends inside a message at file offset %zu: its last %zu bytes are ignored",
                    pos, end - pos);
      if (end == n) {
        warnings_.push_back(std::string(buf) + " (a log cut off while it was written)");
        break;
      }
      warnings_.push_back(std::string(buf) + " before the appended data at offset " + std::to_string(end));
      pos = end;
      continue;
    }
    const char type = char(b[pos + 2]);
    const std::size_t body = pos + 3;
    const std::uint8_t* p = b + body;
    auto defsOnly = [&]() -> Error {
      if (inData) return {std::string("ULog: '") + type + "' definition after the data section began" + at(pos)};
      return {};
    };
    switch (type) {
      case 'B': {
        if (!first) return {"ULog: flag bits message not first" + at(pos)};
        if (size < 40) return {"ULog: flag bits message too short" + at(pos)};
        const std::uint8_t* incompat = p + 8;
        if ((incompat[0] & ~1u) != 0)
          return {"ULog: unknown incompatible flag bits set: cannot read this file" + at(pos)};
        for (int i = 1; i < 8; ++i)
          if (incompat[i]) return {"ULog: unknown incompatible flag bits set: cannot read this file" + at(pos)};
        if (incompat[0] & 1u)  // data appended: up to three offsets where further data begins
          for (int i = 0; i < 3; ++i) {
            const std::uint64_t off = le(p + 16 + 8 * i, 8);
            if (off > body + size && off < n) appended.push_back(std::size_t(off));
          }
        std::sort(appended.begin(), appended.end());
        break;
      }
      case 'F': {
        if (Error e = defsOnly()) return e;
        ULogFormat f;
        const std::string msg = parseFormat(std::string_view(reinterpret_cast<const char*>(p), size), f);
        if (!msg.empty()) return {"ULog: " + msg + at(pos)};
        if (formats_.count(f.name)) return {"ULog: format " + f.name + " defined twice" + at(pos)};
        formats_.emplace(f.name, std::move(f));
        break;
      }
      case 'I':
      case 'P':
      case 'M':
      case 'Q': {
        std::size_t k = 0;
        if (type == 'M' || type == 'Q') ++k;  // is_continued / default_types
        if (size < k + 1) return {std::string("ULog: '") + type + "' message too short" + at(pos)};
        const std::size_t keyLen = p[k];
        if (size < k + 1 + keyLen) return {std::string("ULog: '") + type + "' key longer than its message" + at(pos)};
        const std::string key(reinterpret_cast<const char*>(p + k + 1), keyLen);
        const std::size_t sp = key.find(' ');
        if (sp == std::string::npos) return {"ULog: key \"" + key + "\" is not \"type name\"" + at(pos)};
        const std::string ktype = key.substr(0, sp), kname = key.substr(sp + 1);
        const std::uint8_t* val = p + k + 1 + keyLen;
        const std::size_t valLen = size - (k + 1 + keyLen);
        if (type == 'P' || type == 'Q') {
          if (ktype == "float" && valLen >= 4) {
            const std::uint32_t u = std::uint32_t(le(val, 4));
            float fv;
            std::memcpy(&fv, &u, 4);
            if (type == 'P') params_[kname] = fv;
          } else if (ktype == "int32_t" && valLen >= 4) {
            if (type == 'P') params_[kname] = double(std::int32_t(std::uint32_t(le(val, 4))));
          } else {
            return {"ULog: parameter " + kname + " has unsupported type " + ktype + at(pos)};
          }
        } else if (ktype.rfind("char[", 0) == 0) {
          std::string& dst = info_[kname];
          if (type == 'M' && p[0])
            dst.append(reinterpret_cast<const char*>(val), valLen);
          else
            dst.assign(reinterpret_cast<const char*>(val), valLen);
        } else {
          const int bs = basicSize(ktype);
          if (bs > 0 && std::size_t(bs) <= valLen) info_[kname] = std::to_string(le(val, bs));
        }
        break;
      }
      case 'A': {
        if (size < 4) return {"ULog: subscription message too short" + at(pos)};
        if (!layedOut) {
          if (Error e = layout()) return e;
          layedOut = true;
        }
        inData = true;
        ULogSubscription s;
        s.multiId = p[0];
        s.msgId = std::uint16_t(le(p + 1, 2));
        s.name.assign(reinterpret_cast<const char*>(p + 3), size - 3);
        const auto it = formats_.find(s.name);
        if (it == formats_.end()) return {"ULog: subscription to undefined format \"" + s.name + "\"" + at(pos)};
        s.format = &it->second;
        if (byId.count(s.msgId)) return {"ULog: msg_id " + std::to_string(s.msgId) + " subscribed twice" + at(pos)};
        byId[s.msgId] = subs_.size();
        subs_.push_back(std::move(s));
        break;
      }
      case 'R': {
        if (size < 2) return {"ULog: remove message too short" + at(pos)};
        byId.erase(std::uint16_t(le(p, 2)));
        break;
      }
      case 'D': {
        if (size < 2) return {"ULog: data message too short" + at(pos)};
        const std::uint16_t id = std::uint16_t(le(p, 2));
        const auto it = byId.find(id);
        if (it == byId.end())
          return {"ULog: data for msg_id " + std::to_string(id) + ", which was never subscribed" + at(pos)};
        ULogSubscription& s = subs_[it->second];
        const std::size_t len = size - 2;
        const std::size_t full = std::size_t(s.format->size);
        if (len < std::size_t(s.format->minSize) || len > full)
          return {"ULog: data message of " + s.name + " has " + std::to_string(len) + " bytes, its format needs " +
                  std::to_string(full) + at(pos)};
        s.data.insert(s.data.end(), p + 2, p + 2 + len);
        s.data.insert(s.data.end(), full - len, 0);  // omitted trailing padding
        s.offsets.push_back(pos);
        ++s.samples;
        break;
      }
      case 'L': {
        if (size < 9) return {"ULog: logging message too short" + at(pos)};
        logs_.emplace_back(reinterpret_cast<const char*>(p + 9), size - 9);
        break;
      }
      case 'C': {
        if (size < 11) return {"ULog: tagged logging message too short" + at(pos)};
        logs_.emplace_back(reinterpret_cast<const char*>(p + 11), size - 11);
        break;
      }
      case 'S':
        break;
      case 'O':
        ++dropouts_;
        break;
      default:
        ++unknown[unsigned(std::uint8_t(type))];
        break;  // the specification: ignore unknown messages
    }
    first = false;
    pos = body + size;
  }
  for (const auto& [t, count] : unknown) {
    char buf[120];
    std::snprintf(buf, sizeof buf, "skipped %zu message(s) of unknown type 0x%02x", count, t);
    warnings_.push_back(buf);
  }
  if (!layedOut)
    if (Error e = layout()) return e;
  if (subs_.empty()) return {"ULog: no subscriptions: the file holds definitions only (truncated?)"};
  return {};
}

const ULogSubscription* ULogFile::find(std::string_view name, int multiId) const {
  for (const auto& s : subs_)
    if (s.name == name && s.multiId == multiId) return &s;
  return nullptr;
}

ULogLocator ULogFile::locate(const ULogFormat& fmt, std::string_view path) const {
  ULogLocator loc;
  const ULogFormat* f = &fmt;
  int base = 0;
  while (!path.empty()) {
    const std::size_t dot = path.find('.');
    std::string_view part = path.substr(0, dot);
    path = dot == std::string_view::npos ? std::string_view() : path.substr(dot + 1);
    int index = -1;
    const std::size_t br = part.find('[');
    if (br != std::string_view::npos) {
      index = 0;
      for (std::size_t i = br + 1; i < part.size() && part[i] != ']'; ++i) index = index * 10 + (part[i] - '0');
      part = part.substr(0, br);
    }
    const ULogField* fld = nullptr;
    for (const auto& x : f->fields)
      if (x.name == part) fld = &x;
    if (!fld) return {};
    if (index >= 0 && index >= std::max(fld->arrayLength, 1)) return {};
    if (index > 0 && fld->arrayLength == 0) return {};
    base += fld->offset + std::max(index, 0) * fld->elementSize;
    if (fld->nested) {
      const auto it = formats_.find(fld->type);
      if (it == formats_.end()) return {};
      f = &it->second;
      if (path.empty()) return {};  // a nested struct is not a number
    } else {
      if (!path.empty()) return {};
      loc.offset = base;
      loc.type = fld->type;
      return loc;
    }
  }
  return {};
}

double ULogFile::value(const ULogSubscription& s, std::size_t i, const ULogLocator& loc) {
  const std::uint8_t* p = s.data.data() + i * std::size_t(s.format->size) + std::size_t(loc.offset);
  const std::string& t = loc.type;
  if (t == "float") {
    const std::uint32_t u = std::uint32_t(le(p, 4));
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }
  if (t == "double") {
    const std::uint64_t u = le(p, 8);
    double d;
    std::memcpy(&d, &u, 8);
    return d;
  }
  if (t == "int8_t") return double(std::int8_t(p[0]));
  if (t == "uint8_t" || t == "bool" || t == "char") return double(p[0]);
  if (t == "int16_t") return double(std::int16_t(std::uint16_t(le(p, 2))));
  if (t == "uint16_t") return double(le(p, 2));
  if (t == "int32_t") return double(std::int32_t(std::uint32_t(le(p, 4))));
  if (t == "uint32_t") return double(le(p, 4));
  if (t == "int64_t") return double(std::int64_t(le(p, 8)));
  if (t == "uint64_t") return double(le(p, 8));
  return std::nan("");
}

namespace {

/// Reads named fields of one topic into a stream (time from the topic's timestamp, us -> s).
/// limit: plausible magnitude of the values (0: none). Repeated stamps keep the first sample.
/// drop: a sample holding a non-finite or implausible value, or stamped before the last one kept,
/// is skipped and counted in a warning instead of failing the read. skip: samples not to read
/// (non-zero entries; counted in a warning that gives skipWhy).
Error topicStream(const ULogFile& u, const ULogSubscription& s, const std::vector<std::string>& fields, double scale,
                  double limit, bool drop, Stream& out, std::vector<std::string>& warnings,
                  const std::vector<char>* skip = nullptr, const char* skipWhy = "") {
  const ULogLocator ts = u.locate(*s.format, "timestamp");
  if (!ts.valid() || ts.type != "uint64_t") return {"ULog: topic " + s.name + " has no uint64_t timestamp"};
  if (fields.size() > kMaxRotors) return {"ULog: topic " + s.name + ": too many fields requested"};
  std::vector<ULogLocator> locs;
  for (const auto& f : fields) {
    locs.push_back(u.locate(*s.format, f));
    if (!locs.back().valid()) return {"ULog: topic " + s.name + " has no numeric field " + f};
  }
  out = Stream{};
  out.dim = int(fields.size());
  double row[kMaxRotors];
  std::size_t repeated = 0, bad = 0, backwards = 0, skipped = 0;
  const char* const hint = " (use --drop-bad-rows to skip such samples)";
  for (std::size_t i = 0; i < s.samples; ++i) {
    if (skip && i < skip->size() && (*skip)[i]) {
      ++skipped;
      continue;
    }
    const double t = ULogFile::value(s, i, ts) * 1e-6;
    bool ok = true;
    for (std::size_t k = 0; k < locs.size() && ok; ++k) {
      row[k] = ULogFile::value(s, i, locs[k]) * scale;
      if (!std::isfinite(row[k]) || (limit > 0 && std::fabs(row[k]) > limit)) {
        ok = false;
        if (drop) break;
        char buf[200];
        std::snprintf(buf, sizeof buf, "%s = %g is %s", fields[k].c_str(), row[k],
                      std::isfinite(row[k]) ? "beyond its plausible magnitude" : "not finite");
        return {"ULog: topic " + s.name + ": " + buf +
                (limit > 0 ? " (limit " + std::to_string(int(limit)) + ")" : "") + at(s.offsets[i]) + hint};
      }
    }
    if (!ok) {
      ++bad;
      continue;
    }
    if (!out.t.empty() && t == out.t.back()) {  // PX4 re-publishes a sample: keep the first
      ++repeated;
      continue;
    }
    if (!out.t.empty() && t < out.t.back()) {
      if (drop) {
        ++backwards;
        continue;
      }
      char buf[200];
      std::snprintf(buf, sizeof buf, "ULog: topic %s: time goes backwards from %.6f s to %.6f s", s.name.c_str(),
                    out.t.back(), t);
      return {buf + at(s.offsets[i]) + hint};
    }
    out.push(t, row);
  }
  if (repeated)
    warnings.push_back("topic " + s.name + ": " + std::to_string(repeated) + " repeated time stamps skipped");
  if (bad)
    warnings.push_back("topic " + s.name + ": " + std::to_string(bad) +
                       " samples holding NaN/Inf or implausible values dropped (--drop-bad-rows)");
  if (backwards)
    warnings.push_back("topic " + s.name + ": " + std::to_string(backwards) +
                       " samples stamped before the last one kept dropped (--drop-bad-rows)");
  if (skipped) warnings.push_back("topic " + s.name + ": " + std::to_string(skipped) + " samples skipped: " + skipWhy);
  return {};
}

/// The samples in which any of the given boolean fields that the topic has is false (none of
/// them in its format: empty).
std::vector<char> flaggedInvalid(const ULogFile& u, const ULogSubscription& s,
                                 std::initializer_list<const char*> names) {
  std::vector<ULogLocator> locs;
  for (const char* n : names) {
    const ULogLocator l = u.locate(*s.format, n);
    if (l.valid()) locs.push_back(l);
  }
  std::vector<char> bad;
  if (locs.empty()) return bad;
  bad.resize(s.samples);
  for (std::size_t k = 0; k < s.samples; ++k)
    for (const auto& l : locs) bad[k] = bad[k] || ULogFile::value(s, k, l) == 0;
  return bad;
}

/// The esc_status samples that do not measure every motor: a motor's ESC not flagged online
/// (esc_online_flags), or its slot at or beyond esc_count (the ESCs reporting). Either field counts
/// only in logs that set it at all. An error when no sample reports as many ESCs as the motors'
/// slots need (a vehicle with more rotors than the log's ESCs: zero speeds, not measurements).
Error escUnmeasured(const ULogFile& u, const ULogSubscription& esc, const std::vector<int>& slots,
                    std::vector<char>& off) {
  off.clear();
  const ULogLocator flagsAt = u.locate(*esc.format, "esc_online_flags"), countAt = u.locate(*esc.format, "esc_count");
  if (!flagsAt.valid() && !countAt.valid()) return {};
  unsigned need = 0;
  int slotsNeeded = 0;
  for (int slot : slots) {
    if (slot < 8) need |= 1u << slot;
    slotsNeeded = std::max(slotsNeeded, slot + 1);
  }
  bool flagsSet = false;
  int countMax = 0;
  std::vector<char> offline(esc.samples, 0), uncounted(esc.samples, 0);
  for (std::size_t k = 0; k < esc.samples; ++k) {
    if (flagsAt.valid()) {
      const unsigned flags = unsigned(ULogFile::value(esc, k, flagsAt)) & 0xffu;
      flagsSet = flagsSet || flags != 0;
      offline[k] = (flags & need) != need;
    }
    if (countAt.valid()) {
      const double c = ULogFile::value(esc, k, countAt);
      countMax = std::max(countMax, c > 0 && c < 256 ? int(c) : 0);
      uncounted[k] = !(c >= slotsNeeded);
    }
  }
  if (countMax > 0 && countMax < slotsNeeded)
    return {"ULog: esc_status reports at most " + std::to_string(countMax) +
            " ESCs (esc_count), but the rotor speeds need " + std::to_string(slotsNeeded) +
            " slots: does the vehicle (--vehicle, the mapping) have more rotors than the log?"};
  if (!flagsSet && countMax == 0) return {};
  off.assign(esc.samples, 0);
  for (std::size_t k = 0; k < esc.samples; ++k) off[k] = (flagsSet && offline[k]) || (countMax > 0 && uncounted[k]);
  return {};
}

/// The esc_status slot of each motor (Motor1..N): from esc[i].actuator_function (PX4 1.13 on:
/// 101 + motor index) when one sample names every motor once, else slot order (with a warning
/// when the field is there but does not name them: a slot order that may not be the motors').
std::vector<int> escSlots(const ULogFile& u, const ULogSubscription& esc, int rotors,
                          std::vector<std::string>& warnings) {
  std::vector<int> slot(static_cast<std::size_t>(rotors));
  for (int i = 0; i < rotors; ++i) slot[std::size_t(i)] = i;
  std::vector<ULogLocator> fn;
  for (int i = 0; i < 16; ++i) {
    const ULogLocator l = u.locate(*esc.format, "esc[" + std::to_string(i) + "].actuator_function");
    if (!l.valid()) break;
    fn.push_back(l);
  }
  if (fn.empty()) return slot;
  bool named = false;
  std::size_t from = 0, differ = 0;
  std::vector<int> first, m(static_cast<std::size_t>(rotors));
  for (std::size_t k = 0; k < esc.samples; ++k) {
    std::fill(m.begin(), m.end(), -1);
    bool complete = true;
    for (std::size_t i = 0; i < fn.size(); ++i) {
      const double f = ULogFile::value(esc, k, fn[i]) - 101;
      if (f >= 0 && f < rotors) {
        int& s = m[std::size_t(f)];
        if (s >= 0) complete = false;  // one motor named twice
        s = int(i);
      }
    }
    for (int s : m) complete = complete && s >= 0;
    if (!complete) continue;
    if (!named) {
      named = true;
      first = m;
      from = k;
    } else if (m != first) {
      ++differ;
    }
  }
  if (!named) {
    warnings.push_back("esc_status: actuator_function does not name Motor1.." + std::to_string(rotors) +
                       " once each: rotor speeds taken in ESC slot order; check it is the motor order");
    return slot;
  }
  bool reordered = false;
  for (int i = 0; i < rotors; ++i) reordered = reordered || first[std::size_t(i)] != i;
  if (reordered) {
    std::string order;
    for (int i = 0; i < rotors; ++i) order += (i ? "," : "") + std::to_string(first[std::size_t(i)]);
    warnings.push_back("esc_status: rotor speeds of Motor1.." + std::to_string(rotors) + " from ESC slots " + order +
                       " (actuator_function)");
  }
  if (differ || from > 0)
    warnings.push_back("esc_status: actuator_function changes within the log (" + std::to_string(differ) +
                       " samples name another order, " + std::to_string(from) +
                       " before the first complete one): the first complete order kept");
  return first;
}

}  // namespace

Error flightLogFromULog(const ULogFile& u, int rotors, FlightLog& out, bool dropBad) {
  if (rotors < 1 || rotors > 16) return {"ULog: rotor count must be 1..16"};
  FlightLog log;
  const double rpmToRad = 2 * kPi / 60;
  Error e;
  if (const ULogSubscription* esc = u.find("esc_status")) {
    std::vector<std::string> f;
    const std::vector<int> slots = escSlots(u, *esc, rotors, log.warnings);
    for (int slot : slots) f.push_back("esc[" + std::to_string(slot) + "].esc_rpm");
    std::vector<char> offline;
    if ((e = escUnmeasured(u, *esc, slots, offline))) return e;
    if ((e = topicStream(u, *esc, f, rpmToRad, Plausible::rotorSpeed, dropBad, log.rotorSpeed, log.warnings, &offline,
                         "a motor's ESC not flagged online (esc_online_flags) or not counted (esc_count)")))
      return e;
    for (double& w : log.rotorSpeed.v) w = std::fabs(w);
  } else if (u.find("rpm", 0)) {
    // one rpm topic instance per rotor, merged on the first instance's time stamps
    std::vector<Stream> per(static_cast<std::size_t>(rotors));
    for (int i = 0; i < rotors; ++i) {
      const ULogSubscription* s = u.find("rpm", i);
      if (!s) return {"ULog: topic rpm has no instance " + std::to_string(i) + " (one instance per rotor expected)"};
      const bool old = u.locate(*s->format, "indicated_frequency_rpm").valid();
      if ((e = topicStream(u, *s, {old ? "indicated_frequency_rpm" : "rpm_estimate"}, rpmToRad, Plausible::rotorSpeed,
                           dropBad, per[std::size_t(i)], log.warnings)))
        return e;
    }
    log.rotorSpeed.dim = rotors;
    for (std::size_t k = 0; k < per[0].size(); ++k) {
      double row[16];
      const double t = per[0].t[k];
      bool ok = true;
      for (int i = 0; i < rotors; ++i) {
        const Stream& s = per[std::size_t(i)];
        // nearest sample at or before t
        auto it = std::upper_bound(s.t.begin(), s.t.end(), t);
        if (it == s.t.begin())
          ok = false;
        else
          row[i] = std::fabs(s.v[std::size_t(it - s.t.begin()) - 1]);
      }
      if (ok) log.rotorSpeed.push(t, row);
    }
  } else {
    return {"ULog: no rotor speeds: neither esc_status nor rpm topics are logged"};
  }
  const ULogSubscription* lp = u.find("vehicle_local_position");
  if (!lp) return {"ULog: topic vehicle_local_position (velocity) missing"};
  // samples the estimator flags invalid (dead reckoning without aiding) are not measurements
  const std::vector<char> vBad = flaggedInvalid(u, *lp, {"v_xy_valid", "v_z_valid"}),
                          pBad = flaggedInvalid(u, *lp, {"xy_valid", "z_valid"});
  if ((e = topicStream(u, *lp, {"vx", "vy", "vz"}, 1.0, Plausible::velocity, dropBad, log.velocity, log.warnings, &vBad,
                       "velocity flagged invalid (v_xy_valid, v_z_valid)")))
    return e;
  if (Error pe = topicStream(u, *lp, {"x", "y", "z"}, 1.0, Plausible::position, dropBad, log.position, log.warnings,
                             &pBad, "position flagged invalid (xy_valid, z_valid)")) {
    log.position = Stream{};  // optional: the fit does not need it, mars-replay says so
    log.warnings.push_back("vehicle_local_position: no position (" + pe.message + ")");
  }
  const ULogSubscription* att = u.find("vehicle_attitude");
  if (!att) return {"ULog: topic vehicle_attitude missing"};
  if ((e = topicStream(u, *att, {"q[0]", "q[1]", "q[2]", "q[3]"}, 1.0, 1.5, dropBad, log.attitude, log.warnings)))
    return e;
  if (const ULogSubscription* av = u.find("vehicle_angular_velocity")) {
    if ((e = topicStream(u, *av, {"xyz[0]", "xyz[1]", "xyz[2]"}, 1.0, Plausible::bodyRate, dropBad, log.gyro,
                         log.warnings)))
      return e;
  } else if (const ULogSubscription* sc = u.find("sensor_combined")) {
    if ((e = topicStream(u, *sc, {"gyro_rad[0]", "gyro_rad[1]", "gyro_rad[2]"}, 1.0, Plausible::bodyRate, dropBad,
                         log.gyro, log.warnings)))
      return e;
  } else {
    return {"ULog: no body rate: neither vehicle_angular_velocity nor sensor_combined is logged"};
  }
  if (const ULogSubscription* va = u.find("vehicle_acceleration")) {
    if ((e = topicStream(u, *va, {"xyz[0]", "xyz[1]", "xyz[2]"}, 1.0, Plausible::specificForce, dropBad, log.accel,
                         log.warnings)))
      return e;
  } else if (const ULogSubscription* sc = u.find("sensor_combined")) {
    if ((e = topicStream(u, *sc, {"accelerometer_m_s2[0]", "accelerometer_m_s2[1]", "accelerometer_m_s2[2]"}, 1.0,
                         Plausible::specificForce, dropBad, log.accel, log.warnings)))
      return e;
  } else {
    log.warnings.push_back("no accelerometer topic: specific force from differentiated velocity");
  }
  {
    struct Required {
      const Stream* s;
      const char* what;
      std::initializer_list<const char*> topics;
    };
    for (const Required& r : {Required{&log.rotorSpeed, "rotor speeds", {"esc_status", "rpm"}},
                              Required{&log.velocity, "velocity", {"vehicle_local_position"}},
                              Required{&log.attitude, "attitude", {"vehicle_attitude"}},
                              Required{&log.gyro, "body rate", {"vehicle_angular_velocity", "sensor_combined"}}}) {
      if (r.s->size() >= 2) continue;
      std::string why;  // what the reader skipped or dropped of that topic
      for (const auto& w : log.warnings)
        for (const char* t : r.topics)
          if (w.rfind(std::string("topic ") + t + ":", 0) == 0 || w.rfind(std::string(t) + ":", 0) == 0)
            why += "; " + w;
      return {"ULog: " + std::string(r.what) + ": " + std::to_string(r.s->size()) + " samples kept, at least 2 needed" +
              why};
    }
  }
  for (const auto& w : u.warnings()) log.warnings.push_back("ULog: " + w);
  if (u.dropouts()) log.warnings.push_back(std::to_string(u.dropouts()) + " logging dropouts in the file");
  out = std::move(log);
  return {};
}

ULogWriter::ULogWriter(std::uint64_t startUs) {
  out_.assign(kMagic, kMagic + 7);
  out_.push_back(1);
  for (int i = 0; i < 8; ++i) out_.push_back(std::uint8_t(startUs >> (8 * i)));
  message('B', std::vector<std::uint8_t>(40, 0));
}

void ULogWriter::message(char type, const std::vector<std::uint8_t>& body) {
  out_.push_back(std::uint8_t(body.size() & 0xff));
  out_.push_back(std::uint8_t(body.size() >> 8));
  out_.push_back(std::uint8_t(type));
  out_.insert(out_.end(), body.begin(), body.end());
}

void ULogWriter::format(const std::string& name, const std::string& fields) {
  const std::string s = name + ":" + fields;
  message('F', std::vector<std::uint8_t>(s.begin(), s.end()));
}

void ULogWriter::info(const std::string& key, const std::string& value) {
  const std::string k = "char[" + std::to_string(value.size()) + "] " + key;
  std::vector<std::uint8_t> b{std::uint8_t(k.size())};
  b.insert(b.end(), k.begin(), k.end());
  b.insert(b.end(), value.begin(), value.end());
  message('I', b);
}

void ULogWriter::parameter(const std::string& name, float value) {
  const std::string k = "float " + name;
  std::vector<std::uint8_t> b{std::uint8_t(k.size())};
  b.insert(b.end(), k.begin(), k.end());
  std::uint32_t u;
  std::memcpy(&u, &value, 4);
  for (int i = 0; i < 4; ++i) b.push_back(std::uint8_t(u >> (8 * i)));
  message('P', b);
}

void ULogWriter::parameter(const std::string& name, std::int32_t value) {
  const std::string k = "int32_t " + name;
  std::vector<std::uint8_t> b{std::uint8_t(k.size())};
  b.insert(b.end(), k.begin(), k.end());
  const std::uint32_t u = std::uint32_t(value);
  for (int i = 0; i < 4; ++i) b.push_back(std::uint8_t(u >> (8 * i)));
  message('P', b);
}

std::uint16_t ULogWriter::subscribe(const std::string& name, std::uint8_t multiId) {
  const std::uint16_t id = nextId_++;
  std::vector<std::uint8_t> b{multiId, std::uint8_t(id & 0xff), std::uint8_t(id >> 8)};
  b.insert(b.end(), name.begin(), name.end());
  message('A', b);
  return id;
}

void ULogWriter::data(std::uint16_t msgId, const std::vector<std::uint8_t>& payload) {
  std::vector<std::uint8_t> b{std::uint8_t(msgId & 0xff), std::uint8_t(msgId >> 8)};
  b.insert(b.end(), payload.begin(), payload.end());
  message('D', b);
}

void ULogWriter::log(std::uint8_t level, std::uint64_t timestampUs, const std::string& text) {
  std::vector<std::uint8_t> b{level};
  for (int i = 0; i < 8; ++i) b.push_back(std::uint8_t(timestampUs >> (8 * i)));
  b.insert(b.end(), text.begin(), text.end());
  message('L', b);
}

void ULogWriter::dropout(std::uint16_t ms) { message('O', {std::uint8_t(ms & 0xff), std::uint8_t(ms >> 8)}); }

bool ULogWriter::write(const std::string& path) const {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  const bool ok = std::fwrite(out_.data(), 1, out_.size(), f) == out_.size();
  return std::fclose(f) == 0 && ok;
}

}  // namespace mars::identify
