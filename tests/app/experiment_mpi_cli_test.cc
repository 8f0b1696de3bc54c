// `mpirun -n 2 atc experiment` against one process: the merged results.json
// (but wall-clock fields) and the trial files bit for bit, then --resume on
// the ranks' directories runs nothing again. CTest label mpi.
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "atc/common/file_io.h"

#include <unistd.h>

#if defined(__SANITIZE_ADDRESS__)
#define ATC_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define ATC_TEST_SANITIZED 1
#endif
#endif

namespace atc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;

constexpr const char* kTinyConfig =
    R"({"name": "tiny", "geometries": ["cuboid", "half_sphere"], "modes": ["PCM", "EM"],
        "trials": 1, "min_points": 200, "max_points": 200, "resolution_mm": 0.2,
        "rate_hz": 250})";

json Results(const fs::path& dir) { return json::parse(ReadFileToString(dir / "results.json")); }

std::string WithoutWallClock(const fs::path& dir) {
  json j = Results(dir);
  for (auto& t : j.at("trials")) t.erase("wall_time_s");
  return j.dump(1);
}

int Shell(const std::string& cmd, const fs::path& log) {
  const int status = std::system((cmd + " >'" + log.string() + "' 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(ExperimentMpiCliTest, TwoRanksWriteTheSingleProcessResults) {
#ifdef ATC_TEST_SANITIZED
  GTEST_SKIP() << "OpenMPI's runtime leaks at exit, which LeakSanitizer reports";
#endif
  const fs::path dir = fs::temp_directory_path() / ("atc_mpi_cli_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  WriteFileAtomically(dir / "tiny.json", kTinyConfig);
  const std::string atc = std::string("'") + ATC_BINARY + "' ";
  const std::string config = (dir / "tiny.json").string();
  const fs::path single = dir / "single", ranks = dir / "ranks";
  ASSERT_EQ(
      Shell(atc + "experiment " + config + " --out " + single.string() + " --no-report --jobs 1",
            dir / "single.log"),
      0)
      << ReadFileToString(dir / "single.log");
  const std::string mpirun = "mpirun --allow-run-as-root --oversubscribe -n 2 " + atc +
                             "experiment " + config + " --out " + ranks.string() + " --no-report";
  ASSERT_EQ(Shell(mpirun, dir / "mpi.log"), 0) << ReadFileToString(dir / "mpi.log");
  EXPECT_THAT(ReadFileToString(dir / "mpi.log"), HasSubstr("4 trials on 2 ranks"));
  EXPECT_EQ(WithoutWallClock(ranks), WithoutWallClock(single));
  const json merged = Results(ranks);
  ASSERT_EQ(merged["trials"].size(), 4u);
  for (const auto& t : merged["trials"]) {
    for (const auto& f : t["files"]) {
      EXPECT_EQ(ReadFileToString(ranks / f.get<std::string>()),
                ReadFileToString(single / f.get<std::string>()))
          << f;
    }
  }
  // Each rank kept its two trials: --resume runs none again (same wall times).
  ASSERT_EQ(Shell(mpirun + " --resume", dir / "resume.log"), 0)
      << ReadFileToString(dir / "resume.log");
  EXPECT_EQ(Results(ranks).dump(), merged.dump());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace atc
