#pragma once
/// @file
/// The one typed reader of the fields of ATC's JSON files (configs, plans,
/// profiles, calibration and results files). Every reader goes through it, so
/// that a wrong field gets the same wording whichever file it is in:
///
///   "<file>: missing field '<path>'"
///   "<file>: unknown field '<path>' (expected one of: a, b, c)"
///   "<file>: field '<path>': expected <what>, got <found>"
///
/// where <path> is the field's place in the document (`axes[1].gear_ratio`)
/// and <what> names the type and, for numbers, the accepted interval. Parsing
/// itself is ParseExternalJson (external_json.h): only atc::Error leaves it.

#include <cstdint>
#include <initializer_list>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace atc {

/// The interval a number field accepts; its text is what the error prints
/// ("in [0, 1]", "> 0", "any finite number"). Infinite bounds are not printed.
struct FieldRange {
  double lo{-std::numeric_limits<double>::infinity()};
  double hi{std::numeric_limits<double>::infinity()};
  bool lo_closed{true};
  bool hi_closed{true};

  static FieldRange Any() { return {}; }
  static FieldRange Closed(double lo, double hi) { return {lo, hi, true, true}; }
  /// (lo, hi]: e.g. a radius or a period.
  static FieldRange AboveUpTo(double lo, double hi) { return {lo, hi, false, true}; }
  static FieldRange AtLeast(double lo) { return {lo, std::numeric_limits<double>::infinity()}; }
  static FieldRange Above(double lo) {
    return {lo, std::numeric_limits<double>::infinity(), false, true};
  }

  /// True for a finite value inside the interval (NaN and infinities never are).
  bool Contains(double v) const;
  /// "in [0, 1]", "in (0, 10]", ">= 0", "> 0", "<= 5" or "any finite number".
  std::string Text() const;
  /// "[0, 1]", "(0, 10]", "[0, inf)": the interval alone.
  std::string Interval() const;
};

/// A checked view of one JSON object at `path` of `file`. Cheap to copy (it
/// refers to the document, which must outlive it).
class JsonFields {
 public:
  /// The top-level object of a document.
  /// @throws atc::Error "<file>: expected a JSON object at the top level, found <kind>".
  JsonFields(const nlohmann::json& object, std::string file);

  const std::string& file() const { return file_; }
  /// "<file>: field '<path.key>'" (or "<file>: field '<path>'" for an empty key).
  std::string Where(std::string_view key) const;
  /// The place of `key` in the document: "axes[1].gear_ratio".
  std::string PathOf(std::string_view key) const;
  bool Has(std::string_view key) const;
  /// Present and not null: for optional fields where null means "not given".
  bool HasValue(std::string_view key) const;

  /// @throws atc::Error for the first key of the object not in `known`; a key
  /// within two edits of a known one (fewer than half its length), or a known
  /// key's start before a '_', adds "; did you mean '<known>'?".
  void RejectUnknown(std::initializer_list<std::string_view> known) const;
  void RejectUnknown(const std::vector<std::string>& known) const;

  /// A required field (missing: error) and an optional one (absent: the fallback).
  double Number(std::string_view key, const FieldRange& range) const;
  double Number(std::string_view key, double fallback, const FieldRange& range) const;
  /// hi = INT64_MAX reads "an integer >= lo" in the error.
  std::int64_t Integer(std::string_view key, std::int64_t lo, std::int64_t hi) const;
  std::int64_t Integer(std::string_view key, std::int64_t fallback, std::int64_t lo,
                       std::int64_t hi) const;
  /// A number with a whole value in [lo, hi], stored as an integer or not
  /// (2 and 2.0 alike): for files that have always accepted both.
  std::int64_t WholeNumber(std::string_view key, std::int64_t lo, std::int64_t hi) const;
  std::int64_t WholeNumber(std::string_view key, std::int64_t fallback, std::int64_t lo,
                           std::int64_t hi) const;
  /// An array of exactly `n` such numbers.
  std::vector<std::int64_t> WholeNumbers(std::string_view key, std::size_t n, std::int64_t lo,
                                         std::int64_t hi) const;
  /// A non-negative integer up to 2^64 - 1 (seeds): "expected a non-negative integer".
  std::uint64_t Unsigned(std::string_view key) const;
  bool Bool(std::string_view key) const;
  bool Bool(std::string_view key, bool fallback) const;
  std::string String(std::string_view key) const;
  std::string String(std::string_view key, const std::string& fallback) const;
  /// An array of strings (any length): "field 'names[2]': expected a string, got 3".
  std::vector<std::string> Strings(std::string_view key) const;
  /// A string out of `choices`: "expected one of: PCM, EM, SM, got 'XX'".
  std::string Choice(std::string_view key, std::initializer_list<std::string_view> choices) const;
  /// An array of exactly `n` numbers, each in `range` (n = 0: any length >= 1).
  std::vector<double> Numbers(std::string_view key, std::size_t n, const FieldRange& range) const;
  /// An array of exactly `rows` arrays of `cols` numbers (row-major).
  std::vector<double> Matrix(std::string_view key, std::size_t rows, std::size_t cols,
                             const FieldRange& range) const;

  /// A nested object, and an array of objects.
  JsonFields Object(std::string_view key) const;
  std::optional<JsonFields> OptionalObject(std::string_view key) const;
  /// The nested object, or an empty one at the same path when absent: its
  /// fields' fallbacks apply, and a later check still names "key.field".
  JsonFields ObjectOrEmpty(std::string_view key) const;
  std::vector<JsonFields> Objects(std::string_view key) const;
  /// The raw value of a required field, for shapes the typed getters do not cover.
  const nlohmann::json& Value(std::string_view key) const;
  const nlohmann::json& json() const { return *object_; }

  /// @throws atc::Error "<file>: field '<path.key>': <what>".
  [[noreturn]] void Fail(std::string_view key, const std::string& what) const;
  /// "expected <expected>, got <the value's kind or text>".
  [[noreturn]] void Expected(std::string_view key, const std::string& expected,
                             const nlohmann::json& got) const;

  /// "a string", "an array", "an integer", ... for messages.
  static const char* Kind(const nlohmann::json& value);
  /// A value for a message: numbers and short strings as they are, longer
  /// values by their kind (a message never prints a whole document).
  static std::string Shown(const nlohmann::json& value);

 private:
  JsonFields(const nlohmann::json& object, std::string file, std::string path);
  const nlohmann::json* Find(std::string_view key) const;
  const nlohmann::json& Require(std::string_view key) const;
  double NumberOf(const nlohmann::json& v, const std::string& path, const FieldRange& range) const;
  std::int64_t WholeOf(const nlohmann::json& v, const std::string& key, std::int64_t lo,
                       std::int64_t hi) const;

  const nlohmann::json* object_;
  std::string file_;
  std::string path_;
};

}  // namespace atc
