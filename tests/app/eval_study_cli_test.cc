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

TEST_F(EvalStudyCliTest, ScanMeshVolumesAppearInTheReportPerTrialAndMode) {
  // Cloud and meshes in K (no fiducials): a flat floor at the plan's z = -15;
  // the meshes a 28 x 28 mm floor milled 0.5 mm (EM) and 0.25 mm (PCM) too
  // deep, overcut = area * depth; SM without a mesh.
  std::string cloud = "x_mm,y_mm,z_mm\n";
  for (int i = -9; i <= 9; i += 2) {
    for (int j = -9; j <= 9; j += 2) {
      cloud += std::to_string(i) + "," + std::to_string(j) + ",-15\n";
    }
  }
  WriteFileAtomically(dir_ / "cloud.csv", cloud);
  for (const auto& [name, z] :
       {std::pair<std::string, std::string>{"em.obj", "-15.5"}, {"pcm.obj", "-15.25"}}) {
    WriteFileAtomically(dir_ / name, "v -14 -14 " + z + "\nv 14 -14 " + z + "\nv 14 14 " + z +
                                         "\nv -14 14 " + z + "\nf 1 2 3\nf 1 3 4\n");
  }
  WriteFileAtomically(dir_ / "m.csv",
                      "user,mode,geometry,trial,cloud,fiducials,scan_mesh\n"
                      "u,EM,cuboid,1,cloud.csv,,em.obj\n"
                      "u,PCM,cuboid,1,cloud.csv,,pcm.obj\n"
                      "u,SM,cuboid,1,cloud.csv,,\n");
  const auto r = Atc({"eval", "study", (dir_ / "m.csv").string(), "--out", (dir_ / "o").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string html = ReadFileToString(dir_ / "o" / "report.html");
  EXPECT_THAT(html, HasSubstr("id=\"volumes\""));
  EXPECT_THAT(html, HasSubstr("<td class=\"mode EM\">EM</td><td>392.00</td><td>0.00</td>"));
  EXPECT_THAT(html, HasSubstr("<td class=\"mode PCM\">PCM</td><td>196.00</td><td>0.00</td>"));
  // The trial without a mesh: missing, not 0.
  EXPECT_THAT(html, HasSubstr("<td class=\"mode SM\">SM</td><td>&ndash;</td><td>&ndash;</td>"));
  // Means per mode over the trials with a mesh; none for SM.
  EXPECT_THAT(html, HasSubstr("<td class=\"mode EM\">EM</td><td>1</td><td>392.00</td>"));
  EXPECT_THAT(html, HasSubstr("<td class=\"mode SM\">SM</td><td>0</td><td>&ndash;</td>"));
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
