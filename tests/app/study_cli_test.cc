// Runs the built `atc study` end to end on a small config: study.json's
// fields, the replicate directories (each a run `atc experiment` would write
// with the replicate's seed), replicate seeds that differ, one job against
// two (study.json bit for bit, results.json but wall-clock fields), a resume
// of a finished study, the report, and the refusal of a single replicate.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <set>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"

#include "utils/cli_runner.h"

namespace atc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;

// Three short cuboid trials per replicate: coarse block, few points, 250 Hz.
constexpr double kPi = 3.14159265358979323846;

constexpr const char* kSmallConfig =
    R"({"name": "small", "geometries": ["cuboid"], "modes": ["PCM", "EM", "SM"],
        "trials": 1, "min_points": 200, "max_points": 200, "resolution_mm": 0.2,
        "rate_hz": 250})";

json ReadJson(const fs::path& path) { return json::parse(ReadFileToString(path)); }

std::string WithoutWallClock(const fs::path& results_json) {
  json j = ReadJson(results_json);
  for (auto& t : j.at("trials")) t.erase("wall_time_s");
  return j.dump(1);
}

class StudyCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::atc::testing::MakeTestScratchDir("atc_study_cli");
    WriteFileAtomically(dir_ / "small.json", kSmallConfig);
  }
  void TearDown() override { fs::remove_all(dir_); }
  ::atc::testing::CliResult Run(const std::string& args) {
    return ::atc::testing::RunCommandLine(ATC_BINARY, args);
  }
  std::string Config() const { return (dir_ / "small.json").string(); }
  fs::path dir_;
};

TEST_F(StudyCliTest, WritesReplicatesAndStudyJsonTheSameForOneAndTwoJobs) {
  const fs::path a = dir_ / "a", b = dir_ / "b";
  const auto ra = Run("study " + Config() + " --replicates 2 --out " + a.string() + " --jobs 1");
  ASSERT_EQ(ra.code, 0) << ra.err;
  const auto rb =
      Run("study " + Config() + " --replicates 2 --out " + b.string() + " --jobs 2 --no-report");
  ASSERT_EQ(rb.code, 0) << rb.err;
  EXPECT_THAT(rb.err, HasSubstr("6/6 trials"));
  EXPECT_THAT(rb.err, HasSubstr("of 2 jobs running"));
  EXPECT_THAT(rb.out, HasSubstr("PCM > EM > SM"));
  EXPECT_EQ(ReadFileToString(a / "study.json"), ReadFileToString(b / "study.json"));
  for (const char* rep : {"replicate-1", "replicate-2"}) {
    EXPECT_EQ(WithoutWallClock(a / rep / "results.json"),
              WithoutWallClock(b / rep / "results.json"))
        << rep;
  }
  EXPECT_TRUE(fs::exists(a / "study.html"));
  EXPECT_FALSE(fs::exists(b / "study.html"));
  EXPECT_THAT(ReadFileToString(a / "study.html"), HasSubstr("<svg"));

  const json s = ReadJson(a / "study.json");
  ASSERT_EQ(s.at("replicates"), 2);
  const auto seeds = s.at("replicate_seeds").get<std::vector<std::uint64_t>>();
  ASSERT_EQ(seeds.size(), 2u);
  EXPECT_NE(seeds[0], seeds[1]);
  EXPECT_NE(seeds[0], 1u);  // Not the config's own seed.
  // Every replicate ran with its seed, and its trials with seeds of their own.
  std::set<std::uint64_t> trial_seeds;
  for (int k = 1; k <= 2; ++k) {
    const json r = ReadJson(a / ("replicate-" + std::to_string(k)) / "results.json");
    EXPECT_EQ(r.at("config").at("seed").get<std::uint64_t>(), seeds[k - 1]);
    ASSERT_EQ(r.at("trials").size(), 3u);
    for (const auto& t : r.at("trials")) trial_seeds.insert(t.at("seed").get<std::uint64_t>());
  }
  EXPECT_EQ(trial_seeds.size(), 2u);  // One operator per trial, shared by the modes.

  ASSERT_EQ(s.at("cells").size(), 3u);
  for (const auto& c : s.at("cells")) {
    EXPECT_EQ(c.at("geometry"), "cuboid");
    const auto means = c.at("replicate_means_mm").get<std::vector<double>>();
    ASSERT_EQ(means.size(), 2u);
    // trials = 1: a replicate's mean is its one trial's rms.
    for (int k = 1; k <= 2; ++k) {
      const json r = ReadJson(a / ("replicate-" + std::to_string(k)) / "results.json");
      for (const auto& t : r.at("trials")) {
        if (t.at("mode") == c.at("mode")) {
          EXPECT_EQ(t.at("rms_mm").get<double>(), means[k - 1]);
        }
      }
    }
    EXPECT_DOUBLE_EQ(c.at("mean_rms_mm").get<double>(), (means[0] + means[1]) / 2.0);
    EXPECT_NEAR(c.at("sd_rms_mm").get<double>(), std::abs(means[0] - means[1]) / std::sqrt(2.0),
                1e-12);
    // Two replicates: t_{0.975,1} = tan(0.475 pi) (Cauchy), half width t sd / sqrt(2).
    const double half = std::tan(0.475 * kPi) * std::abs(means[0] - means[1]) / 2.0;
    EXPECT_NEAR(c.at("ci95_low_mm").get<double>(), (means[0] + means[1]) / 2.0 - half, 1e-9);
    EXPECT_NEAR(c.at("ci95_high_mm").get<double>(), (means[0] + means[1]) / 2.0 + half, 1e-9);
    for (const char* key :
         {"paper_mean_mm", "paper_ci95_low_mm", "paper_ci95_high_mm", "within_0_05_fraction"}) {
      EXPECT_TRUE(c.at(key).is_number()) << key;
    }
  }
  ASSERT_EQ(s.at("orderings").size(), 1u);
  const json& o = s.at("orderings")[0];
  EXPECT_EQ(o.at("geometry"), "cuboid");
  EXPECT_EQ(o.at("order"), "PCM > EM > SM");
  EXPECT_EQ(o.at("steps").size(), 2u);
  EXPECT_EQ(s.at("trials").size(), 3u);

  // A finished study resumes without running a trial, to the same study.json.
  const auto rc =
      Run("study " + Config() + " --replicates 2 --out " + b.string() + " --resume --no-report");
  ASSERT_EQ(rc.code, 0) << rc.err;
  EXPECT_THAT(rc.err, HasSubstr("6/6 trials (6 kept)"));
  EXPECT_EQ(ReadFileToString(a / "study.json"), ReadFileToString(b / "study.json"));
}

TEST_F(StudyCliTest, AReplicateIsTheExperimentWithTheReplicateSeed) {
  const fs::path study = dir_ / "study";
  const auto r = Run("study " + Config() + " --replicates 2 --out " + study.string() +
                     " --jobs 2 --no-report");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto seed = ReadJson(study / "study.json").at("replicate_seeds")[1].get<std::uint64_t>();
  json config = json::parse(kSmallConfig);
  config["seed"] = seed;
  WriteFileAtomically(dir_ / "replicate2.json", config.dump());
  const fs::path run = dir_ / "run";
  const auto e = Run("experiment " + (dir_ / "replicate2.json").string() + " --out " +
                     run.string() + " --jobs 2 --no-report");
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_EQ(WithoutWallClock(run / "results.json"),
            WithoutWallClock(study / "replicate-2" / "results.json"));
  // atc report of a study directory writes its page.
  const auto rep = Run("report " + study.string());
  ASSERT_EQ(rep.code, 0) << rep.err;
  EXPECT_THAT(ReadFileToString(study / "study.html"), HasSubstr("Ordering PCM"));
}

TEST_F(StudyCliTest, RefusesASingleReplicate) {
  const auto r = Run("study " + Config() + " --replicates 1 --out " + (dir_ / "x").string());
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("--replicates"));
  EXPECT_FALSE(fs::exists(dir_ / "x" / "study.json"));
}

}  // namespace
}  // namespace atc
