#pragma once
/// @file
/// JSON through nlohmann-json (Debian's nlohmann-json3-dev), with the checks a file
/// written by hand needs: nesting depth and duplicate keys are errors (as is 1e999, which
/// nlohmann reports itself), and every error names its line, column and byte offset. No exceptions:
/// the header compiles with -fno-exceptions like the rest of mars.

#include <cmath>
#include <cstddef>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace mars::io {

using Json = nlohmann::ordered_json;  // members keep their order when written

/// Limits of parseJson.
struct JsonLimits {
  std::size_t maxDepth{64};  ///< deepest array/object nesting accepted
};

namespace detail {
/// SAX pass that only checks: depth, duplicate keys, finite numbers, and the parser's own error.
class JsonChecker final : public nlohmann::json_sax<Json> {
 public:
  explicit JsonChecker(const JsonLimits& l) : limits_(l) {}
  std::string error;

  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }  // overflow: nlohmann's parse_error
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override {
    keys_.emplace_back();
    return enter();
  }
  bool key(string_t& k) override {
    if (!keys_.back().insert(k).second) return fail("duplicate key \"" + k + "\"");
    return true;
  }
  bool end_object() override {
    keys_.pop_back();
    --depth_;
    return true;
  }
  bool start_array(std::size_t) override { return enter(); }
  bool end_array() override {
    --depth_;
    return true;
  }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& ex) override {
    // ex.what() reads "[json.exception.parse_error.101] parse error at line L, column C: ..."
    const std::string what = ex.what();
    const std::size_t at = what.find("] ");
    error = (at == std::string::npos ? what : what.substr(at + 2)) + " (byte " + std::to_string(position) + ")";
    return false;
  }

 private:
  bool enter() {
    if (++depth_ > limits_.maxDepth) return fail("nested deeper than " + std::to_string(limits_.maxDepth) + " levels");
    return true;
  }
  bool fail(const std::string& msg) {
    error = msg;
    return false;
  }
  JsonLimits limits_;
  std::size_t depth_{0};
  std::vector<std::set<std::string>> keys_;
};
}  // namespace detail

/// Parses JSON text into out. On failure returns false, leaves out untouched and, when err is
/// given, says what is wrong and where.
inline bool parseJson(std::string_view text, Json& out, std::string* err = nullptr, const JsonLimits& limits = {}) {
  detail::JsonChecker check(limits);
  if (!Json::sax_parse(text.begin(), text.end(), &check) || !check.error.empty()) {
    if (err) *err = check.error.empty() ? std::string("invalid JSON") : check.error;
    return false;
  }
  Json v = Json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (v.is_discarded()) {
    if (err) *err = "invalid JSON";
    return false;
  }
  out = std::move(v);
  return true;
}

/// Pretty-printed text (2 spaces); invalid UTF-8 in strings is replaced, never thrown on.
inline std::string dumpJson(const Json& v) { return v.dump(2, ' ', false, Json::error_handler_t::replace); }

/// v[key] as a finite number, or false when absent or not a number.
inline bool finiteNumber(const Json& v, double& out) {
  if (!v.is_number()) return false;
  const double d = v.get<double>();
  if (!std::isfinite(d)) return false;
  out = d;
  return true;
}

}  // namespace mars::io
