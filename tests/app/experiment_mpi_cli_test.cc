// `mpirun -n 2 atc experiment` against one process: the merged results.json
// (but wall-clock fields) and the trial files bit for bit, then --resume on
// the ranks' directories runs nothing again. CTest label mpi.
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

class ExperimentMpiCliTest : public ::atc::testing::MpirunScratchTest {
 protected:
  ExperimentMpiCliTest() : MpirunScratchTest("atc_mpi_cli", ATC_BINARY) {}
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

}  // namespace
}  // namespace atc
