// `mpirun -n 2 atc study` against one process: study.json bit for bit, each
// replicate's results.json (but wall-clock fields) and trial files, then
// --resume on the ranks' directories runs nothing again. CTest label mpi.
#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"

#include "utils/cli_runner.h"
#include "utils/tiny_experiment.h"

namespace atc {
namespace {

namespace fs = std::filesystem;
using ::atc::testing::ReadJsonFile;
using ::atc::testing::ResultsWithoutWallClock;
using ::atc::testing::RunUnderMpirun;
using nlohmann::json;
using ::testing::HasSubstr;

class StudyMpiCliTest : public ::atc::testing::MpirunScratchTest {
 protected:
  StudyMpiCliTest() : MpirunScratchTest("atc_study_mpi_cli", ATC_BINARY) {}
};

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

}  // namespace
}  // namespace atc
