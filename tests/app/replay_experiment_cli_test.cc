// Runs the built `atc replay` and `atc experiment` end to end: output columns,
// validity of every target against the constraint, error messages naming the
// line, exit codes, results.json fields and --resume.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "atc/calibration/calibration_file.h"
#include "atc/common/csv.h"
#include "atc/common/file_io.h"
#include "atc/geometry/collision_world.h"
#include "atc/geometry/triangle_mesh.h"
#include "atc/pipeline/telemetry.h"

#include "utils/cli_runner.h"
#include <unistd.h>

namespace atc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

using RunResult = ::atc::testing::CliResult;

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("atc_cli_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // Runs `atc <args>` (a command-line fragment, single-quoted paths).
  RunResult Run(const std::string& args) {
    return ::atc::testing::RunCommandLine(ATC_BINARY, args);
  }
  fs::path dir_;
};

TEST_F(CliTest, ReplayExampleKeepsEveryTargetOutsideTheConstraint) {
  const fs::path out = dir_ / "out.csv";
  const auto r =
      Run("replay --constraint datasets/replay/cuboid_pocket.obj --radius-mm 2.5 "
          "--input datasets/replay/home.csv --output " +
          out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("penetrating 0"));
  const NumericTable t = ParseNumericTable(
      [&] {
        // status is text: replace it by a number to reuse the numeric reader.
        std::string s = ReadFileToString(out);
        for (const std::string w :
             {",free,", ",contact,", ",stuck,", ",penetrating,", ",invalid,"}) {
          for (std::size_t p = s.find(w); p != std::string::npos; p = s.find(w))
            s.replace(p, w.size(), ",0,");
        }
        return s;
      }(),
      out.string(),
      {.required_columns = {"t_s", "home_x_mm", "target_x_mm", "target_y_mm", "target_z_mm",
                            "status", "phases", "contacts"}});
  ASSERT_EQ(t.rows(), 10001u);
  const auto mesh = geometry::LoadMesh("datasets/replay/cuboid_pocket.obj").mesh;
  const geometry::CollisionWorld world(mesh);
  const std::size_t cx = *t.FindColumn("target_x_mm");
  for (std::size_t i = 0; i < t.rows(); ++i) {
    const Eigen::Vector3d p(t.at(i, cx), t.at(i, cx + 1), t.at(i, cx + 2));
    ASSERT_GE(world.Distance(p, 10.0), 2.5 - 1e-6) << "row " << i;
  }
}

TEST_F(CliTest, ReplayMalformedRowNamesTheLine) {
  WriteFileAtomically(dir_ / "bad.csv", "t_s,x_mm,y_mm,z_mm\n0,0,0,10\n0.001,0,zero,10\n");
  const auto r =
      Run("replay --constraint datasets/replay/cuboid_pocket.obj --radius-mm 2.5 "
          "--input " +
          (dir_ / "bad.csv").string() + " --output " + (dir_ / "o.csv").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("bad.csv:3"));
  EXPECT_FALSE(fs::exists(dir_ / "o.csv"));
}

TEST_F(CliTest, ReplayRejectsANonFinitePlacement) {
  // std::stod reads "inf": the mesh would have been moved to infinity.
  const auto r =
      Run("replay --constraint datasets/replay/cuboid_pocket.obj@0,inf,0 --radius-mm 2.5 "
          "--input datasets/replay/home.csv --output " +
          (dir_ / "o.csv").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("'inf' is not a finite number"));
  EXPECT_FALSE(fs::exists(dir_ / "o.csv"));
}

TEST_F(CliTest, ReplayBadUsageExitsTwo) {
  EXPECT_EQ(Run("replay --radius-mm 2.5").code, 2);
  EXPECT_EQ(Run("--version").code, 0);
}

TEST_F(CliTest, ExperimentWritesResultsAndResumes) {
  WriteFileAtomically(dir_ / "c.json",
                      R"({"name": "t", "geometries": ["cuboid"], "modes": ["EM"], "trials": 1,
                          "min_points": 300, "max_points": 300, "resolution_mm": 0.1})");
  const fs::path out = dir_ / "run";
  const auto r =
      Run("experiment " + (dir_ / "c.json").string() + " --out " + out.string() + " --no-report");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(ReadFileToString(out / "results.json"));
  ASSERT_EQ(j["trials"].size(), 1u);
  const auto& t = j["trials"][0];
  for (const char* k : {"geometry", "trial", "mode", "n", "rms_mm", "var_mm2", "min_mm", "max_mm",
                        "model", "milling_time_s", "seed"}) {
    EXPECT_TRUE(t.contains(k)) << k;
  }
  EXPECT_EQ(t["geometry"], "cuboid");
  EXPECT_EQ(t["mode"], "EM");
  EXPECT_EQ(t["n"], 300);
  EXPECT_GT(t["rms_mm"].get<double>(), 0.05);
  EXPECT_LT(t["rms_mm"].get<double>(), 2.0);
  EXPECT_NEAR(t["var_mm2"].get<double>(),
              std::pow(t["rms_mm"].get<double>(), 2) - std::pow(t["mean_mm"].get<double>(), 2),
              1e-9);
  EXPECT_TRUE(fs::exists(out / t["files"]["deviations_csv"].get<std::string>()));
  EXPECT_TRUE(fs::exists(out / t["files"]["cloud_pcd"].get<std::string>()));
  // --resume finds the trial and runs nothing: same results, quickly.
  const auto r2 = Run("experiment " + (dir_ / "c.json").string() + " --out " + out.string() +
                      " --no-report --resume");
  ASSERT_EQ(r2.code, 0) << r2.err;
  const auto j2 = nlohmann::json::parse(ReadFileToString(out / "results.json"));
  EXPECT_EQ(j2["trials"][0]["rms_mm"], t["rms_mm"]);
  EXPECT_EQ(j2["trials"][0]["wall_time_s"], t["wall_time_s"]);
}

TEST_F(CliTest, ExperimentBadConfigNamesTheField) {
  WriteFileAtomically(dir_ / "c.json", R"({"trials": 0})");
  const auto r =
      Run("experiment " + (dir_ / "c.json").string() + " --out " + (dir_ / "o").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("trials"));
  WriteFileAtomically(dir_ / "d.json", R"({"trails": 3})");
  EXPECT_THAT(
      Run("experiment " + (dir_ / "d.json").string() + " --out " + (dir_ / "o").string()).err,
      HasSubstr("unknown field 'trails'"));
}

TEST_F(CliTest, RunSimulatedStageWritesCompleteTelemetry) {
  const fs::path tlm = dir_ / "run.atctlm";
  const auto r =
      Run("run --config datasets/hw/sim.json --duration-s 1 --telemetry " + tlm.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("ticks"));
  ASSERT_TRUE(fs::exists(tlm));
  EXPECT_FALSE(fs::exists(tlm.string() + ".partial"));
  // The status line labels its values.
  EXPECT_THAT(r.err, HasSubstr("| worst latency "));
  EXPECT_THAT(r.err, HasSubstr("| safe state "));
  const auto info = Run("telemetry info " + tlm.string());
  ASSERT_EQ(info.code, 0) << info.err;
  EXPECT_THAT(info.out, HasSubstr("none"));  // Operating ticks.
  for (const char* field : {"duration:", "rate:", "worst tick:", "worst interval:",
                            "mode:           EM", "powered:", "episodes", "spindle on:"}) {
    EXPECT_THAT(info.out, HasSubstr(field)) << info.out;
  }
  // The CSV keeps the numeric columns and adds names and run time.
  const auto csv = Run("telemetry csv " + tlm.string() + " --out " + (dir_ / "t.csv").string());
  ASSERT_EQ(csv.code, 0) << csv.err;
  const NumericTable table = [&] {
    // The name columns are text: read the numbers before them.
    std::string text = ReadFileToString(dir_ / "t.csv");
    std::string numeric;
    std::size_t pos = 0;
    while (pos < text.size()) {
      std::size_t eol = text.find('\n', pos);
      if (eol == std::string::npos) eol = text.size();
      const std::string line = text.substr(pos, eol - pos);
      std::size_t cut = 0;
      // The format's columns and t_run_s: the names follow.
      const std::string fields = pipeline::TelemetryFieldList();
      const auto numeric_columns = std::count(fields.begin(), fields.end(), ',') + 2;
      for (std::ptrdiff_t k = 0; k < numeric_columns; ++k) cut = line.find(',', cut) + 1;
      numeric += line.substr(0, cut - 1) + "\n";
      pos = eol + 1;
    }
    return ParseNumericTable(numeric, "t.csv");
  }();
  ASSERT_GT(table.rows(), 100u);
  const std::size_t t_s = *table.FindColumn("t_s"), t_run = *table.FindColumn("t_run_s");
  EXPECT_EQ(table.at(0, t_run), 0.0);
  EXPECT_NEAR(table.at(table.rows() - 1, t_run), table.at(table.rows() - 1, t_s) - table.at(0, t_s),
              1e-6);
  const std::string text = ReadFileToString(dir_ / "t.csv");
  EXPECT_THAT(
      text.substr(0, text.find('\n')),
      ::testing::EndsWith(
          ",powered,spindle_on,sam_state,t_run_s,mode_name,bc_status_name,safe_cause_name"));
  // The simulated stage's output follows its command, a tick later.
  const std::size_t powered = *table.FindColumn("powered"), on = *table.FindColumn("spindle_on");
  std::size_t on_ticks = 0;
  for (std::size_t i = 1; i < table.rows(); ++i) {
    EXPECT_EQ(table.at(i, on), table.at(i - 1, powered)) << i;
    on_ticks += table.at(i, on) == 1.0;
  }
  EXPECT_GT(on_ticks, 100u);
  EXPECT_THAT(text, HasSubstr(",EM,free,none\n"));
  const auto home =
      Run("telemetry home " + tlm.string() + " --out " + (dir_ / "home.csv").string());
  ASSERT_EQ(home.code, 0) << home.err;
  const auto replay =
      Run("replay --constraint datasets/replay/cuboid_pocket.obj --radius-mm 2.5 "
          "--input " +
          (dir_ / "home.csv").string() + " --output " + (dir_ / "replayed.csv").string());
  EXPECT_EQ(replay.code, 0) << replay.err;
  EXPECT_THAT(replay.out, HasSubstr("penetrating 0"));
  WriteFileAtomically(dir_ / "bad.json", R"({"constraints": [], "motors": "sim"})");
  const auto bad = Run("run --config " + (dir_ / "bad.json").string() + " --duration-s 1");
  EXPECT_EQ(bad.code, 1);
  EXPECT_THAT(bad.err, HasSubstr("constraints"));
  // A typo is an error naming the key, before any file is read.
  WriteFileAtomically(dir_ / "typo.json",
                      R"({"constraints": ["missing.obj"], "hand": "h.csv", "moters": "sim"})");
  const auto typo = Run("run --config " + (dir_ / "typo.json").string() + " --duration-s 1");
  EXPECT_EQ(typo.code, 1);
  EXPECT_THAT(typo.err, HasSubstr("typo.json: unknown field 'moters'"));
}

// The calibration's burr radius is used; a radius_mm in the config that
// disagrees with it is refused rather than silently replaced.
TEST_F(CliTest, RunRefusesARadiusThatDisagreesWithTheCalibration) {
  calibration::CalibrationData cal;
  cal.burr_radius_mm = 3.0;
  // atc run homes the simulated stage and checks its switches against the record.
  cal.homing_offsets_mm = Eigen::Vector3d::Constant(-14.0);
  cal.created = calibration::CurrentUtcTimestamp();
  calibration::WriteCalibrationFile(dir_ / "cal.json", cal);
  const std::string files =
      "\"constraints\": [\"" + fs::absolute("datasets/replay/cuboid_pocket.obj").string() +
      "\"], \"hand\": \"" + fs::absolute("datasets/replay/home.csv").string() +
      "\", \"calibration\": \"cal.json\"";
  WriteFileAtomically(dir_ / "disagree.json", "{" + files + ", \"radius_mm\": 2.5}");
  const auto r = Run("run --config " + (dir_ / "disagree.json").string() + " --duration-s 0.1");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("radius_mm = 2.5 mm but the calibration"));
  EXPECT_THAT(r.err, HasSubstr("burr_radius_mm = 3"));
  // Agreeing, or left out: the run goes ahead.
  WriteFileAtomically(dir_ / "agree.json", "{" + files + ", \"radius_mm\": 3.0}");
  const fs::path tlm = dir_ / "agree.atctlm";
  const auto ok = Run("run --config " + (dir_ / "agree.json").string() +
                      " --duration-s 0.1 --telemetry " + tlm.string());
  EXPECT_EQ(ok.code, 0) << ok.err;
  WriteFileAtomically(dir_ / "left_out.json", "{" + files + "}");
  const auto left_out = Run("run --config " + (dir_ / "left_out.json").string() +
                            " --duration-s 0.1 --telemetry " + tlm.string());
  EXPECT_EQ(left_out.code, 0) << left_out.err;
}

// atc run in the semi-automatic mode, the hand held still over the pocket:
// the burr mills the configured plan volume by itself, never leaves it, and
// says when nothing reachable is left (status line, telemetry, summary).
TEST_F(CliTest, RunSemiAutomaticMillsThePlanVolumeAndSaysDone) {
  WriteFileAtomically(dir_ / "hand.csv", "t_s,x_mm,y_mm,z_mm\n0,0,0,0\n100,0,0,0\n");
  const std::string mesh = fs::absolute("datasets/replay/cuboid_pocket.obj").string();
  const std::string config =
      R"({"constraints": [")" + mesh + R"("], "mode": "SAM", "hand": "hand.csv",
          "sam": {"region_min_K": [-4, -4, -6], "region_max_K": [4, 4, 0], "step_mm": 2,
                  "overshoot_mm": 2, "feed_mm_per_s": 100, "cells_per_tick": 64}})";
  WriteFileAtomically(dir_ / "sam.json", config);
  const fs::path tlm = dir_ / "sam.atctlm";
  const auto r = Run("run --config " + (dir_ / "sam.json").string() +
                     " --duration-s 4 --telemetry " + tlm.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("| SAM done: move on"));
  // 5 x 5 x 4 lattice cells at 2 mm in the box, all free (the walls are at 15 mm).
  EXPECT_THAT(r.out, HasSubstr("SAM: 1 stations, 100 cells milled, 0 skipped, last state done"));
  ASSERT_EQ(Run("telemetry csv " + tlm.string() + " --out " + (dir_ / "sam.csv").string()).code, 0);
  std::istringstream csv(ReadFileToString(dir_ / "sam.csv"));
  std::string line;
  std::getline(csv, line);
  const auto split = [](const std::string& l) {
    std::vector<std::string> cells(1);
    for (char c : l) {
      if (c == ',') {
        cells.emplace_back();
      } else {
        cells.back().push_back(c);
      }
    }
    return cells;
  };
  const std::vector<std::string> names = split(line);
  const auto column = [&](const std::string& n) {
    return static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin());
  };
  const std::size_t state = column("sam_state"), x = column("target_x_mm"),
                    z = column("target_z_mm");
  ASSERT_LT(state, names.size());
  int milling = 0, done = 0;
  while (std::getline(csv, line)) {
    const std::vector<std::string> c = split(line);
    if (c[state] == "3") {
      ++milling;
      EXPECT_LE(std::abs(std::stod(c[x])), 4.0 + 1e-9) << line;
      EXPECT_GE(std::stod(c[z]), -6.0 - 1e-9) << line;
      EXPECT_LE(std::stod(c[z]), 1e-9) << line;
    }
    done += c[state] == "4";
  }
  EXPECT_GT(milling, 1000);  // 100 cells, 2 mm apart, at 100 mm/s: 2 s and more.
  EXPECT_GT(done, 0);
  // Mode SAM without the plan's volume is refused, naming the field.
  WriteFileAtomically(dir_ / "no_region.json",
                      R"({"constraints": [")" + mesh + R"("], "mode": "SAM", "hand": "hand.csv"})");
  const auto bad = Run("run --config " + (dir_ / "no_region.json").string() + " --duration-s 0.1");
  EXPECT_EQ(bad.code, 1);
  EXPECT_THAT(bad.err, HasSubstr("field 'sam.region_min_K': required for mode SAM"));
}

}  // namespace
}  // namespace atc
