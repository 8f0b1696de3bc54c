// `mpirun -n 2 atc study` against one process: study.json bit for bit, each
// replicate's results.json (but wall-clock fields) and trial files, then
// --resume on the ranks' directories runs nothing again. CTest label mpi.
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

// Two replicates of two cuboid trials: four trials, two per rank.
constexpr const char* kTinyConfig =
    R"({"name": "tiny", "geometries": ["cuboid"], "modes": ["PCM", "SM"],
        "trials": 1, "min_points": 200, "max_points": 200, "resolution_mm": 0.2,
        "rate_hz": 250})";

json ReadJson(const fs::path& path) { return json::parse(ReadFileToString(path)); }

std::string WithoutWallClock(const fs::path& results_json) {
  json j = ReadJson(results_json);
  for (auto& t : j.at("trials")) t.erase("wall_time_s");
  return j.dump(1);
}

int Shell(const std::string& cmd, const fs::path& log) {
  const int status = std::system((cmd + " >'" + log.string() + "' 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(StudyMpiCliTest, TwoRanksWriteTheSingleProcessStudy) {
#ifdef ATC_TEST_SANITIZED
  GTEST_SKIP() << "OpenMPI's runtime leaks at exit, which LeakSanitizer reports";
#endif
  const fs::path dir =
      fs::temp_directory_path() / ("atc_study_mpi_cli_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  WriteFileAtomically(dir / "tiny.json", kTinyConfig);
  const std::string atc = std::string("'") + ATC_BINARY + "' ";
  const std::string study = "study " + (dir / "tiny.json").string() + " --replicates 2";
  const fs::path single = dir / "single", ranks = dir / "ranks";
  ASSERT_EQ(Shell(atc + study + " --out " + single.string() + " --no-report --jobs 1",
                  dir / "single.log"),
            0)
      << ReadFileToString(dir / "single.log");
  const std::string mpirun = "mpirun --allow-run-as-root --oversubscribe -n 2 " + atc + study +
                             " --out " + ranks.string() + " --no-report";
  ASSERT_EQ(Shell(mpirun, dir / "mpi.log"), 0) << ReadFileToString(dir / "mpi.log");
  const std::string log = ReadFileToString(dir / "mpi.log");
  EXPECT_THAT(log, HasSubstr("2 replicates, 4 trials on 2 ranks"));
  EXPECT_THAT(log, HasSubstr("2 ranks: 4/4 trials"));
  EXPECT_THAT(log, HasSubstr("PCM > SM"));
  const std::string study_json = ReadFileToString(ranks / "study.json");
  EXPECT_EQ(study_json, ReadFileToString(single / "study.json"));
  for (const char* rep : {"replicate-1", "replicate-2"}) {
    EXPECT_EQ(WithoutWallClock(ranks / rep / "results.json"),
              WithoutWallClock(single / rep / "results.json"))
        << rep;
    const json merged = ReadJson(ranks / rep / "results.json");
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
  ASSERT_EQ(Shell(mpirun + " --resume", dir / "resume.log"), 0)
      << ReadFileToString(dir / "resume.log");
  EXPECT_EQ(ReadFileToString(ranks / "replicate-1" / "results.json") +
                ReadFileToString(ranks / "replicate-2" / "results.json"),
            before);
  EXPECT_EQ(ReadFileToString(ranks / "study.json"), study_json);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace atc
