// The semi-automatic mode (SAM, the paper's outlook, Sec. 4) in the reports:
// read from results.json, a row, box and statistic of its own wherever the
// paper's modes have one, without paper values; a run without SAM trials
// reports as before SAM was known.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/csv.h"
#include "atc/common/file_io.h"
#include "atc/datasets/reference_tables.h"
#include "atc/reports/mode_statistics.h"
#include "atc/reports/modes.h"
#include "atc/reports/report.h"
#include "atc/reports/results.h"

#include "synthetic_results.h"

namespace atc::reports {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

// Deviations of the SAM trials, chosen so that their statistics have closed
// forms: trial 1 {±0.1, ±0.2}: mean 0, var = rms^2 = 0.1 / 4 = 0.025, min -0.2,
// max 0.2; trial 2 {±0.1, ±0.3, 0}: mean 0, var = rms^2 = 0.2 / 5 = 0.04,
// min -0.3, max 0.3.
const std::vector<double> kSamDeviations[] = {{0.1, -0.1, 0.2, -0.2}, {0.3, 0.1, 0.0, -0.1, -0.3}};
const double kSamRms[] = {std::sqrt(0.025), 0.2};
const double kSamVar[] = {0.025, 0.04};
const double kSamMax[] = {0.2, 0.3};
const double kSamTime[] = {95.0, 105.0};

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line)) lines.push_back(line);
  return lines;
}

// The lines of `text` without those containing `drop`.
std::string Without(const std::string& text, const std::string& drop) {
  std::string out;
  for (const std::string& line : Lines(text)) {
    if (line.find(drop) == std::string::npos) out += line + "\n";
  }
  return out;
}

std::string CsvNumber(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

// Appends SAM trials 1 and 2 of the cuboid to dir/results.json, each with its
// deviations file (so the report's recomputation from the points checks them).
void AddSamTrials(const fs::path& dir) {
  nlohmann::json doc = nlohmann::json::parse(ReadFileToString(dir / "results.json"));
  for (int k = 0; k < 2; ++k) {
    const std::string csv_name = "trials/cuboid_t" + std::to_string(k + 1) + "_SAM_deviations.csv";
    std::string csv = "x_mm,y_mm,z_mm,d_mm\n";
    for (std::size_t i = 0; i < kSamDeviations[k].size(); ++i) {
      csv += FormatDouble(-10.0 + 5.0 * i) + "," + FormatDouble(2.0 * i) + ",-15," +
             FormatDouble(kSamDeviations[k][i]) + "\n";
    }
    WriteFileAtomically(dir / csv_name, csv);
    doc["trials"].push_back({{"geometry", "cuboid"},
                             {"trial", k + 1},
                             {"mode", "SAM"},
                             {"operator", "experienced"},
                             {"seed", 900 + k},
                             {"n", kSamDeviations[k].size()},
                             {"rms_mm", kSamRms[k]},
                             {"var_mm2", kSamVar[k]},
                             {"min_mm", -kSamMax[k]},
                             {"max_mm", kSamMax[k]},
                             {"mean_mm", 0.0},
                             {"milling_time_s", kSamTime[k]},
                             {"files", {{"deviations_csv", csv_name}}}});
  }
  WriteFileAtomically(dir / "results.json", doc.dump(2));
}

class SamModeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    without_ = testing::MakeTempDir("atc-sam-test-without");
    with_ = testing::MakeTempDir("atc-sam-test-with");
    const testing::SyntheticRunOptions options{
        .seed = 11, .geometries = {"cuboid"}, .trials = 2, .min_points = 200, .max_points = 400};
    trials_ = testing::WriteSyntheticRun(without_, options);
    testing::WriteSyntheticRun(with_, options);
    AddSamTrials(with_);
  }
  void TearDown() override {
    fs::remove_all(without_);
    fs::remove_all(with_);
  }
  // The synthetic trial of (mode, trial).
  const testing::SyntheticTrial& Synthetic(const std::string& mode, int trial) const {
    for (const auto& t : trials_) {
      if (t.mode == mode && t.trial == trial) return t;
    }
    throw std::runtime_error("no synthetic trial " + mode);
  }
  fs::path without_, with_;
  std::vector<testing::SyntheticTrial> trials_;
};

TEST(ReportModesTest, ThePapersOrderThenSam) {
  ASSERT_EQ(kReportModes.size(), 4u);
  EXPECT_EQ(ReportModeList(), "PCM, EM, SM, SAM");
  EXPECT_EQ(ReportModeNames(), (std::vector<std::string>{"PCM", "EM", "SM", "SAM"}));
  for (std::size_t i = 0; i < kReportModes.size(); ++i) {
    EXPECT_EQ(ReportModeOrder(kReportModes[i].name), i);
    EXPECT_EQ(FindReportMode(kReportModes[i].name), &kReportModes[i]);
  }
  EXPECT_EQ(FindReportMode("sam"), nullptr);  // results.json spells modes exactly.
  EXPECT_EQ(ReportModeOrder("XM"), kReportModes.size());
  // Colours as the report has always drawn the paper's modes; SAM's is its own.
  EXPECT_STREQ(ReportModeColour("PCM"), "#d95f02");
  EXPECT_STREQ(ReportModeColour("EM"), "#1b9e77");
  EXPECT_STREQ(ReportModeColour("SM"), "#7570b3");
  std::set<std::string> colours;
  for (const ReportMode& m : kReportModes) colours.insert(m.colour);
  EXPECT_EQ(colours.size(), kReportModes.size());
}

// in_paper against the paper's own tables: exactly the modes they have rows of.
TEST(ReportModesTest, InPaperIsTheModesOfThePapersTables) {
  std::set<std::string> paper;
  for (const char* g : {"cuboid", "half_sphere"}) {
    for (const auto& row : datasets::PaperReferenceTable(g).rows) paper.insert(row.mode);
  }
  for (const ReportMode& m : kReportModes)
    EXPECT_EQ(m.in_paper, paper.count(m.name) == 1) << m.name;
  EXPECT_EQ(paper.size(), 3u);
}

TEST_F(SamModeTest, SamTrialsAreRead) {
  const RunResults run = LoadRunResults(with_ / "results.json");
  int sam = 0;
  for (const TrialResult& t : run.trials) {
    if (t.mode != "SAM") continue;
    EXPECT_EQ(t.n, static_cast<std::int64_t>(kSamDeviations[sam].size()));
    EXPECT_DOUBLE_EQ(t.rms_mm, kSamRms[sam]);
    ++sam;
  }
  EXPECT_EQ(sam, 2);
}

TEST_F(SamModeTest, TablesHaveASamRowWithoutPaperValues) {
  const ReportSummary summary = GenerateReport(with_);
  // The SAM statistics agree with their points (else a warning naming the trial).
  for (const std::string& w : summary.warnings) EXPECT_THAT(w, Not(HasSubstr("SAM")));
  const std::vector<std::string> csv = Lines(ReadFileToString(with_ / "tables.csv"));
  // Cuboid trials 1, 2: PCM, EM, SM, SAM of the run; trial 3: the paper's PCM,
  // EM, SM only; then the paper's 9 rows of the half sphere.
  ASSERT_EQ(csv.size(), 1u + 4u + 4u + 3u + 9u);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(csv[1 + 4 * k + 2].rfind("cuboid," + std::to_string(k + 1) + ",SM,", 0), 0u);
    EXPECT_EQ(csv[1 + 4 * k + 3], "cuboid," + std::to_string(k + 1) + ",SAM," +
                                      std::to_string(kSamDeviations[k].size()) + "," +
                                      CsvNumber(kSamRms[k]) + "," + CsvNumber(kSamVar[k]) + "," +
                                      CsvNumber(-kSamMax[k]) + "," + CsvNumber(kSamMax[k]) +
                                      ",0,," + CsvNumber(kSamTime[k]) + ",,,,,");
  }
  EXPECT_EQ(csv[9].rfind("cuboid,3,PCM,,,,,,,,,", 0), 0u);
  const std::string md = ReadFileToString(with_ / "tables.md");
  EXPECT_THAT(md, HasSubstr("| 1 | SAM | 4 | 0.158 | 0.0250 | -0.200 | 0.200 | 0.000 | - | 95.0 | "
                            "- | - | - | - | - |\n"));
  EXPECT_THAT(md, HasSubstr("| 2 | SAM | 5 | 0.200 | 0.0400 | -0.300 | 0.300 | 0.000 | - | "
                            "105.0 | - | - | - | - | - |\n"));
  EXPECT_THAT(ReadFileToString(with_ / "tables.tex"),
              HasSubstr("1 & SAM & 4 & 0.158 & 0.0250 & $-0.200$ & 0.200 & 0.000 & -- & 95.0 & "
                        "-- & -- & -- & -- & -- \\\\\n"));
  // The page: the mean over SAM's two trials, dashes (not 0) for the paper's.
  const std::string html = ReadFileToString(with_ / "report.html");
  char mean_rms[32];
  std::snprintf(mean_rms, sizeof(mean_rms), "%.3f", (kSamRms[0] + kSamRms[1]) / 2);
  EXPECT_THAT(html,
              HasSubstr(std::string("<td class=\"mode SAM\">SAM</td><td>2</td><td>") + mean_rms +
                        "</td><td>-0.250</td><td>0.250</td><td>&ndash;</td><td>&ndash;</"
                        "td><td>&ndash;</td><td>&ndash;</td></tr>"));
  EXPECT_THAT(html, HasSubstr("td.SM{color:#7570b3}td.SAM{color:#e7298a}\n"));
  EXPECT_THAT(html, HasSubstr("SAM is the semi-automatic mode of the paper's outlook"));
}

TEST_F(SamModeTest, FiguresHaveASamBoxAndMapColumn) {
  GenerateReport(with_);
  const fs::path gp = with_ / "figures" / "gnuplot";
  // The boxes: SAM's points exactly, in SAM's colour, after SM within each trial.
  std::string box_data = ReadFileToString(gp / "fig12_cuboid_boxplot_t2_SAM.dat");
  EXPECT_EQ(Lines(box_data).size(), 1u + kSamDeviations[1].size());
  const std::string box = ReadFileToString(gp / "fig12_cuboid_boxplot.gp");
  EXPECT_THAT(box, HasSubstr("\"SM\" 3, \"SAM\" 4, \"PCM\" 6, \"EM\" 7, \"SM\" 8, \"SAM\" 9)"));
  EXPECT_THAT(box, HasSubstr("\"fig12_cuboid_boxplot_t1_SAM.dat\" using (4):1 lc rgb \"#e7298a\""));
  const std::string maps = ReadFileToString(gp / "fig11_cuboid_deviation_maps.gp");
  EXPECT_THAT(maps, HasSubstr("set title \"Trial 2, SAM\""));
  EXPECT_THAT(maps, HasSubstr("set size ratio -1 0.22,"));  // Four columns of 0.88 / 4.
}

TEST_F(SamModeTest, StatisticsCompareSamWithTheOtherModes) {
  const ModeStatistics s = ComputeModeStatistics(LoadRunResults(with_ / "results.json"));
  const ModeSummaryRow* sam = nullptr;
  for (const auto& r : s.summaries) {
    if (r.metric == "rms_mm" && r.mode == "SAM") sam = &r;
  }
  ASSERT_NE(sam, nullptr);
  EXPECT_EQ(sam->summary.n, 2);
  EXPECT_NEAR(sam->summary.mean, (kSamRms[0] + kSamRms[1]) / 2, 1e-12);
  // Per metric: the paper's three pairs, then PCM-SAM, EM-SAM, SM-SAM, each
  // after its first mode's other pairs.
  std::vector<std::string> rms_pairs;
  for (const auto& p : s.pairs) {
    if (p.metric != "rms_mm") continue;
    rms_pairs.push_back(p.mode_a + "-" + p.mode_b);
    if (p.mode_b != "SAM") continue;
    EXPECT_EQ(p.comparison.n, 2) << p.mode_a;
    const double expected =
        (Synthetic(p.mode_a, 1).rms_mm - kSamRms[0] + Synthetic(p.mode_a, 2).rms_mm - kSamRms[1]) /
        2;
    EXPECT_NEAR(p.comparison.mean_difference, expected, 1e-12) << p.mode_a;
  }
  EXPECT_EQ(rms_pairs,
            (std::vector<std::string>{"PCM-EM", "PCM-SM", "PCM-SAM", "EM-SM", "EM-SAM", "SM-SAM"}));
}

// Without SAM trials nothing mentions SAM, and with them every written table
// is the one without plus its SAM lines (the paper's rows are untouched).
TEST_F(SamModeTest, ARunWithoutSamIsUnchanged) {
  GenerateReport(without_);
  GenerateReport(with_);
  const auto read = [](const fs::path& dir, const char* name) {
    return ReadFileToString(dir / name);
  };
  for (const char* name : {"tables.md", "tables.csv", "tables.tex", "statistics.md",
                           "statistics.csv", "statistics.tex", "report.html"}) {
    EXPECT_THAT(read(without_, name), Not(HasSubstr("SAM"))) << name;
  }
  EXPECT_EQ(Without(read(with_, "tables.csv"), ",SAM,"), read(without_, "tables.csv"));
  EXPECT_EQ(Without(read(with_, "tables.md"), "| SAM |"), read(without_, "tables.md"));
  EXPECT_EQ(Without(read(with_, "tables.tex"), " & SAM & "), read(without_, "tables.tex"));
  EXPECT_EQ(Without(read(with_, "statistics.csv"), "SAM"), read(without_, "statistics.csv"));
  EXPECT_EQ(Without(read(with_, "statistics.md"), "SAM"), read(without_, "statistics.md"));
  // The page's mode colours are those it has always had.
  EXPECT_THAT(read(without_, "report.html"),
              HasSubstr("\ntd.mode{font-weight:bold;text-align:left}td.PCM{color:#d95f02}td.EM{"
                        "color:#1b9e77}td.SM{color:#7570b3}\ntable.trials td{"));
  const fs::path gp = without_ / "figures" / "gnuplot";
  for (const char* stem : {"fig12_cuboid_boxplot", "fig11_cuboid_deviation_maps"}) {
    EXPECT_THAT(ReadFileToString(gp / (std::string(stem) + ".gp")), Not(HasSubstr("SAM"))) << stem;
  }
}

}  // namespace
}  // namespace atc::reports
