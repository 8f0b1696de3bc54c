// Runs the built `atc eval study`: the example study end to end (results.json,
// tables, statistics, report), and its exit codes (2 bad usage, 1 failed work
// naming the manifest line).
#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"

#include "utils/cli_runner.h"

namespace atc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class EvalStudyCliTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTestScratchDir("atc_eval_study"); }
  void TearDown() override { fs::remove_all(dir_); }
  testing::CliResult Atc(const std::vector<std::string>& args) {
    return testing::RunProgram(ATC_BINARY, args);
  }
  fs::path dir_;
};

TEST_F(EvalStudyCliTest, ExampleStudyWritesResultsTablesStatisticsAndReport) {
  const fs::path ex = dir_ / "example";
  const auto w = Atc({"eval", "study", "--write-example", ex.string(), "--points", "150"});
  ASSERT_EQ(w.code, 0) << w.err;
  const auto r =
      Atc({"eval", "study", (ex / "manifest.csv").string(), "--out", (dir_ / "out").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("study: 36 trials evaluated"));
  for (const char* f : {"results.json", "tables.md", "tables.csv", "tables.tex", "statistics.md",
                        "statistics.csv", "statistics.tex", "report.html"}) {
    EXPECT_TRUE(fs::exists(dir_ / "out" / f)) << f;
  }
  const auto j = nlohmann::json::parse(ReadFileToString(dir_ / "out" / "results.json"));
  EXPECT_EQ(j.at("config").at("kind"), "scan_study");
  EXPECT_EQ(j.at("trials").size(), 36u);
  const std::string html = ReadFileToString(dir_ / "out" / "report.html");
  EXPECT_THAT(html, HasSubstr("id=\"statistics\""));
  EXPECT_THAT(html, HasSubstr("id=\"surfaces\""));
}

TEST_F(EvalStudyCliTest, ExitCodes) {
  EXPECT_EQ(Atc({"eval", "study", "m.csv"}).code, 2);  // No --out.
  WriteFileAtomically(dir_ / "m.csv",
                      "user,mode,geometry,trial,cloud,fiducials\nu,EM,cuboid,1,missing.csv,\n");
  const auto r = Atc({"eval", "study", (dir_ / "m.csv").string(), "--out", (dir_ / "o").string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("m.csv:2: "));
  EXPECT_THAT(r.err, HasSubstr("missing.csv"));
  EXPECT_FALSE(fs::exists(dir_ / "o" / "results.json"));
}

}  // namespace
}  // namespace atc
