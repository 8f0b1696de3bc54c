#include "atc/common/json_fields.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

#include "atc/common/edit_distance.h"
#include "atc/common/error.h"

namespace atc {
namespace {

// Shortest text that reads back as the same double, in plain digits where a
// person would write them ("10", "0.25", "-100000") and in exponent form for
// very small or large magnitudes ("1e-05", "1.7976931348623157e+308").
std::string NumberText(double v) {
  char buf[64];
  const double a = std::fabs(v);
  const bool plain = a == 0.0 || (a >= 1e-4 && a < 1e15);
  const auto result = plain ? std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::fixed)
                            : std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, result.ptr);
}

std::string JoinKeys(const std::vector<std::string>& keys) {
  std::string out;
  for (const auto& k : keys) out += (out.empty() ? "" : ", ") + k;
  return out;
}

std::string IntegerExpected(std::int64_t lo, std::int64_t hi) {
  return hi == std::numeric_limits<std::int64_t>::max()
             ? "an integer >= " + std::to_string(lo)
             : "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
}

}  // namespace

bool FieldRange::Contains(double v) const {
  return std::isfinite(v) && (lo_closed ? v >= lo : v > lo) && (hi_closed ? v <= hi : v < hi);
}

std::string FieldRange::Text() const {
  const bool has_lo = std::isfinite(lo);
  const bool has_hi = std::isfinite(hi);
  if (has_lo && has_hi) return "in " + Interval();
  if (has_lo) return (lo_closed ? ">= " : "> ") + NumberText(lo);
  if (has_hi) return (hi_closed ? "<= " : "< ") + NumberText(hi);
  return "any finite number";
}

std::string FieldRange::Interval() const {
  return std::string(std::isfinite(lo) && lo_closed ? "[" : "(") +
         (std::isfinite(lo) ? NumberText(lo) : "-inf") + ", " +
         (std::isfinite(hi) ? NumberText(hi) : "inf") +
         (std::isfinite(hi) && hi_closed ? "]" : ")");
}

JsonFields::JsonFields(const nlohmann::json& object, std::string file)
    : JsonFields(object, std::move(file), "") {
  ATC_THROW_UNLESS(object.is_object(),
                   file_ << ": expected a JSON object at the top level, found " << Kind(object));
}

JsonFields::JsonFields(const nlohmann::json& object, std::string file, std::string path)
    : object_(&object), file_(std::move(file)), path_(std::move(path)) {}

std::string JsonFields::PathOf(std::string_view key) const {
  if (key.empty()) return path_;
  if (path_.empty()) return std::string(key);
  return path_ + "." + std::string(key);
}

std::string JsonFields::Where(std::string_view key) const {
  return file_ + ": field '" + PathOf(key) + "'";
}

bool JsonFields::Has(std::string_view key) const { return Find(key) != nullptr; }

bool JsonFields::HasValue(std::string_view key) const {
  const nlohmann::json* v = Find(key);
  return v != nullptr && !v->is_null();
}

const nlohmann::json* JsonFields::Find(std::string_view key) const {
  const auto it = object_->find(key);
  return it == object_->end() ? nullptr : &*it;
}

const nlohmann::json& JsonFields::Require(std::string_view key) const {
  const nlohmann::json* v = Find(key);
  ATC_THROW_UNLESS(v != nullptr, file_ << ": missing field '" << PathOf(key) << "'");
  return *v;
}

const nlohmann::json& JsonFields::Value(std::string_view key) const { return Require(key); }

void JsonFields::Fail(std::string_view key, const std::string& what) const {
  throw Error(Where(key) + ": " + what);
}

void JsonFields::Expected(std::string_view key, const std::string& expected,
                          const nlohmann::json& got) const {
  Fail(key, "expected " + expected + ", got " + Shown(got));
}

const char* JsonFields::Kind(const nlohmann::json& value) {
  switch (value.type()) {
    case nlohmann::json::value_t::null:
      return "null";
    case nlohmann::json::value_t::object:
      return "an object";
    case nlohmann::json::value_t::array:
      return "an array";
    case nlohmann::json::value_t::string:
      return "a string";
    case nlohmann::json::value_t::boolean:
      return "a boolean";
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned:
      return "an integer";
    case nlohmann::json::value_t::number_float:
      return "a number";
    default:
      return "a binary value";
  }
}

std::string JsonFields::Shown(const nlohmann::json& value) {
  constexpr std::size_t kMaxShown = 40;
  if (value.is_number_float()) return NumberText(value.get<double>());
  if (value.is_number() || value.is_boolean() || value.is_null()) return value.dump();
  if (value.is_string()) {
    const auto& s = value.get_ref<const std::string&>();
    bool printable = s.size() <= kMaxShown;
    for (const unsigned char c : s) printable = printable && c >= 0x20 && c < 0x7f;
    return printable ? "'" + s + "'"
                     : std::string("a string of ") + std::to_string(s.size()) + " bytes";
  }
  return Kind(value);
}

void JsonFields::RejectUnknown(std::initializer_list<std::string_view> known) const {
  std::vector<std::string> keys;
  for (const auto k : known) keys.emplace_back(k);
  RejectUnknown(keys);
}

void JsonFields::RejectUnknown(const std::vector<std::string>& known) const {
  for (const auto& item : object_->items()) {
    bool ok = false;
    for (const auto& k : known) ok = ok || item.key() == k;
    if (!ok) {
      const std::string shown = Shown(nlohmann::json(item.key()));
      const bool printable = shown.front() == '\'';
      // The closest known key within two edits (and fewer edits than half
      // the key, so that "pin" does not become "bit"), or one that is the key
      // with its unit left off ("sync_period" for "sync_period_ms").
      std::string hint;
      std::size_t best = 3;
      for (const auto& k : known) {
        if (!printable) break;
        const std::size_t d = k.rfind(item.key() + "_", 0) == 0 ? 0 : EditDistance(item.key(), k);
        if (d < best && 2 * d < item.key().size()) {
          best = d;
          hint = "; did you mean '" + k + "'?";
        }
      }
      throw Error(file_ + ": unknown field " +
                  (printable ? "'" + PathOf(item.key()) + "'" : shown) +
                  " (expected one of: " + JoinKeys(known) + hint + ")");
    }
  }
}

double JsonFields::NumberOf(const nlohmann::json& v, const std::string& key,
                            const FieldRange& range) const {
  const bool bounded = std::isfinite(range.lo) || std::isfinite(range.hi);
  const std::string expected = bounded ? "a number " + range.Text() : "a finite number";
  if (!v.is_number()) Expected(key, expected, v);
  const double x = v.get<double>();
  if (!range.Contains(x)) Expected(key, expected, v);
  return x;
}

double JsonFields::Number(std::string_view key, const FieldRange& range) const {
  return NumberOf(Require(key), std::string(key), range);
}

double JsonFields::Number(std::string_view key, double fallback, const FieldRange& range) const {
  const nlohmann::json* v = Find(key);
  return v == nullptr ? fallback : NumberOf(*v, std::string(key), range);
}

std::int64_t JsonFields::Integer(std::string_view key, std::int64_t lo, std::int64_t hi) const {
  const nlohmann::json& v = Require(key);
  const std::string expected = IntegerExpected(lo, hi);
  // get<int64_t>() of an out-of-range unsigned or of a float is not checked by
  // the library: test the kind and the range on the stored representation.
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (hi < 0 || u > static_cast<std::uint64_t>(hi)) Expected(key, expected, v);
    if (static_cast<std::int64_t>(u) < lo) Expected(key, expected, v);
    return static_cast<std::int64_t>(u);
  }
  if (!v.is_number_integer()) Expected(key, expected, v);
  const auto i = v.get<std::int64_t>();
  if (i < lo || i > hi) Expected(key, expected, v);
  return i;
}

std::int64_t JsonFields::Integer(std::string_view key, std::int64_t fallback, std::int64_t lo,
                                 std::int64_t hi) const {
  return Has(key) ? Integer(key, lo, hi) : fallback;
}

std::int64_t JsonFields::WholeOf(const nlohmann::json& v, const std::string& key, std::int64_t lo,
                                 std::int64_t hi) const {
  const std::string expected = IntegerExpected(lo, hi);
  if (!v.is_number()) Expected(key, expected, v);
  if (v.is_number_integer()) {
    // Checked on the stored representation, as Integer() does.
    if (v.is_number_unsigned()) {
      const auto u = v.get<std::uint64_t>();
      if (hi < 0 || u > static_cast<std::uint64_t>(hi) || static_cast<std::int64_t>(u) < lo) {
        Expected(key, expected, v);
      }
      return static_cast<std::int64_t>(u);
    }
    const auto i = v.get<std::int64_t>();
    if (i < lo || i > hi) Expected(key, expected, v);
    return i;
  }
  const double x = v.get<double>();
  // [-2^63, 2^63) holds exactly the doubles that convert to int64; the range
  // is then checked on the integer (hi as a double could round up).
  constexpr double kTwo63 = 9223372036854775808.0;
  if (!std::isfinite(x) || x != std::floor(x) || x < -kTwo63 || x >= kTwo63) {
    Expected(key, expected, v);
  }
  const auto i = static_cast<std::int64_t>(x);
  if (i < lo || i > hi) Expected(key, expected, v);
  return i;
}

std::int64_t JsonFields::WholeNumber(std::string_view key, std::int64_t lo, std::int64_t hi) const {
  return WholeOf(Require(key), std::string(key), lo, hi);
}

std::int64_t JsonFields::WholeNumber(std::string_view key, std::int64_t fallback, std::int64_t lo,
                                     std::int64_t hi) const {
  return Has(key) ? WholeNumber(key, lo, hi) : fallback;
}

std::vector<std::int64_t> JsonFields::WholeNumbers(std::string_view key, std::size_t n,
                                                   std::int64_t lo, std::int64_t hi) const {
  const nlohmann::json& v = Require(key);
  if (!v.is_array() || v.size() != n) {
    Fail(key, "expected an array of " + std::to_string(n) + " integers, got " +
                  (v.is_array() ? "an array of " + std::to_string(v.size()) : Shown(v)));
  }
  std::vector<std::int64_t> out;
  for (std::size_t i = 0; i < n; ++i) {
    out.push_back(WholeOf(v[i], std::string(key) + "[" + std::to_string(i) + "]", lo, hi));
  }
  return out;
}

std::uint64_t JsonFields::Unsigned(std::string_view key) const {
  const nlohmann::json& v = Require(key);
  if (v.is_number_unsigned()) return v.get<std::uint64_t>();
  if (v.is_number_integer() && v.get<std::int64_t>() >= 0) {
    return static_cast<std::uint64_t>(v.get<std::int64_t>());
  }
  Expected(key, "a non-negative integer", v);
}

bool JsonFields::Bool(std::string_view key) const {
  const nlohmann::json& v = Require(key);
  if (!v.is_boolean()) Expected(key, "true or false", v);
  return v.get<bool>();
}

bool JsonFields::Bool(std::string_view key, bool fallback) const {
  return Has(key) ? Bool(key) : fallback;
}

std::string JsonFields::String(std::string_view key) const {
  const nlohmann::json& v = Require(key);
  if (!v.is_string()) Expected(key, "a string", v);
  return v.get<std::string>();
}

std::string JsonFields::String(std::string_view key, const std::string& fallback) const {
  return Has(key) ? String(key) : fallback;
}

std::vector<std::string> JsonFields::Strings(std::string_view key) const {
  const nlohmann::json& v = Require(key);
  if (!v.is_array()) Expected(key, "an array of strings", v);
  std::vector<std::string> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!v[i].is_string()) {
      Expected(std::string(key) + "[" + std::to_string(i) + "]", "a string", v[i]);
    }
    out.push_back(v[i].get<std::string>());
  }
  return out;
}

std::string JsonFields::Choice(std::string_view key,
                               std::initializer_list<std::string_view> choices) const {
  const nlohmann::json& v = Require(key);
  std::vector<std::string> names(choices.begin(), choices.end());
  const std::string expected = "one of: " + JoinKeys(names);
  if (!v.is_string()) Expected(key, expected, v);
  const auto& s = v.get_ref<const std::string&>();
  for (const auto c : choices) {
    if (s == c) return s;
  }
  Expected(key, expected, v);
}

std::vector<double> JsonFields::Numbers(std::string_view key, std::size_t n,
                                        const FieldRange& range) const {
  const nlohmann::json& v = Require(key);
  const std::string expected =
      n == 0 ? "a non-empty array of numbers" : "an array of " + std::to_string(n) + " numbers";
  if (!v.is_array() || (n == 0 ? v.empty() : v.size() != n)) {
    Fail(key, "expected " + expected + ", got " +
                  (v.is_array() ? "an array of " + std::to_string(v.size()) : Shown(v)));
  }
  std::vector<double> out;
  out.reserve(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    out.push_back(NumberOf(v[i], std::string(key) + "[" + std::to_string(i) + "]", range));
  }
  return out;
}

std::vector<double> JsonFields::Matrix(std::string_view key, std::size_t rows, std::size_t cols,
                                       const FieldRange& range) const {
  const nlohmann::json& v = Require(key);
  if (!v.is_array() || v.size() != rows) {
    Fail(key, "expected an array of " + std::to_string(rows) + " rows of " + std::to_string(cols) +
                  " numbers, got " +
                  (v.is_array() ? "an array of " + std::to_string(v.size()) : Shown(v)));
  }
  std::vector<double> out;
  for (std::size_t r = 0; r < rows; ++r) {
    const std::string row_key = std::string(key) + "[" + std::to_string(r) + "]";
    const nlohmann::json& row = v[r];
    if (!row.is_array() || row.size() != cols) {
      Fail(row_key,
           "expected an array of " + std::to_string(cols) + " numbers, got " +
               (row.is_array() ? "an array of " + std::to_string(row.size()) : Shown(row)));
    }
    for (std::size_t c = 0; c < cols; ++c) {
      out.push_back(NumberOf(row[c], row_key + "[" + std::to_string(c) + "]", range));
    }
  }
  return out;
}

JsonFields JsonFields::Object(std::string_view key) const {
  const nlohmann::json& v = Require(key);
  if (!v.is_object()) Expected(key, "an object", v);
  return JsonFields(v, file_, PathOf(key));
}

std::optional<JsonFields> JsonFields::OptionalObject(std::string_view key) const {
  if (!Has(key)) return std::nullopt;
  return Object(key);
}

JsonFields JsonFields::ObjectOrEmpty(std::string_view key) const {
  static const nlohmann::json kEmpty = nlohmann::json::object();
  if (!Has(key)) return JsonFields(kEmpty, file_, PathOf(key));
  return Object(key);
}

std::vector<JsonFields> JsonFields::Objects(std::string_view key) const {
  const nlohmann::json& v = Require(key);
  if (!v.is_array()) Expected(key, "an array of objects", v);
  std::vector<JsonFields> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string item = std::string(key) + "[" + std::to_string(i) + "]";
    if (!v[i].is_object()) Expected(item, "an object", v[i]);
    out.push_back(JsonFields(v[i], file_, PathOf(item)));
  }
  return out;
}

}  // namespace atc
