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

// In the wording of every reader of ATC's JSON files: the file, the field's
// place in the document, what it expects and what it found.
TEST(StudyReportTest, MalformedFieldsAreNamed) {
  json bad = Study();
  bad["cells"][1]["ci95_low_mm"] = "low";
  EXPECT_THAT([&] { StudyForestPlotSvg(bad.dump(), "s.json"); },
              ::testing::ThrowsMessage<Error>(::testing::StrEq(
                  "s.json: field 'cells[1].ci95_low_mm': expected a finite number, got 'low'")));
  bad = Study();
  bad.erase("cells");
  EXPECT_THAT([&] { StudyForestPlotSvg(bad.dump(), "s.json"); },
              ::testing::ThrowsMessage<Error>(::testing::StrEq("s.json: missing field 'cells'")));
  EXPECT_THAT([&] { StudyForestPlotSvg("[1]", "s.json"); },
              ::testing::ThrowsMessage<Error>(::testing::StrEq(
                  "s.json: expected a JSON object at the top level, found an array")));
  EXPECT_THAT([&] { WriteStudyReport(fs::temp_directory_path() / "atc_no_such_study_dir"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("study.json: not found")));
}

// Every table's fields, read from study.json on disk: one edit at a time,
// each refused naming study.json and the field.
TEST(StudyReportTest, MalformedTableFieldsOfTheFileAreNamed) {
  const fs::path dir =
      fs::temp_directory_path() / ("atc_study_report_bad_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string file = (dir / "study.json").string();
  const struct {
    const char* path;  // JSON pointer of the edited field.
    json value;        // null with erase: the field removed.
    bool erase;
    std::string message;  // After "<file>: ".
  } cases[] = {
      {"/orderings/0/steps/0/higher", nullptr, true,
       "missing field 'orderings[0].steps[0].higher'"},
      {"/orderings/0/steps/0/t", "2", false,
       "field 'orderings[0].steps[0].t': expected a finite number, got '2'"},
      {"/orderings/0/steps", 1, false,
       "field 'orderings[0].steps': expected an array of objects, got 1"},
      {"/orderings/0/fraction", nullptr, true, "missing field 'orderings[0].fraction'"},
      {"/trials/0/trial", 1.5, false,
       "field 'trials[0].trial': expected an integer in [-2147483648, 2147483647], got 1.5"},
      {"/trials/0/operator", json::array(), false,
       "field 'trials[0].operator': expected a string, got an array"},
      {"/trials/0/paper_rms_mm", true, false,
       "field 'trials[0].paper_rms_mm': expected a finite number, got true"},
      {"/cells/0/replicate_means_mm", 2, false,
       "field 'cells[0].replicate_means_mm': expected an array, got 2"},
      {"/config/name", 3, false, "field 'config.name': expected a string, got 3"},
  };
  for (const auto& k : cases) {
    json j = Study();
    const json::json_pointer p(k.path);
    if (k.erase) {
      j.at(p.parent_pointer()).erase(p.back());
    } else {
      j.at(p) = k.value;
    }
    WriteFileAtomically(dir / "study.json", j.dump());
    EXPECT_THAT([&] { WriteStudyReport(dir); },
                ::testing::ThrowsMessage<Error>(::testing::StrEq(file + ": " + k.message)));
    EXPECT_FALSE(fs::exists(dir / "study.html")) << k.path;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace atc::reports
