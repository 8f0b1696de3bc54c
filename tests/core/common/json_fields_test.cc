// JsonFields: the one reader of JSON fields. Each getter is checked on the
// value it accepts, the values it refuses and the exact wording of the error.
#include "atc/common/json_fields.h"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"

#include "utils/error_of.h"

namespace atc {
namespace {

using nlohmann::json;

using ::atc::testing::ErrorOf;

const json kDoc = json::parse(R"({
  "radius_mm": 2.5, "count": 3, "big": 18446744073709551615, "neg": -4, "flag": true,
  "mode": "EM", "name": "burr", "v": [1, 2, 3], "m": [[1, 0], [0, 1]], "ragged": [[1, 0], [0]],
  "axes": [{"gear": 2.0}, {"gear": -1}], "stage": {"period_s": 0.001, "inner": {"x": "a"}},
  "long": "0123456789012345678901234567890123456789012345678901234567890123456789"
})");

TEST(JsonFields, TheTopLevelMustBeAnObject) {
  EXPECT_EQ(ErrorOf([] { JsonFields(json::array(), "f.json"); }),
            "f.json: expected a JSON object at the top level, found an array");
  EXPECT_EQ(ErrorOf([] { JsonFields(json(3), "f.json"); }),
            "f.json: expected a JSON object at the top level, found an integer");
}

TEST(JsonFields, NumbersAndTheirRanges) {
  const JsonFields f(kDoc, "f.json");
  EXPECT_EQ(f.Number("radius_mm", FieldRange::AboveUpTo(0, 10)), 2.5);
  EXPECT_EQ(f.Number("count", FieldRange::Any()), 3.0);
  EXPECT_EQ(f.Number("absent", 7.0, FieldRange::Closed(0, 1)), 7.0);  // the fallback is not checked
  EXPECT_EQ(ErrorOf([&] { f.Number("radius_mm", FieldRange::AboveUpTo(0, 2)); }),
            "f.json: field 'radius_mm': expected a number in (0, 2], got 2.5");
  EXPECT_EQ(ErrorOf([&] { f.Number("neg", FieldRange::AtLeast(0)); }),
            "f.json: field 'neg': expected a number >= 0, got -4");
  EXPECT_EQ(ErrorOf([&] { f.Number("neg", FieldRange::Above(0)); }),
            "f.json: field 'neg': expected a number > 0, got -4");
  EXPECT_EQ(ErrorOf([&] { f.Number("mode", FieldRange::Any()); }),
            "f.json: field 'mode': expected a finite number, got 'EM'");
  EXPECT_EQ(ErrorOf([&] { f.Number("missing", FieldRange::Any()); }),
            "f.json: missing field 'missing'");
  // Bounds print as short as they read back, never as 300 digits.
  EXPECT_EQ(FieldRange::Closed(0, std::numeric_limits<double>::max()).Text(),
            "in [0, 1.7976931348623157e+308]");
  EXPECT_EQ(FieldRange::Closed(1e-5, 0.1).Text(), "in [1e-05, 0.1]");
  EXPECT_EQ(FieldRange({0, 1, false, false}).Interval(), "(0, 1)");
  EXPECT_EQ(FieldRange::AtLeast(2).Interval(), "[2, inf)");
  EXPECT_FALSE(FieldRange::Any().Contains(std::numeric_limits<double>::quiet_NaN()));
  EXPECT_FALSE(FieldRange::Any().Contains(std::numeric_limits<double>::infinity()));
  EXPECT_TRUE(FieldRange::Closed(0, 1).Contains(1.0));
  EXPECT_FALSE(FieldRange::AboveUpTo(0, 1).Contains(0.0));
}

TEST(JsonFields, IntegersAreCheckedOnTheirStoredKind) {
  const JsonFields f(kDoc, "f.json");
  EXPECT_EQ(f.Integer("count", 1, 5), 3);
  EXPECT_EQ(f.Integer("neg", -10, 0), -4);
  EXPECT_EQ(f.Integer("absent", 9, 1, 5), 9);
  EXPECT_EQ(ErrorOf([&] { f.Integer("radius_mm", 0, 10); }),
            "f.json: field 'radius_mm': expected an integer in [0, 10], got 2.5");
  EXPECT_EQ(ErrorOf([&] { f.Integer("big", 0, 1000); }),
            "f.json: field 'big': expected an integer in [0, 1000], got 18446744073709551615");
  EXPECT_EQ(ErrorOf([&] { f.Integer("neg", 0, 10); }),
            "f.json: field 'neg': expected an integer in [0, 10], got -4");
}

TEST(JsonFields, UnsignedAcceptsTheWholeRangeOfSeeds) {
  const JsonFields f(kDoc, "f.json");
  EXPECT_EQ(f.Unsigned("big"), std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(f.Unsigned("count"), 3u);
  EXPECT_EQ(ErrorOf([&] { f.Unsigned("neg"); }),
            "f.json: field 'neg': expected a non-negative integer, got -4");
  EXPECT_EQ(ErrorOf([&] { f.Unsigned("radius_mm"); }),
            "f.json: field 'radius_mm': expected a non-negative integer, got 2.5");
  EXPECT_EQ(ErrorOf([&] { f.Unsigned("missing"); }), "f.json: missing field 'missing'");
  // Without an upper bound the range reads as one.
  EXPECT_EQ(ErrorOf([&] { f.Integer("neg", 0, std::numeric_limits<std::int64_t>::max()); }),
            "f.json: field 'neg': expected an integer >= 0, got -4");
}

TEST(JsonFields, WholeNumbersMayBeStoredAsFloats) {
  const json doc = json::parse(R"({"a": 3, "b": 3.0, "c": 2.5, "d": 1e300, "e": "3",
                                   "ids": [1, 2.0, 3], "bad": [1, 2, 200]})");
  const JsonFields f(doc, "f.json");
  EXPECT_EQ(f.WholeNumber("a", 1, 5), 3);
  EXPECT_EQ(f.WholeNumber("b", 1, 5), 3);
  EXPECT_EQ(f.WholeNumber("absent", 4, 1, 5), 4);
  EXPECT_EQ(ErrorOf([&] { f.WholeNumber("c", 1, 5); }),
            "f.json: field 'c': expected an integer in [1, 5], got 2.5");
  EXPECT_EQ(ErrorOf([&] { f.WholeNumber("d", 1, 5); }),
            "f.json: field 'd': expected an integer in [1, 5], got 1e+300");
  EXPECT_EQ(ErrorOf([&] { f.WholeNumber("e", 1, 5); }),
            "f.json: field 'e': expected an integer in [1, 5], got '3'");
  EXPECT_EQ(ErrorOf([&] { f.WholeNumber("a", 4, 5); }),
            "f.json: field 'a': expected an integer in [4, 5], got 3");
  // 2^63 as a float is one past INT64_MAX: refused, not wrapped.
  const json huge = json::parse(R"({"x": 9223372036854775808.0, "y": 4611686018427387904.0})");
  const JsonFields h(huge, "h.json");
  const std::int64_t max = std::numeric_limits<std::int64_t>::max();
  EXPECT_EQ(ErrorOf([&] { h.WholeNumber("x", 0, max); }),
            "h.json: field 'x': expected an integer >= 0, got 9223372036854775808");
  EXPECT_EQ(h.WholeNumber("y", 0, max), std::int64_t{1} << 62);
  EXPECT_EQ(f.WholeNumbers("ids", 3, 1, 127), (std::vector<std::int64_t>{1, 2, 3}));
  EXPECT_EQ(ErrorOf([&] { f.WholeNumbers("bad", 3, 1, 127); }),
            "f.json: field 'bad[2]': expected an integer in [1, 127], got 200");
  EXPECT_EQ(ErrorOf([&] { f.WholeNumbers("ids", 2, 1, 127); }),
            "f.json: field 'ids': expected an array of 2 integers, got an array of 3");
}

TEST(JsonFields, UnknownFieldsSuggestTheClosestKnownOne) {
  const json doc = json::parse(R"({"moters": 1})");
  const JsonFields f(doc, "f.json");
  EXPECT_EQ(ErrorOf([&] {
              f.RejectUnknown({"mode", "motors", "meters_x"});
            }),
            "f.json: unknown field 'moters' (expected one of: mode, motors, meters_x; did you "
            "mean 'motors'?)");
  // More than two edits away: no guess.
  EXPECT_EQ(ErrorOf([&] {
              f.RejectUnknown({"tracker", "hand"});
            }),
            "f.json: unknown field 'moters' (expected one of: tracker, hand)");
}

TEST(JsonFields, AnAbsentObjectIsEmptyAtItsPath) {
  const JsonFields f(kDoc, "f.json");
  const JsonFields absent = f.ObjectOrEmpty("camera");
  EXPECT_EQ(absent.Number("rate_hz", 60.0, FieldRange::Any()), 60.0);
  EXPECT_EQ(absent.Where("rate_hz"), "f.json: field 'camera.rate_hz'");
  EXPECT_EQ(f.ObjectOrEmpty("stage").Number("period_s", FieldRange::Any()), 0.001);
  EXPECT_EQ(ErrorOf([&] { f.ObjectOrEmpty("name"); }),
            "f.json: field 'name': expected an object, got 'burr'");
}

TEST(JsonFields, ArraysOfStrings) {
  const json doc = json::parse(R"({"g": ["cuboid", "half_sphere"], "e": [], "bad": ["a", 3]})");
  const JsonFields f(doc, "f.json");
  EXPECT_EQ(f.Strings("g"), (std::vector<std::string>{"cuboid", "half_sphere"}));
  EXPECT_TRUE(f.Strings("e").empty());
  EXPECT_EQ(ErrorOf([&] { f.Strings("bad"); }), "f.json: field 'bad[1]': expected a string, got 3");
  EXPECT_EQ(ErrorOf([&] { JsonFields(kDoc, "k.json").Strings("name"); }),
            "k.json: field 'name': expected an array of strings, got 'burr'");
}

TEST(JsonFields, NullCountsAsNotGivenForHasValue) {
  const json doc = json::parse(R"({"a": null, "b": 0})");
  const JsonFields f(doc, "f.json");
  EXPECT_TRUE(f.Has("a"));
  EXPECT_FALSE(f.HasValue("a"));
  EXPECT_TRUE(f.HasValue("b"));
  EXPECT_FALSE(f.HasValue("c"));
}

TEST(JsonFields, StringsChoicesAndBooleans) {
  const JsonFields f(kDoc, "f.json");
  EXPECT_EQ(f.String("name"), "burr");
  EXPECT_EQ(f.String("absent", "x"), "x");
  EXPECT_TRUE(f.Bool("flag"));
  EXPECT_FALSE(f.Bool("absent", false));
  EXPECT_EQ(f.Choice("mode", {"PCM", "EM", "SM"}), "EM");
  EXPECT_EQ(ErrorOf([&] {
              f.Choice("name", {"PCM", "EM", "SM"});
            }),
            "f.json: field 'name': expected one of: PCM, EM, SM, got 'burr'");
  EXPECT_EQ(ErrorOf([&] { f.String("count"); }), "f.json: field 'count': expected a string, got 3");
  EXPECT_EQ(ErrorOf([&] { f.Bool("count"); }),
            "f.json: field 'count': expected true or false, got 3");
  // A long or unprintable value is described, not printed.
  EXPECT_EQ(ErrorOf([&] { f.Number("long", FieldRange::Any()); }),
            "f.json: field 'long': expected a finite number, got a string of 70 bytes");
  EXPECT_EQ(ErrorOf([&] { f.String("stage"); }),
            "f.json: field 'stage': expected a string, got an object");
}

TEST(JsonFields, ArraysAndMatricesNameTheElement) {
  const JsonFields f(kDoc, "f.json");
  EXPECT_EQ(f.Numbers("v", 3, FieldRange::Any()), (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(f.Numbers("v", 0, FieldRange::Any()).size(), 3u);
  EXPECT_EQ(ErrorOf([&] { f.Numbers("v", 2, FieldRange::Any()); }),
            "f.json: field 'v': expected an array of 2 numbers, got an array of 3");
  EXPECT_EQ(ErrorOf([&] { f.Numbers("v", 3, FieldRange::Closed(0, 2)); }),
            "f.json: field 'v[2]': expected a number in [0, 2], got 3");
  EXPECT_EQ(f.Matrix("m", 2, 2, FieldRange::Any()), (std::vector<double>{1, 0, 0, 1}));
  EXPECT_EQ(ErrorOf([&] { f.Matrix("ragged", 2, 2, FieldRange::Any()); }),
            "f.json: field 'ragged[1]': expected an array of 2 numbers, got an array of 1");
  EXPECT_EQ(ErrorOf([&] { f.Matrix("v", 2, 2, FieldRange::Any()); }),
            "f.json: field 'v': expected an array of 2 rows of 2 numbers, got an array of 3");
}

TEST(JsonFields, NestedObjectsCarryTheirPath) {
  const JsonFields f(kDoc, "f.json");
  const JsonFields stage = f.Object("stage");
  EXPECT_EQ(stage.Number("period_s", FieldRange::Above(0)), 0.001);
  EXPECT_EQ(ErrorOf([&] { stage.Object("inner").Number("x", FieldRange::Any()); }),
            "f.json: field 'stage.inner.x': expected a finite number, got 'a'");
  EXPECT_EQ(ErrorOf([&] { stage.Number("y", FieldRange::Any()); }),
            "f.json: missing field 'stage.y'");
  const auto axes = f.Objects("axes");
  ASSERT_EQ(axes.size(), 2u);
  EXPECT_EQ(ErrorOf([&] { axes[1].Number("gear", FieldRange::Above(0)); }),
            "f.json: field 'axes[1].gear': expected a number > 0, got -1");
  EXPECT_EQ(ErrorOf([&] { f.Objects("v"); }), "f.json: field 'v[0]': expected an object, got 1");
  EXPECT_FALSE(f.OptionalObject("absent").has_value());
  EXPECT_EQ(ErrorOf([&] { f.Object("name"); }),
            "f.json: field 'name': expected an object, got 'burr'");
}

TEST(JsonFields, UnknownFieldsAreNamedWithTheKnownOnes) {
  const JsonFields f(kDoc, "f.json");
  EXPECT_EQ(ErrorOf([&] { f.Object("stage").RejectUnknown({"period_s"}); }),
            "f.json: unknown field 'stage.inner' (expected one of: period_s)");
  EXPECT_EQ(ErrorOf([&] { f.Object("stage").RejectUnknown({"period_s", "inner"}); }), "no error");
  const json odd = json::parse(R"({"a\u0001b": 1})");
  EXPECT_EQ(ErrorOf([&] { JsonFields(odd, "g.json").RejectUnknown({"a"}); }),
            "g.json: unknown field a string of 3 bytes (expected one of: a)");
}

TEST(JsonFields, ParseErrorsNameTheFile) {
  EXPECT_THAT(ErrorOf([] { ParseExternalJson<json>("{\"a\": 1,", "p.json"); }),
              ::testing::StartsWith("p.json: invalid JSON: "));
}

}  // namespace
}  // namespace atc
