// Runs the built `atc experiment --jobs/--shard` and `atc merge` end to end:
// one job against two (results.json bit for bit but wall-clock fields, and
// the trial files), shards merged against the single run, the refusals of
// merge, and a shard killed (SIGKILL) or a run interrupted (SIGINT) part way,
// then resumed: the finished trials are kept, only the others run.
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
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

// Four short trials.
std::string TinyConfig() {
  return ::atc::testing::TinyExperimentConfig("tiny", {"cuboid", "half_sphere"}, {"PCM", "EM"});
}
// Twelve cuboid trials for the fault tests, six in each of two shards.
std::string SixConfig() {
  return ::atc::testing::TinyExperimentConfig("twelve", {"cuboid"}, {"PCM", "EM", "SM"}, 4);
}

using RunResult = ::atc::testing::CliResult;

json Results(const fs::path& dir) { return ::atc::testing::ReadJsonFile(dir / "results.json"); }
// The trials of DIR/results.json (a value: a range-for over Results(dir)["trials"]
// would outlive the temporary document).
json Trials(const fs::path& dir) { return Results(dir).at("trials"); }

// DIR/results.json without the wall-clock field, as text.
std::string WithoutWallClock(const fs::path& dir) {
  return ::atc::testing::ResultsWithoutWallClock(dir / "results.json");
}

class ExperimentJobsCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::atc::testing::MakeTestScratchDir("atc_jobs_cli");
    WriteFileAtomically(dir_ / "tiny.json", TinyConfig());
    WriteFileAtomically(dir_ / "six.json", SixConfig());
  }
  void TearDown() override { fs::remove_all(dir_); }
  // Runs `atc <args>` (a command-line fragment, single-quoted paths).
  RunResult Run(const std::string& args) {
    return ::atc::testing::RunCommandLine(ATC_BINARY, args);
  }
  std::string Tiny() const { return (dir_ / "tiny.json").string(); }
  std::string Six() const { return (dir_ / "six.json").string(); }
  // Starts atc in the background (output to dir_/bg.txt).
  pid_t Spawn(const std::vector<std::string>& args) {
    return ::atc::testing::SpawnInBackground(ATC_BINARY, args, dir_ / "bg.txt");
  }
  // Waits until DIR/results.json lists at least one trial or the process ends.
  static void WaitForFirstTrial(pid_t pid, const fs::path& dir) {
    for (;;) {
      int status = 0;
      if (::waitpid(pid, &status, WNOHANG) == pid) {
        ADD_FAILURE() << "atc ended before it was signalled";
        return;
      }
      if (fs::exists(dir / "results.json") && !Results(dir)["trials"].empty()) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  static int Wait(pid_t pid) {
    int status = 0;
    ::waitpid(pid, &status, 0);
    if (WIFEXITED(status)) return WEXITSTATUS(status);
    return WIFSIGNALED(status) ? 128 + WTERMSIG(status) : -1;
  }
  // Every trial of DIR once, with its files.
  static std::set<std::string> CheckTrials(const fs::path& dir) {
    std::set<std::string> keys;
    for (const auto& t : Trials(dir)) {
      const std::string key = t["geometry"].get<std::string>() + " " +
                              t["mode"].get<std::string>() + " " +
                              std::to_string(t["trial"].get<int>());
      EXPECT_TRUE(keys.insert(key).second) << key << " twice";
      for (const auto& f : t["files"]) EXPECT_TRUE(fs::exists(dir / f.get<std::string>())) << f;
    }
    return keys;
  }
  fs::path dir_;
};

TEST_F(ExperimentJobsCliTest, OneJobAndTwoJobsWriteTheSameResults) {
  const fs::path a = dir_ / "a", b = dir_ / "b";
  const auto ra = Run("experiment " + Tiny() + " --out " + a.string() + " --no-report --jobs 1");
  ASSERT_EQ(ra.code, 0) << ra.err;
  const auto rb = Run("experiment " + Tiny() + " --out " + b.string() + " --no-report --jobs 2");
  ASSERT_EQ(rb.code, 0) << rb.err;
  EXPECT_THAT(rb.err, HasSubstr("4/4 trials"));
  EXPECT_THAT(rb.err, HasSubstr("of 2 jobs running"));
  EXPECT_THAT(rb.out, HasSubstr("geometry/mode"));
  EXPECT_EQ(WithoutWallClock(a), WithoutWallClock(b));
  const json j = Results(b);
  ASSERT_EQ(j["trials"].size(), 4u);
  for (const auto& t : j["trials"]) {
    EXPECT_GT(t["wall_time_s"].get<double>(), 0.0);
    for (const auto& f : t["files"]) {
      EXPECT_EQ(ReadFileToString(a / f.get<std::string>()),
                ReadFileToString(b / f.get<std::string>()))
          << f;
    }
  }
}

TEST_F(ExperimentJobsCliTest, ShardsMergeIntoTheSingleRun) {
  const fs::path whole = dir_ / "whole", s1 = dir_ / "s1", s2 = dir_ / "s2";
  ASSERT_EQ(Run("experiment " + Tiny() + " --out " + whole.string() + " --no-report").code, 0);
  const auto r1 = Run("experiment " + Tiny() + " --out " + s1.string() + " --shard 1/2 --jobs 1");
  ASSERT_EQ(r1.code, 0) << r1.err;
  EXPECT_THAT(r1.out, HasSubstr("shard 1/2: 2 trials"));
  EXPECT_FALSE(fs::exists(s1 / "report.html"));
  ASSERT_EQ(Run("experiment " + Tiny() + " --out " + s2.string() + " --shard 2/2").code, 0);
  EXPECT_EQ(Results(s1)["trials"].size(), 2u);

  const fs::path merged = dir_ / "merged";
  const auto m = Run("merge " + s2.string() + " " + s1.string() + " --out " + merged.string() +
                     " --no-report");
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_THAT(m.out, HasSubstr("geometry/mode"));
  EXPECT_EQ(WithoutWallClock(merged), WithoutWallClock(whole));
  for (const auto& t : Trials(merged)) {
    for (const auto& f : t["files"]) {
      EXPECT_EQ(ReadFileToString(merged / f.get<std::string>()),
                ReadFileToString(whole / f.get<std::string>()))
          << f;
    }
  }

  // Refusals: exit 1, naming the shard or the directory.
  const auto missing = Run("merge " + s1.string() + " --out " + (dir_ / "m2").string());
  EXPECT_EQ(missing.code, 1);
  EXPECT_THAT(missing.err, HasSubstr("shard(s) 2/2 missing"));
  const auto overlap = Run("merge " + s1.string() + " " + s2.string() + " " + s1.string() +
                           " --out " + (dir_ / "m2").string());
  EXPECT_EQ(overlap.code, 1);
  EXPECT_THAT(overlap.err, HasSubstr(s1.string() + " overlap"));
  json seed2 = json::parse(TinyConfig());
  seed2["seed"] = 2;
  WriteFileAtomically(dir_ / "seed2.json", seed2.dump());
  const fs::path other = dir_ / "other";
  ASSERT_EQ(Run("experiment " + (dir_ / "seed2.json").string() + " --out " + other.string() +
                " --shard 2/2")
                .code,
            0);
  const auto mismatch =
      Run("merge " + s1.string() + " " + other.string() + " --out " + (dir_ / "m2").string());
  EXPECT_EQ(mismatch.code, 1);
  EXPECT_THAT(mismatch.err, HasSubstr(other.string() + ": written with another config"));
  EXPECT_FALSE(fs::exists(dir_ / "m2" / "results.json"));

  // Bad usage: exit 2.
  EXPECT_EQ(Run("experiment " + Tiny() + " --out " + s1.string() + " --shard 3/2").code, 2);
  EXPECT_EQ(Run("experiment " + Tiny() + " --out " + s1.string() + " --jobs 0").code, 2);
  EXPECT_EQ(Run("merge --out " + (dir_ / "m3").string()).code, 2);
}

// A shard killed part way keeps its finished trials (each with its files) and
// no half trial; --resume runs exactly the others.
TEST_F(ExperimentJobsCliTest, KilledShardResumesOnlyItsUnfinishedTrials) {
  const fs::path s = dir_ / "s";
  const pid_t pid =
      Spawn({"experiment", Six(), "--out", s.string(), "--shard", "2/2", "--jobs", "1"});
  WaitForFirstTrial(pid, s);
  ::kill(pid, SIGKILL);
  EXPECT_EQ(Wait(pid), 128 + SIGKILL);
  const std::set<std::string> kept = CheckTrials(s);
  ASSERT_GE(kept.size(), 1u);
  ASSERT_LT(kept.size(), 6u) << "all trials finished before the kill";
  std::vector<double> walls;
  for (const auto& t : Trials(s)) walls.push_back(t["wall_time_s"].get<double>());

  const auto r = Run("experiment " + Six() + " --out " + s.string() + " --shard 2/2 --resume");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("6/6 trials (" + std::to_string(kept.size()) + " kept)"));
  const std::set<std::string> all = CheckTrials(s);
  EXPECT_EQ(all.size(), 6u);
  for (const auto& k : kept) EXPECT_EQ(all.count(k), 1u) << k;
  // The kept trials were not run again: their wall times are the killed run's.
  std::size_t same = 0;
  for (const auto& t : Trials(s)) {
    for (double w : walls) same += t["wall_time_s"].get<double>() == w;
  }
  EXPECT_EQ(same, kept.size());
}

// Ctrl-C: the trials in flight finish, the run exits 1 and --resume completes it.
TEST_F(ExperimentJobsCliTest, InterruptedRunKeepsItsTrialsAndResumes) {
  const fs::path out = dir_ / "run";
  const pid_t pid =
      Spawn({"experiment", Six(), "--out", out.string(), "--shard", "1/2", "--jobs", "2"});
  WaitForFirstTrial(pid, out);
  ::kill(pid, SIGINT);
  EXPECT_EQ(Wait(pid), 1);
  EXPECT_THAT(ReadFileToString(dir_ / "bg.txt"), HasSubstr("interrupted"));
  const std::size_t kept = CheckTrials(out).size();
  ASSERT_LT(kept, 6u);
  EXPECT_FALSE(fs::exists(out / "report.html"));
  const auto r = Run("experiment " + Six() + " --out " + out.string() + " --shard 1/2 --resume");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("(" + std::to_string(kept) + " kept)"));
  EXPECT_EQ(CheckTrials(out).size(), 6u);
}

}  // namespace
}  // namespace atc
