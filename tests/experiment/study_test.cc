// A study's summary against values computed by hand: replicate means of
// synthetic trials, sample SD, Student t intervals (t_{0.975,2} in its
// closed form (2p - 1) sqrt(2 / (4 p (1 - p))) = 4.30265...), the paired t test in its closed form
// for two degrees of freedom (P(|T| > t) = 1 - t / sqrt(t^2 + 2)), the exact
// Wilcoxon signed-rank p of three differences (2^3 sign patterns), and the
// paper's intervals over its Table 1 rows. Also the replicate seeds, the
// refusals of incomplete input, and the study shards against the flat list
// of all replicates' trials cut by brute force.
#include "atc/experiment/study.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"

#include "utils/cli_runner.h"
#include "utils/error_of.h"

namespace atc::experiment {
namespace {

using ::testing::HasSubstr;

const double kT975Df2 = 0.95 * std::sqrt(2.0 / (4.0 * 0.975 * 0.025));
constexpr double kTol = 1e-12;

ExperimentConfig CuboidConfig() {
  ExperimentConfig c;
  c.geometries = {"cuboid"};
  c.trials = 2;
  return c;
}

// Replicate means per mode; trial 1 is 0.01 below the mean, trial 2 above.
const std::vector<double> kPcm = {0.53, 0.45, 0.50};
const std::vector<double> kEm = {0.40, 0.41, 0.36};
const std::vector<double> kSm = {0.20, 0.18, 0.40};  // Replicate 3: EM < SM.

std::vector<std::vector<TrialResult>> Replicates() {
  std::vector<std::vector<TrialResult>> out(3);
  for (int k = 0; k < 3; ++k) {
    const std::vector<std::pair<std::string, std::vector<double>>> modes = {
        {"PCM", kPcm}, {"EM", kEm}, {"SM", kSm}};
    for (const auto& [mode, means] : modes) {
      for (int t = 1; t <= 2; ++t) {
        TrialResult r;
        r.geometry = "cuboid";
        r.mode = mode;
        r.trial = t;
        r.operator_name = t == 1 ? "experienced" : "novice_a";
        r.rms_mm = means[k] + (t == 1 ? -0.01 : 0.01);
        r.fit.converged = !(k == 1 && t == 2 && mode == "EM");
        out[k].push_back(r);
      }
    }
  }
  return out;
}

StudySummary Summary() {
  return SummarizeStudy(CuboidConfig(), Replicates(), LoadPaperTables({"cuboid"}, ""));
}

TEST(StudyTest, CellsHoldTheReplicateMeansAndTheirTIntervals) {
  const StudySummary s = Summary();
  ASSERT_EQ(s.replicates, 3);
  ASSERT_EQ(s.cells.size(), 3u);
  const StudyCell& pcm = s.cells[0];
  EXPECT_EQ(pcm.geometry, "cuboid");
  EXPECT_EQ(pcm.mode, "PCM");
  ASSERT_EQ(pcm.replicate_means_mm.size(), 3u);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(pcm.replicate_means_mm[k], kPcm[k], kTol);
  // mean 0.49333..., SD sqrt(((0.53-m)^2 + (0.45-m)^2 + (0.50-m)^2) / 2).
  const double mean = (0.53 + 0.45 + 0.50) / 3.0;
  const double sd = std::sqrt(
      (std::pow(0.53 - mean, 2) + std::pow(0.45 - mean, 2) + std::pow(0.50 - mean, 2)) / 2.0);
  EXPECT_NEAR(pcm.mean_rms_mm, mean, kTol);
  EXPECT_NEAR(pcm.sd_rms_mm, 0.04041451884327381, 1e-12);
  EXPECT_NEAR(pcm.sd_rms_mm, sd, kTol);
  EXPECT_NEAR(pcm.ci95_low_mm, mean - kT975Df2 * sd / std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(pcm.ci95_high_mm, mean + kT975Df2 * sd / std::sqrt(3.0), 1e-12);
  // Paper Table 1, PCM: 0.44, 0.49, 0.49.
  ASSERT_TRUE(pcm.paper_mean_mm.has_value());
  EXPECT_NEAR(*pcm.paper_mean_mm, 1.42 / 3.0, kTol);
  const double paper_sd =
      std::sqrt((std::pow(0.44 - 1.42 / 3, 2) * 1 + std::pow(0.49 - 1.42 / 3, 2) * 2) / 2.0);
  EXPECT_NEAR(*pcm.paper_ci95_low_mm, 1.42 / 3 - kT975Df2 * paper_sd / std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(*pcm.paper_ci95_high_mm, 1.42 / 3 + kT975Df2 * paper_sd / std::sqrt(3.0), 1e-12);
  // |0.53 - 0.4733| > 0.05; 0.45 and 0.50 are within.
  EXPECT_NEAR(*pcm.within_0_05_fraction, 2.0 / 3.0, kTol);
  EXPECT_EQ(pcm.unconverged_trials, 0);
  EXPECT_EQ(s.cells[1].mode, "EM");
  EXPECT_EQ(s.cells[1].unconverged_trials, 1);
  EXPECT_EQ(s.cells[2].mode, "SM");
  // Paper SM 0.16, 0.21, 0.18: mean 0.1833; only 0.20 and 0.18 are within 0.05.
  EXPECT_NEAR(*s.cells[2].within_0_05_fraction, 2.0 / 3.0, kTol);
}

TEST(StudyTest, OrderingCountsReplicatesAndTestsEachStepPaired) {
  const StudySummary s = Summary();
  ASSERT_EQ(s.orderings.size(), 1u);
  const StudyOrdering& o = s.orderings[0];
  EXPECT_EQ(o.geometry, "cuboid");
  EXPECT_EQ(o.order, "PCM > EM > SM");
  EXPECT_EQ(o.replicates, 3);
  EXPECT_NEAR(o.fraction, 2.0 / 3.0, kTol);  // Replicate 3 has EM < SM.
  ASSERT_EQ(o.steps.size(), 2u);
  // PCM - EM: 0.13, 0.04, 0.14.
  const OrderingStep& a = o.steps[0];
  EXPECT_EQ(a.higher, "PCM");
  EXPECT_EQ(a.lower, "EM");
  EXPECT_NEAR(a.fraction, 1.0, kTol);
  EXPECT_NEAR(a.mean_difference_mm, 0.31 / 3.0, 1e-12);
  EXPECT_NEAR(a.t, 3.2496829938379483, 1e-9);
  EXPECT_EQ(a.df, 2);
  EXPECT_NEAR(a.p_value, 1.0 - a.t / std::sqrt(a.t * a.t + 2.0), 1e-9);
  EXPECT_NEAR(a.p_value, 0.08306494027001565, 1e-9);
  EXPECT_NEAR(a.wilcoxon_p_value, 2.0 / 8.0, 1e-12);  // All three positive.
  // EM - SM: 0.20, 0.23, -0.04; the negative one has the smallest rank: W = 5.
  const OrderingStep& b = o.steps[1];
  EXPECT_NEAR(b.fraction, 2.0 / 3.0, kTol);
  EXPECT_NEAR(b.t, 1.5215349135496967, 1e-9);
  EXPECT_NEAR(b.p_value, 0.26753297923528574, 1e-9);
  EXPECT_NEAR(b.sd_difference_mm, 0.14798648586948743, 1e-12);
  EXPECT_NEAR(b.wilcoxon_p_value, 4.0 / 8.0, 1e-12);  // P(W >= 5) = 2/8, two-sided.
}

TEST(StudyTest, PerTrialSpreadBesideThePapersRow) {
  const StudySummary s = Summary();
  ASSERT_EQ(s.trials.size(), 6u);  // 3 modes x 2 trials.
  const StudyTrialSpread& t = s.trials[0];
  EXPECT_EQ(t.mode, "PCM");
  EXPECT_EQ(t.trial, 1);
  EXPECT_EQ(t.operator_name, "experienced");
  ASSERT_EQ(t.rms_mm.size(), 3u);
  // 0.52, 0.44, 0.49.
  EXPECT_NEAR(t.mean_rms_mm, 1.45 / 3.0, kTol);
  EXPECT_NEAR(t.sd_rms_mm, 0.04041451884327381, 1e-12);
  EXPECT_NEAR(t.min_rms_mm, 0.44, kTol);
  EXPECT_NEAR(t.max_rms_mm, 0.52, kTol);
  ASSERT_TRUE(t.paper_rms_mm.has_value());
  EXPECT_DOUBLE_EQ(*t.paper_rms_mm, 0.44);  // Table 1, trial 1, PCM.
  EXPECT_EQ(s.trials[1].trial, 2);
  EXPECT_DOUBLE_EQ(*s.trials[1].paper_rms_mm, 0.49);
}

TEST(StudyTest, RefusesOneReplicateAndAMissingTrial) {
  auto reps = Replicates();
  EXPECT_THAT([&] { SummarizeStudy(CuboidConfig(), {reps[0]}, {}); },
              ::testing::ThrowsMessage<Error>(HasSubstr("at least 2")));
  reps[1].pop_back();  // SM trial 2 of replicate 2.
  EXPECT_THAT([&] { SummarizeStudy(CuboidConfig(), reps, {}); },
              ::testing::ThrowsMessage<Error>(HasSubstr("replicate 2 lacks trial cuboid SM 2")));
  StudyOptions options;
  options.replicates = 1;
  EXPECT_THAT([&] { options.Validate(); },
              ::testing::ThrowsMessage<Error>(HasSubstr("replicates = 1")));
}

TEST(StudyTest, NoPaperTableLeavesThePaperFieldsEmpty) {
  const StudySummary s = SummarizeStudy(CuboidConfig(), Replicates(), {});
  EXPECT_FALSE(s.cells[0].paper_mean_mm.has_value());
  EXPECT_FALSE(s.cells[0].within_0_05_fraction.has_value());
  EXPECT_FALSE(s.trials[0].paper_rms_mm.has_value());
}

// SAM (no paper values) gets its cell and trials after the paper's modes;
// the ordering stays the paper's chain of its three modes.
TEST(StudyTest, SamGetsACellOutsideThePapersOrdering) {
  ExperimentConfig c = CuboidConfig();
  c.modes.push_back(control::Mode::kSam);
  std::vector<std::vector<TrialResult>> reps = Replicates();
  const std::vector<double> sam = {0.16, 0.17, 0.15};
  for (int k = 0; k < 3; ++k) {
    for (int t = 1; t <= 2; ++t) {
      TrialResult r;
      r.geometry = "cuboid";
      r.mode = "SAM";
      r.trial = t;
      r.rms_mm = sam[static_cast<std::size_t>(k)] + (t == 1 ? -0.01 : 0.01);
      r.fit.converged = true;
      reps[static_cast<std::size_t>(k)].push_back(r);
    }
  }
  const StudySummary s = SummarizeStudy(c, reps, LoadPaperTables({"cuboid"}, ""));
  ASSERT_EQ(s.cells.size(), 4u);
  EXPECT_EQ(s.cells[3].mode, "SAM");
  EXPECT_EQ(s.cells[3].replicate_means_mm, sam);
  EXPECT_FALSE(s.cells[3].paper_mean_mm.has_value());
  EXPECT_FALSE(s.cells[3].within_0_05_fraction.has_value());
  ASSERT_EQ(s.orderings.size(), 1u);
  EXPECT_EQ(s.orderings[0].order, "PCM > EM > SM");
  EXPECT_EQ(s.trials.size(), 4u * 2u);
}

TEST(StudyTest, ReplicateSeedsDifferPerReplicateAndConfigSeed) {
  std::set<std::uint64_t> seeds;
  for (int k = 1; k <= 1000; ++k) seeds.insert(ReplicateSeed(1, k));
  EXPECT_EQ(seeds.size(), 1000u);
  EXPECT_EQ(seeds.count(1), 0u);
  EXPECT_EQ(ReplicateSeed(1, 3), ReplicateSeed(1, 3));
  EXPECT_NE(ReplicateSeed(1, 2), ReplicateSeed(2, 1));
  const ExperimentConfig c = ReplicateConfig(CuboidConfig(), 2);
  EXPECT_EQ(c.seed, ReplicateSeed(1, 2));
  EXPECT_EQ(c.trials, 2);
  EXPECT_EQ(ReplicateDir("out", 7), std::filesystem::path("out") / "replicate-7");
}

// The marker of a study shard as PrepareStudyDirectory writes it reads back;
// a malformed one is refused in the wording of every reader of ATC's JSON
// files, naming the file and the field.
TEST(StudyTest, StudyShardMarkerReadsBackAndNamesAMalformedField) {
  namespace fs = std::filesystem;
  using nlohmann::json;
  const fs::path dir = ::atc::testing::MakeTestScratchDir("atc_study_marker");
  const ExperimentConfig c = CuboidConfig();
  StudyOptions options;
  options.replicates = 3;
  options.runner.shard = {2, 5};
  PrepareStudyDirectory(c, dir, options);
  const fs::path path = dir / kStudyShardFileName;
  const std::string written = ReadFileToString(path);
  const std::optional<StudyShardMarker> m = ReadStudyShardFile(dir);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->shard.index, 2);
  EXPECT_EQ(m->shard.count, 5);
  EXPECT_EQ(m->replicates, 3);
  EXPECT_EQ(m->trials, StudyShardTrials(c, 3, {2, 5}).size());
  EXPECT_EQ(json::parse(m->config_json), json::parse(ExperimentConfigToJson(c)));
  const struct {
    std::function<void(json&)> edit;
    std::string message;  // After "<file>: ".
  } cases[] = {
      {[](json& j) { j["index"] = 6; }, "field 'index': expected an integer in [1, 5], got 6"},
      {[](json& j) { j.erase("count"); }, "missing field 'count'"},
      {[](json& j) { j["replicates"] = 1; }, "field 'replicates': expected an integer in [2, " +
                                                 std::to_string(StudyOptions::kMaxReplicates) +
                                                 "], got 1"},
      {[](json& j) { j["trials"] = 2.5; },
       "field 'trials': expected an integer in [0, 2147483647], got 2.5"},
      {[](json& j) { j["toolkit_version"] = 1; },
       "field 'toolkit_version': expected a string, got 1"},
      {[](json& j) { j["config"] = "x"; }, "field 'config': expected an object, got 'x'"},
      {[](json& j) { j = 3; }, "expected a JSON object at the top level, found an integer"},
  };
  for (const auto& k : cases) {
    json j = json::parse(written);
    k.edit(j);
    WriteFileAtomically(path, j.dump());
    EXPECT_EQ(::atc::testing::ErrorOf([&] { ReadStudyShardFile(dir); }),
              path.string() + ": " + k.message);
  }
  fs::remove_all(dir);
}

// A study shard is the K-th round-robin slice of the flat list of every
// replicate's trials (StudyShardTrials); what it runs of replicate k is the
// experiment shard ReplicateShard names. Against the flat list cut by hand,
// for splits below, at and above the list's length.
TEST(StudyTest, StudyShardsAreTheFlatListsSlicesAndExperimentShardsOfEachReplicate) {
  ExperimentConfig c;
  c.geometries = {"cuboid", "half_sphere"};
  c.trials = 2;
  const std::vector<TrialKey> keys = EnumerateTrials(c);
  const std::size_t per_replicate = keys.size();
  ASSERT_EQ(per_replicate, 12u);
  for (int replicates : {2, 3, 5}) {
    const std::size_t flat_size = per_replicate * static_cast<std::size_t>(replicates);
    for (int n : {1, 2, 5, 7, 12, 13, 64}) {
      std::set<std::string> seen;
      std::size_t smallest = flat_size, largest = 0;
      for (int k = 1; k <= n; ++k) {
        const auto slice = StudyShardTrials(c, replicates, {k, n});
        // By hand: flat position p = (replicate - 1) * T + j belongs to shard p mod n + 1.
        std::vector<std::string> expected;
        for (std::size_t p = 0; p < flat_size; ++p) {
          if (static_cast<int>(p % static_cast<std::size_t>(n)) + 1 != k) continue;
          expected.push_back(std::to_string(p / per_replicate + 1) + ":" +
                             keys[p % per_replicate].ToString());
        }
        std::vector<std::string> got;
        for (const auto& [r, key] : slice) got.push_back(std::to_string(r) + ":" + key.ToString());
        EXPECT_EQ(got, expected) << k << "/" << n << ", " << replicates << " replicates";
        // The same trials as the replicates' experiment shards.
        std::vector<std::string> parts;
        for (int r = 1; r <= replicates; ++r) {
          for (const auto& key : ShardTrials(c, ReplicateShard({k, n}, r, per_replicate)))
            parts.push_back(std::to_string(r) + ":" + key.ToString());
        }
        std::sort(parts.begin(), parts.end());
        std::sort(got.begin(), got.end());
        EXPECT_EQ(parts, got) << k << "/" << n << ", " << replicates << " replicates";
        for (const auto& g : got) EXPECT_TRUE(seen.insert(g).second) << g << " in two shards";
        smallest = std::min(smallest, slice.size());
        largest = std::max(largest, slice.size());
      }
      EXPECT_EQ(seen.size(), flat_size) << n << " shards";
      EXPECT_LE(largest - smallest, 1u) << n << " shards";
      // For each replicate the N study shards hold its N distinct shards.
      for (int r = 1; r <= replicates; ++r) {
        std::set<int> indices;
        for (int k = 1; k <= n; ++k) {
          const Shard part = ReplicateShard({k, n}, r, per_replicate);
          EXPECT_EQ(part.count, n);
          indices.insert(part.index);
        }
        EXPECT_EQ(indices.size(), static_cast<std::size_t>(n));
      }
    }
  }
  EXPECT_THROW(StudyShardTrials(c, 2, {3, 2}), Error);
}

}  // namespace
}  // namespace atc::experiment
