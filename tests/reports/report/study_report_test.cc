// study.html and its forest plot from a hand-written study.json: one marker
// per interval (ours filled, the paper's open), drawn where the axis puts
// its value; a missing paper interval is left out; malformed input is an
// error naming the file and field.
#include "atc/reports/study_report.h"

#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"

#include <unistd.h>

namespace atc::reports {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using ::testing::HasSubstr;

json Cell(const char* mode, double mean, double lo, double hi, json paper_mean) {
  return {{"geometry", "cuboid"},
          {"mode", mode},
          {"replicate_means_mm", {mean, mean}},
          {"mean_rms_mm", mean},
          {"sd_rms_mm", 0.01},
          {"ci95_low_mm", lo},
          {"ci95_high_mm", hi},
          {"paper_mean_mm", paper_mean},
          {"paper_ci95_low_mm", paper_mean.is_null() ? json(nullptr) : json(0.40)},
          {"paper_ci95_high_mm", paper_mean.is_null() ? json(nullptr) : json(0.55)},
          {"within_0_05_fraction", 0.5},
          {"unconverged_trials", 0}};
}

json Study() {
  return {{"config", {{"name", "demo"}}},
          {"cells", {Cell("PCM", 0.50, 0.45, 0.55, 0.47), Cell("EM", 0.40, 0.35, 0.45, nullptr)}},
          {"orderings",
           {{{"geometry", "cuboid"},
             {"order", "PCM > EM"},
             {"replicates", 2},
             {"fraction", 1.0},
             {"steps",
              {{{"higher", "PCM"},
                {"lower", "EM"},
                {"fraction", 1.0},
                {"mean_difference_mm", 0.1},
                {"sd_difference_mm", 0.0},
                {"t", nullptr},
                {"df", 1},
                {"p_value", nullptr},
                {"wilcoxon_p_value", nullptr}}}}}}},
          {"trials",
           {{{"geometry", "cuboid"},
             {"mode", "PCM"},
             {"trial", 1},
             {"operator", "experienced"},
             {"mean_rms_mm", 0.5},
             {"sd_rms_mm", 0.01},
             {"min_rms_mm", 0.49},
             {"max_rms_mm", 0.51},
             {"paper_rms_mm", 0.44}}}}};
}

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

// The numbers that follow each occurrence of `prefix`.
std::vector<double> Attributes(const std::string& text, const std::string& prefix) {
  std::vector<double> out;
  for (std::size_t p = text.find(prefix); p != std::string::npos; p = text.find(prefix, p + 1))
    out.push_back(std::stod(text.substr(p + prefix.size(), 16)));
  return out;
}

TEST(StudyReportTest, ForestPlotHasOneMarkerPerInterval) {
  const std::string svg = StudyForestPlotSvg(Study().dump(), "study.json");
  EXPECT_THAT(svg, HasSubstr("<svg"));
  EXPECT_EQ(Count(svg, "<circle"), 2u);  // Ours: PCM and EM.
  EXPECT_EQ(Count(svg, "<rect"), 1u);    // The paper: PCM only (EM has none).
  // Markers in order of value: EM 0.40 left of the paper's 0.47 left of PCM 0.50.
  const std::vector<double> cx = Attributes(svg, "<circle cx=\"");
  ASSERT_EQ(cx.size(), 2u);
  const std::vector<double> rx = Attributes(svg, "<rect x=\"");
  ASSERT_EQ(rx.size(), 1u);
  const double paper_x = rx[0] + 4.0;  // The square's centre.
  EXPECT_LT(cx[1], paper_x);
  EXPECT_LT(paper_x, cx[0]);
  // Linear axis: (0.50 - 0.47) / (0.47 - 0.40) of the distance.
  EXPECT_NEAR((cx[0] - paper_x) / (paper_x - cx[1]), 0.03 / 0.07, 0.02);
}

TEST(StudyReportTest, WritesThePageWithTablesAndPlot) {
  const fs::path dir =
      fs::temp_directory_path() / ("atc_study_report_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  WriteFileAtomically(dir / "study.json", Study().dump());
  const fs::path page = WriteStudyReport(dir);
  EXPECT_EQ(page, dir / "study.html");
  const std::string html = ReadFileToString(page);
  EXPECT_THAT(html, HasSubstr("Study demo"));
  EXPECT_THAT(html, HasSubstr("[0.450, 0.550]"));
  EXPECT_THAT(html, HasSubstr("PCM &gt; EM"));
  EXPECT_THAT(html, HasSubstr("experienced"));
  EXPECT_THAT(html, HasSubstr("<svg"));
  EXPECT_THAT(html, ::testing::Not(HasSubstr("<script")));
  EXPECT_THAT(html, ::testing::Not(HasSubstr("<link")));
  fs::remove_all(dir);
}

TEST(StudyReportTest, MalformedFieldsAreNamed) {
  json bad = Study();
  bad["cells"][1]["ci95_low_mm"] = "low";
  EXPECT_THAT([&] { StudyForestPlotSvg(bad.dump(), "s.json"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("s.json: cells[1]: field 'ci95_low_mm'")));
  bad = Study();
  bad.erase("cells");
  EXPECT_THAT([&] { StudyForestPlotSvg(bad.dump(), "s.json"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("field 'cells'")));
  EXPECT_THAT([&] { WriteStudyReport(fs::temp_directory_path() / "atc_no_such_study_dir"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("study.json: not found")));
}

}  // namespace
}  // namespace atc::reports
