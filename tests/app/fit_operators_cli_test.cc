// Runs the built `atc fit-operators` end to end on a tiny config (one cuboid
// trial per mode, coarse block, few points, 250 Hz): fit.json's fields, the
// objective recomputed from its cells and the paper's table, the best point
// no worse than the start, fitted-config.json re-run by `atc experiment` to
// the recorded means, the held-out table's prediction, and the refusals of
// bad field names and flags.
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"
#include "atc/datasets/reference_tables.h"

#include "utils/cli_runner.h"

namespace atc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;

constexpr const char* kTinyConfig =
    R"({"name": "tiny", "geometries": ["cuboid"], "modes": ["PCM", "EM", "SM"],
        "trials": 1, "min_points": 200, "max_points": 200, "resolution_mm": 0.2,
        "rate_hz": 250})";

json ReadJson(const fs::path& path) { return json::parse(ReadFileToString(path)); }

// The paper's mean delta_rms of a mode, straight from the compiled-in table.
double PaperMean(const std::string& geometry, const std::string& mode) {
  double sum = 0.0;
  int n = 0;
  for (const auto& row : datasets::PaperReferenceTable(geometry).rows) {
    if (row.mode == mode) sum += row.rms_mm, ++n;
  }
  return sum / n;
}

class FitOperatorsCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::atc::testing::MakeTestScratchDir("atc_fit_operators_cli");
    WriteFileAtomically(dir_ / "tiny.json", kTinyConfig);
  }
  void TearDown() override { fs::remove_all(dir_); }
  ::atc::testing::CliResult Run(const std::string& args) {
    return ::atc::testing::RunCommandLine(ATC_BINARY, args);
  }
  std::string Config() const { return (dir_ / "tiny.json").string(); }
  fs::path dir_;
};

// Checks one point's cells against the paper and its objective against them.
void ExpectConsistentPoint(const json& point, const std::string& geometry) {
  const auto& cells = point.at("cells");
  ASSERT_EQ(cells.size(), 3u);
  double objective = 0.0;
  const char* modes[] = {"PCM", "EM", "SM"};
  for (std::size_t i = 0; i < 3; ++i) {
    const json& c = cells[i];
    EXPECT_EQ(c.at("geometry"), geometry);
    EXPECT_EQ(c.at("mode"), modes[i]);
    EXPECT_DOUBLE_EQ(c.at("paper_mean_mm").get<double>(), PaperMean(geometry, modes[i]));
    const double sim = c.at("simulated_mean_mm").get<double>();
    ASSERT_EQ(c.at("replicate_means_mm").size(), 1u);
    EXPECT_DOUBLE_EQ(c.at("replicate_means_mm")[0].get<double>(), sim);
    EXPECT_GT(sim, 0.0);
    const double d = sim - PaperMean(geometry, modes[i]);
    EXPECT_NEAR(c.at("difference_mm").get<double>(), d, 1e-12);
    objective += d * d;
  }
  if (point.contains("objective_mm2")) {
    EXPECT_NEAR(point.at("objective_mm2").get<double>(), objective, 1e-12);
  }
}

// --x-tolerance and --f-tolerance reach the simplex: tolerances that every
// simplex meets stop the fit as converged after its first simplex.
TEST_F(FitOperatorsCliTest, ToleranceFlagsDecideConvergence) {
  const fs::path out = dir_ / "fit";
  const auto r = Run("fit-operators " + Config() +
                     " --fields experienced.push_mm --table 1 --out " + out.string() +
                     " --max-evaluations 10 --x-tolerance 1 --f-tolerance 100 --jobs 2"
                     " --no-prediction");
  ASSERT_EQ(r.code, 0) << r.err;
  const json fit = ReadJson(out / "fit.json");
  EXPECT_EQ(fit.at("stop_reason"), "converged");
  EXPECT_EQ(fit.at("converged"), true);
  EXPECT_LT(fit.at("evaluations").get<int>(), 10);
  EXPECT_EQ(fit.at("x_tolerance"), 1.0);
  EXPECT_EQ(fit.at("f_tolerance_mm2"), 100.0);
}

TEST_F(FitOperatorsCliTest, FitsTable1AndItsFittedConfigRerunsToTheRecordedMeans) {
  const fs::path out = dir_ / "fit";
  const auto r = Run("fit-operators " + Config() +
                     " --fields experienced.push_mm,experienced.stroke_spacing_mm=3.5:5"
                     " --table 1 --out " +
                     out.string() + " --max-evaluations 3 --jobs 2 --no-prediction");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("evaluation 2:"));
  const json fit = ReadJson(out / "fit.json");
  EXPECT_EQ(fit.at("complete"), true);
  EXPECT_EQ(fit.at("table"), "1");
  EXPECT_EQ(fit.at("geometries"), json::array({"cuboid"}));
  EXPECT_EQ(fit.at("replicates"), 1);
  EXPECT_EQ(fit.at("seeds"), json::array({1}));  // The config's seed.
  EXPECT_EQ(fit.at("evaluations"), 3);
  EXPECT_EQ(fit.at("stop_reason"), "max_evaluations");
  EXPECT_TRUE(fit.at("prediction").is_null());
  ASSERT_EQ(fit.at("fields").size(), 2u);
  const json& push = fit.at("fields")[0];
  EXPECT_EQ(push.at("name"), "experienced.push_mm");
  EXPECT_EQ(push.at("profile"), "experienced");
  EXPECT_EQ(push.at("field"), "push_mm");
  EXPECT_DOUBLE_EQ(push.at("start").get<double>(), 0.35);
  EXPECT_DOUBLE_EQ(push.at("lower").get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(push.at("upper").get<double>(), 5.0);
  const json& stroke = fit.at("fields")[1];
  EXPECT_DOUBLE_EQ(stroke.at("start").get<double>(), 4.25);
  EXPECT_DOUBLE_EQ(stroke.at("lower").get<double>(), 3.5);
  EXPECT_DOUBLE_EQ(stroke.at("upper").get<double>(), 5.0);

  // History: the start first, each point inside its box, each objective its cells'.
  const auto& history = fit.at("history");
  ASSERT_EQ(history.size(), 3u);
  ASSERT_EQ(fit.at("objective_history_mm2").size(), 3u);
  EXPECT_DOUBLE_EQ(history[0].at("values").at("experienced.push_mm").get<double>(), 0.35);
  double min_objective = INFINITY;
  for (std::size_t k = 0; k < history.size(); ++k) {
    EXPECT_EQ(history[k].at("evaluation"), k);
    ExpectConsistentPoint(history[k], "cuboid");
    const double o = history[k].at("objective_mm2").get<double>();
    EXPECT_EQ(fit.at("objective_history_mm2")[k].get<double>(), o);
    min_objective = std::min(min_objective, o);
    const double p = history[k].at("values").at("experienced.push_mm").get<double>();
    const double s = history[k].at("values").at("experienced.stroke_spacing_mm").get<double>();
    EXPECT_TRUE(p >= 0.0 && p <= 5.0) << p;
    EXPECT_TRUE(s >= 3.5 && s <= 5.0) << s;
  }
  // Three distinct points (the initial simplex) with different objectives:
  // the fields do act on the simulated means.
  EXPECT_NE(history[0].at("objective_mm2"), history[1].at("objective_mm2"));
  const json& best = fit.at("best");
  EXPECT_EQ(best.at("objective_mm2").get<double>(), min_objective);
  EXPECT_LE(best.at("objective_mm2").get<double>(),
            fit.at("start").at("objective_mm2").get<double>());
  ExpectConsistentPoint(best, "cuboid");
  EXPECT_EQ(push.at("best"), best.at("values").at("experienced.push_mm"));

  // fitted-config.json: the config with the best values, which `atc
  // experiment` re-runs to the best point's means.
  const json fitted = ReadJson(out / "fitted-config.json");
  ASSERT_EQ(fitted.at("operators").size(), 3u);
  EXPECT_EQ(fitted.at("operators")[0].at("push_mm"), best.at("values").at("experienced.push_mm"));
  EXPECT_EQ(fitted.at("operators")[0].at("stroke_spacing_mm"),
            best.at("values").at("experienced.stroke_spacing_mm"));
  EXPECT_EQ(fitted.at("operators")[1].at("push_mm"), 0.45);  // novice_a untouched.
  const fs::path rerun = dir_ / "rerun";
  const auto e = Run("experiment " + (out / "fitted-config.json").string() + " --out " +
                     rerun.string() + " --jobs 1 --no-report");
  ASSERT_EQ(e.code, 0) << e.err;
  const json results = ReadJson(rerun / "results.json");
  ASSERT_EQ(results.at("trials").size(), 3u);
  for (const auto& cell : best.at("cells")) {
    bool found = false;
    for (const auto& t : results.at("trials")) {
      if (t.at("mode") != cell.at("mode")) continue;
      found = true;
      EXPECT_DOUBLE_EQ(t.at("rms_mm").get<double>(), cell.at("simulated_mean_mm").get<double>())
          << cell.at("mode");
    }
    EXPECT_TRUE(found) << cell.at("mode");
  }
  EXPECT_TRUE(fs::exists(out / "best" / "replicate-0" / "results.json"));
  EXPECT_FALSE(fs::exists(out / "work"));
}

TEST_F(FitOperatorsCliTest, PredictsTheHeldOutTable) {
  const fs::path out = dir_ / "fit";
  const auto r =
      Run("fit-operators " + Config() + " --fields experienced.push_mm --table 1 --out " +
          out.string() + " --max-evaluations 2 --jobs 2");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("held-out table 2"));
  const json fit = ReadJson(out / "fit.json");
  const json& p = fit.at("prediction");
  ASSERT_TRUE(p.is_object());
  EXPECT_EQ(p.at("table"), "2");
  EXPECT_EQ(p.at("geometries"), json::array({"half_sphere"}));
  json start_point = {{"cells", p.at("start_cells")},
                      {"objective_mm2", p.at("start_objective_mm2")}};
  json best_point = {{"cells", p.at("best_cells")}, {"objective_mm2", p.at("best_objective_mm2")}};
  ExpectConsistentPoint(start_point, "half_sphere");
  ExpectConsistentPoint(best_point, "half_sphere");
  EXPECT_TRUE(fs::exists(out / "prediction" / "best" / "replicate-0" / "results.json"));
  EXPECT_TRUE(fs::exists(out / "prediction" / "start" / "replicate-0" / "results.json"));
}

TEST_F(FitOperatorsCliTest, RefusesBadFieldsAndFlagsClearly) {
  const std::string base = "fit-operators " + Config() + " --out " + (dir_ / "x").string();
  // Bad field specs are errors of the run (exit 1), bad flags of the command
  // line (exit 2); each case names its arguments when it fails.
  struct Case {
    std::string args;
    int code;
    std::string message;
  };
  const Case cases[] = {
      {" --fields experienced.push_mmm --table 1", 1,
       "field 'experienced.push_mmm': unknown or non-numeric profile field 'push_mmm'"},
      // tiny has one trial: experienced only.
      {" --fields novice_a.push_mm --table 1", 1, "unknown profile 'novice_a'"},
      {" --fields experienced.push_mm=0:9 --table 1", 1, "valid range [0, 5]"},
      {" --fields experienced.push_mm --table 3", 2, "--table"},
      {" --fields experienced.push_mm --table 1 --max-evaluations 0", 2, "--max-evaluations"},
      {" --fields experienced.push_mm --table 1 --replicates 0", 2, "--replicates"},
      {" --table 1", 2, "--fields"},
  };
  for (const Case& c : cases) {
    const auto r = Run(base + c.args);
    EXPECT_EQ(r.code, c.code) << c.args;
    EXPECT_THAT(r.err, HasSubstr(c.message)) << c.args;
  }
  EXPECT_FALSE(fs::exists(dir_ / "x" / "fit.json"));  // Nothing ran.
}

}  // namespace
}  // namespace atc
