#include "atc/eval/operator/operator_profile.h"

#include <algorithm>
#include <filesystem>
#include <limits>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"

#include "utils/error_of.h"

namespace atc::eval {
namespace {

using ::testing::HasSubstr;

// The error message of `fn`, or "" when it does not throw atc::Error.
using ::atc::testing::ErrorOf;

TEST(OperatorProfile, DefaultsAreTheFeasibilityFit) {
  const OperatorProfile p;
  EXPECT_EQ(p.name, "nominal");
  EXPECT_EQ(p.speed_mm_per_s, 15.0);
  EXPECT_EQ(p.stroke_spacing_mm, 4.5);
  EXPECT_EQ(p.stock_mm, 1.2);
  EXPECT_EQ(p.drift_across_rms_mm, 0.5);
  EXPECT_EQ(p.drift_along_rms_mm, 0.1);
  EXPECT_EQ(p.tremor_across_rms_mm, 0.22);
  EXPECT_EQ(p.tremor_along_rms_mm, 0.05);
  EXPECT_EQ(p.tremor_low_hz, 8.0);
  EXPECT_EQ(p.tremor_high_hz, 12.0);
  EXPECT_EQ(p.drift_cutoff_hz, 1.0);
  EXPECT_EQ(p.push_mm, 0.5);
  EXPECT_EQ(p.return_speed_mm_per_s, 20.0);
  EXPECT_NO_THROW(p.Validate());
  EXPECT_EQ(MakeOperatorProfile("nominal"), p);
}

TEST(OperatorProfile, NamedProfilesAreValidAndNamed) {
  ASSERT_EQ(OperatorProfileNames().size(), 4u);
  for (const std::string& name : OperatorProfileNames()) {
    const OperatorProfile p = MakeOperatorProfile(name);
    EXPECT_EQ(p.name, name);
    EXPECT_NO_THROW(p.Validate()) << name;
  }
}

TEST(OperatorProfile, UsersDifferInSpeedTremorDriftAndPush) {
  const OperatorProfile users[3] = {MakeOperatorProfile("experienced"),
                                    MakeOperatorProfile("novice_a"),
                                    MakeOperatorProfile("novice_b")};
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 3; ++j) {
      EXPECT_NE(users[i].speed_mm_per_s, users[j].speed_mm_per_s) << i << " " << j;
      EXPECT_NE(users[i].push_mm, users[j].push_mm) << i << " " << j;
      EXPECT_NE(users[i].tremor_across_rms_mm, users[j].tremor_across_rms_mm) << i << " " << j;
      EXPECT_NE(users[i].drift_across_rms_mm, users[j].drift_across_rms_mm) << i << " " << j;
    }
  }
  // The experienced user is the steadiest and pushes least; the hasty novice the opposite.
  EXPECT_LT(users[0].tremor_across_rms_mm, users[1].tremor_across_rms_mm);
  EXPECT_LT(users[1].tremor_across_rms_mm, users[2].tremor_across_rms_mm);
  EXPECT_LT(users[0].drift_across_rms_mm, users[2].drift_across_rms_mm);
  EXPECT_LT(users[0].push_mm, users[2].push_mm);
  EXPECT_LT(users[0].stroke_spacing_mm, users[2].stroke_spacing_mm);
  // Across-shaft motion dominates for everyone (the fit's 4:1).
  for (const OperatorProfile& u : users) {
    EXPECT_GE(u.tremor_across_rms_mm, 3.0 * u.tremor_along_rms_mm) << u.name;
    EXPECT_GE(u.drift_across_rms_mm, 3.0 * u.drift_along_rms_mm) << u.name;
  }
}

// The users bracket the one parameter set of the feasibility fit.
TEST(OperatorProfile, UsersBracketTheNominalFit) {
  const OperatorProfile nominal;
  const OperatorProfile users[3] = {MakeOperatorProfile("experienced"),
                                    MakeOperatorProfile("novice_a"),
                                    MakeOperatorProfile("novice_b")};
  const std::pair<const char*, double OperatorProfile::*> fields[] = {
      {"speed", &OperatorProfile::speed_mm_per_s},
      {"stroke", &OperatorProfile::stroke_spacing_mm},
      {"tremor across", &OperatorProfile::tremor_across_rms_mm},
      {"tremor along", &OperatorProfile::tremor_along_rms_mm},
      {"drift across", &OperatorProfile::drift_across_rms_mm},
      {"drift along", &OperatorProfile::drift_along_rms_mm},
      {"push", &OperatorProfile::push_mm}};
  for (const auto& [name, member] : fields) {
    double lo = users[0].*member, hi = users[0].*member;
    for (const OperatorProfile& u : users) {
      lo = std::min(lo, u.*member);
      hi = std::max(hi, u.*member);
    }
    EXPECT_LE(lo, nominal.*member) << name;
    EXPECT_GE(hi, nominal.*member) << name;
  }
  // What the users share with the nominal set.
  for (const OperatorProfile& u : users) {
    EXPECT_EQ(u.stock_mm, nominal.stock_mm) << u.name;
    EXPECT_EQ(u.return_speed_mm_per_s, nominal.return_speed_mm_per_s) << u.name;
    EXPECT_EQ(u.shaft_normal_blend, nominal.shaft_normal_blend) << u.name;
  }
}

TEST(OperatorProfile, UnknownNameListsTheKnownOnes) {
  const std::string e = ErrorOf([] { MakeOperatorProfile("surgeon"); });
  EXPECT_THAT(e, HasSubstr("'surgeon'"));
  EXPECT_THAT(e, HasSubstr("novice_b"));
}

TEST(OperatorProfile, JsonRoundTripsEveryProfile) {
  for (const std::string& name : OperatorProfileNames()) {
    OperatorProfile p = MakeOperatorProfile(name);
    p.spiral_from_pole = name == "novice_a";
    p.shaft_normal_blend = 0.123456789012345;
    const std::string text = OperatorProfileToJson(p);
    EXPECT_EQ(ParseOperatorProfileJson(text, "mem"), p) << text;
  }
}

TEST(OperatorProfile, JsonOverridesTheBase) {
  const OperatorProfile p =
      ParseOperatorProfileJson(R"({"base": "novice_b", "push_mm": 1.0})", "mem");
  OperatorProfile expected = MakeOperatorProfile("novice_b");
  expected.push_mm = 1.0;
  EXPECT_EQ(p, expected);
  const OperatorProfile q = ParseOperatorProfileJson(
      R"({"name": "lab user 4", "speed_mm_per_s": 22, "spiral_from_pole": true})", "mem");
  EXPECT_EQ(q.name, "lab user 4");
  EXPECT_EQ(q.speed_mm_per_s, 22.0);
  EXPECT_TRUE(q.spiral_from_pole);
  EXPECT_EQ(q.tremor_across_rms_mm, OperatorProfile{}.tremor_across_rms_mm);
}

TEST(OperatorProfile, JsonErrorsNameSourceAndField) {
  auto parse = [](const char* text) {
    return ErrorOf([text] { ParseOperatorProfileJson(text, "user.json"); });
  };
  EXPECT_THAT(parse(R"({"push_mm": 0.5,)"), HasSubstr("user.json: invalid JSON"));
  // nlohmann reports a number beyond double range as out_of_range, not as
  // parse_error; it escaped as a foreign exception (tests/fuzz/regressions).
  EXPECT_THAT(parse(R"({"push_mm": 1e400})"), HasSubstr("user.json: invalid JSON"));
  // nlohmann's dump() recurses per level: printing this value in the error
  // overflowed the stack. Nesting is now bounded at parse time.
  const std::string deep =
      "{\"push_mm\": " + std::string(200000, '[') + std::string(200000, ']') + "}";
  EXPECT_THAT(parse(deep.c_str()), HasSubstr("user.json: invalid JSON: nesting deeper than 256"));
  EXPECT_THAT(parse(R"([1, 2])"),
              HasSubstr("user.json: expected a JSON object at the top level, found an array"));
  EXPECT_THAT(parse(R"({"tremor_rms_mm": 0.2})"),
              HasSubstr("user.json: unknown field 'tremor_rms_mm' (expected one of: base, name, "));
  EXPECT_THAT(parse(R"({"speed_mm_per_s": "fast"})"),
              HasSubstr("field 'speed_mm_per_s': expected a number in (0, 200], got 'fast'"));
  EXPECT_THAT(parse(R"({"spiral_from_pole": 1})"), HasSubstr("field 'spiral_from_pole'"));
  EXPECT_THAT(parse(R"({"name": 3})"), HasSubstr("field 'name'"));
  EXPECT_THAT(parse(R"({"name": ""})"), HasSubstr("field 'name'"));
  EXPECT_THAT(parse(R"({"base": "nobody"})"), HasSubstr("field 'base'"));
  EXPECT_THAT(parse(R"({"push_mm": -1})"),
              HasSubstr("user.json: field 'push_mm': expected a number in [0, 5], got -1"));
  EXPECT_THAT(parse(R"({"tremor_low_hz": 13})"), HasSubstr("field 'tremor_high_hz'"));
  EXPECT_THAT(parse(R"({"drift_cutoff_hz": 3})"), HasSubstr("field 'drift_cutoff_hz'"));
}

TEST(OperatorProfile, EveryNumericFieldIsRangeChecked) {
  // Every key the writer emits, except the two non-numeric ones, rejects an
  // absurd value with a message naming that key.
  const auto json = nlohmann::json::parse(OperatorProfileToJson(OperatorProfile{}));
  int checked = 0;
  for (const auto& [key, value] : json.items()) {
    if (key == "name" || key == "spiral_from_pole") continue;
    for (const char* bad : {"-1e9", "1e9"}) {
      const std::string text = "{\"" + key + "\": " + bad + "}";
      const std::string e = ErrorOf([&] { ParseOperatorProfileJson(text, "k.json"); });
      EXPECT_THAT(e, HasSubstr("k.json: field '" + key + "'")) << text;
    }
    ++checked;
  }
  EXPECT_EQ(checked, 14);
}

TEST(OperatorProfile, LoadsFromFileAndNamesMissingPath) {
  const auto dir = std::filesystem::temp_directory_path() / "atc_operator_profile_test";
  const auto path = dir / "novice.json";
  WriteFileAtomically(path, R"({"base": "novice_a", "tremor_across_rms_mm": 0.3})");
  const OperatorProfile p = LoadOperatorProfile(path);
  EXPECT_EQ(p.name, "novice_a");
  EXPECT_EQ(p.tremor_across_rms_mm, 0.3);
  WriteFileAtomically(path, R"({"base": "novice_a", "tremor_across_rms_mm": -0.3})");
  EXPECT_THAT(ErrorOf([&] { LoadOperatorProfile(path); }),
              HasSubstr(path.string() + ": field 'tremor_across_rms_mm'"));
  std::filesystem::remove_all(dir);
  EXPECT_THAT(ErrorOf([&] { LoadOperatorProfile(path); }), HasSubstr(path.string()));
}

TEST(OperatorProfile, ValidateNamesFieldValueAndRule) {
  OperatorProfile p;
  p.speed_mm_per_s = 0.0;
  EXPECT_THAT(ErrorOf([&] { p.Validate(); }),
              HasSubstr("'speed_mm_per_s': expected a number in (0, 200], got 0"));
  p = OperatorProfile{};
  p.shaft_normal_blend = 1.0;
  EXPECT_THAT(ErrorOf([&] { p.Validate(); }),
              HasSubstr("'shaft_normal_blend': expected a number in [0, 1), got 1"));
  p = OperatorProfile{};
  p.tremor_along_rms_mm = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(ErrorOf([&] { p.Validate(); }), HasSubstr("'tremor_along_rms_mm'"));
}

}  // namespace
}  // namespace atc::eval
