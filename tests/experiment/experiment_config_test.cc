#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/experiment/experiment.h"

#include "utils/error_of.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;

class ExperimentConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("atc_experiment_config_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path Write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }
  std::string ErrorOf(const fs::path& config) {
    return ::atc::testing::ErrorOf([&] { LoadExperimentConfig(config); });
  }
  fs::path dir_;
};

TEST_F(ExperimentConfigTest, OperatorsAreNamesObjectsOrFiles) {
  Write("heavy.json", R"({"base": "novice_b", "name": "heavy", "push_mm": 1.0})");
  const auto config = LoadExperimentConfig(Write("c.json", R"({
    "operators": ["experienced", {"base": "novice_a", "name": "slow", "speed_mm_per_s": 8},
                  "heavy.json"]})"));
  ASSERT_EQ(config.operators.size(), 3u);
  EXPECT_EQ(config.operators[0], eval::MakeOperatorProfile("experienced"));
  EXPECT_EQ(config.operators[1].name, "slow");
  EXPECT_EQ(config.operators[1].speed_mm_per_s, 8.0);
  EXPECT_EQ(config.operators[1].push_mm, eval::MakeOperatorProfile("novice_a").push_mm);
  EXPECT_EQ(config.operators[2].name, "heavy");
  EXPECT_EQ(config.operators[2].push_mm, 1.0);
  EXPECT_EQ(config.operators[2].speed_mm_per_s,
            eval::MakeOperatorProfile("novice_b").speed_mm_per_s);
}

TEST_F(ExperimentConfigTest, ConfigJsonRoundTripsWithWholeProfiles) {
  const auto config = LoadExperimentConfig(Write("c.json", R"({
    "seed": 9, "operators": [{"base": "novice_b", "name": "x", "tremor_across_rms_mm": 0.31}]})"));
  const auto again = LoadExperimentConfig(Write("again.json", ExperimentConfigToJson(config)));
  EXPECT_EQ(ExperimentConfigToJson(again), ExperimentConfigToJson(config));
  ASSERT_EQ(again.operators.size(), 1u);
  EXPECT_EQ(again.operators[0], config.operators[0]);
}

TEST_F(ExperimentConfigTest, BadOperatorEntriesNameTheEntry) {
  EXPECT_NE(ErrorOf(Write("a.json", R"({"operators": ["surgeon"]})")).find("operators[0]"),
            std::string::npos);
  const std::string unknown_field =
      ErrorOf(Write("b.json", R"({"operators": ["experienced", {"push": 1}]})"));
  EXPECT_NE(unknown_field.find("operators[1]"), std::string::npos) << unknown_field;
  EXPECT_NE(unknown_field.find("'push'"), std::string::npos) << unknown_field;
  const std::string bad_value =
      ErrorOf(Write("c.json", R"({"operators": [{"speed_mm_per_s": -1}]})"));
  EXPECT_NE(bad_value.find("speed_mm_per_s"), std::string::npos) << bad_value;
  const std::string missing = ErrorOf(Write("d.json", R"({"operators": ["nowhere.json"]})"));
  EXPECT_NE(missing.find("nowhere.json"), std::string::npos) << missing;
  EXPECT_NE(ErrorOf(Write("e.json", R"({"operators": [3]})")).find("operators[0]"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write("f.json", R"({"operators": []})")).find("operators"), std::string::npos);
}

TEST_F(ExperimentConfigTest, ResumeRefusesResultsOfAnotherConfig) {
  ExperimentConfig config;
  config.geometries = {"cuboid"};
  const fs::path out = dir_ / "out";
  fs::create_directories(out);
  ExperimentConfig other = config;
  other.operators[0].push_mm = 0.9;
  std::ofstream(out / "results.json")
      << R"({"trials": [], "config": )" << ExperimentConfigToJson(other) << "}";
  EXPECT_THAT(
      ::atc::testing::ErrorOf([&] { RunExperiment(config, out, /*resume=*/true, {}, nullptr); }),
      ::testing::HasSubstr("'operators'"))
      << "resumed over another config";
  // The file is left as it was: nothing is lost.
  std::ifstream in(out / "results.json");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("0.9"), std::string::npos);
}

TEST_F(ExperimentConfigTest, ResumeRejectsACorruptResultsFile) {
  ExperimentConfig config;
  const fs::path out = dir_ / "out";
  fs::create_directories(out);
  std::ofstream(out / "results.json") << "{\"trials\": [";
  EXPECT_THAT(
      ::atc::testing::ErrorOf([&] { RunExperiment(config, out, /*resume=*/true, {}, nullptr); }),
      ::testing::HasSubstr("results.json"))
      << "resumed from a corrupt file";
}

// A trial record that is not what WriteResults writes is refused in the
// wording of every reader (JsonFields), naming the record's field.
TEST_F(ExperimentConfigTest, ResumeNamesTheFieldOfABadTrialRecord) {
  const ExperimentConfig config;
  const fs::path out = dir_ / "records";
  fs::create_directories(out);
  const std::string src = (out / "results.json").string();
  const std::string trial = R"("geometry": "cuboid", "mode": "EM", "seed": 7, "n": 3)";
  const struct {
    std::string trials;
    std::string expected;
  } cases[] = {
      {"3", src + ": field 'trials': expected an array of objects, got 3"},
      {"[1]", src + ": field 'trials[0]': expected an object, got 1"},
      {"[{" + trial + ", \"trial\": 1.5}]",
       src +
           ": field 'trials[0].trial': expected an integer in [-2147483648, 2147483647], got 1.5"},
      {"[{" + trial + ", \"trial\": 1e10}]",
       src + ": field 'trials[0].trial': expected an integer in [-2147483648, 2147483647], got "
             "10000000000"},
      {R"([{"geometry": "cuboid", "mode": "EM", "trial": 0, "n": 3}])",
       src + ": missing field 'trials[0].seed'"},
      {R"([{"geometry": "cuboid", "mode": "EM", "trial": 0, "seed": -1, "n": 3}])",
       src + ": field 'trials[0].seed': expected a non-negative integer, got -1"},
      {R"([{"geometry": 1, "mode": "EM", "trial": 0, "seed": 1, "n": 3}])",
       src + ": field 'trials[0].geometry': expected a string, got 1"},
  };
  for (const auto& c : cases) {
    std::ofstream(out / "results.json") << R"({"trials": )" << c.trials << "}";
    EXPECT_THAT([&] { ReadFinishedTrials(config, out); },
                ::testing::ThrowsMessage<atc::Error>(::testing::HasSubstr(
                    c.expected + " (cannot resume; use another --out or drop --resume)")))
        << c.trials;
  }
  // A record of another seed is skipped, not refused: another config's trial.
  std::ofstream(out / "results.json") << R"({"trials": [{)" << trial << R"(, "trial": 0}]})";
  EXPECT_TRUE(ReadFinishedTrials(config, out).empty());
}

}  // namespace
}  // namespace atc::experiment
