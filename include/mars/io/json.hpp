#pragma once
/// @file A small JSON reader and writer for coefficient and mapping files (RFC 8259 subset:
/// everything but \u escapes above U+007F, which are rejected). No exceptions, depth-limited,
/// locale-free number conversion. Not for per-step use: it allocates.

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace mars::io {

/// One JSON value: null, bool, number, string, array or object (members in file order).
class JsonValue {
 public:
  enum class Type : unsigned char { Null, Bool, Number, String, Array, Object };

  JsonValue() = default;
  static JsonValue number(double v) {
    JsonValue j;
    j.type_ = Type::Number;
    j.num_ = v;
    return j;
  }
  static JsonValue boolean(bool v) {
    JsonValue j;
    j.type_ = Type::Bool;
    j.num_ = v ? 1 : 0;
    return j;
  }
  static JsonValue string(std::string s) {
    JsonValue j;
    j.type_ = Type::String;
    j.str_ = std::move(s);
    return j;
  }
  static JsonValue array() {
    JsonValue j;
    j.type_ = Type::Array;
    return j;
  }
  static JsonValue object() {
    JsonValue j;
    j.type_ = Type::Object;
    return j;
  }

  Type type() const { return type_; }
  bool isNull() const { return type_ == Type::Null; }
  bool isNumber() const { return type_ == Type::Number; }
  bool isString() const { return type_ == Type::String; }
  bool isArray() const { return type_ == Type::Array; }
  bool isObject() const { return type_ == Type::Object; }
  bool isBool() const { return type_ == Type::Bool; }

  double asNumber(double fallback = 0) const { return type_ == Type::Number ? num_ : fallback; }
  bool asBool(bool fallback = false) const { return type_ == Type::Bool ? num_ != 0 : fallback; }
  const std::string& asString() const { return str_; }

  /// Array elements (empty unless an array).
  const std::vector<JsonValue>& items() const { return items_; }
  /// Object members in file order (empty unless an object).
  const std::vector<std::pair<std::string, JsonValue>>& members() const { return members_; }

  /// Member named key, or nullptr (also when this is not an object).
  const JsonValue* find(std::string_view key) const {
    for (const auto& m : members_)
      if (m.first == key) return &m.second;
    return nullptr;
  }

  /// Appends to an array.
  JsonValue& push(JsonValue v) {
    items_.push_back(std::move(v));
    return items_.back();
  }
  /// Sets (or replaces) an object member.
  JsonValue& set(std::string key, JsonValue v) {
    for (auto& m : members_)
      if (m.first == key) return m.second = std::move(v);
    members_.emplace_back(std::move(key), std::move(v));
    return members_.back().second;
  }

 private:
  friend class JsonParser;
  Type type_{Type::Null};
  double num_{0};
  std::string str_;
  std::vector<JsonValue> items_;
  std::vector<std::pair<std::string, JsonValue>> members_;
};

/// Where and why parsing failed.
struct JsonError {
  std::size_t line{0}, column{0};
  std::string message;
};

/// Recursive-descent parser; nesting deeper than kMaxDepth is an error (bounded stack).
class JsonParser {
 public:
  static constexpr int kMaxDepth = 64;

  /// Parses text into out; on failure returns false and fills err (out is then unspecified).
  static bool parse(std::string_view text, JsonValue& out, JsonError* err = nullptr) {
    JsonParser p(text);
    bool ok = p.value(out, 0);
    if (ok) {
      p.skipSpace();
      if (p.pos_ != text.size()) ok = p.fail("trailing characters after the JSON value");
    }
    if (!ok && err) {
      err->message = p.error_;
      err->line = 1;
      err->column = 1;
      for (std::size_t i = 0; i < p.pos_ && i < text.size(); ++i) {
        if (text[i] == '\n') {
          ++err->line;
          err->column = 1;
        } else {
          ++err->column;
        }
      }
    }
    return ok;
  }

 private:
  explicit JsonParser(std::string_view t) : s_(t) {}

  bool fail(const char* msg) {
    if (error_.empty()) error_ = msg;
    return false;
  }
  void skipSpace() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r')) ++pos_;
  }
  bool literal(std::string_view word) {
    if (s_.substr(pos_, word.size()) != word) return fail("invalid literal");
    pos_ += word.size();
    return true;
  }

  bool value(JsonValue& out, int depth) {
    if (depth > kMaxDepth) return fail("nesting too deep");
    skipSpace();
    if (pos_ >= s_.size()) return fail("unexpected end of input");
    const char c = s_[pos_];
    if (c == '{') return object(out, depth);
    if (c == '[') return array(out, depth);
    if (c == '"') {
      out.type_ = JsonValue::Type::String;
      return string(out.str_);
    }
    if (c == 't') {
      out = JsonValue::boolean(true);
      return literal("true");
    }
    if (c == 'f') {
      out = JsonValue::boolean(false);
      return literal("false");
    }
    if (c == 'n') {
      out = JsonValue();
      return literal("null");
    }
    return number(out);
  }

  bool number(JsonValue& out) {
    // JSON grammar: -?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?
    const std::size_t start = pos_;
    if (pos_ < s_.size() && s_[pos_] == '-') ++pos_;
    auto digits = [&] {
      const std::size_t d0 = pos_;
      while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') ++pos_;
      return pos_ - d0;
    };
    if (pos_ < s_.size() && s_[pos_] == '0') ++pos_;
    else if (digits() == 0) return fail("invalid number");
    if (pos_ < s_.size() && s_[pos_] == '.') {
      ++pos_;
      if (digits() == 0) return fail("invalid number: digits expected after '.'");
    }
    if (pos_ < s_.size() && (s_[pos_] == 'e' || s_[pos_] == 'E')) {
      ++pos_;
      if (pos_ < s_.size() && (s_[pos_] == '+' || s_[pos_] == '-')) ++pos_;
      if (digits() == 0) return fail("invalid number: exponent digits expected");
    }
    double v = 0;
    const auto r = std::from_chars(s_.data() + start, s_.data() + pos_, v);
    if (r.ec != std::errc() || !std::isfinite(v)) return fail("number out of range");
    out = JsonValue::number(v);
    return true;
  }

  bool string(std::string& out) {
    ++pos_;  // opening quote
    out.clear();
    while (pos_ < s_.size()) {
      const char c = s_[pos_++];
      if (c == '"') return true;
      if (static_cast<unsigned char>(c) < 0x20) return fail("control character in string");
      if (c != '\\') {
        out += c;
        continue;
      }
      if (pos_ >= s_.size()) break;
      const char e = s_[pos_++];
      switch (e) {
        case '"': out += '"'; break;
        case '\\': out += '\\'; break;
        case '/': out += '/'; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          if (pos_ + 4 > s_.size()) return fail("truncated \\u escape");
          unsigned code = 0;
          const auto r = std::from_chars(s_.data() + pos_, s_.data() + pos_ + 4, code, 16);
          if (r.ptr != s_.data() + pos_ + 4) return fail("invalid \\u escape");
          if (code > 0x7f) return fail("\\u escape beyond ASCII is not supported");
          out += static_cast<char>(code);
          pos_ += 4;
          break;
        }
        default: return fail("invalid escape in string");
      }
    }
    return fail("unterminated string");
  }

  bool array(JsonValue& out, int depth) {
    ++pos_;
    out = JsonValue::array();
    skipSpace();
    if (pos_ < s_.size() && s_[pos_] == ']') {
      ++pos_;
      return true;
    }
    for (;;) {
      JsonValue v;
      if (!value(v, depth + 1)) return false;
      out.items_.push_back(std::move(v));
      skipSpace();
      if (pos_ >= s_.size()) return fail("unterminated array");
      const char c = s_[pos_++];
      if (c == ']') return true;
      if (c != ',') return fail("',' or ']' expected in array");
    }
  }

  bool object(JsonValue& out, int depth) {
    ++pos_;
    out = JsonValue::object();
    skipSpace();
    if (pos_ < s_.size() && s_[pos_] == '}') {
      ++pos_;
      return true;
    }
    for (;;) {
      skipSpace();
      if (pos_ >= s_.size() || s_[pos_] != '"') return fail("member name expected in object");
      std::string key;
      if (!string(key)) return false;
      skipSpace();
      if (pos_ >= s_.size() || s_[pos_] != ':') return fail("':' expected after member name");
      ++pos_;
      JsonValue v;
      if (!value(v, depth + 1)) return false;
      if (out.find(key)) return fail("duplicate member name");
      out.members_.emplace_back(std::move(key), std::move(v));
      skipSpace();
      if (pos_ >= s_.size()) return fail("unterminated object");
      const char c = s_[pos_++];
      if (c == '}') return true;
      if (c != ',') return fail("',' or '}' expected in object");
    }
  }

  std::string_view s_;
  std::size_t pos_{0};
  std::string error_;
};

/// Serialises v with two-space indentation; numbers in shortest round-trip form.
inline void writeJson(const JsonValue& v, std::string& out, int indent = 0) {
  auto pad = [&](int n) { out.append(std::size_t(2 * n), ' '); };
  switch (v.type()) {
    case JsonValue::Type::Null: out += "null"; break;
    case JsonValue::Type::Bool: out += v.asBool() ? "true" : "false"; break;
    case JsonValue::Type::Number: {
      char buf[32];
      const double d = v.asNumber();
      const auto r = std::isfinite(d) ? std::to_chars(buf, buf + sizeof buf, d) : std::to_chars(buf, buf + sizeof buf, 0);
      out.append(buf, r.ptr);
      break;
    }
    case JsonValue::Type::String: {
      out += '"';
      for (const char c : v.asString()) {
        if (c == '"' || c == '\\') {
          out += '\\';
          out += c;
        } else if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", unsigned(static_cast<unsigned char>(c)));
          out += buf;
        } else {
          out += c;
        }
      }
      out += '"';
      break;
    }
    case JsonValue::Type::Array: {
      bool flat = true;  // arrays of numbers stay on one line
      for (const auto& e : v.items()) flat = flat && (e.isNumber() || e.isBool() || e.isNull());
      out += '[';
      for (std::size_t i = 0; i < v.items().size(); ++i) {
        if (i) out += flat ? ", " : ",";
        if (!flat) {
          out += '\n';
          pad(indent + 1);
        }
        writeJson(v.items()[i], out, indent + 1);
      }
      if (!flat && !v.items().empty()) {
        out += '\n';
        pad(indent);
      }
      out += ']';
      break;
    }
    case JsonValue::Type::Object: {
      out += '{';
      for (std::size_t i = 0; i < v.members().size(); ++i) {
        out += i ? ",\n" : "\n";
        pad(indent + 1);
        writeJson(JsonValue::string(v.members()[i].first), out, indent + 1);
        out += ": ";
        writeJson(v.members()[i].second, out, indent + 1);
      }
      if (!v.members().empty()) {
        out += '\n';
        pad(indent);
      }
      out += '}';
      break;
    }
  }
}

}  // namespace mars::io
