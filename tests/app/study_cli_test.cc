// Runs the built `atc study` end to end on a small config: study.json's
// fields, the replicate directories (each a run `atc experiment` would write
// with the replicate's seed), replicate seeds that differ, one job against
// two (study.json bit for bit, results.json but wall-clock fields), a resume
// of a finished study, the report, and the refusal of a single replicate.
// Study shards (--shard K/N) merged by `atc merge` against the single study
// (study.json bit for bit, results.json but wall-clock fields, trial files),
// the merge's and the resume's refusals, and a shard killed (SIGKILL) part way
// then resumed: the finished trials are kept, only the others run.
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "atc/common/file_io.h"

#include "utils/cli_runner.h"
#include "utils/tiny_experiment.h"
#include <unistd.h>

namespace atc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

// Three short cuboid trials per replicate.
std::string SmallConfig() {
  return ::atc::testing::TinyExperimentConfig("small", {"cuboid"}, {"PCM", "EM", "SM"});
}

using ::atc::testing::ReadJsonFile;
using ::atc::testing::ResultsWithoutWallClock;

class StudyCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::atc::testing::MakeTestScratchDir("atc_study_cli");
    WriteFileAtomically(dir_ / "small.json", SmallConfig());
  }
  void TearDown() override { fs::remove_all(dir_); }
  ::atc::testing::CliResult Run(const std::string& args) {
    return ::atc::testing::RunCommandLine(ATC_BINARY, args);
  }
  std::string Config() const { return (dir_ / "small.json").string(); }
  // Starts atc in the background (output to dir_/bg.txt).
  pid_t Spawn(const std::vector<std::string>& args) {
    return ::atc::testing::SpawnInBackground(ATC_BINARY, args, dir_ / "bg.txt");
  }
  fs::path dir_;
};

// The trials of every replicate of a study (shard) directory, "k:geometry mode
// trial" -> wall_time_s, each checked once and with its files.
std::map<std::string, double> StudyTrials(const fs::path& dir, int replicates) {
  std::map<std::string, double> out;
  for (int k = 1; k <= replicates; ++k) {
    const fs::path rep = dir / ("replicate-" + std::to_string(k));
    if (!fs::exists(rep / "results.json")) continue;
    const json results = ReadJsonFile(rep / "results.json");  // Outlives the loop.
    for (const auto& t : results.at("trials")) {
      const std::string key = std::to_string(k) + ":" + t.at("geometry").get<std::string>() + " " +
                              t.at("mode").get<std::string>() + " " +
                              std::to_string(t.at("trial").get<int>());
      EXPECT_TRUE(out.emplace(key, t.at("wall_time_s").get<double>()).second) << key << " twice";
      for (const auto& f : t.at("files")) EXPECT_TRUE(fs::exists(rep / f.get<std::string>())) << f;
    }
  }
  return out;
}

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
    EXPECT_EQ(ResultsWithoutWallClock(a / rep / "results.json"),
              ResultsWithoutWallClock(b / rep / "results.json"))
        << rep;
  }
  EXPECT_TRUE(fs::exists(a / "study.html"));
  EXPECT_FALSE(fs::exists(b / "study.html"));
  EXPECT_THAT(ReadFileToString(a / "study.html"), HasSubstr("<svg"));

  const json s = ReadJsonFile(a / "study.json");
  ASSERT_EQ(s.at("replicates"), 2);
  const auto seeds = s.at("replicate_seeds").get<std::vector<std::uint64_t>>();
  ASSERT_EQ(seeds.size(), 2u);
  EXPECT_NE(seeds[0], seeds[1]);
  EXPECT_NE(seeds[0], 1u);  // Not the config's own seed.
  // Every replicate ran with its seed, and its trials with seeds of their own.
  std::set<std::uint64_t> trial_seeds;
  for (int k = 1; k <= 2; ++k) {
    const json r = ReadJsonFile(a / ("replicate-" + std::to_string(k)) / "results.json");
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
      const json r = ReadJsonFile(a / ("replicate-" + std::to_string(k)) / "results.json");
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
  const auto seed =
      ReadJsonFile(study / "study.json").at("replicate_seeds")[1].get<std::uint64_t>();
  json config = json::parse(SmallConfig());
  config["seed"] = seed;
  WriteFileAtomically(dir_ / "replicate2.json", config.dump());
  const fs::path run = dir_ / "run";
  const auto e = Run("experiment " + (dir_ / "replicate2.json").string() + " --out " +
                     run.string() + " --jobs 2 --no-report");
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_EQ(ResultsWithoutWallClock(run / "results.json"),
            ResultsWithoutWallClock(study / "replicate-2" / "results.json"));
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

// Four shards of two replicates of three trials: slices of 2, 2, 1 and 1
// trials, shard 4/4 with nothing of replicate 1. Merged in any order, they
// are the single study.
TEST_F(StudyCliTest, ShardsMergeIntoTheSingleStudy) {
  const fs::path whole = dir_ / "whole";
  ASSERT_EQ(
      Run("study " + Config() + " --replicates 2 --out " + whole.string() + " --jobs 2 --no-report")
          .code,
      0);
  std::vector<fs::path> shards;
  for (int k = 1; k <= 4; ++k) {
    shards.push_back(dir_ / ("s" + std::to_string(k)));
    const auto r = Run("study " + Config() + " --replicates 2 --out " + shards.back().string() +
                       " --shard " + std::to_string(k) + "/4 --jobs 1");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("study shard " + std::to_string(k) + "/4"));
    EXPECT_FALSE(fs::exists(shards.back() / "study.json"));
    EXPECT_FALSE(fs::exists(shards.back() / "study.html"));
  }
  EXPECT_EQ(StudyTrials(shards[0], 2).size(), 2u);
  EXPECT_EQ(StudyTrials(shards[3], 2).size(), 1u);
  const fs::path merged = dir_ / "merged";
  const auto m = Run("merge " + shards[2].string() + " " + shards[0].string() + " " +
                     shards[3].string() + " " + shards[1].string() + " --out " + merged.string());
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_THAT(m.err, HasSubstr("merged 4 study shard(s), 2 replicates, 6 trials"));
  EXPECT_THAT(m.out, HasSubstr("PCM > EM > SM"));
  EXPECT_EQ(ReadFileToString(merged / "study.json"), ReadFileToString(whole / "study.json"));
  EXPECT_TRUE(fs::exists(merged / "study.html"));
  EXPECT_FALSE(fs::exists(merged / "study-shard.json"));
  for (const char* rep : {"replicate-1", "replicate-2"}) {
    EXPECT_EQ(ResultsWithoutWallClock(merged / rep / "results.json"),
              ResultsWithoutWallClock(whole / rep / "results.json"))
        << rep;
    EXPECT_FALSE(fs::exists(merged / rep / "shard.json")) << rep;
    const json trials = ReadJsonFile(whole / rep / "results.json").at("trials");
    for (const auto& t : trials) {
      for (const auto& f : t.at("files")) {
        EXPECT_EQ(ReadFileToString(merged / rep / f.get<std::string>()),
                  ReadFileToString(whole / rep / f.get<std::string>()))
            << rep << " " << f;
      }
    }
  }
}

TEST_F(StudyCliTest, MergeAndResumeRefuseShardsOfAnotherStudy) {
  std::vector<std::string> s;
  for (int k = 1; k <= 2; ++k) {
    s.push_back((dir_ / ("s" + std::to_string(k))).string());
    ASSERT_EQ(Run("study " + Config() + " --replicates 2 --out " + s.back() + " --shard " +
                  std::to_string(k) + "/2 --jobs 1")
                  .code,
              0);
  }
  const std::string out = " --out " + (dir_ / "m").string();
  auto refused = [&](const std::string& dirs, const std::string& message) {
    const auto r = Run("merge " + dirs + out);
    EXPECT_EQ(r.code, 1) << dirs;
    EXPECT_THAT(r.err, HasSubstr(message)) << dirs;
    EXPECT_FALSE(fs::exists(dir_ / "m" / "study.json")) << dirs;
    EXPECT_FALSE(fs::exists(dir_ / "m" / "replicate-1" / "results.json")) << dirs;
  };
  refused(s[0], "study shard(s) 2/2 missing");
  refused(s[0] + " " + s[1] + " " + s[0], s[0] + " overlap");
  // A study shard's replicate directory is an experiment shard: they do not mix.
  refused(s[1] + " " + s[0] + "/replicate-1",
          s[0] + "/replicate-1 is an experiment shard (shard.json)");
  // Another config (seed) and another replicate count, each a real shard 2/2.
  json seed2 = json::parse(SmallConfig());
  seed2["seed"] = 2;
  WriteFileAtomically(dir_ / "seed2.json", seed2.dump());
  const std::string other = (dir_ / "other").string(), three = (dir_ / "three").string();
  ASSERT_EQ(Run("study " + (dir_ / "seed2.json").string() + " --replicates 2 --out " + other +
                " --shard 2/2 --jobs 1")
                .code,
            0);
  refused(s[0] + " " + other, other + ": written with another config");
  ASSERT_EQ(
      Run("study " + Config() + " --replicates 3 --out " + three + " --shard 2/2 --jobs 1").code,
      0);
  refused(s[0] + " " + three, three + ": 3 replicates");
  // A shard that lost a trial (killed before writing it) is incomplete.
  const fs::path cut = dir_ / "cut";
  fs::copy(s[1], cut, fs::copy_options::recursive);
  json r2 = ReadJsonFile(cut / "replicate-2" / "results.json");
  r2["trials"].erase(r2["trials"].begin());
  WriteFileAtomically(cut / "replicate-2" / "results.json", r2.dump(1));
  refused(s[0] + " " + cut.string(), cut.string() +
                                         ": study shard 2/2 of 2 replicates is "
                                         "incomplete (replicate-2: 1 of 2 trials)");

  // --resume refuses another shard, another replicate count and a whole study.
  const auto other_shard =
      Run("study " + Config() + " --replicates 2 --out " + s[0] + " --shard 2/2 --resume");
  EXPECT_EQ(other_shard.code, 1);
  EXPECT_THAT(other_shard.err, HasSubstr("cannot resume: it holds study shard 1/2"));
  const auto other_count =
      Run("study " + Config() + " --replicates 3 --out " + s[0] + " --shard 1/2 --resume");
  EXPECT_EQ(other_count.code, 1);
  EXPECT_THAT(other_count.err, HasSubstr("not study shard 1/2 of 3 replicates"));
  const auto as_whole = Run("study " + Config() + " --replicates 2 --out " + s[0] + " --resume");
  EXPECT_EQ(as_whole.code, 1);
  EXPECT_THAT(as_whole.err, HasSubstr("not a whole study"));
  EXPECT_EQ(Run("study " + Config() + " --replicates 2 --out " + s[0] + " --shard 3/2").code, 2);
}

// A study shard killed part way keeps its finished trials (each with its
// files) and no half trial; --resume runs exactly the others, none twice.
TEST_F(StudyCliTest, KilledStudyShardResumesOnlyItsUnfinishedTrials) {
  json two = json::parse(SmallConfig());
  two["trials"] = 2;  // 6 trials a replicate, 12 in all, 6 in shard 1/2.
  WriteFileAtomically(dir_ / "two.json", two.dump());
  const std::string config = (dir_ / "two.json").string();
  const fs::path s = dir_ / "s";
  const pid_t pid = Spawn(
      {"study", config, "--replicates", "2", "--out", s.string(), "--shard", "1/2", "--jobs", "1"});
  for (;;) {
    int status = 0;
    ASSERT_NE(::waitpid(pid, &status, WNOHANG), pid) << "atc ended before it was killed";
    if (!StudyTrials(s, 2).empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  const std::map<std::string, double> kept = StudyTrials(s, 2);
  ASSERT_GE(kept.size(), 1u);
  ASSERT_LT(kept.size(), 6u) << "all trials finished before the kill";
  EXPECT_FALSE(fs::exists(s / "study.json"));

  const auto r = Run("study " + config + " --replicates 2 --out " + s.string() +
                     " --shard 1/2 --resume --jobs 2");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("shard 1/2 6/6 trials (" + std::to_string(kept.size()) + " kept)"));
  const std::map<std::string, double> all = StudyTrials(s, 2);
  EXPECT_EQ(all.size(), 6u);
  // The kept trials were not run again: their wall times are the killed run's.
  for (const auto& [key, wall] : kept) {
    ASSERT_EQ(all.count(key), 1u) << key;
    EXPECT_EQ(all.at(key), wall) << key;
  }
}

}  // namespace
}  // namespace atc
