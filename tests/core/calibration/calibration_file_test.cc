#include "atc/calibration/calibration_file.h"

#include <filesystem>
#include <string>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"

#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc::calibration {
namespace {

using ::atc::testing::CompareMatrices;
using ::testing::HasSubstr;
using ::testing::StartsWith;

CalibrationData Sample() {
  CalibrationData d;
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, -0.8, 0.5).normalized()).toRotationMatrix();
  d.X_CD = geometry::RigidTransform(R, Eigen::Vector3d(-412.25, 87.5, 1730.125));
  d.registration_rms_mm = 0.137;
  d.p_DH_D = Eigen::Vector3d(3.25, -4.5, 151.75);
  d.pivot_rms_mm = 0.21;
  d.burr_radius_mm = 2.5;
  d.homing_offsets_mm = Eigen::Vector3d(-3.0, 7.25, 12.0);
  d.created = "2024-05-01T12:00:00Z";
  return d;
}

std::filesystem::path TempDir() {
  const auto dir = std::filesystem::temp_directory_path() / "atc_calibration_file_test";
  std::filesystem::create_directories(dir);
  return dir;
}

std::string ErrorOf(const std::string& text) {
  return ::atc::testing::ErrorOf([&] { CalibrationFromJson(text, "cal.json"); });
}

// The sample document with one member replaced (or removed when `value` is
// empty); `path` may name a member of X_CA as "X_CA.rotation".
std::string Mutated(const std::string& path, const std::string& value) {
  nlohmann::ordered_json root = nlohmann::ordered_json::parse(CalibrationToJson(Sample()));
  nlohmann::ordered_json* parent = &root;
  std::string key = path;
  if (path.rfind("X_CA.", 0) == 0) {
    parent = &root["X_CA"];
    key = path.substr(5);
  }
  if (value.empty()) {
    parent->erase(key);
  } else {
    (*parent)[key] = nlohmann::ordered_json::parse(value);
  }
  return root.dump(2);
}

TEST(CalibrationFile, RoundTripThroughAnAtomicWrite) {
  const auto path = TempDir() / "round_trip" / "cal.json";
  std::filesystem::remove_all(path.parent_path());
  const CalibrationData d = Sample();
  WriteCalibrationFile(path, d);
  const CalibrationData back = ReadCalibrationFile(path);
  EXPECT_TRUE(CompareMatrices(back.X_CD.rotation(), d.X_CD.rotation(), 1e-15));
  EXPECT_TRUE(CompareMatrices(back.X_CD.translation(), d.X_CD.translation(), 0.0));
  EXPECT_EQ(back.registration_rms_mm, d.registration_rms_mm);
  EXPECT_TRUE(CompareMatrices(back.p_DH_D, d.p_DH_D, 0.0));
  EXPECT_EQ(back.pivot_rms_mm, d.pivot_rms_mm);
  EXPECT_EQ(back.burr_radius_mm, d.burr_radius_mm);
  EXPECT_TRUE(CompareMatrices(back.homing_offsets_mm, d.homing_offsets_mm, 0.0));
  EXPECT_EQ(back.created, d.created);
  // Fixed header fields, pretty text, nothing else left in the directory.
  const std::string text = ReadFileToString(path);
  EXPECT_THAT(text, StartsWith("{\n  \"format\": \"atc-calibration\",\n  \"version\": 1,\n"));
  EXPECT_EQ(text.back(), '\n');
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(path.parent_path()),
                          std::filesystem::directory_iterator()),
            1);
  // Writing again gives the same bytes.
  WriteCalibrationFile(path, back);
  EXPECT_EQ(ReadFileToString(path), text);
  std::filesystem::remove_all(path.parent_path());
}

TEST(CalibrationFile, RoundedRotationIsAcceptedAndMadeExact) {
  // A hand-edited rotation with 8 digits: within 1e-6 of orthonormal.
  const std::string text = Mutated(
      "X_CA.rotation", "[[0.70710678, -0.70710678, 0], [0.70710678, 0.70710678, 0], [0, 0, 1]]");
  const CalibrationData d = CalibrationFromJson(text, "cal.json");
  EXPECT_TRUE(d.X_CD.IsRigid(1e-14));
  EXPECT_NEAR(d.X_CD.rotation()(0, 1), -std::sqrt(0.5), 1e-8);
}

TEST(CalibrationFile, EveryMissingFieldIsNamed) {
  for (const char* field :
       {"format", "version", "created", "X_CA", "registration_rms_mm", "r_A_mm", "pivot_rms_mm",
        "burr_radius_mm", "homing_offsets_mm", "X_CA.rotation", "X_CA.translation_mm"}) {
    EXPECT_EQ(ErrorOf(Mutated(field, "")), std::string("cal.json: missing field '") + field + "'");
  }
}

TEST(CalibrationFile, OutOfRangeValuesNameFieldValueAndRange) {
  struct Case {
    const char* field;
    const char* value;
    const char* message;
  };
  const Case cases[] = {
      {"burr_radius_mm", "-1",
       "cal.json: field 'burr_radius_mm': expected a number in (0, 10], got -1"},
      {"burr_radius_mm", "0",
       "cal.json: field 'burr_radius_mm': expected a number in (0, 10], got 0"},
      {"burr_radius_mm", "10.5",
       "cal.json: field 'burr_radius_mm': expected a number in (0, 10], got 10.5"},
      {"registration_rms_mm", "-0.1",
       "cal.json: field 'registration_rms_mm': expected a number in [0, 10], got -0.1"},
      {"registration_rms_mm", "11",
       "cal.json: field 'registration_rms_mm': expected a number in [0, 10], got 11"},
      {"pivot_rms_mm", "25",
       "cal.json: field 'pivot_rms_mm': expected a number in [0, 10], got 25"},
      {"r_A_mm", "[0, 0, 2000]",
       "cal.json: field 'r_A_mm[2]': expected a number in [-1000, 1000], got 2000"},
      {"homing_offsets_mm", "[0, 20000, 0]",
       "cal.json: field 'homing_offsets_mm[1]': expected a number in [-10000, 10000], got 20000"},
      {"X_CA.translation_mm", "[0, 0, -1e5]",
       "cal.json: field 'X_CA.translation_mm[2]': expected a number in [-10000, 10000], got "
       "-100000"},
  };
  for (const auto& c : cases) {
    EXPECT_EQ(ErrorOf(Mutated(c.field, c.value)), c.message);
  }
  // Values inside the ranges, including the closed ends, load.
  EXPECT_EQ(ErrorOf(Mutated("burr_radius_mm", "10")), "no error");
  EXPECT_EQ(ErrorOf(Mutated("registration_rms_mm", "0")), "no error");
}

TEST(CalibrationFile, WrongTypesAndShapesAreNamed) {
  struct Case {
    const char* field;
    const char* value;
    const char* message;
  };
  const Case cases[] = {
      {"burr_radius_mm", "\"2.5\"",
       "field 'burr_radius_mm': expected a number in (0, 10], got '2.5'"},
      {"created", "5", "field 'created': expected a string, got 5"},
      {"created", "\"\"", "field 'created': expected a non-empty time string"},
      {"r_A_mm", "[1, 2]", "field 'r_A_mm': expected an array of 3 numbers, got an array of 2"},
      {"r_A_mm", "{}", "field 'r_A_mm': expected an array of 3 numbers, got an object"},
      {"homing_offsets_mm", "[1, null, 3]",
       "field 'homing_offsets_mm[1]': expected a number in [-10000, 10000], got null"},
      {"X_CA", "[1]", "field 'X_CA': expected an object, got an array"},
      {"X_CA.rotation", "[[1, 0, 0], [0, 1, 0]]",
       "field 'X_CA.rotation': expected an array of 3 rows of 3 numbers, got an array of 2"},
      {"X_CA.rotation", "[[1, 0, 0], [0, 1, 0], [0, 0]]",
       "field 'X_CA.rotation[2]': expected an array of 3 numbers, got an array of 2"},
      {"X_CA.rotation", "[[1, 0, 0], [0, 1, 0], [0, 0, -1]]",
       "field 'X_CA.rotation': is not a rotation matrix (max |R^T R - I| = 0, tolerance 1e-06; det "
       "= -1, must be > 0)"},
      {"X_CA.rotation", "[[1, 0.01, 0], [0, 1, 0], [0, 0, 1]]",
       "field 'X_CA.rotation': is not a rotation matrix"},
      {"X_CA.scale", "1", "unknown field 'X_CA.scale' (expected one of: rotation, translation_mm)"},
      {"format", "\"atc-config\"", "field 'format': expected 'atc-calibration', got 'atc-config'"},
      {"version", "2", "field 'version': expected 1 (the only version this toolkit reads), got 2"},
      {"burr_radius", "2.5",
       "unknown field 'burr_radius' (expected one of: format, version, created, X_CA, "
       "registration_rms_mm, r_A_mm, pivot_rms_mm, burr_radius_mm, homing_offsets_mm; did you "
       "mean 'burr_radius_mm'?)"},
  };
  for (const auto& c : cases) {
    const std::string message = ErrorOf(Mutated(c.field, c.value));
    EXPECT_THAT(message, StartsWith("cal.json: ")) << c.field;
    EXPECT_THAT(message, HasSubstr(c.message)) << c.field;
  }
}

TEST(CalibrationFile, MalformedJsonAndWrongTopLevel) {
  EXPECT_THAT(
      ErrorOf("{\n  \"format\": \"atc-calibration\",\n  \"version\": 1,,\n}"),
      StartsWith("cal.json: invalid JSON: [json.exception.parse_error.101] parse error at line 3, "
                 "column 16"));
  EXPECT_EQ(ErrorOf("[]"), "cal.json: expected a JSON object at the top level, found an array");
  EXPECT_EQ(ErrorOf("{}"), "cal.json: missing field 'format'");
  EXPECT_THAT(
      ErrorOf(""),
      StartsWith("cal.json: invalid JSON: [json.exception.parse_error.101] parse error at line 1, "
                 "column 1"));
}

TEST(CalibrationFile, InvalidDataIsNeverWritten) {
  const auto path = TempDir() / "invalid" / "cal.json";
  std::filesystem::remove_all(path.parent_path());
  CalibrationData d = Sample();
  d.burr_radius_mm = -1.0;
  EXPECT_EQ(::atc::testing::ErrorOf([&] { WriteCalibrationFile(path, d); }),
            path.string() + ": field 'burr_radius_mm': expected a number in (0, 10], got -1");
  EXPECT_FALSE(std::filesystem::exists(path));
  d = Sample();
  d.created.clear();
  EXPECT_THROW(CalibrationToJson(d), Error);
  d = Sample();
  d.X_CD = geometry::RigidTransform(2.0 * Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  EXPECT_THAT(::atc::testing::ErrorOf([&] { CalibrationToJson(d); }),
              StartsWith("calibration: field 'X_CA.rotation': is not a rotation matrix"));
  EXPECT_THAT(::atc::testing::ErrorOf([&] { ReadCalibrationFile(path); }),
              HasSubstr(path.string()));
}

TEST(CalibrationFile, BurrRadiusEnteredByTheUser) {
  EXPECT_EQ(ParseBurrRadius("2.5"), 2.5);
  EXPECT_EQ(ParseBurrRadius(" 10 "), 10.0);
  const auto error_of = [](std::string_view text) {
    return ::atc::testing::ErrorOf([&] { ParseBurrRadius(text); });
  };
  EXPECT_EQ(error_of("abc"), "burr radius 'abc' is not a number (mm)");
  EXPECT_EQ(error_of(""), "burr radius '' is not a number (mm)");
  EXPECT_EQ(error_of("2.5mm"), "burr radius '2.5mm' is not a number (mm)");
  EXPECT_EQ(error_of("0"), "burr radius = 0 out of range (0, 10] mm");
  EXPECT_EQ(error_of("-1"), "burr radius = -1 out of range (0, 10] mm");
  EXPECT_EQ(error_of("11"), "burr radius = 11 out of range (0, 10] mm");
  EXPECT_EQ(error_of("nan"), "burr radius = nan out of range (0, 10] mm");
  EXPECT_NO_THROW(CheckBurrRadius(0.001));
  EXPECT_THROW(CheckBurrRadius(std::nan("")), Error);
}

TEST(CalibrationFile, TimestampFormat) {
  // "YYYY-MM-DDTHH:MM:SSZ" (std::regex trips a GCC 12 warning under ASan).
  const std::string t = CurrentUtcTimestamp();
  const std::string pattern = "dddd-dd-ddTdd:dd:ddZ";
  ASSERT_EQ(t.size(), pattern.size()) << t;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (pattern[i] == 'd') {
      EXPECT_TRUE(t[i] >= '0' && t[i] <= '9') << t;
    } else {
      EXPECT_EQ(t[i], pattern[i]) << t;
    }
  }
  EXPECT_GE(t.substr(0, 4), "2024");
}

}  // namespace
}  // namespace atc::calibration
