// The semi-automatic mode in the simulated experiment: the stations of the
// simulated user, its repositioning only when told, and SAM trials on the
// paper's two geometries. Coarse block and lattice, small cloud.

#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"
#include "atc/experiment/experiment.h"

#include "sam_operator.h"
#include "utils/cli_runner.h"
#include "utils/error_of.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector3d;

class SamTrialTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = ::atc::testing::MakeTestScratchDir("atc_sam_trial"); }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// Every point of the box lies within the reach (along each axis) of a
// station; the first level is at the top, none below lo.z + reach.
TEST(SamStations, CoverTheBoxWithinTheirReach) {
  const Vector3d lo(-12, -11, -12), hi(12, 12, 0);
  const double h = 6.75;
  const std::vector<Vector3d> stations = internal::SamStations(lo, hi, h);
  EXPECT_EQ(stations.size(), 2u * 2u * 2u);
  EXPECT_EQ(stations.front().z(), hi.z());
  for (const Vector3d& s : stations) EXPECT_GE(s.z(), lo.z() + h - 1e-9);
  for (double x = lo.x(); x <= hi.x(); x += 0.5) {
    for (double y = lo.y(); y <= hi.y(); y += 0.5) {
      for (double z = lo.z(); z <= hi.z(); z += 0.5) {
        bool covered = false;
        for (const Vector3d& s : stations) {
          covered = covered || (Vector3d(x, y, z) - s).cwiseAbs().maxCoeff() <= h + 1e-9;
        }
        ASSERT_TRUE(covered) << x << " " << y << " " << z;
      }
    }
  }
  // Consecutive stations of a level are neighbours (boustrophedon).
  for (std::size_t i = 1; i < 4; ++i) {
    EXPECT_LE((stations[i] - stations[i - 1]).norm(), 2 * (hi.x() - lo.x())) << i;
  }
  EXPECT_THAT(::atc::testing::ErrorOf([&] { internal::SamStations(hi, lo, h); }),
              ::testing::HasSubstr("no plan volume"));
  EXPECT_THAT(::atc::testing::ErrorOf([&] { internal::SamStations(lo, hi, 0.0); }),
              ::testing::HasSubstr("reach"));
}

// The user holds each station until SAM says "done" after its own planning;
// a "done" left over from the previous station does not move it on.
TEST(SamOperator, MovesOnOnlyWhenTold) {
  eval::OperatorProfile profile;
  std::mt19937_64 rng(7);
  const std::vector<Vector3d> stations{{0, 0, 0}, {5, 0, 0}};
  internal::SamOperator op(stations, profile, rng, 10.0);
  using pipeline::SamState;
  const double dt = 1e-3;
  int k = 0;
  for (; k < 5000 && op.stations_reached() == 0; ++k) op.Step(dt, SamState::kFollowing);
  ASSERT_EQ(op.stations_reached(), 1);
  EXPECT_NEAR(k * dt, 10.0 / profile.speed_mm_per_s, 2 * dt);   // At the user's speed.
  for (int i = 0; i < 2000; ++i) op.Step(dt, SamState::kDone);  // Stale: not told.
  EXPECT_EQ(op.pose().intended_K, stations[0]);
  op.Step(dt, SamState::kMilling);
  op.Step(dt, SamState::kDone);  // Told.
  for (int i = 0; i < 2000 && op.stations_reached() == 1; ++i) op.Step(dt, SamState::kFollowing);
  EXPECT_EQ(op.pose().intended_K, stations[1]);
  EXPECT_FALSE(op.finished());
  op.Step(dt, SamState::kPlanning);
  op.Step(dt, SamState::kDone);
  EXPECT_TRUE(op.finished());
  // Held still: tremor and drift only.
  EXPECT_LT((op.pose().home_K() - stations[1]).norm(), 3.0);
}

ExperimentConfig ExactTracking() {
  ExperimentConfig c;       // The paper experiment's physics ...
  c.camera_rate_hz = 1000;  // ... with an exact tracker,
  c.camera_latency_s = 0.0;
  c.min_points = 300;  // a small cloud, a coarser block
  c.max_points = 300;
  c.resolution_mm = 0.1;
  c.sam_step_mm = 2.0;  // and a coarse lattice.
  return c;
}

// With exact tracking SAM mills all of the plan's free volume, says it is done
// at every station, and cuts nothing outside the plan beyond the stage's lag
// (the paper's 30 ms camera costs 500-800 mm^3 of overcut in the same trial).
TEST_F(SamTrialTest, ExactTrackingMillsThePlanAndNothingElse) {
  for (const char* geometry : {"cuboid", "half_sphere"}) {
    SCOPED_TRACE(geometry);
    const TrialResult r = RunTrial(ExactTracking(), geometry, control::Mode::kSam, 1, dir_);
    ASSERT_TRUE(r.sam.has_value());
    EXPECT_TRUE(r.sam->finished);
    EXPECT_EQ(r.sam->stations_held, r.sam->stations);
    EXPECT_GT(r.sam->cells, 500);
    EXPECT_EQ(r.sam->done_cells, r.sam->cells);
    EXPECT_EQ(r.sam->skipped_cells, 0);
    ASSERT_TRUE(r.overcut_volume_mm3.has_value());
    EXPECT_LT(*r.overcut_volume_mm3, 2.0);
    EXPECT_TRUE(r.fit.converged) << r.fit.message;
    EXPECT_LT(r.rms_mm, 0.3);     // The 2 mm lattice's ridges, 0.2 mm high.
    EXPECT_EQ(r.safe_ticks, 20);  // Only the camera's start.
  }
}

// results.json records what SAM did; a resumed run reads it back.
TEST_F(SamTrialTest, ResultsJsonRecordsAndResumesTheSamRecord) {
  ExperimentConfig c = ExactTracking();
  c.geometries = {"cuboid"};
  c.modes = {control::Mode::kSam};
  c.trials = 1;
  const std::vector<TrialResult> run = RunExperiment(c, dir_, false, nullptr, nullptr);
  ASSERT_EQ(run.size(), 1u);
  ASSERT_TRUE(run[0].sam.has_value());
  const nlohmann::json j = nlohmann::json::parse(ReadFileToString(dir_ / "results.json"));
  const nlohmann::json& t = j.at("trials").at(0);
  EXPECT_EQ(t.at("mode"), "SAM");
  EXPECT_EQ(t.at("sam").at("cells").get<std::int64_t>(), run[0].sam->cells);
  EXPECT_EQ(t.at("sam").at("finished"), true);
  EXPECT_EQ(j.at("config").at("sam_step_mm"), 2.0);
  const std::vector<TrialResult> done = ReadFinishedTrials(c, dir_);
  ASSERT_EQ(done.size(), 1u);
  ASSERT_TRUE(done[0].sam.has_value());
  EXPECT_EQ(done[0].sam->done_cells, run[0].sam->done_cells);
  EXPECT_EQ(done[0].sam->stations, run[0].sam->stations);
}

// The shipped comparison is the paper experiment with SAM beside EM and SM.
TEST(SamConfig, ShippedConfigIsThePaperExperimentWithSam) {
  ExperimentConfig c = LoadExperimentConfig("datasets/experiments/sam.json");
  EXPECT_EQ(c.modes, (std::vector<control::Mode>{control::Mode::kEm, control::Mode::kSm,
                                                 control::Mode::kSam}));
  const ExperimentConfig paper = LoadExperimentConfig("datasets/experiments/paper.json");
  c.name = paper.name;
  c.modes = paper.modes;
  EXPECT_EQ(ExperimentConfigToJson(c), ExperimentConfigToJson(paper));
}

TEST(SamConfig, StepAndFeedAreChecked) {
  EXPECT_THAT(::atc::testing::ErrorOf([] {
                ParseExperimentConfig(R"({"modes": ["SAM"], "sam_step_mm": 2.5})", "c.json");
              }),
              ::testing::HasSubstr("sam_step_mm"));
  EXPECT_THAT(::atc::testing::ErrorOf(
                  [] { ParseExperimentConfig(R"({"sam_feed_mm_per_s": 0})", "c.json"); }),
              ::testing::HasSubstr("field 'sam_feed_mm_per_s'"));
  EXPECT_EQ(ParseExperimentConfig(R"({"modes": ["sam"]})", "c.json").modes,
            std::vector<control::Mode>{control::Mode::kSam});
}

}  // namespace
}  // namespace atc::experiment
