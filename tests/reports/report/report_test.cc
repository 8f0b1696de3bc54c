#include "atc/reports/report.h"

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"
#include "atc/common/version.h"
#include "atc/datasets/reference_tables.h"

#include "synthetic_results.h"
#include "utils/error_of.h"

namespace atc::reports {
namespace {

namespace fs = std::filesystem;
using ::atc::testing::ErrorOf;
using ::testing::HasSubstr;
using ::testing::Not;

const char* kStems[] = {"fig12_cuboid_boxplot", "fig13_half_sphere_boxplot",
                        "fig11_cuboid_deviation_maps", "fig11_half_sphere_deviation_maps"};

std::string Base64Decode(const std::string& in) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::string out;
  unsigned buffer = 0;
  int bits = 0;
  for (char c : in) {
    if (c == '=') break;
    const int v = value(c);
    if (v < 0) ADD_FAILURE() << "bad base64 character " << static_cast<int>(c);
    buffer = (buffer << 6) | static_cast<unsigned>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>((buffer >> bits) & 0xff);
    }
  }
  return out;
}

// Width and height from a PNG's IHDR chunk, or {0, 0} if it is not a PNG.
std::pair<std::uint32_t, std::uint32_t> PngSize(const std::string& b) {
  if (b.size() < 24 || b.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || b.compare(12, 4, "IHDR") != 0) {
    return {0, 0};
  }
  auto be32 = [&](std::size_t o) {
    return (static_cast<std::uint32_t>(static_cast<unsigned char>(b[o])) << 24) |
           (static_cast<std::uint32_t>(static_cast<unsigned char>(b[o + 1])) << 16) |
           (static_cast<std::uint32_t>(static_cast<unsigned char>(b[o + 2])) << 8) |
           static_cast<std::uint32_t>(static_cast<unsigned char>(b[o + 3]));
  };
  return {be32(16), be32(20)};
}

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line)) lines.push_back(line);
  return lines;
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> f;
  std::size_t start = 0;
  while (true) {
    const auto c = line.find(',', start);
    f.push_back(line.substr(start, c == std::string::npos ? c : c - start));
    if (c == std::string::npos) return f;
    start = c + 1;
  }
}

class ReportTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTempDir("atc-report-test"); }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Read(const std::string& rel) { return ReadFileToString(dir_ / rel); }
  fs::path dir_;
};

TEST_F(ReportTest, WritesEveryFileAndEachParses) {
  const auto trials = testing::WriteSyntheticRun(dir_, {.seed = 7});
  ASSERT_EQ(trials.size(), 12u);  // 2 geometries x 2 trials x 3 modes.
  const ReportSummary summary = GenerateReport(dir_);
  EXPECT_TRUE(summary.warnings.empty()) << summary.warnings.front();

  // Figures: SVG documents, PNGs of the expected size, PDFs.
  for (const char* stem : kStems) {
    const std::string svg = Read(std::string("figures/") + stem + ".svg");
    EXPECT_THAT(svg, HasSubstr("<svg")) << stem;
    EXPECT_NE(svg.rfind("</svg>"), std::string::npos) << stem;
    const auto [w, h] = PngSize(Read(std::string("figures/") + stem + ".png"));
    if (std::string(stem).find("boxplot") != std::string::npos) {
      EXPECT_GE(w, 760u) << stem;
      EXPECT_EQ(h, 520u) << stem;
    } else {
      EXPECT_EQ(w, 1200u) << stem;
      EXPECT_EQ(h, 70u + 340u * 2u) << stem;  // Two trials: two rows of panels.
    }
    const std::string pdf = Read(std::string("figures/") + stem + ".pdf");
    EXPECT_EQ(pdf.rfind("%PDF-", 0), 0u) << stem;
    EXPECT_THAT(pdf, HasSubstr("%%EOF")) << stem;
    EXPECT_TRUE(fs::is_regular_file(dir_ / "figures" / "gnuplot" / (std::string(stem) + ".gp")));
  }

  // tables.csv: one row per (trial, mode) of the run or the paper (3 trials).
  const auto csv = SplitLines(Read("tables.csv"));
  ASSERT_EQ(csv.size(), 1u + 2u * 9u);
  EXPECT_EQ(csv[0],
            "geometry,trial,mode,n,rms_mm,var_mm2,min_mm,max_mm,mean_mm,pv_minzone_mm,"
            "milling_time_s,paper_n,paper_rms_mm,paper_var_mm2,paper_min_mm,paper_max_mm");
  int run_rows = 0;
  for (std::size_t i = 1; i < csv.size(); ++i) {
    const auto f = SplitCsv(csv[i]);
    ASSERT_EQ(f.size(), 16u) << csv[i];
    const datasets::ReferenceTable table = datasets::PaperReferenceTable(f[0]);
    const datasets::ReferenceRow* paper = table.Find(std::stoi(f[1]), f[2]);
    ASSERT_NE(paper, nullptr) << csv[i];
    EXPECT_EQ(std::stoi(f[11]), paper->n);
    EXPECT_DOUBLE_EQ(std::stod(f[14]), paper->min_mm);
    EXPECT_DOUBLE_EQ(std::stod(f[15]), paper->max_mm);
    for (const auto& t : trials) {
      if (t.geometry == f[0] && t.trial == std::stoi(f[1]) && t.mode == f[2]) {
        ++run_rows;
        EXPECT_EQ(std::stoul(f[3]), t.n);
        EXPECT_NEAR(std::stod(f[4]), t.rms_mm, 1e-8);
        EXPECT_NEAR(std::stod(f[6]), t.min_mm, 1e-8);
        EXPECT_NEAR(std::stod(f[7]), t.max_mm, 1e-8);
      }
    }
    if (std::stoi(f[1]) == 3) {
      EXPECT_TRUE(f[3].empty()) << "trial 3 is only in the paper";
    }
  }
  EXPECT_EQ(run_rows, 12);

  // tables.md: two tables of 9 rows and 15 cells each.
  const auto md = SplitLines(Read("tables.md"));
  int headings = 0, rows = 0;
  for (const auto& l : md) {
    if (l.rfind("### Table", 0) == 0) ++headings;
    if (l.rfind("| ", 0) == 0 && l.find("Trial") == std::string::npos) {
      ++rows;
      EXPECT_EQ(std::count(l.begin(), l.end(), '|'), 16) << l;
    }
  }
  EXPECT_EQ(headings, 2);
  EXPECT_EQ(rows, 18);

  // tables.tex: booktabs structure; 15 cells in every data row.
  const std::string tex = Read("tables.tex");
  for (const char* cmd : {"\\begin{table}", "\\end{table}", "\\toprule", "\\midrule",
                          "\\bottomrule", "\\begin{tabular}", "\\end{tabular}"}) {
    std::size_t count = 0;
    for (auto p = tex.find(cmd); p != std::string::npos; p = tex.find(cmd, p + 1)) ++count;
    EXPECT_EQ(count, 2u) << cmd;
  }
  bool in_body = false;
  int tex_rows = 0;
  for (const auto& l : SplitLines(tex)) {
    if (l == "\\midrule") in_body = true;
    if (l == "\\bottomrule") in_body = false;
    if (in_body && l.size() > 2 && l.compare(l.size() - 2, 2, "\\\\") == 0) {
      ++tex_rows;
      EXPECT_EQ(std::count(l.begin(), l.end(), '&'), 14) << l;
    }
  }
  EXPECT_EQ(tex_rows, 18);

  // report.html: self-contained, figures decode to the SVG files, content present.
  const std::string html = Read("report.html");
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_THAT(html, Not(HasSubstr("http://")));
  EXPECT_THAT(html, Not(HasSubstr("https://")));
  EXPECT_THAT(html, Not(HasSubstr("<link")));
  // (No std::regex: its recursive matcher overflows the stack on long data URIs.)
  int images = 0;
  for (auto at = html.find("src=\""); at != std::string::npos; at = html.find("src=\"", at + 1)) {
    const auto end = html.find('"', at + 5);
    ASSERT_NE(end, std::string::npos);
    const std::string value = html.substr(at + 5, end - at - 5);
    ASSERT_EQ(value.rfind("data:image/svg+xml;base64,", 0), 0u) << value.substr(0, 60);
    const std::string svg = Base64Decode(value.substr(26));
    bool matches = false;
    for (const char* stem : kStems) matches |= svg == Read(std::string("figures/") + stem + ".svg");
    EXPECT_TRUE(matches) << "figure " << images << " is none of the SVG files";
    ++images;
  }
  EXPECT_EQ(images, 4);
  EXPECT_THAT(html, HasSubstr(std::string("ATC ") + kVersion));
  EXPECT_THAT(html, HasSubstr("Paper, Table 1"));
  EXPECT_THAT(html, HasSubstr("Paper, Table 2"));
  EXPECT_THAT(html, HasSubstr("<dd>7; per trial"));                // config.seed
  EXPECT_THAT(html, HasSubstr("synthetic &lt;run&gt; &amp; co"));  // config, escaped
  EXPECT_THAT(html, HasSubstr("None: every file named in results.json was read"));
  EXPECT_THAT(html, HasSubstr("<code>7000</code>"));  // The first trial's seed.
}

TEST_F(ReportTest, MissingOptionalFilesAreListedNotFatal) {
  const auto trials = testing::WriteSyntheticRun(
      dir_, {.seed = 3, .geometries = {"half_sphere"}, .declare_missing_files = true});
  fs::remove(dir_ / trials[0].deviations_csv);
  WriteFileAtomically(dir_ / trials[1].deviation_map_csv, "x_mm,y_mm,d_mm\n0,0,oops\n");
  const ReportSummary summary = GenerateReport(dir_);
  auto has = [&](const std::string& s) {
    return std::any_of(summary.warnings.begin(), summary.warnings.end(),
                       [&](const std::string& w) { return w.find(s) != std::string::npos; });
  };
  EXPECT_TRUE(has("half_sphere trial 1 PCM: deviations_csv '" + trials[0].deviations_csv +
                  "' does not exist"));
  EXPECT_TRUE(has("half_sphere trial 1 EM: deviation_map_csv: "));
  EXPECT_TRUE(has(":2")) << "the malformed map's error names its line";
  EXPECT_TRUE(has("mesh_ply 'trials/absent_mesh.ply' does not exist"));
  EXPECT_TRUE(has("cloud_pcd 'trials/absent_cloud.pcd' does not exist"));
  const std::string html = Read("report.html");
  EXPECT_THAT(html, HasSubstr("does not exist"));
  EXPECT_THAT(html, HasSubstr("no deviations file"));
  // The cuboid has no trials: no cuboid figures, and the page says so.
  EXPECT_FALSE(fs::exists(dir_ / "figures" / "fig12_cuboid_boxplot.svg"));
  EXPECT_THAT(html, HasSubstr("No cuboid trials."));
  EXPECT_TRUE(fs::is_regular_file(dir_ / "figures" / "fig13_half_sphere_boxplot.png"));
  // The map figure shows the panels that are missing.
  EXPECT_THAT(Read("figures/gnuplot/fig11_half_sphere_deviation_maps.gp"),
              HasSubstr("no deviation map (unreadable)"));
}

TEST_F(ReportTest, DisagreeingStatisticsAreWarned) {
  testing::WriteSyntheticRun(dir_, {.seed = 4, .geometries = {"cuboid"}, .trials = 1});
  auto doc = nlohmann::json::parse(Read("results.json"));
  doc["trials"][2]["rms_mm"] = doc["trials"][2]["rms_mm"].get<double>() + 0.01;
  doc["trials"][2]["n"] = doc["trials"][2]["n"].get<int>() + 1;
  WriteFileAtomically(dir_ / "results.json", doc.dump());
  const ReportSummary summary = GenerateReport(dir_);
  ASSERT_EQ(summary.warnings.size(), 1u);
  EXPECT_THAT(summary.warnings[0], HasSubstr("cuboid trial 1 SM: results.json disagrees"));
  EXPECT_THAT(summary.warnings[0], HasSubstr("rms"));
  EXPECT_THAT(summary.warnings[0], HasSubstr("n "));
}

TEST_F(ReportTest, UnconvergedFitsAreListedAsInconsistentInputs) {
  testing::WriteSyntheticRun(dir_, {.seed = 4, .geometries = {"cuboid"}, .trials = 1});
  auto doc = nlohmann::json::parse(Read("results.json"));
  doc["git_describe"] = "abc1234-dirty";
  doc["trials"][0]["fit"] = {{"converged", true}, {"termination", "converged"}, {"iterations", 3}};
  doc["trials"][1]["fit"] = {
      {"converged", false}, {"termination", "no_convergence"}, {"iterations", 200}};
  WriteFileAtomically(dir_ / "results.json", doc.dump());
  const ReportSummary summary = GenerateReport(dir_);
  ASSERT_EQ(summary.warnings.size(), 1u);
  const std::string label = doc["trials"][1]["geometry"].get<std::string>() + " trial " +
                            std::to_string(doc["trials"][1]["trial"].get<int>()) + " " +
                            doc["trials"][1]["mode"].get<std::string>();
  EXPECT_THAT(summary.warnings[0], HasSubstr(label + ": the fit did not converge"));
  EXPECT_THAT(summary.warnings[0], HasSubstr("no_convergence after 200 iterations"));
  const std::string html = Read("report.html");
  EXPECT_THAT(html, HasSubstr("no_convergence after 200 iterations"));  // Inputs section.
  EXPECT_THAT(html, HasSubstr("abc1234-dirty"));
  EXPECT_THAT(html, HasSubstr("converged, 3 iterations"));  // Trials table.
}

// The volumes against the plan: a column per trial and the mean per mode;
// a trial without them shows a dash, a run without any says so.
TEST_F(ReportTest, VolumesAreTabulatedPerTrialAndMode) {
  testing::WriteSyntheticRun(dir_, {.seed = 4, .geometries = {"cuboid"}, .trials = 2});
  GenerateReport(dir_);
  EXPECT_THAT(Read("report.html"), HasSubstr("Volumes against the plan</h2>\n<p class=\"note\">"));
  EXPECT_THAT(Read("report.html"), HasSubstr("Not recorded in results.json"));
  auto doc = nlohmann::json::parse(Read("results.json"));
  // Two trials per mode: the first mode's trials get 12 and 13 mm^3 (mean
  // 12.50), undercut 3.25 and null (mean 3.25 over the one that has it).
  const std::string mode = doc["trials"][0]["mode"];
  int k = 0;
  for (auto& t : doc["trials"]) {
    if (t["mode"] != mode) continue;
    t["overcut_volume_mm3"] = k == 0 ? 12.0 : 13.0;
    t["undercut_volume_mm3"] = k == 0 ? nlohmann::json(3.25) : nlohmann::json(nullptr);
    ++k;
  }
  ASSERT_EQ(k, 2);
  WriteFileAtomically(dir_ / "results.json", doc.dump());
  GenerateReport(dir_);
  const std::string html = Read("report.html");
  EXPECT_THAT(html, Not(HasSubstr("Not recorded in results.json")));
  EXPECT_THAT(html, HasSubstr("<td>12.00</td><td>3.25</td>"));
  EXPECT_THAT(html, HasSubstr("<td>13.00</td><td>&ndash;</td>"));
  EXPECT_THAT(html, HasSubstr(">" + mode + "</td><td>2</td><td>12.50</td><td>3.25</td>"));
  // A run of cuboids only: no (empty) half-sphere table beside the cuboid's.
  EXPECT_THAT(html, HasSubstr("<caption>Volumes (cuboid)</caption>"));
  EXPECT_THAT(html, Not(HasSubstr("Volumes (half_sphere)")));
}

// The osteotomy's cut planes: a section with a row per trial and plane and
// the mean per mode, a CSV beside the tables; a run without them has neither.
// The page's first line says what the run holds, not always the foam blocks.
TEST_F(ReportTest, FirstLineNamesWhatTheRunHolds) {
  const auto first_line = [&](std::vector<std::string> geometries) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    testing::WriteSyntheticRun(dir_, {.seed = 4, .geometries = std::move(geometries), .trials = 1});
    GenerateReport(dir_);
    const std::string html = Read("report.html");
    const std::size_t at = html.find("<p class=\"note\">", html.find("<h1>"));
    return html.substr(at, html.find("</p>", at) - at);
  };
  EXPECT_THAT(first_line({"cuboid", "half_sphere"}),
              HasSubstr(">Foam block tests of the paper (Sec. 2.8.1, Tables 1 and 2, Figs. 11 to "
                        "13) as measured in this run."));
  EXPECT_THAT(first_line({"osteotomy"}),
              HasSubstr(">The femoral neck osteotomy (Sec. 2.8.2: the cut planes against the "
                        "plan) as measured in this run."));
  EXPECT_THAT(first_line({"cuboid", "osteotomy"}),
              HasSubstr(">Foam block tests of the paper (Sec. 2.8.1, Tables 1 and 2, Figs. 11 to "
                        "13) and the femoral neck osteotomy"));
}

TEST_F(ReportTest, CutPlanesAreTabulatedOnlyWhenTheRunHasThem) {
  testing::WriteSyntheticRun(dir_, {.seed = 4, .geometries = {"cuboid"}, .trials = 2});
  GenerateReport(dir_);
  EXPECT_THAT(Read("report.html"), Not(HasSubstr("id=\"cut_planes\"")));
  EXPECT_FALSE(fs::exists(dir_ / "cut_planes.csv"));
  auto doc = nlohmann::json::parse(Read("results.json"));
  const std::string mode = doc["trials"][0]["mode"];
  int k = 0;
  for (auto& t : doc["trials"]) {
    if (t["mode"] != mode) continue;
    t["cut_planes"] = {{{"name", "distal_cut"},
                        {"n", 10},
                        {"rms_mm", 0.25},
                        {"pv_mm", 1.5},
                        {"position_error_mm", k == 0 ? -0.5 : -0.25},
                        {"angle_error_deg", 0.5}}};
    ++k;
  }
  ASSERT_EQ(k, 2);
  WriteFileAtomically(dir_ / "results.json", doc.dump());
  GenerateReport(dir_);
  const std::string html = Read("report.html");
  EXPECT_THAT(html, HasSubstr("Cut planes against the plan (osteotomy, Sec. 2.8.2)</h2>"));
  EXPECT_THAT(html, HasSubstr("<td>distal_cut</td><td>10</td><td>0.250</td><td>1.500</td>"
                              "<td>-0.500</td><td>0.500</td>"));
  // Mean per mode over the two trials: position (-0.5 - 0.25) / 2.
  EXPECT_THAT(html, HasSubstr(">" + mode +
                              "</td><td>distal_cut</td><td>2</td><td>0.250</td><td>1.500</td>"
                              "<td>-0.375</td><td>0.500</td>"));
  EXPECT_TRUE(fs::exists(dir_ / "cut_planes.csv"));
  EXPECT_THAT(Read("tables.md"), HasSubstr("cut planes against the plan"));
}

TEST_F(ReportTest, AMapThatContradictsItsPointsIsListed) {
  testing::WriteSyntheticRun(dir_, {.seed = 4, .geometries = {"cuboid"}, .trials = 1});
  const auto doc = nlohmann::json::parse(Read("results.json"));
  ASSERT_TRUE(GenerateReport(dir_).warnings.empty());  // Synthetic maps agree with their points.
  // Material seen where the pointer touched the floor: 12 mm on every cell
  // with x > 5 (about a third of the points).
  const std::string map_file = doc["trials"][0]["files"]["deviation_map_csv"];
  std::istringstream in(Read(map_file));
  std::string line, out;
  std::getline(in, line);
  out = line + "\n";
  while (std::getline(in, line)) {
    double x, y, d;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf", &x, &y, &d), 3);
    out += x > 5 ? std::to_string(x) + "," + std::to_string(y) + ",12\n" : line + "\n";
  }
  WriteFileAtomically(dir_ / map_file, out);
  const ReportSummary summary = GenerateReport(dir_);
  ASSERT_EQ(summary.warnings.size(), 1u);
  EXPECT_THAT(summary.warnings[0], HasSubstr("deviation_map_csv disagrees with its points"));
  EXPECT_THAT(summary.warnings[0], HasSubstr("map d 12.000 mm"));
  EXPECT_THAT(Read("report.html"), HasSubstr("disagrees with its points"));
}

TEST_F(ReportTest, MalformedResultsNameTheFieldAndWriteNothing) {
  testing::WriteSyntheticRun(dir_, {.seed = 5, .geometries = {"cuboid"}, .trials = 1});
  auto doc = nlohmann::json::parse(Read("results.json"));
  doc["trials"][1]["rms_mm"] = "big";
  WriteFileAtomically(dir_ / "results.json", doc.dump());
  EXPECT_THAT(
      ErrorOf([&] { GenerateReport(dir_); }),
      HasSubstr("results.json: field 'trials[1].rms_mm': expected a number >= 0, got 'big'"));
  EXPECT_FALSE(fs::exists(dir_ / "report.html"));
  EXPECT_FALSE(fs::exists(dir_ / "figures"));
}

TEST_F(ReportTest, MissingResultsOrDirectoryIsAnError) {
  EXPECT_THROW(GenerateReport(dir_), std::exception);
  EXPECT_THAT(ErrorOf([&] { GenerateReport(dir_); }), HasSubstr("results.json: no such file"));
  EXPECT_THROW(GenerateReport(dir_ / "absent"), std::exception);
}

TEST_F(ReportTest, MissingGnuplotNamesTheDebianPackage) {
  testing::WriteSyntheticRun(dir_, {.seed = 6, .geometries = {"cuboid"}, .trials = 1});
  ReportOptions options;
  options.gnuplot = "/nonexistent/bin/gnuplot";
  const std::string e = ErrorOf([&] { GenerateReport(dir_, options); });
  EXPECT_THAT(e, HasSubstr("gnuplot-nox"));
  EXPECT_THAT(e, HasSubstr("/nonexistent/bin/gnuplot"));
  EXPECT_FALSE(fs::exists(dir_ / "report.html"));
}

TEST_F(ReportTest, FailingGnuplotIsAnError) {
  testing::WriteSyntheticRun(dir_, {.seed = 6, .geometries = {"cuboid"}, .trials = 1});
  // A stand-in that reports an error like gnuplot does and exits non-zero.
  const fs::path fake = dir_ / "fake_gnuplot";
  WriteFileAtomically(fake, "#!/bin/sh\necho 'line 3: unknown terminal' >&2\nexit 1\n");
  fs::permissions(fake, fs::perms::owner_all);
  ReportOptions options;
  options.gnuplot = fake.string();
  const std::string e = ErrorOf([&] { GenerateReport(dir_, options); });
  EXPECT_THAT(e, HasSubstr("gnuplot failed on fig12_cuboid_boxplot.gp"));
  EXPECT_THAT(e, HasSubstr("line 3: unknown terminal"));
}

TEST_F(ReportTest, ReferenceDirectoryReplacesThePaperTables) {
  testing::WriteSyntheticRun(dir_, {.seed = 8, .geometries = {"cuboid"}, .trials = 1});
  const fs::path ref = dir_ / "ref";
  WriteFileAtomically(ref / "table1_cuboid.csv",
                      "trial,mode,n,rms_mm,var_mm2,min_mm,max_mm\n1,EM,1234,0.77,0.59,-2.5,2.25\n");
  WriteFileAtomically(ref / "table2_half_sphere.csv",
                      "trial,mode,n,rms_mm,var_mm2,min_mm,max_mm\n");
  ReportOptions options;
  options.reference_dir = ref;
  GenerateReport(dir_, options);
  const auto csv = SplitLines(Read("tables.csv"));
  ASSERT_EQ(csv.size(), 1u + 3u);  // Run rows PCM, EM, SM of trial 1; no paper-only rows.
  EXPECT_THAT(csv[2], HasSubstr(",1234,0.77,0.59,-2.5,2.25"));
  EXPECT_THAT(csv[1], ::testing::EndsWith(",,,,,"));

  WriteFileAtomically(ref / "table1_cuboid.csv",
                      "trial,mode,n,rms_mm,var_mm2,min_mm,max_mm\n1,XX,1,1,1,1,1\n");
  EXPECT_THAT(ErrorOf([&] { GenerateReport(dir_, options); }),
              HasSubstr("table1_cuboid.csv:2: mode"));
  options.reference_dir = dir_ / "no_such_dir";
  EXPECT_THROW(GenerateReport(dir_, options), std::exception);
}

TEST(ReportOptionsTest, ValidateNamesTheField) {
  ReportOptions options;
  EXPECT_NO_THROW(options.Validate());
  options.gnuplot_timeout_s = 0;
  EXPECT_THAT(ErrorOf([&] { options.Validate(); }), HasSubstr("gnuplot_timeout_s"));
  options = {};
  options.consistency_tolerance_mm = -1;
  EXPECT_THROW(options.Validate(), std::exception);
}

}  // namespace
}  // namespace atc::reports
