// `mpirun -n 2 atc experiment` against one process: the merged results.json
// (but wall-clock fields) and the trial files bit for bit, then --resume on
// the ranks' directories runs nothing again; and a rank killed (SIGKILL) part
// way: the finished trials are kept, nothing looks complete, and --resume
// runs exactly the others. CTest label mpi.
#include <chrono>
#include <csignal>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"

#include "utils/background_process.h"
#include "utils/cli_runner.h"
#include "utils/tiny_experiment.h"

namespace atc {
namespace {

namespace fs = std::filesystem;
using ::atc::testing::ReadJsonFile;
using ::atc::testing::ResultsWithoutWallClock;
using ::atc::testing::RunUnderMpirun;
using ::atc::testing::WrittenTrial;
using ::atc::testing::WrittenTrials;
using nlohmann::json;
using ::testing::HasSubstr;

// True once DIR/results.json lists a trial.
bool HasATrial(const fs::path& dir) { return !WrittenTrials(dir).empty(); }

class ExperimentMpiCliTest : public ::atc::testing::MpirunScratchTest {
 protected:
  ExperimentMpiCliTest() : MpirunScratchTest("atc_mpi_cli", ATC_BINARY) {}
  // A bound on every wait for a run of a few seconds, far above it even on a
  // loaded machine: only a hang reaches it.
  static constexpr std::chrono::seconds kLimit{300};
  void KillRankThenResume(int victim);
};

TEST_F(ExperimentMpiCliTest, TwoRanksWriteTheSingleProcessResults) {
  // Four trials, two per rank.
  WriteFileAtomically(dir_ / "tiny.json", ::atc::testing::TinyExperimentConfig(
                                              "tiny", {"cuboid", "half_sphere"}, {"PCM", "EM"}));
  const std::string config = (dir_ / "tiny.json").string();
  const fs::path single = dir_ / "single", ranks = dir_ / "ranks";
  const auto one = ::atc::testing::RunProgram(
      ATC_BINARY, {"experiment", config, "--out", single.string(), "--no-report", "--jobs", "1"});
  ASSERT_EQ(one.code, 0) << one.err;
  const std::vector<std::string> on_ranks{"experiment", config, "--out", ranks.string(),
                                          "--no-report"};
  const auto mpi = RunUnderMpirun(2, ATC_BINARY, on_ranks);
  ASSERT_EQ(mpi.code, 0) << mpi.out << mpi.err;
  EXPECT_THAT(mpi.out + mpi.err, HasSubstr("4 trials on 2 ranks"));
  EXPECT_EQ(ResultsWithoutWallClock(ranks / "results.json"),
            ResultsWithoutWallClock(single / "results.json"));
  const json merged = ReadJsonFile(ranks / "results.json");
  ASSERT_EQ(merged["trials"].size(), 4u);
  for (const auto& t : merged["trials"]) {
    for (const auto& f : t["files"]) {
      EXPECT_EQ(ReadFileToString(ranks / f.get<std::string>()),
                ReadFileToString(single / f.get<std::string>()))
          << f;
    }
  }
  // Each rank kept its two trials: --resume runs none again (same wall times).
  std::vector<std::string> resume = on_ranks;
  resume.push_back("--resume");
  const auto again = RunUnderMpirun(2, ATC_BINARY, resume);
  ASSERT_EQ(again.code, 0) << again.out << again.err;
  EXPECT_EQ(ReadJsonFile(ranks / "results.json").dump(), merged.dump());
}

// Kills rank `victim` of `mpirun -n 2 atc experiment` (six trials a rank, one
// at a time) after its first finished trial, then resumes with the same -n.
void ExperimentMpiCliTest::KillRankThenResume(int victim) {
  WriteFileAtomically(dir_ / "twelve.json", ::atc::testing::TinyExperimentConfig(
                                                "twelve", {"cuboid"}, {"PCM", "EM", "SM"}, 4));
  const std::string config = (dir_ / "twelve.json").string();
  const fs::path single = dir_ / "single", out = dir_ / "ranks";
  const auto one = ::atc::testing::RunProgram(
      ATC_BINARY, {"experiment", config, "--out", single.string(), "--no-report", "--jobs", "1"});
  ASSERT_EQ(one.code, 0) << one.err;
  const std::string mpirun = ::atc::testing::FindMpirun();
  ASSERT_FALSE(mpirun.empty()) << "mpirun not found on PATH";
  std::vector<std::string> run{"experiment",  config,   "--out", out.string(),
                               "--no-report", "--jobs", "1"};
  const std::vector<fs::path> rank_dirs{out / "ranks" / "1_of_2", out / "ranks" / "2_of_2"};
  const fs::path& victim_dir = rank_dirs[static_cast<std::size_t>(victim)];
  {
    ::atc::testing::BackgroundProcess job(
        mpirun, ::atc::testing::MpirunArguments(2, ATC_BINARY, run), dir_ / "killed.txt");
    const pid_t pid = job.RankPid(ATC_BINARY, victim, kLimit);
    ASSERT_GT(pid, 0) << "no atc process of rank " << victim << ":\n"
                      << ReadFileToString(dir_ / "killed.txt");
    const pid_t survivor = job.RankPid(ATC_BINARY, 1 - victim, kLimit);
    ASSERT_GT(survivor, 0) << "no atc process of rank " << 1 - victim;
    ASSERT_TRUE(job.WaitUntil([&] { return HasATrial(victim_dir); }, kLimit))
        << "rank " << victim << " finished no trial:\n"
        << ReadFileToString(dir_ / "killed.txt");
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    const auto code = job.Wait(kLimit);
    ASSERT_TRUE(code.has_value()) << "mpirun still running after rank " << victim << " was killed";
    EXPECT_NE(*code, 0) << ReadFileToString(dir_ / "killed.txt");
    // mpirun took the other rank down: nothing writes the ranks' directories
    // any more (a straggler would race the resumed run).
    ASSERT_TRUE(::atc::testing::WaitUntilGone(survivor, kLimit))
        << "rank " << 1 - victim << " still running after mpirun ended";
  }
  // Nothing looks complete: no merged results.json, and the killed rank's
  // directory is an incomplete shard that atc merge refuses.
  EXPECT_FALSE(fs::exists(out / "results.json"));
  const auto merge = ::atc::testing::RunProgram(
      ATC_BINARY,
      {"merge", rank_dirs[0].string(), rank_dirs[1].string(), "--out", (dir_ / "m").string()});
  EXPECT_EQ(merge.code, 1);
  EXPECT_THAT(merge.err, HasSubstr("is incomplete"));
  EXPECT_THAT(merge.err, HasSubstr("rerun that mpirun command with --resume"));  // Not one shard.
  EXPECT_FALSE(fs::exists(dir_ / "m" / "results.json"));
  // The finished trials are kept, each once with its files.
  const std::vector<std::map<std::string, WrittenTrial>> kept{WrittenTrials(rank_dirs[0]),
                                                              WrittenTrials(rank_dirs[1])};
  const std::size_t victim_kept = kept[static_cast<std::size_t>(victim)].size();
  ASSERT_GE(victim_kept, 1u);
  ASSERT_LT(victim_kept, 6u) << "all the killed rank's trials finished before the kill";

  run.push_back("--resume");
  ASSERT_TRUE(::atc::testing::MpirunSucceedsWithin(mpirun, 2, ATC_BINARY, run, dir_ / "resumed.txt",
                                                   kLimit));
  // The single process's results, trial files bit for bit ...
  EXPECT_EQ(ResultsWithoutWallClock(out / "results.json"),
            ResultsWithoutWallClock(single / "results.json"));
  const json merged = ReadJsonFile(out / "results.json");
  ASSERT_EQ(merged["trials"].size(), 12u);
  for (const auto& t : merged["trials"]) {
    for (const auto& f : t["files"]) {
      EXPECT_EQ(ReadFileToString(out / f.get<std::string>()),
                ReadFileToString(single / f.get<std::string>()))
          << f;
    }
  }
  // ... every rank's six trials once, the kept ones not run again: the killed
  // run's wall times, their files not rewritten.
  for (std::size_t r = 0; r < rank_dirs.size(); ++r) {
    const auto all = WrittenTrials(rank_dirs[r]);
    EXPECT_EQ(all.size(), 6u) << rank_dirs[r];
    ASSERT_NO_FATAL_FAILURE(::atc::testing::ExpectKeptTrialsNotRunAgain(all, kept[r]));
  }
}

TEST_F(ExperimentMpiCliTest, KilledRankLosesOnlyItsUnfinishedTrials) { KillRankThenResume(1); }

// Rank 0 is the one that prints the progress line and merges.
TEST_F(ExperimentMpiCliTest, KilledRankZeroLosesOnlyItsUnfinishedTrials) { KillRankThenResume(0); }

}  // namespace
}  // namespace atc
