// Golden values of one short trial: the whole chain (operator, camera,
// pipeline, stage, spindle, material removal, digitizer, fit) must give these
// numbers bit for bit. They were computed on the reference toolchain (GCC 12,
// libstdc++, glibc, x86-64); the random variates are the project's own
// (atc/common/random.h), so a standard library cannot change them, but a libm
// with other sin/cos/log roundings can: elsewhere the test is skipped.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"
#include "atc/experiment/experiment.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;

std::string Hex(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%a", x);
  return buf;
}

class TrialGoldenTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() /
        ("atc_trial_golden_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

ExperimentConfig ShortConfig() {
  ExperimentConfig c;  // The paper experiment's defaults, seed 1 ...
  c.min_points = 300;  // ... with a fixed, small cloud and a coarser block.
  c.max_points = 400;
  c.resolution_mm = 0.1;
  return c;
}

// The default cut merges the burr's steps within cut_tolerance_mm (1 um) of
// the path: the statistics move in the fifth digit against the step-by-step
// cut below, the tick counts not at all (EM: the material does not act on
// the hand while the burr cuts).
TEST_F(TrialGoldenTest, HalfSphereEmTrialOne) {
#if !(defined(__GLIBCXX__) && defined(__GLIBC__) && defined(__x86_64__))
  GTEST_SKIP() << "golden values are of the reference toolchain (libstdc++, glibc, x86-64)";
#endif
  const TrialResult r = RunTrial(ShortConfig(), "half_sphere", control::Mode::kEm, 1, dir_);
  EXPECT_TRUE(r.fit.converged) << r.fit.message;
  EXPECT_EQ(r.fit.iterations, 8);
  EXPECT_EQ(r.seed, 1000003ull + 101ull + 7ull);
  EXPECT_EQ(r.digitizer.requested, 321);
  EXPECT_EQ(r.digitizer.attempts, 321);
  EXPECT_EQ(r.n, 321u);
  EXPECT_EQ(r.ticks, 83939);
  EXPECT_EQ(r.powered_ticks, 83889);
  EXPECT_EQ(Hex(r.rms_mm), "0x1.824aea5ebab1p-2");
  EXPECT_EQ(Hex(r.min_mm), "-0x1.15d7a6f36492p+0");
  EXPECT_EQ(Hex(r.max_mm), "0x1.288281de68428p+0");
  EXPECT_EQ(Hex(r.mean_mm), "-0x1.a06b2de537ceep-5");
}

// Every step cut as it is (cut_tolerance_mm 0): the values of the exact
// projection (docs/controller.md) and of the hand model's own sine
// (multisine_sin.h, last bits against libm's); a change of the controller,
// the sampler, the cut or the fit moves them on purpose.
TEST_F(TrialGoldenTest, HalfSphereEmTrialOneCutStepByStep) {
#if !(defined(__GLIBCXX__) && defined(__GLIBC__) && defined(__x86_64__))
  GTEST_SKIP() << "golden values are of the reference toolchain (libstdc++, glibc, x86-64)";
#endif
  ExperimentConfig c = ShortConfig();
  c.cut_tolerance_mm = 0.0;
  const TrialResult r = RunTrial(c, "half_sphere", control::Mode::kEm, 1, dir_);
  EXPECT_TRUE(r.fit.converged) << r.fit.message;
  EXPECT_EQ(r.fit.iterations, 15);
  EXPECT_EQ(r.n, 321u);
  EXPECT_EQ(r.ticks, 83939);
  EXPECT_EQ(r.powered_ticks, 83889);
  EXPECT_EQ(Hex(r.rms_mm), "0x1.82532d6103d6fp-2");
  EXPECT_EQ(Hex(r.min_mm), "-0x1.15d49579d0bbp+0");
  EXPECT_EQ(Hex(r.max_mm), "0x1.28879f7921078p+0");
  EXPECT_EQ(Hex(r.mean_mm), "-0x1.a0dc0fd7d0294p-5");
}

// results.json records how the run was made, and a trial written before the
// fit record (and the half-sphere sign) existed is run again on resume.
TEST_F(TrialGoldenTest, ResultsRecordProvenanceAndResumeRerunsOldTrials) {
  ExperimentConfig c = ShortConfig();
  c.geometries = {"half_sphere"};
  c.modes = {control::Mode::kEm};
  c.trials = 1;
  RunExperiment(c, dir_, /*resume=*/false, {}, nullptr);
  auto j = nlohmann::json::parse(ReadFileToString(dir_ / "results.json"));
  EXPECT_FALSE(j.at("git_describe").get<std::string>().empty());
  for (const char* k : {"eigen", "ceres", "cgal", "pcl", "compiler", "standard_library"}) {
    EXPECT_FALSE(j.at("library_versions").at(k).get<std::string>().empty()) << k;
  }
  const auto& o = j.at("options");
  EXPECT_EQ(o.at("pipeline").at("smoothing").at("amplitude_mm"), 1.25);
  EXPECT_EQ(o.at("pipeline").at("smoothing").at("frequency_hz"), 10.0);
  EXPECT_EQ(o.at("pipeline").at("recover_hold_s"), 0.02);
  EXPECT_EQ(o.at("camera").at("latency_s"), c.camera_latency_s);
  EXPECT_EQ(o.at("digitizer").at("noise_sigma_mm"), c.pointer_sigma_mm);
  // How the trials ran (jobs, shards, ranks) is not part of the results.
  EXPECT_FALSE(o.contains("runner"));
  auto& t = j.at("trials").at(0);
  EXPECT_EQ(t.at("fit").at("converged"), true);
  EXPECT_EQ(t.at("fit").at("termination"), "converged");
  EXPECT_EQ(t.at("digitizer").at("points"), t.at("n"));
  // The volumes against the plan (new fields; the six means above are not
  // affected): the bowl is milled, so most of the planned cavity is gone.
  ASSERT_TRUE(t.at("overcut_volume_mm3").is_number());
  EXPECT_GE(t.at("overcut_volume_mm3").get<double>(), 0.0);
  EXPECT_LT(t.at("undercut_volume_mm3").get<double>(), 0.05 * 2.0 / 3.0 * M_PI * 15 * 15 * 15);
  const nlohmann::json volumes = {t.at("overcut_volume_mm3"), t.at("undercut_volume_mm3")};
  const double min_mm = t.at("min_mm");

  // As an older runner wrote it: no fit record, the opposite half-sphere sign.
  t.erase("fit");
  t["min_mm"] = -t.at("max_mm").get<double>();
  t["max_mm"] = -min_mm;
  WriteFileAtomically(dir_ / "results.json", j.dump(2));
  RunExperiment(c, dir_, /*resume=*/true, {}, nullptr);
  const auto again = nlohmann::json::parse(ReadFileToString(dir_ / "results.json"));
  EXPECT_EQ(again.at("trials").size(), 1u);
  EXPECT_TRUE(again.at("trials").at(0).contains("fit"));
  EXPECT_EQ(again.at("trials").at(0).at("min_mm"), min_mm);
  EXPECT_EQ(again.at("trials").at(0).at("overcut_volume_mm3"), volumes[0]);
  EXPECT_EQ(again.at("trials").at(0).at("undercut_volume_mm3"), volumes[1]);
}

}  // namespace
}  // namespace atc::experiment
