// The runner's writer (WriteResults) against the one reader of results.json
// (eval::ParseResultsFile) and the resume on it (ReadFinishedTrials): every
// field comes back as written, for a report and for a resume, and a wrong
// field is refused naming it. The trials are made by hand, with a value of
// its own in every field, so that a field read into another or not at all
// shows; the oracle is the trial that was written. (tests/eval/results_file
// reads what the `atc experiment` binary writes.)

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/common/version.h"
#include "atc/eval/results_file.h"
#include "atc/experiment/experiment.h"

#include "trial_geometry.h"
#include "utils/cli_runner.h"
#include "utils/error_of.h"
#include "utils/tiny_experiment.h"

namespace atc::experiment {
namespace {

using eval::LoadResultsFile;
using eval::ParseResultsFile;
using eval::ResultsCheck;
using eval::ResultsCutPlaneRecord;
using eval::ResultsFile;
using eval::ResultsFileOptions;
using eval::ResultsTrialRecord;

namespace fs = std::filesystem;
using experiment::TrialResult;
using json = nlohmann::json;
using ::testing::HasSubstr;

experiment::ExperimentConfig Config() {
  return experiment::ParseExperimentConfig(
      testing::TinyExperimentConfig("round_trip", {"osteotomy", "cuboid"}, {"EM", "SAM"}),
      "config.json");
}

experiment::FitQuality Fit(bool converged, const std::string& termination, int iterations,
                           const std::string& message) {
  return {converged, termination, iterations, message};
}

// Trial 1 of the osteotomy under SAM (cut planes, SAM record, volumes) and of
// the cuboid under EM (none of them), at the seeds the config runs them with.
std::vector<TrialResult> Trials(const experiment::ExperimentConfig& config) {
  TrialResult a;
  a.geometry = "osteotomy";
  a.mode = "SAM";
  a.trial = 1;
  a.operator_name = "experienced";
  a.seed = experiment::internal::TrialSeed(
      config, *experiment::internal::FindTrialGeometry(a.geometry), a.trial);
  a.n = 211;
  a.rms_mm = 0.1234567890123;
  a.var_mm2 = 0.0152;
  a.min_mm = -0.75;
  a.max_mm = 0.5;
  a.mean_mm = 0.03125;
  a.pv_mm = 1.25;
  a.pv_minzone_mm = 1.1875;
  a.model_json = R"({"planes":[{"normal":[1,0,0],"offset_mm":-5.5}]})";
  a.milling_time_s = 41.5;
  a.wall_time_s = 2.75;
  a.ticks = 10375;
  a.powered_ticks = 9001;
  a.safe_ticks = 17;
  a.overflows = 3;
  a.dir = "trials/osteotomy_SAM_1";
  a.fit = Fit(true, "converged", 12, "Function tolerance reached.");
  a.overcut_volume_mm3 = 12.5;
  a.undercut_volume_mm3 = 0.0625;
  a.digitizer = {200, 260, 40, 20, 211};
  experiment::CutPlaneEvaluation distal;
  distal.name = "distal_cut";
  distal.n = 120;
  distal.rms_mm = 0.0625;
  distal.pv_mm = 0.375;
  distal.position_error_mm = -0.1875;
  distal.angle_error_deg = 0.4375;
  distal.planned_min_mm = -0.25;
  distal.planned_max_mm = 0.3125;
  distal.normal_K = Eigen::Vector3d(0.6, -0.8, 0.0);
  distal.offset_mm = -7.125;
  distal.fit = Fit(true, "converged", 4, "");
  experiment::CutPlaneEvaluation proximal = distal;
  proximal.name = "proximal_cut";
  proximal.n = 91;
  proximal.position_error_mm = 0.15625;
  proximal.normal_K = Eigen::Vector3d(-0.6, 0.8, 0.0);
  proximal.fit = Fit(false, "no_convergence", 50, "Maximum number of iterations reached.");
  a.cut_planes = {distal, proximal};
  a.sam = TrialResult::Sam{14, 12, 3000000000LL, 2750, 250, true};

  TrialResult b;
  b.geometry = "cuboid";
  b.mode = "EM";
  b.trial = 1;
  b.operator_name = "novice_a";
  b.seed = experiment::internal::TrialSeed(
      config, *experiment::internal::FindTrialGeometry(b.geometry), b.trial);
  b.n = 200;
  b.rms_mm = 0.25;
  b.var_mm2 = 0.0576;
  b.min_mm = -0.625;
  b.max_mm = -0.015625;
  b.mean_mm = -0.3;
  b.pv_mm = 0.609375;
  b.pv_minzone_mm = 0.59375;
  b.model_json = R"({"normal":[0,0,1],"offset_mm":-3.0})";
  b.milling_time_s = 20.25;
  b.wall_time_s = 1.5;
  b.ticks = 5063;
  b.powered_ticks = 5000;
  b.safe_ticks = 0;
  b.overflows = 0;
  b.dir = "trials/cuboid_EM_1";
  b.fit = Fit(false, "failure", 0, "Residual blocks are empty.");
  b.digitizer = {200, 203, 3, 0, 200};
  return {a, b};
}

// Every field of `r` is the one `t` was written with.
void ExpectRecordOf(const ResultsTrialRecord& r, const TrialResult& t) {
  EXPECT_EQ(r.key.geometry, t.geometry);
  EXPECT_EQ(r.key.mode, t.mode);
  EXPECT_EQ(r.key.trial, t.trial);
  EXPECT_EQ(r.key.seed, t.seed);
  EXPECT_EQ(r.operator_name, t.operator_name);
  EXPECT_EQ(r.n, static_cast<std::int64_t>(t.n));
  EXPECT_EQ(r.rms_mm, t.rms_mm);
  EXPECT_EQ(r.var_mm2, t.var_mm2);
  EXPECT_EQ(r.min_mm, t.min_mm);
  EXPECT_EQ(r.max_mm, t.max_mm);
  EXPECT_EQ(r.mean_mm, t.mean_mm);
  EXPECT_EQ(r.pv_mm, t.pv_mm);
  EXPECT_EQ(r.pv_minzone_mm, t.pv_minzone_mm);
  EXPECT_EQ(json::parse(r.model_json), json::parse(t.model_json));
  EXPECT_EQ(r.milling_time_s, t.milling_time_s);
  EXPECT_EQ(r.wall_time_s, t.wall_time_s);
  EXPECT_EQ(r.ticks, t.ticks);
  EXPECT_EQ(r.powered_ticks, t.powered_ticks);
  EXPECT_EQ(r.safe_ticks, t.safe_ticks);
  EXPECT_EQ(r.interval_overflows, t.overflows);
  EXPECT_EQ(r.overcut_volume_mm3, t.overcut_volume_mm3);
  EXPECT_EQ(r.undercut_volume_mm3, t.undercut_volume_mm3);
  EXPECT_EQ(r.files.deviations_csv, t.dir + "/deviations.csv");
  EXPECT_EQ(r.files.cloud_pcd, t.dir + "/cloud.pcd");
  EXPECT_EQ(r.files.deviation_map_csv, t.cut_planes.empty() ? t.dir + "/deviation_map.csv" : "");
  EXPECT_EQ(r.files.mesh_ply, "");
  ASSERT_TRUE(r.fit.has_value());
  EXPECT_EQ(r.fit->converged, t.fit.converged);
  EXPECT_EQ(r.fit->termination, t.fit.termination);
  EXPECT_EQ(r.fit->iterations, t.fit.iterations);
  EXPECT_EQ(r.fit->message, t.fit.message);
  ASSERT_TRUE(r.digitizer.has_value());
  EXPECT_EQ(r.digitizer->requested, t.digitizer.requested);
  EXPECT_EQ(r.digitizer->attempts, t.digitizer.attempts);
  EXPECT_EQ(r.digitizer->misses, t.digitizer.misses);
  EXPECT_EQ(r.digitizer->started_inside, t.digitizer.started_inside);
  EXPECT_EQ(r.digitizer->points, t.digitizer.points);
  ASSERT_EQ(r.cut_planes.size(), t.cut_planes.size());
  for (std::size_t i = 0; i < t.cut_planes.size(); ++i) {
    const ResultsCutPlaneRecord& c = r.cut_planes[i];
    const experiment::CutPlaneEvaluation& e = t.cut_planes[i];
    EXPECT_EQ(c.name, e.name);
    EXPECT_EQ(c.n, static_cast<std::int64_t>(e.n));
    EXPECT_EQ(c.rms_mm, e.rms_mm);
    EXPECT_EQ(c.pv_mm, e.pv_mm);
    EXPECT_EQ(c.position_error_mm, e.position_error_mm);
    EXPECT_EQ(c.angle_error_deg, e.angle_error_deg);
    EXPECT_EQ(c.planned_min_mm, e.planned_min_mm);
    EXPECT_EQ(c.planned_max_mm, e.planned_max_mm);
    EXPECT_EQ(c.normal, (std::array<double, 3>{e.normal_K.x(), e.normal_K.y(), e.normal_K.z()}));
    EXPECT_EQ(c.offset_mm, e.offset_mm);
    EXPECT_EQ(c.fit.converged, e.fit.converged);
    EXPECT_EQ(c.fit.termination, e.fit.termination);
    EXPECT_EQ(c.fit.iterations, e.fit.iterations);
    EXPECT_EQ(c.fit.message, e.fit.message);
  }
  ASSERT_EQ(r.sam.has_value(), t.sam.has_value());
  if (t.sam) {
    EXPECT_EQ(r.sam->stations, t.sam->stations);
    EXPECT_EQ(r.sam->stations_held, t.sam->stations_held);
    EXPECT_EQ(r.sam->cells, t.sam->cells);
    EXPECT_EQ(r.sam->done_cells, t.sam->done_cells);
    EXPECT_EQ(r.sam->skipped_cells, t.sam->skipped_cells);
    EXPECT_EQ(r.sam->finished, t.sam->finished);
  }
}

class ResultsFileRoundTripTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::MakeTestScratchDir("atc_results_file");
    experiment::WriteResults(config_, trials_, dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  json Written() const { return testing::ReadJsonFile(dir_ / "results.json"); }
  void Rewrite(const json& doc) const {
    WriteFileAtomically(dir_ / "results.json", doc.dump(2) + "\n");
  }

  const experiment::ExperimentConfig config_ = Config();
  const std::vector<TrialResult> trials_ = Trials(config_);
  fs::path dir_;
};

TEST_F(ResultsFileRoundTripTest, EveryFieldTheRunnerWritesIsReadBack) {
  for (const ResultsCheck check : {ResultsCheck::kReport, ResultsCheck::kResume}) {
    ResultsFileOptions options;
    options.check = check;
    const ResultsFile file = LoadResultsFile(dir_ / "results.json", options);
    EXPECT_EQ(file.source, (dir_ / "results.json").string());
    EXPECT_EQ(file.toolkit_version, kVersion);
    EXPECT_EQ(file.git_describe, kGitDescribe);
    EXPECT_EQ(json::parse(file.config_json),
              json::parse(experiment::ExperimentConfigToJson(config_)));
    EXPECT_EQ(file.config_seed, config_.seed);
    ASSERT_EQ(file.trials.size(), trials_.size());
    for (std::size_t i = 0; i < trials_.size(); ++i) {
      EXPECT_EQ(file.trials[i].index, i);
      ExpectRecordOf(file.trials[i], trials_[i]);
    }
  }
}

// The resume converts the records back into the trials written: written
// again, they give the same file, byte for byte.
TEST_F(ResultsFileRoundTripTest, AResumedRunWritesTheSameFile) {
  const std::string before = ReadFileToString(dir_ / "results.json");
  const std::vector<TrialResult> done = experiment::ReadFinishedTrials(config_, dir_);
  ASSERT_EQ(done.size(), trials_.size());
  for (std::size_t i = 0; i < done.size(); ++i) EXPECT_EQ(done[i].dir, trials_[i].dir);
  experiment::WriteResults(config_, done, dir_);
  EXPECT_EQ(ReadFileToString(dir_ / "results.json"), before);
}

// A record of another seed is skipped unread; one without the fit record
// (older runs) is read but run again; a report reads both.
TEST_F(ResultsFileRoundTripTest, AResumeSkipsAnotherSeedAndRerunsATrialWithoutFit) {
  json doc = Written();
  doc["trials"][0]["seed"] = trials_[0].seed + 1;
  doc["trials"][0]["rms_mm"] = "not read";
  doc["trials"][1].erase("fit");
  Rewrite(doc);
  EXPECT_TRUE(experiment::ReadFinishedTrials(config_, dir_).empty());
  doc["trials"][0]["rms_mm"] = 0.5;
  Rewrite(doc);
  const ResultsFile file = LoadResultsFile(dir_ / "results.json");
  ASSERT_EQ(file.trials.size(), 2u);
  EXPECT_FALSE(file.trials[1].fit.has_value());
}

struct Mutation {
  const char* name;
  std::function<void(json&)> apply;
  const char* expected;  // The error after "<file>: ".
};

TEST_F(ResultsFileRoundTripTest, AWrongFieldIsNamed) {
  const Mutation both[] = {
      {"normal size",
       [](json& d) {
         d["trials"][0]["cut_planes"][1]["normal"] = {1, 2};
       },
       "field 'trials[0].cut_planes[1].normal': expected an array of 3 numbers"},
      {"plane rms", [](json& d) { d["trials"][0]["cut_planes"][0]["rms_mm"] = -0.5; },
       "field 'trials[0].cut_planes[0].rms_mm': expected a number >= 0, got -0.5"},
      {"sam finished", [](json& d) { d["trials"][0]["sam"]["finished"] = "yes"; },
       "field 'trials[0].sam.finished': expected true or false, got 'yes'"},
      {"digitizer points", [](json& d) { d["trials"][1]["digitizer"]["points"] = 1.5; },
       "field 'trials[1].digitizer.points': expected an integer in [-2147483648, 2147483647], "
       "got 1.5"},
      {"digitizer type", [](json& d) { d["trials"][1]["digitizer"] = 7; },
       "field 'trials[1].digitizer': expected an object, got 7"},
      {"wall time", [](json& d) { d["trials"][1]["wall_time_s"] = -1; },
       "field 'trials[1].wall_time_s': expected a number >= 0, got -1"},
      {"fit termination", [](json& d) { d["trials"][1]["fit"].erase("termination"); },
       "missing field 'trials[1].fit.termination'"},
      {"mode", [](json& d) { d["trials"][1]["mode"] = "XM"; },
       "field 'trials[1].mode': expected one of: PCM, EM, SM, SAM, got 'XM'"},
      {"mean", [](json& d) { d["trials"][1]["mean_mm"] = 0.0; },
       "field 'trials[1].mean_mm': lies outside [min_mm, max_mm]"},
      {"duplicate", [](json& d) { d["trials"].push_back(d["trials"][1]); },
       "field 'trials[2]': duplicate entry for geometry cuboid, trial 1, mode EM"},
  };
  // What a resume needs to write a kept trial back as it was.
  const Mutation resume_only[] = {
      {"model", [](json& d) { d["trials"][1].erase("model"); }, "missing field 'trials[1].model'"},
      {"plane fit", [](json& d) { d["trials"][0]["cut_planes"][0].erase("fit"); },
       "missing field 'trials[0].cut_planes[0].fit'"},
  };
  const std::string src = (dir_ / "results.json").string();
  const json written = Written();
  for (const ResultsCheck check : {ResultsCheck::kReport, ResultsCheck::kResume}) {
    ResultsFileOptions options;
    options.check = check;
    for (const auto& c : both) {
      json doc = written;
      c.apply(doc);
      EXPECT_THAT(testing::ErrorOf([&] { ParseResultsFile(doc.dump(), src, options); }),
                  HasSubstr(src + ": " + c.expected))
          << c.name;
    }
    for (const auto& c : resume_only) {
      json doc = written;
      c.apply(doc);
      if (check == ResultsCheck::kReport) {
        EXPECT_NO_THROW(ParseResultsFile(doc.dump(), src, options)) << c.name;
      } else {
        EXPECT_THAT(testing::ErrorOf([&] { ParseResultsFile(doc.dump(), src, options); }),
                    HasSubstr(src + ": " + c.expected))
            << c.name;
      }
    }
  }
  // The resume refuses the file in the same words, and says what to do.
  json doc = written;
  doc["trials"][0]["sam"]["finished"] = "yes";
  Rewrite(doc);
  EXPECT_THAT(testing::ErrorOf([&] { experiment::ReadFinishedTrials(config_, dir_); }),
              HasSubstr(src + ": field 'trials[0].sam.finished': expected true or false, got "
                              "'yes' (cannot resume; use another --out or drop --resume)"));
}

}  // namespace
}  // namespace atc::experiment
