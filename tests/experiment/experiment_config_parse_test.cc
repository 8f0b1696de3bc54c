// The experiment config parser (`atc experiment --config`): the paper config,
// integer fields, types, and what the fuzzer found (tests/fuzz).
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/experiment/experiment.h"

namespace atc::experiment {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(ExperimentConfig, PaperConfigParsesAndRoundTrips) {
  const ExperimentConfig c = LoadExperimentConfig("datasets/experiments/paper.json");
  EXPECT_EQ(c.name, "paper");
  EXPECT_EQ(c.trials, 3);
  EXPECT_EQ(c.min_points, 1200);
  EXPECT_EQ(c.modes.size(), 3u);
  const std::string json = ExperimentConfigToJson(c);
  EXPECT_EQ(ExperimentConfigToJson(ParseExperimentConfig(json, "results.json")), json);
}

TEST(ExperimentConfig, IntegerFieldsTakeIntegersInRange) {
  const ExperimentConfig c = ParseExperimentConfig(
      R"({"trials": 2.0, "seed": 18446744073709551615, "min_points": 10, "max_points": 1e4})",
      "c.json");
  EXPECT_EQ(c.trials, 2);
  EXPECT_EQ(c.seed, 18446744073709551615ull);
  EXPECT_EQ(c.max_points, 10000);
  // get<int>() used to truncate 2.5 and to cast 1e300 out of range (undefined).
  EXPECT_THAT([] { ParseExperimentConfig(R"({"trials": 2.5})", "c.json"); },
              ThrowsMessage<Error>(
                  HasSubstr("c.json: field 'trials': expected an integer in [1, 1000], got 2.5")));
  EXPECT_THAT(
      [] { ParseExperimentConfig(R"({"min_points": 1e300})", "c.json"); },
      ThrowsMessage<Error>(HasSubstr(
          "c.json: field 'min_points': expected an integer in [10, 10000000], got 1e+300")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"seed": -1})", "c.json"); },
              ThrowsMessage<Error>(
                  HasSubstr("c.json: field 'seed': expected a non-negative integer, got -1")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"max_points": 2147483648})", "c.json"); },
              ThrowsMessage<Error>(
                  HasSubstr("c.json: field 'max_points': expected an integer in [10, 10000000]")));
}

TEST(ExperimentConfig, TypesAndJsonErrorsNameTheFile) {
  EXPECT_THAT([] { ParseExperimentConfig(R"({"rate_hz": true})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr(
                  "c.json: field 'rate_hz': expected a number in (0, 100000], got true")));
  EXPECT_THAT(
      [] { ParseExperimentConfig(R"({"trails": 3})", "c.json"); },
      ThrowsMessage<Error>(HasSubstr("c.json: unknown field 'trails' (expected one of: name, ")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"modes": ["XM"]})", "c.json"); },
              ThrowsMessage<Error>(
                  HasSubstr("c.json: field 'modes[0]': expected PCM, EM, SM or SAM, got 'XM'")));
  // nlohmann's out_of_range for 1e400 escaped as a foreign exception.
  EXPECT_THAT([] { ParseExperimentConfig(R"({"rate_hz": 1e400})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr("c.json: invalid JSON")));
  // settle_s * rate_hz is cast to int64 when a trial runs: bounded here.
  EXPECT_THAT([] { ParseExperimentConfig(R"({"settle_s": 1e300})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr(
                  "c.json: field 'settle_s': expected a number in [0, 3600], got 1e+300")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"rate_hz": 1e9})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr(
                  "c.json: field 'rate_hz': expected a number in (0, 100000], got 1000000000")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"trials": 0})", "c.json"); },
              ThrowsMessage<Error>(
                  HasSubstr("c.json: field 'trials': expected an integer in [1, 1000], got 0")));
}

// The fields the reader checks (file, field, expected range) are those
// Validate checks for configs built in code.
TEST(ExperimentConfig, GeometriesAndCrossChecks) {
  EXPECT_THAT(
      [] { ParseExperimentConfig(R"({"geometries": ["cuboid", "plate"]})", "c.json"); },
      ThrowsMessage<Error>(HasSubstr(
          "c.json: field 'geometries[1]': expected one of: cuboid, half_sphere, osteotomy, got "
          "'plate'")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"geometries": []})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr("c.json: experiment: field 'geometries' is empty")));
  EXPECT_THAT(
      [] { ParseExperimentConfig(R"({"min_points": 500, "max_points": 400})", "c.json"); },
      ThrowsMessage<Error>(HasSubstr("c.json: experiment: fields 'min_points'/'max_points'")));
  ExperimentConfig c;
  c.settle_s = 4000;
  EXPECT_THAT(
      [&] { c.Validate(); },
      ThrowsMessage<Error>(HasSubstr("experiment: field 'settle_s' = 4000 out of [0, 3600]")));
}

// The ablation fields: SM circle, tracker rotation noise, finishing passes.
// Their defaults are the paper experiment's (the SM oscillator's own defaults),
// so a config without them runs as before.
TEST(ExperimentConfig, SmTrackerAndFinishingPassFields) {
  const ExperimentConfig d = ParseExperimentConfig("{}", "c.json");
  EXPECT_EQ(d.sm_amplitude_mm, control::SmoothingOscillatorOptions{}.amplitude_mm);
  EXPECT_EQ(d.sm_frequency_hz, control::SmoothingOscillatorOptions{}.frequency_hz);
  EXPECT_EQ(d.camera_rotation_noise_rad, 0.0);
  EXPECT_EQ(d.finishing_passes, 1);
  const ExperimentConfig c = ParseExperimentConfig(
      R"({"sm_amplitude_mm": 0.75, "sm_frequency_hz": 20, "camera_rotation_noise_rad": 0.002,
          "finishing_passes": 2})",
      "c.json");
  EXPECT_EQ(c.sm_amplitude_mm, 0.75);
  EXPECT_EQ(c.sm_frequency_hz, 20.0);
  EXPECT_EQ(c.camera_rotation_noise_rad, 0.002);
  EXPECT_EQ(c.finishing_passes, 2);
  EXPECT_NO_THROW(ParseExperimentConfig(R"({"sm_amplitude_mm": 0})", "c.json"));
  const std::string json = ExperimentConfigToJson(c);
  EXPECT_EQ(ExperimentConfigToJson(ParseExperimentConfig(json, "results.json")), json);
  EXPECT_THAT([] { ParseExperimentConfig(R"({"sm_amplitude_mm": -1})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr("c.json: field 'sm_amplitude_mm': expected a number "
                                             "in [0, 10], got -1")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"sm_frequency_hz": 0})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr("c.json: field 'sm_frequency_hz'")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"camera_rotation_noise_rad": 2})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr("c.json: field 'camera_rotation_noise_rad'")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"finishing_passes": 1.5})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr(
                  "c.json: field 'finishing_passes': expected an integer in [1, 10], got 1.5")));
  // 10 mm at 20 Hz is a 1257 mm/s circle, faster than the stage follows.
  EXPECT_THAT(
      [] { ParseExperimentConfig(R"({"sm_amplitude_mm": 10, "sm_frequency_hz": 20})", "c.json"); },
      ThrowsMessage<Error>(HasSubstr("c.json: experiment: fields 'sm_amplitude_mm'/"
                                     "'sm_frequency_hz': SmoothingOscillatorOptions: peak path "
                                     "speed")));
  ExperimentConfig bad;
  bad.finishing_passes = 0;
  EXPECT_THAT([&] { bad.Validate(); },
              ThrowsMessage<Error>(HasSubstr("experiment: field 'finishing_passes' = 0")));
}

}  // namespace
}  // namespace atc::experiment
