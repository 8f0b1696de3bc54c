// The femoral neck osteotomy as a trial (paper Sec. 2.8.2): the operator
// removes the slab through the plan's constraints, both cut faces are
// digitized and compared with the planned planes. Coarse block, small cloud.

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"
#include "atc/experiment/experiment.h"

#include "utils/cli_runner.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;

class OsteotomyTrialTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = ::atc::testing::MakeTestScratchDir("atc_osteotomy"); }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

ExperimentConfig ShortConfig() {
  ExperimentConfig c;  // The paper experiment's physics ...
  c.geometries = {"osteotomy"};
  c.min_points = 300;  // ... with a small cloud and a coarser block.
  c.max_points = 300;
  c.resolution_mm = 0.1;
  return c;
}

// The shipped config is the paper experiment's on the osteotomy: the same
// physics, modes, operators, trials and seed.
TEST(OsteotomyConfigTest, ShippedConfigIsThePaperExperimentOnTheOsteotomy) {
  ExperimentConfig c = LoadExperimentConfig("datasets/experiments/osteotomy.json");
  EXPECT_EQ(c.geometries, std::vector<std::string>{"osteotomy"});
  const ExperimentConfig paper = LoadExperimentConfig("datasets/experiments/paper.json");
  c.name = paper.name;
  c.geometries = paper.geometries;
  EXPECT_EQ(ExperimentConfigToJson(c), ExperimentConfigToJson(paper));
}

// With the paper's tracker (30 Hz, 30 ms late) and pointer (0.15 mm), the
// faces are where the plan puts them to within the errors of Tables 1-2.
TEST_F(OsteotomyTrialTest, EmTrialMillsBothCutPlanesToThePlan) {
  const TrialResult r = RunTrial(ShortConfig(), "osteotomy", control::Mode::kEm, 1, dir_);
  ASSERT_EQ(r.cut_planes.size(), 2u);
  EXPECT_EQ(r.cut_planes[0].name, "distal_cut");
  EXPECT_EQ(r.cut_planes[1].name, "proximal_cut");
  EXPECT_EQ(r.n, 300u);
  EXPECT_EQ(r.digitizer.misses, 0);
  for (const CutPlaneEvaluation& c : r.cut_planes) {
    SCOPED_TRACE(c.name);
    EXPECT_TRUE(c.fit.converged) << c.fit.message;
    EXPECT_GT(c.n, 100u);  // Both faces get points (by area: 52 % / 48 %).
    EXPECT_LT(std::abs(c.position_error_mm), 0.5);
    EXPECT_LT(c.angle_error_deg, 2.0);
    EXPECT_GT(c.rms_mm, 0.05);  // At least the pointer's noise ...
    EXPECT_LT(c.rms_mm, 0.5);   // ... and no more than the paper's worst.
  }
  EXPECT_FALSE(r.overcut_volume_mm3.has_value());  // Box stock: no volumes (docs).
}

// Ideal tracking (1 kHz, no latency) and an exact pointer: the ATC keeps the
// burr out of the protected bone, so no contact lies beyond either planned
// plane by more than the 0.05 mm the evaluation tests allow the pointer on
// a milled face, and the faces are flat to the walls' scallops.
TEST_F(OsteotomyTrialTest, IdealTrackingNeverCutsIntoTheProtectedBone) {
  ExperimentConfig c = ShortConfig();
  c.camera_rate_hz = 1000;
  c.camera_latency_s = 0.0;
  c.pointer_sigma_mm = 0.0;
  const TrialResult r = RunTrial(c, "osteotomy", control::Mode::kEm, 1, dir_);
  ASSERT_EQ(r.cut_planes.size(), 2u);
  for (const CutPlaneEvaluation& p : r.cut_planes) {
    SCOPED_TRACE(p.name);
    EXPECT_GT(p.planned_min_mm, -0.05);
    EXPECT_LT(std::abs(p.position_error_mm), 0.3);
    EXPECT_LT(p.angle_error_deg, 1.0);
  }
}

// results.json carries the cut planes and the plan's geometry; a resumed run
// reads them back.
TEST_F(OsteotomyTrialTest, ResultsJsonRecordsAndResumesTheCutPlanes) {
  ExperimentConfig c = ShortConfig();
  c.modes = {control::Mode::kEm};
  c.trials = 1;
  const std::vector<TrialResult> run = RunExperiment(c, dir_, false, nullptr, nullptr);
  ASSERT_EQ(run.size(), 1u);
  const nlohmann::json j = nlohmann::json::parse(ReadFileToString(dir_ / "results.json"));
  const nlohmann::json& t = j.at("trials").at(0);
  EXPECT_EQ(t.at("geometry"), "osteotomy");
  ASSERT_EQ(t.at("cut_planes").size(), 2u);
  EXPECT_EQ(t.at("cut_planes").at(1).at("name"), "proximal_cut");
  EXPECT_EQ(t.at("cut_planes").at(0).at("position_error_mm").get<double>(),
            run[0].cut_planes[0].position_error_mm);
  EXPECT_TRUE(t.at("overcut_volume_mm3").is_null());
  const nlohmann::json& o = j.at("options").at("osteotomy");
  EXPECT_EQ(o.at("plan"), "femoral_neck_osteotomy.json");
  EXPECT_NEAR(o.at("slab_half_thickness_mm").get<double>(), 5.0, 1e-9);
  EXPECT_EQ(o.at("cut_planes").at(0).at("normal"), nlohmann::json::array({1.0, 0.0, 0.0}));

  const std::vector<TrialResult> done = ReadFinishedTrials(c, dir_);
  ASSERT_EQ(done.size(), 1u);
  ASSERT_EQ(done[0].cut_planes.size(), 2u);
  EXPECT_EQ(done[0].cut_planes[1].angle_error_deg, run[0].cut_planes[1].angle_error_deg);
  EXPECT_EQ(done[0].cut_planes[0].fit.converged, run[0].cut_planes[0].fit.converged);
}

}  // namespace
}  // namespace atc::experiment
