// The one reader of results.json (eval::ParseResultsFile) against what the
// runner writes: a tiny `atc experiment` of the cuboid and the osteotomy under
// EM and SAM (every record the runner has: cut planes, the SAM record), read
// with both checks; every field is compared with the document as a plain JSON
// parser sees it, and a wrong field is refused naming it.

#include "atc/eval/results_file.h"

#include <filesystem>
#include <functional>
#include <set>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"

#include "utils/cli_runner.h"
#include "utils/error_of.h"
#include "utils/tiny_experiment.h"

namespace atc::eval {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using ::testing::HasSubstr;

// Every field a trial record of the runner may have; a field the runner
// starts writing fails ExpectRecordOf until the reader and this list know it.
const std::set<std::string> kTrialFields = {"geometry",
                                            "trial",
                                            "mode",
                                            "operator",
                                            "seed",
                                            "n",
                                            "rms_mm",
                                            "var_mm2",
                                            "min_mm",
                                            "max_mm",
                                            "mean_mm",
                                            "pv_mm",
                                            "pv_minzone_mm",
                                            "model",
                                            "milling_time_s",
                                            "wall_time_s",
                                            "ticks",
                                            "powered_ticks",
                                            "safe_ticks",
                                            "interval_overflows",
                                            "overcut_volume_mm3",
                                            "undercut_volume_mm3",
                                            "files",
                                            "fit",
                                            "digitizer",
                                            "cut_planes",
                                            "sam"};

std::optional<double> OptionalNumber(const json& t, const char* key) {
  if (!t.contains(key) || t.at(key).is_null()) return std::nullopt;
  return t.at(key).get<double>();
}

void ExpectFit(const ResultsFitRecord& f, const json& j) {
  EXPECT_EQ(f.converged, j.at("converged").get<bool>());
  EXPECT_EQ(f.termination, j.at("termination").get<std::string>());
  EXPECT_EQ(f.iterations, j.at("iterations").get<std::int64_t>());
  EXPECT_EQ(f.message, j.at("message").get<std::string>());
}

std::string PathOr(const json& files, const char* key) {
  return files.contains(key) && files.at(key).is_string() ? files.at(key).get<std::string>() : "";
}

void ExpectRecordOf(const ResultsTrialRecord& r, const json& t) {
  for (const auto& item : t.items()) EXPECT_EQ(kTrialFields.count(item.key()), 1u) << item.key();
  EXPECT_EQ(r.key.geometry, t.at("geometry").get<std::string>());
  EXPECT_EQ(r.key.trial, t.at("trial").get<int>());
  EXPECT_EQ(r.key.mode, t.at("mode").get<std::string>());
  EXPECT_EQ(r.key.seed, t.at("seed").get<std::uint64_t>());
  EXPECT_EQ(r.operator_name, t.at("operator").get<std::string>());
  EXPECT_EQ(r.n, t.at("n").get<std::int64_t>());
  for (const auto& [key, value] : {std::pair{"rms_mm", r.rms_mm},
                                   {"var_mm2", r.var_mm2},
                                   {"min_mm", r.min_mm},
                                   {"max_mm", r.max_mm},
                                   {"mean_mm", r.mean_mm}}) {
    EXPECT_EQ(value, t.at(key).get<double>()) << key;
  }
  EXPECT_EQ(r.pv_mm, OptionalNumber(t, "pv_mm"));
  EXPECT_EQ(r.pv_minzone_mm, OptionalNumber(t, "pv_minzone_mm"));
  EXPECT_EQ(r.milling_time_s, OptionalNumber(t, "milling_time_s"));
  EXPECT_EQ(r.wall_time_s, OptionalNumber(t, "wall_time_s"));
  EXPECT_EQ(r.overcut_volume_mm3, OptionalNumber(t, "overcut_volume_mm3"));
  EXPECT_EQ(r.undercut_volume_mm3, OptionalNumber(t, "undercut_volume_mm3"));
  EXPECT_EQ(r.ticks, t.at("ticks").get<std::int64_t>());
  EXPECT_EQ(r.powered_ticks, t.at("powered_ticks").get<std::int64_t>());
  EXPECT_EQ(r.safe_ticks, t.at("safe_ticks").get<std::int64_t>());
  EXPECT_EQ(r.interval_overflows, t.at("interval_overflows").get<std::int64_t>());
  EXPECT_EQ(json::parse(r.model_json), t.at("model"));
  const json& files = t.at("files");
  EXPECT_EQ(r.files.deviations_csv, PathOr(files, "deviations_csv"));
  EXPECT_EQ(r.files.deviation_map_csv, PathOr(files, "deviation_map_csv"));
  EXPECT_EQ(r.files.mesh_ply, PathOr(files, "mesh_ply"));
  EXPECT_EQ(r.files.cloud_pcd, PathOr(files, "cloud_pcd"));
  ASSERT_TRUE(r.fit.has_value());
  ExpectFit(*r.fit, t.at("fit"));
  ASSERT_TRUE(r.digitizer.has_value());
  const json& d = t.at("digitizer");
  EXPECT_EQ(r.digitizer->requested, d.at("requested").get<int>());
  EXPECT_EQ(r.digitizer->attempts, d.at("attempts").get<int>());
  EXPECT_EQ(r.digitizer->misses, d.at("misses").get<int>());
  EXPECT_EQ(r.digitizer->started_inside, d.at("started_inside").get<int>());
  EXPECT_EQ(r.digitizer->points, d.at("points").get<int>());
  const json planes = t.value("cut_planes", json::array());
  ASSERT_EQ(r.cut_planes.size(), planes.size());
  for (std::size_t i = 0; i < planes.size(); ++i) {
    const ResultsCutPlaneRecord& c = r.cut_planes[i];
    const json& p = planes[i];
    EXPECT_EQ(c.name, p.at("name").get<std::string>());
    EXPECT_EQ(c.n, p.at("n").get<std::int64_t>());
    EXPECT_EQ(c.rms_mm, p.at("rms_mm").get<double>());
    EXPECT_EQ(c.pv_mm, p.at("pv_mm").get<double>());
    EXPECT_EQ(c.position_error_mm, p.at("position_error_mm").get<double>());
    EXPECT_EQ(c.angle_error_deg, p.at("angle_error_deg").get<double>());
    EXPECT_EQ(c.planned_min_mm, p.at("planned_min_mm").get<double>());
    EXPECT_EQ(c.planned_max_mm, p.at("planned_max_mm").get<double>());
    EXPECT_EQ(c.normal, (p.at("normal").get<std::array<double, 3>>()));
    EXPECT_EQ(c.offset_mm, p.at("offset_mm").get<double>());
    ExpectFit(c.fit, p.at("fit"));
  }
  ASSERT_EQ(r.sam.has_value(), t.contains("sam"));
  if (r.sam) {
    const json& m = t.at("sam");
    EXPECT_EQ(r.sam->stations, m.at("stations").get<int>());
    EXPECT_EQ(r.sam->stations_held, m.at("stations_held").get<int>());
    EXPECT_EQ(r.sam->cells, m.at("cells").get<std::int64_t>());
    EXPECT_EQ(r.sam->done_cells, m.at("done_cells").get<std::int64_t>());
    EXPECT_EQ(r.sam->skipped_cells, m.at("skipped_cells").get<std::int64_t>());
    EXPECT_EQ(r.sam->finished, m.at("finished").get<bool>());
  }
}

// One tiny run for the whole suite (under a second).
class ResultsFileTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(testing::MakeTestScratchDir("atc_results_file"));
    WriteFileAtomically(
        *dir_ / "config.json",
        testing::TinyExperimentConfig("reader", {"cuboid", "osteotomy"}, {"EM", "SAM"}));
    const testing::CliResult r =
        testing::RunProgram(ATC_BINARY, {"experiment", (*dir_ / "config.json").string(), "--out",
                                         (*dir_ / "run").string(), "--no-report"});
    ASSERT_EQ(r.code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static fs::path Results() { return *dir_ / "run" / "results.json"; }
  static fs::path* dir_;
};
fs::path* ResultsFileTest::dir_ = nullptr;

TEST_F(ResultsFileTest, EveryFieldTheRunnerWritesIsReadBack) {
  const json doc = testing::ReadJsonFile(Results());
  ASSERT_EQ(doc.at("trials").size(), 4u);
  for (const ResultsCheck check : {ResultsCheck::kReport, ResultsCheck::kResume}) {
    ResultsFileOptions options;
    options.check = check;
    const ResultsFile file = LoadResultsFile(Results(), options);
    EXPECT_EQ(file.source, Results().string());
    EXPECT_EQ(file.toolkit_version, doc.at("toolkit_version").get<std::string>());
    EXPECT_EQ(file.git_describe, doc.at("git_describe").get<std::string>());
    EXPECT_EQ(file.config_json, doc.at("config").dump(2));
    EXPECT_EQ(file.config_seed, doc.at("config").at("seed").get<std::uint64_t>());
    ASSERT_EQ(file.trials.size(), doc.at("trials").size());
    std::size_t with_planes = 0, with_sam = 0;
    for (std::size_t i = 0; i < file.trials.size(); ++i) {
      EXPECT_EQ(file.trials[i].index, i);
      ExpectRecordOf(file.trials[i], doc.at("trials")[i]);
      with_planes += file.trials[i].cut_planes.empty() ? 0 : 1;
      with_sam += file.trials[i].sam ? 1 : 0;
    }
    EXPECT_EQ(with_planes, 2u);  // The osteotomy's two trials.
    EXPECT_EQ(with_sam, 2u);
  }
}

// A resume reads only what `keep` keeps: the rest of another record is not
// judged (here a wrong field in it).
TEST_F(ResultsFileTest, AResumeSkipsWhatItDoesNotKeep) {
  json doc = testing::ReadJsonFile(Results());
  doc["trials"][0]["rms_mm"] = "not read";
  ResultsFileOptions options;
  options.check = ResultsCheck::kResume;
  const std::string skipped =
      doc["trials"][0]["geometry"].get<std::string>() + doc["trials"][0]["mode"].get<std::string>();
  options.keep = [&](const ResultsTrialKey& k) { return k.geometry + k.mode != skipped; };
  const ResultsFile file = ParseResultsFile(doc.dump(), "results.json", options);
  ASSERT_EQ(file.trials.size(), 3u);
  EXPECT_EQ(file.trials[0].index, 1u);
  EXPECT_THAT(testing::ErrorOf([&] { ParseResultsFile(doc.dump(), "results.json"); }),
              HasSubstr("results.json: field 'trials[0].rms_mm': expected a number >= 0, got "
                        "'not read'"));
}

struct Mutation {
  const char* name;
  std::function<void(json&)> apply;
  const char* expected;  // The error after "<file>: ".
};

// Which record is which: the runner writes them by geometry, trial, mode.
json& Of(json& doc, const std::string& geometry, const std::string& mode) {
  for (json& t : doc["trials"]) {
    if (t["geometry"] == geometry && t["mode"] == mode) return t;
  }
  ADD_FAILURE() << geometry << " " << mode;
  return doc;
}

TEST_F(ResultsFileTest, AWrongFieldIsNamed) {
  const json written = testing::ReadJsonFile(Results());
  json probe = written;
  const std::string ost =
      "trials[" + std::to_string(&Of(probe, "osteotomy", "SAM") - &probe["trials"][0]) + "]";
  const Mutation both[] = {
      {"normal size",
       [](json& d) {
         Of(d, "osteotomy", "SAM")["cut_planes"][1]["normal"] = {1, 2};
       },
       ".cut_planes[1].normal': expected an array of 3 numbers"},
      {"plane angle",
       [](json& d) { Of(d, "osteotomy", "SAM")["cut_planes"][0]["angle_error_deg"] = -1; },
       ".cut_planes[0].angle_error_deg': expected a number >= 0, got -1"},
      {"sam finished", [](json& d) { Of(d, "osteotomy", "SAM")["sam"]["finished"] = "yes"; },
       ".sam.finished': expected true or false, got 'yes'"},
      {"digitizer points", [](json& d) { Of(d, "osteotomy", "SAM")["digitizer"]["points"] = 1.5; },
       ".digitizer.points': expected an integer in [-2147483648, 2147483647], got 1.5"},
      {"wall time", [](json& d) { Of(d, "osteotomy", "SAM")["wall_time_s"] = -1; },
       ".wall_time_s': expected a number >= 0, got -1"},
      {"fit termination", [](json& d) { Of(d, "osteotomy", "SAM")["fit"].erase("termination"); },
       ".fit.termination'"},
      {"mode", [](json& d) { Of(d, "osteotomy", "SAM")["mode"] = "XM"; },
       ".mode': expected one of: PCM, EM, SM, SAM, got 'XM'"},
      {"mean",
       [](json& d) {
         json& t = Of(d, "osteotomy", "SAM");
         t["mean_mm"] = t["max_mm"].get<double>() + 1;
       },
       ".mean_mm': lies outside [min_mm, max_mm]"},
  };
  // What a resume needs to write a kept trial back as it was; a report does not.
  const Mutation resume_only[] = {
      {"model", [](json& d) { Of(d, "osteotomy", "SAM").erase("model"); }, ".model'"},
      {"plane fit", [](json& d) { Of(d, "osteotomy", "SAM")["cut_planes"][0].erase("fit"); },
       ".cut_planes[0].fit'"},
  };
  const std::string src = "run/results.json";
  for (const ResultsCheck check : {ResultsCheck::kReport, ResultsCheck::kResume}) {
    ResultsFileOptions options;
    options.check = check;
    for (const auto& c : both) {
      json doc = written;
      c.apply(doc);
      const std::string e = testing::ErrorOf([&] { ParseResultsFile(doc.dump(), src, options); });
      EXPECT_THAT(e, ::testing::StartsWith(src + ": ")) << c.name;
      EXPECT_THAT(e, HasSubstr(ost + c.expected)) << c.name;
    }
    for (const auto& c : resume_only) {
      json doc = written;
      c.apply(doc);
      if (check == ResultsCheck::kReport) {
        EXPECT_NO_THROW(ParseResultsFile(doc.dump(), src, options)) << c.name;
      } else {
        EXPECT_THAT(testing::ErrorOf([&] { ParseResultsFile(doc.dump(), src, options); }),
                    HasSubstr(src + ": missing field '" + ost + c.expected))
            << c.name;
      }
    }
  }
}

}  // namespace
}  // namespace atc::eval
