#include "atc/reports/mode_statistics.h"

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/file_io.h"
#include "atc/reports/report.h"
#include "atc/reports/results.h"

#include "synthetic_results.h"

namespace atc::reports {
namespace {

using ::testing::HasSubstr;

std::string Trial(const std::string& geometry, int trial, const std::string& mode, double rms,
                  double min, double max) {
  return "{\"geometry\": \"" + geometry + "\", \"trial\": " + std::to_string(trial) +
         ", \"mode\": \"" + mode + "\", \"operator\": \"u\", \"seed\": 0, \"n\": 10, " +
         "\"rms_mm\": " + std::to_string(rms) +
         ", \"var_mm2\": 0, \"min_mm\": " + std::to_string(min) +
         ", \"max_mm\": " + std::to_string(max) + ", \"mean_mm\": 0}";
}

RunResults ExampleRun() {
  // Cuboid: PCM on trials 1..3, EM on 1..3, SM on trials 1 and 3 only.
  std::string t = "{\"toolkit_version\": \"0\", \"config\": {}, \"trials\": [";
  t += Trial("cuboid", 1, "PCM", 0.40, -1.0, 0.5) + ",";
  t += Trial("cuboid", 2, "PCM", 0.50, -1.2, 0.6) + ",";
  t += Trial("cuboid", 3, "PCM", 0.45, -0.9, 0.4) + ",";
  t += Trial("cuboid", 1, "EM", 0.30, -0.8, 0.5) + ",";
  t += Trial("cuboid", 2, "EM", 0.35, -0.7, 0.5) + ",";
  t += Trial("cuboid", 3, "EM", 0.20, -0.6, 0.3) + ",";
  t += Trial("cuboid", 1, "SM", 0.25, -0.5, 0.2) + ",";
  t += Trial("cuboid", 3, "SM", 0.15, -0.4, 0.3) + "]}";
  return ParseRunResults(t, "results.json");
}

TEST(ModeStatistics, SummariesAndPairsOverCommonTrials) {
  const ModeStatistics s = ComputeModeStatistics(ExampleRun());
  const ModeSummaryRow* pcm = nullptr;
  const ModeSummaryRow* sm = nullptr;
  for (const auto& r : s.summaries) {
    if (r.metric == "rms_mm" && r.mode == "PCM") pcm = &r;
    if (r.metric == "rms_mm" && r.mode == "SM") sm = &r;
  }
  ASSERT_NE(pcm, nullptr);
  ASSERT_NE(sm, nullptr);
  EXPECT_EQ(pcm->summary.n, 3);
  EXPECT_NEAR(pcm->summary.mean, 0.45, 1e-12);
  EXPECT_NEAR(pcm->summary.sd, 0.05, 1e-12);  // Deviations -0.05, 0.05, 0.
  // t_{0.975, 2} = 4.302652729749462 (mpmath), half width t * sd / sqrt(3).
  EXPECT_NEAR(pcm->summary.ci95_high - 0.45, 4.302652729749462 * 0.05 / std::sqrt(3.0), 1e-12);
  EXPECT_EQ(sm->summary.n, 2);
  // 3 metrics x 3 mode pairs.
  ASSERT_EQ(s.pairs.size(), 9u);
  for (const auto& p : s.pairs) {
    if (p.metric != "rms_mm") continue;
    if (p.mode_a == "PCM" && p.mode_b == "EM") {
      EXPECT_EQ(p.comparison.n, 3);
      EXPECT_NEAR(p.comparison.mean_difference, (0.10 + 0.15 + 0.25) / 3, 1e-12);
      EXPECT_EQ(p.comparison.wilcoxon_w, 6);           // All three differences positive.
      EXPECT_EQ(p.comparison.wilcoxon_p_value, 0.25);  // Exact: 2 / 2^3.
    }
    if (p.mode_b == "SM") {
      EXPECT_EQ(p.comparison.n, 2) << p.mode_a;  // Trial 2 has no SM.
    }
  }
}

TEST(ModeStatistics, CsvHasEmptyFieldsForUndefinedValues) {
  std::string t = "{\"toolkit_version\": \"0\", \"config\": {}, \"trials\": [";
  t += Trial("half_sphere", 1, "EM", 0.30, -0.8, 0.5) + "]}";
  const ModeStatistics s = ComputeModeStatistics(ParseRunResults(t, "results.json"));
  const std::string csv = ModeStatisticsCsv(s);
  EXPECT_THAT(csv, HasSubstr("kind,geometry,metric,mode,mode_b,n,mean,sd,ci95_low,ci95_high,"));
  // One trial: the SD and interval are undefined, so empty.
  EXPECT_THAT(csv, HasSubstr("summary,half_sphere,rms_mm,EM,,1,0.29999999999999999,,,,,,,,\n"));
  EXPECT_TRUE(s.pairs.empty());
  EXPECT_THAT(ModeStatisticsLatex(s), HasSubstr("\\label{tab:atc-mode-statistics}"));
}

TEST(ModeStatistics, ReportHasTheSectionAndTheFiles) {
  const auto dir = testing::MakeTempDir("atc-mode-statistics");
  testing::WriteSyntheticRun(dir, {});
  const ReportSummary summary = GenerateReport(dir);
  const std::string html = ReadFileToString(dir / "report.html");
  EXPECT_THAT(html, HasSubstr("<h2 id=\"statistics\">Statistics across trials and users</h2>"));
  EXPECT_THAT(html, HasSubstr("Paired comparisons (cuboid)"));
  for (const char* f : {"statistics.md", "statistics.csv", "statistics.tex"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  }
  EXPECT_THAT(ReadFileToString(dir / "statistics.md"), HasSubstr("| delta_rms | PCM - EM |"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace atc::reports
