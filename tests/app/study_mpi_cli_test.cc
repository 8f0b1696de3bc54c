// `mpirun -n 2 atc study` against one process: study.json bit for bit, each
// replicate's results.json (but wall-clock fields) and trial files, then
// --resume on the ranks' directories runs nothing again; and a rank killed
// (SIGKILL) part way: the finished trials are kept, no study.json, and
// --resume runs exactly the others. CTest label mpi.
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

class StudyMpiCliTest : public ::atc::testing::MpirunScratchTest {
 protected:
  StudyMpiCliTest() : MpirunScratchTest("atc_study_mpi_cli", ATC_BINARY) {}
};

// Every trial of a study directory's replicates, by "<replicate>:geometry mode trial".
std::map<std::string, WrittenTrial> StudyTrials(const fs::path& dir, int replicates) {
  std::map<std::string, WrittenTrial> all;
  for (int k = 1; k <= replicates; ++k) {
    for (const auto& [key, t] : WrittenTrials(dir / ("replicate-" + std::to_string(k))))
      all.emplace(std::to_string(k) + ":" + key, t);
  }
  return all;
}

TEST_F(StudyMpiCliTest, TwoRanksWriteTheSingleProcessStudy) {
  // Two replicates of two cuboid trials: four trials, two per rank.
  WriteFileAtomically(dir_ / "tiny.json",
                      ::atc::testing::TinyExperimentConfig("tiny", {"cuboid"}, {"PCM", "SM"}));
  const std::vector<std::string> study{"study", (dir_ / "tiny.json").string(), "--replicates", "2"};
  const fs::path single = dir_ / "single", ranks = dir_ / "ranks";
  std::vector<std::string> one_process = study;
  one_process.insert(one_process.end(), {"--out", single.string(), "--no-report", "--jobs", "1"});
  const auto one = ::atc::testing::RunProgram(ATC_BINARY, one_process);
  ASSERT_EQ(one.code, 0) << one.err;
  std::vector<std::string> on_ranks = study;
  on_ranks.insert(on_ranks.end(), {"--out", ranks.string(), "--no-report"});
  const auto mpi = RunUnderMpirun(2, ATC_BINARY, on_ranks);
  ASSERT_EQ(mpi.code, 0) << mpi.out << mpi.err;
  const std::string log = mpi.out + mpi.err;
  EXPECT_THAT(log, HasSubstr("2 replicates, 4 trials on 2 ranks"));
  EXPECT_THAT(log, HasSubstr("2 ranks: 4/4 trials"));
  EXPECT_THAT(log, HasSubstr("PCM > SM"));
  const std::string study_json = ReadFileToString(ranks / "study.json");
  EXPECT_EQ(study_json, ReadFileToString(single / "study.json"));
  for (const char* rep : {"replicate-1", "replicate-2"}) {
    EXPECT_EQ(ResultsWithoutWallClock(ranks / rep / "results.json"),
              ResultsWithoutWallClock(single / rep / "results.json"))
        << rep;
    const json merged = ReadJsonFile(ranks / rep / "results.json");
    ASSERT_EQ(merged.at("trials").size(), 2u) << rep;
    for (const auto& t : merged.at("trials")) {
      for (const auto& f : t.at("files")) {
        EXPECT_EQ(ReadFileToString(ranks / rep / f.get<std::string>()),
                  ReadFileToString(single / rep / f.get<std::string>()))
            << rep << " " << f;
      }
    }
  }
  // Each rank kept its two trials: --resume runs none again (same wall times).
  const std::string before = ReadFileToString(ranks / "replicate-1" / "results.json") +
                             ReadFileToString(ranks / "replicate-2" / "results.json");
  on_ranks.push_back("--resume");
  const auto again = RunUnderMpirun(2, ATC_BINARY, on_ranks);
  ASSERT_EQ(again.code, 0) << again.out << again.err;
  EXPECT_EQ(ReadFileToString(ranks / "replicate-1" / "results.json") +
                ReadFileToString(ranks / "replicate-2" / "results.json"),
            before);
  EXPECT_EQ(ReadFileToString(ranks / "study.json"), study_json);
}

// Two replicates of six cuboid trials, six a rank; rank 1 is killed after its
// first finished trial, then the same command resumes with the same -n.
TEST_F(StudyMpiCliTest, KilledRankLosesOnlyItsUnfinishedTrials) {
  constexpr std::chrono::seconds kLimit{300};  // Only a hang reaches it.
  WriteFileAtomically(dir_ / "six.json", ::atc::testing::TinyExperimentConfig(
                                             "six", {"cuboid"}, {"PCM", "EM", "SM"}, 2));
  const std::vector<std::string> study{
      "study", (dir_ / "six.json").string(), "--replicates", "2", "--no-report", "--jobs", "1"};
  const fs::path single = dir_ / "single", out = dir_ / "ranks";
  std::vector<std::string> one_process = study;
  one_process.insert(one_process.end(), {"--out", single.string()});
  const auto one = ::atc::testing::RunProgram(ATC_BINARY, one_process);
  ASSERT_EQ(one.code, 0) << one.err;
  const std::string mpirun = ::atc::testing::FindMpirun();
  ASSERT_FALSE(mpirun.empty()) << "mpirun not found on PATH";
  std::vector<std::string> run = study;
  run.insert(run.end(), {"--out", out.string()});
  const std::vector<fs::path> rank_dirs{out / "ranks" / "1_of_2", out / "ranks" / "2_of_2"};
  {
    ::atc::testing::BackgroundProcess job(
        mpirun, ::atc::testing::MpirunArguments(2, ATC_BINARY, run), dir_ / "killed.txt");
    const pid_t victim = job.RankPid(ATC_BINARY, 1, kLimit);
    const pid_t survivor = job.RankPid(ATC_BINARY, 0, kLimit);
    ASSERT_GT(victim, 0) << ReadFileToString(dir_ / "killed.txt");
    ASSERT_GT(survivor, 0) << ReadFileToString(dir_ / "killed.txt");
    ASSERT_TRUE(job.WaitUntil([&] { return !StudyTrials(rank_dirs[1], 2).empty(); }, kLimit))
        << ReadFileToString(dir_ / "killed.txt");
    ASSERT_EQ(::kill(victim, SIGKILL), 0);
    const auto code = job.Wait(kLimit);
    ASSERT_TRUE(code.has_value()) << "mpirun still running after rank 1 was killed";
    EXPECT_NE(*code, 0);
    ASSERT_TRUE(::atc::testing::WaitUntilGone(survivor, kLimit)) << "rank 0 outlived mpirun";
  }
  // Nothing looks complete: no study.json, no merged replicate.
  EXPECT_FALSE(fs::exists(out / "study.json"));
  EXPECT_FALSE(fs::exists(out / "replicate-1" / "results.json"));
  EXPECT_FALSE(fs::exists(out / "replicate-2" / "results.json"));
  const std::vector<std::map<std::string, WrittenTrial>> kept{StudyTrials(rank_dirs[0], 2),
                                                              StudyTrials(rank_dirs[1], 2)};
  ASSERT_GE(kept[1].size(), 1u);
  ASSERT_LT(kept[1].size(), 6u) << "all the killed rank's trials finished before the kill";

  run.push_back("--resume");
  ASSERT_TRUE(::atc::testing::MpirunSucceedsWithin(mpirun, 2, ATC_BINARY, run, dir_ / "resumed.txt",
                                                   kLimit));
  EXPECT_EQ(ReadFileToString(out / "study.json"), ReadFileToString(single / "study.json"));
  for (const char* rep : {"replicate-1", "replicate-2"}) {
    EXPECT_EQ(ResultsWithoutWallClock(out / rep / "results.json"),
              ResultsWithoutWallClock(single / rep / "results.json"))
        << rep;
    const json merged = ReadJsonFile(out / rep / "results.json");
    for (const auto& t : merged.at("trials")) {
      for (const auto& f : t.at("files")) {
        EXPECT_EQ(ReadFileToString(out / rep / f.get<std::string>()),
                  ReadFileToString(single / rep / f.get<std::string>()))
            << rep << " " << f;
      }
    }
  }
  // Every rank's six trials once; the kept ones not run again.
  for (std::size_t r = 0; r < rank_dirs.size(); ++r) {
    const auto all = StudyTrials(rank_dirs[r], 2);
    EXPECT_EQ(all.size(), 6u) << rank_dirs[r];
    ASSERT_NO_FATAL_FAILURE(::atc::testing::ExpectKeptTrialsNotRunAgain(all, kept[r]));
  }
}

}  // namespace
}  // namespace atc
