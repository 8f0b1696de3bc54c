#include "atc/reports/results.h"

#include <functional>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/reports/tables.h"

#include "utils/error_of.h"

namespace atc::reports {
namespace {

using ::atc::testing::ErrorOf;
using ::testing::HasSubstr;
using json = nlohmann::json;

json ValidTrial() {
  return {{"geometry", "cuboid"},
          {"trial", 1},
          {"mode", "EM"},
          {"operator", "a"},
          {"seed", 18446744073709551615ull},
          {"n", 3},
          {"rms_mm", 0.5},
          {"var_mm2", 0.2},
          {"min_mm", -1.0},
          {"max_mm", 1.0},
          {"mean_mm", 0.1},
          {"pv_minzone_mm", 1.9},
          {"model", {{"normal", {0, 0, 1}}}},
          {"milling_time_s", 12.5},
          {"files", {{"deviations_csv", "d.csv"}, {"deviation_map_csv", nullptr}}}};
}

json ValidDoc() {
  json second = ValidTrial();
  second["geometry"] = "half_sphere";
  second.erase("pv_minzone_mm");
  second.erase("files");
  second.erase("model");
  return {{"toolkit_version", "9.9.9"},
          {"config", {{"seed", 42}, {"anything", {1, 2}}}},
          {"trials", {ValidTrial(), second}}};
}

TEST(ResultsTest, ParsesTheContract) {
  const RunResults run = ParseRunResults(ValidDoc().dump(), "results.json");
  EXPECT_EQ(run.toolkit_version, "9.9.9");
  ASSERT_TRUE(run.config_seed.has_value());
  EXPECT_EQ(*run.config_seed, 42u);
  EXPECT_THAT(run.config_json, HasSubstr("\"anything\""));
  ASSERT_EQ(run.trials.size(), 2u);
  const TrialResult& t = run.trials[0];
  EXPECT_EQ(t.geometry, "cuboid");
  EXPECT_EQ(t.mode, "EM");
  EXPECT_EQ(t.seed, 18446744073709551615ull);
  EXPECT_EQ(t.n, 3);
  EXPECT_DOUBLE_EQ(t.rms_mm, 0.5);
  EXPECT_EQ(t.pv_minzone_mm.value_or(-1), 1.9);
  EXPECT_EQ(t.files.deviations_csv, "d.csv");
  EXPECT_TRUE(t.files.deviation_map_csv.empty());
  EXPECT_THAT(t.model_json, HasSubstr("normal"));
  EXPECT_FALSE(run.trials[1].pv_minzone_mm.has_value());
  EXPECT_TRUE(run.trials[1].model_json.empty());
  EXPECT_EQ(run.trials[1].index, 1u);
  EXPECT_EQ(run.Trials("half_sphere").size(), 1u);
  EXPECT_EQ(run.Trials("cuboid").size(), 1u);
  EXPECT_FALSE(t.fit.has_value());  // Optional: runs that do not record it.
  EXPECT_TRUE(run.git_describe.empty());
}

TEST(ResultsTest, ParsesTheFitRecordAndRevision) {
  json doc = ValidDoc();
  doc["git_describe"] = "v0.1-3-gabc1234-dirty";
  doc["trials"][1]["fit"] = {
      {"converged", false}, {"termination", "no_convergence"}, {"iterations", 200}};
  const RunResults run = ParseRunResults(doc.dump(), "results.json");
  EXPECT_EQ(run.git_describe, "v0.1-3-gabc1234-dirty");
  ASSERT_TRUE(run.trials[1].fit.has_value());
  EXPECT_FALSE(run.trials[1].fit->converged);
  EXPECT_EQ(run.trials[1].fit->termination, "no_convergence");
  EXPECT_EQ(run.trials[1].fit->iterations, 200);
}

// The volumes against the plan are optional: a results.json written before
// they existed (ValidDoc has none) is read with them absent; null is absent.
TEST(ResultsTest, VolumesAreOptional) {
  json doc = ValidDoc();
  doc["trials"][0]["overcut_volume_mm3"] = 12.25;
  doc["trials"][0]["undercut_volume_mm3"] = 0.0;
  doc["trials"][1]["overcut_volume_mm3"] = nullptr;
  const RunResults run = ParseRunResults(doc.dump(), "results.json");
  EXPECT_EQ(run.trials[0].overcut_volume_mm3.value_or(-1), 12.25);
  EXPECT_EQ(run.trials[0].undercut_volume_mm3.value_or(-1), 0.0);
  EXPECT_FALSE(run.trials[1].overcut_volume_mm3.has_value());
  EXPECT_FALSE(run.trials[1].undercut_volume_mm3.has_value());
  const RunResults old = ParseRunResults(ValidDoc().dump(), "results.json");
  EXPECT_FALSE(old.trials[0].overcut_volume_mm3.has_value());
}

// The osteotomy's "cut_planes" are read, listed per plane in tables.md and
// cut_planes.csv, and absent from a run without them (no file, no table).
TEST(ResultsTest, CutPlanesAreReadAndTabulated) {
  json doc = ValidDoc();
  doc["trials"][0]["geometry"] = "osteotomy";
  doc["trials"][0]["cut_planes"] = {{{"name", "distal_cut"},
                                     {"n", 2},
                                     {"rms_mm", 0.25},
                                     {"pv_mm", 1.5},
                                     {"position_error_mm", -0.125},
                                     {"angle_error_deg", 0.5},
                                     {"offset_mm", -5}},
                                    {{"name", "proximal_cut"},
                                     {"n", 1},
                                     {"rms_mm", 0.0},
                                     {"pv_mm", 0.0},
                                     {"position_error_mm", 0.375},
                                     {"angle_error_deg", 0.0}}};
  const RunResults run = ParseRunResults(doc.dump(), "results.json");
  ASSERT_EQ(run.trials[0].cut_planes.size(), 2u);
  const TrialCutPlane& d = run.trials[0].cut_planes[0];
  EXPECT_EQ(d.name, "distal_cut");
  EXPECT_EQ(d.n, 2);
  EXPECT_EQ(d.position_error_mm, -0.125);
  EXPECT_EQ(run.trials[0].cut_planes[1].position_error_mm, 0.375);
  EXPECT_TRUE(run.trials[1].cut_planes.empty());

  const std::vector<ComparisonTable> tables = {
      BuildComparison(run, "osteotomy", datasets::ReferenceTable{})};
  EXPECT_EQ(CutPlanesCsv(tables),
            "geometry,trial,mode,plane,n,rms_mm,pv_mm,position_error_mm,angle_error_deg\n"
            "osteotomy,1,EM,distal_cut,2,0.25,1.5,-0.125,0.5\n"
            "osteotomy,1,EM,proximal_cut,1,0,0,0.375,0\n");
  EXPECT_THAT(CutPlanesMarkdown(tables),
              HasSubstr("| 1 | EM | distal_cut | 2 | 0.250 | 1.500 | -0.125 | 0.500 |"));
  EXPECT_THAT(CutPlanesLatex(tables),
              HasSubstr("1 & EM & distal\\_cut & 2 & 0.250 & 1.500 & $-0.125$ & 0.500 \\\\"));
  const RunResults paper = ParseRunResults(ValidDoc().dump(), "results.json");
  const std::vector<ComparisonTable> none = {
      BuildComparison(paper, "cuboid", datasets::ReferenceTable{})};
  EXPECT_EQ(CutPlanesCsv(none), "");
  EXPECT_EQ(CutPlanesMarkdown(none), "");
  EXPECT_EQ(CutPlanesLatex(none), "");

  doc["trials"][0]["cut_planes"][0]["angle_error_deg"] = -1;
  EXPECT_THAT(ErrorOf([&] { ParseRunResults(doc.dump(), "results.json"); }),
              HasSubstr("angle_error_deg"));
}

struct Mutation {
  const char* name;
  std::function<void(json&)> apply;
  const char* expected;  // Substring of the error.
};

// The messages are JsonFields' (the same wording as every other config and
// results file): the file, the field's path and what was expected.
TEST(ResultsTest, ErrorsNameTheFileAndTheField) {
  const Mutation cases[] = {
      {"no version", [](json& d) { d.erase("toolkit_version"); },
       "missing field 'toolkit_version'"},
      {"no config", [](json& d) { d.erase("config"); }, "missing field 'config'"},
      {"no trials", [](json& d) { d.erase("trials"); }, "missing field 'trials'"},
      {"trials object", [](json& d) { d["trials"] = json::object(); },
       "field 'trials': expected an array of objects, got an object"},
      {"trials empty", [](json& d) { d["trials"] = json::array(); },
       "field 'trials': expected a non-empty array of trial objects (nothing to report)"},
      {"trial not object", [](json& d) { d["trials"][1] = 3; },
       "field 'trials[1]': expected an object, got 3"},
      {"rms string", [](json& d) { d["trials"][1]["rms_mm"] = "0.3"; },
       "field 'trials[1].rms_mm': expected a number >= 0, got '0.3'"},
      {"rms missing", [](json& d) { d["trials"][0].erase("rms_mm"); },
       "missing field 'trials[0].rms_mm'"},
      {"geometry", [](json& d) { d["trials"][0]["geometry"] = "cube 1"; },
       "field 'trials[0].geometry': expected a geometry name (a letter, then up to 63 letters, "
       "digits, '_' or '-'), got 'cube 1'"},
      {"geometry type", [](json& d) { d["trials"][0]["geometry"] = 1; },
       "field 'trials[0].geometry': expected a string, got 1"},
      {"mode", [](json& d) { d["trials"][1]["mode"] = "XM"; },
       "field 'trials[1].mode': expected one of: PCM, EM, SM, SAM, got 'XM'"},
      {"mode case", [](json& d) { d["trials"][1]["mode"] = "sam"; },
       "field 'trials[1].mode': expected one of: PCM, EM, SM, SAM, got 'sam'"},
      {"mode type", [](json& d) { d["trials"][1]["mode"] = 3; },
       "field 'trials[1].mode': expected one of: PCM, EM, SM, SAM, got 3"},
      {"trial 0", [](json& d) { d["trials"][0]["trial"] = 0; },
       "field 'trials[0].trial': expected an integer in [1, 1000000], got 0"},
      {"trial float", [](json& d) { d["trials"][0]["trial"] = 1.5; },
       "field 'trials[0].trial': expected an integer in [1, 1000000], got 1.5"},
      {"seed negative", [](json& d) { d["trials"][0]["seed"] = -3; },
       "field 'trials[0].seed': expected a non-negative integer, got -3"},
      {"n negative", [](json& d) { d["trials"][0]["n"] = -1; },
       "field 'trials[0].n': expected an integer >= 0, got -1"},
      {"var negative", [](json& d) { d["trials"][0]["var_mm2"] = -0.1; },
       "field 'trials[0].var_mm2': expected a number >= 0, got -0.1"},
      {"min > max", [](json& d) { d["trials"][0]["min_mm"] = 2.0; },
       "field 'trials[0].min_mm': exceeds max_mm"},
      {"mean outside", [](json& d) { d["trials"][0]["mean_mm"] = 5.0; },
       "field 'trials[0].mean_mm': lies outside [min_mm, max_mm]"},
      {"operator", [](json& d) { d["trials"][0]["operator"] = 7; },
       "field 'trials[0].operator': expected a string, got 7"},
      {"files type", [](json& d) { d["trials"][0]["files"] = "x"; },
       "field 'trials[0].files': expected an object, got 'x'"},
      {"file path type", [](json& d) { d["trials"][0]["files"]["mesh_ply"] = 1; },
       "field 'trials[0].files.mesh_ply': expected a path string or null, got 1"},
      {"fit type", [](json& d) { d["trials"][0]["fit"] = 1; },
       "field 'trials[0].fit': expected an object, got 1"},
      {"fit converged missing", [](json& d) { d["trials"][0]["fit"] = json::object(); },
       "missing field 'trials[0].fit.converged'"},
      {"fit converged type",
       [](json& d) {
         d["trials"][0]["fit"] = {{"converged", 1}};
       },
       "field 'trials[0].fit.converged': expected true or false, got 1"},
      {"fit iterations type",
       [](json& d) {
         d["trials"][0]["fit"] = {{"converged", true}, {"iterations", "3"}};
       },
       "field 'trials[0].fit.iterations': expected an integer >= 0, got '3'"},
      {"git_describe type", [](json& d) { d["git_describe"] = 3; },
       "field 'git_describe': expected a string, got 3"},
      {"model type", [](json& d) { d["trials"][0]["model"] = 1; },
       "field 'trials[0].model': expected an object, got 1"},
      {"time negative", [](json& d) { d["trials"][0]["milling_time_s"] = -1; },
       "field 'trials[0].milling_time_s': expected a number >= 0, got -1"},
      {"overcut negative", [](json& d) { d["trials"][0]["overcut_volume_mm3"] = -0.5; },
       "field 'trials[0].overcut_volume_mm3': expected a number >= 0, got -0.5"},
      {"undercut type", [](json& d) { d["trials"][0]["undercut_volume_mm3"] = "1"; },
       "field 'trials[0].undercut_volume_mm3': expected a number >= 0, got '1'"},
      {"duplicate", [](json& d) { d["trials"][1]["geometry"] = "cuboid"; },
       "field 'trials[1]': duplicate entry for geometry cuboid, trial 1, mode EM"},
  };
  for (const auto& c : cases) {
    json doc = ValidDoc();
    c.apply(doc);
    const std::string e = ErrorOf([&] { ParseRunResults(doc.dump(), "run/results.json"); });
    EXPECT_THAT(e, ::testing::StartsWith("run/results.json: ")) << c.name;
    EXPECT_THAT(e, HasSubstr(c.expected)) << c.name;
  }
}

// Any identifier-like geometry is a run's own (atc eval --geometry); the
// paper's two are not special to the reader.
TEST(ResultsTest, AnyGeometryNameIsAccepted) {
  json doc = ValidDoc();
  doc["trials"][0]["geometry"] = "plate-2";
  doc["trials"][1]["geometry"] = "Bowl_R20";
  const RunResults run = ParseRunResults(doc.dump(), "r.json");
  EXPECT_EQ(run.trials[0].geometry, "plate-2");
  EXPECT_EQ(run.Geometries(), (std::vector<std::string>{"plate-2", "Bowl_R20"}));
  EXPECT_TRUE(IsGeometryName("a"));
  EXPECT_TRUE(IsGeometryName(std::string(64, 'g')));
  EXPECT_FALSE(IsGeometryName(std::string(65, 'g')));
  for (const char* bad : {"", "1cube", "_x", "a b", "a/b", "a.b", "h\u00e9"}) {
    EXPECT_FALSE(IsGeometryName(bad)) << bad;
  }
}

TEST(ResultsTest, MalformedJsonNamesTheFileAndPosition) {
  const std::string e = ErrorOf(
      [] { ParseRunResults("{\n  \"toolkit_version\": \"1\",\n  \"config\": {,\n}", "r.json"); });
  EXPECT_THAT(e, HasSubstr("r.json: malformed JSON"));
  EXPECT_THAT(e, HasSubstr("line 3"));
  // A number beyond double range is nlohmann's out_of_range, not parse_error.
  EXPECT_THAT([] { ParseRunResults("{\"toolkit_version\": 1e999}", "r.json"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("r.json: malformed JSON")));
  EXPECT_THROW(ParseRunResults("[1, 2]", "r.json"), std::exception);
}

TEST(ResultsTest, LoadNamesAMissingFile) {
  EXPECT_THAT(ErrorOf([] { LoadRunResults("/nonexistent/dir/results.json"); }),
              HasSubstr("/nonexistent/dir/results.json"));
}

}  // namespace
}  // namespace atc::reports
