// The experiment runner: shard slices against a brute-force partition check,
// trials on several threads against one thread (bit for bit, files too),
// resume of shards, and the refusals of MergeShards.
#include "atc/experiment/runner.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"
#include "atc/experiment/experiment.h"

#include "utils/error_of.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Four short trials (coarse block, few points, 250 Hz loop).
ExperimentConfig TinyConfig() {
  ExperimentConfig c;
  c.name = "tiny";
  c.geometries = {"cuboid", "half_sphere"};
  c.modes = {control::Mode::kPcm, control::Mode::kEm};
  c.trials = 1;
  c.min_points = 200;
  c.max_points = 200;
  c.resolution_mm = 0.2;
  c.rate_hz = 250;
  return c;
}

// results.json without the wall-clock field, as text.
std::string WithoutWallClock(const fs::path& dir) {
  json j = json::parse(ReadFileToString(dir / "results.json"));
  for (auto& t : j.at("trials")) t.erase("wall_time_s");
  return j.dump(1);
}

using ::atc::testing::ErrorOf;

class RunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("atc_runner_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // A hand-written shard directory (no trial files): the first `keep` trials
  // of the shard's slice of `config`.
  fs::path MakeShardDir(const std::string& name, Shard shard, const ExperimentConfig& config,
                        std::size_t keep) const {
    json trials = json::array();
    for (const auto& k : ShardTrials(config, shard)) {
      if (trials.size() == keep) break;
      trials.push_back({{"geometry", k.geometry},
                        {"mode", std::string(control::ToString(k.mode))},
                        {"trial", k.trial},
                        {"n", 200},
                        {"rms_mm", 0.1},
                        {"var_mm2", 0.01},
                        {"min_mm", -0.1},
                        {"max_mm", 0.1}});
    }
    const json results = {{"toolkit_version", "x"},
                          {"config", json::parse(ExperimentConfigToJson(config))},
                          {"trials", trials}};
    const fs::path d = dir_ / name;
    WriteFileAtomically(d / "results.json", results.dump(2));
    WriteFileAtomically(d / kShardFileName,
                        json{{"index", shard.index}, {"count", shard.count}}.dump());
    return d;
  }
  fs::path dir_;
};

TEST(ShardTest, ParsesKOverNOnly) {
  const Shard s = ParseShard("2/8");
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 8);
  EXPECT_EQ(ToString(s), "2/8");
  for (const char* bad : {"", "2", "/8", "2/", "0/3", "4/3", "-1/3", "+1/3", "1/0", "a/b", "1/3x",
                          " 1/3", "1/100001", "99999999999/3"}) {
    const std::string e = ErrorOf([&] { ParseShard(bad); });
    EXPECT_NE(e.find("shard '" + std::string(bad) + "'"), std::string::npos) << bad << ": " << e;
  }
}

TEST(ShardTest, SlicesPartitionTheTrials) {
  ExperimentConfig c;
  c.trials = 7;  // 2 geometries x 7 trials x 3 modes = 42 trials.
  const auto all = EnumerateTrials(c);
  ASSERT_EQ(all.size(), 42u);
  for (int n = 1; n <= 50; ++n) {
    std::map<std::string, int> owners;
    std::size_t smallest = all.size(), largest = 0;
    for (int k = 1; k <= n; ++k) {
      const auto slice = ShardTrials(c, {k, n});
      smallest = std::min(smallest, slice.size());
      largest = std::max(largest, slice.size());
      for (const auto& t : slice) ++owners[t.ToString()];
    }
    ASSERT_EQ(owners.size(), all.size()) << n << " shards";
    for (const auto& t : all) EXPECT_EQ(owners[t.ToString()], 1) << t.ToString();
    EXPECT_LE(largest - smallest, 1u) << n << " shards";
  }
  // The slices are fixed by the config alone: the k-th trial goes to shard k mod N.
  const auto second_of_four = ShardTrials(c, {2, 4});
  ASSERT_FALSE(second_of_four.empty());
  EXPECT_EQ(second_of_four[0].ToString(), all[1].ToString());
  EXPECT_EQ(second_of_four[1].ToString(), all[5].ToString());
}

TEST(RunnerOptionsTest, ValidateNamesTheField) {
  RunnerOptions o;
  o.jobs = -1;
  EXPECT_NE(ErrorOf([&] { o.Validate(); }).find("jobs"), std::string::npos);
  o.jobs = 2;
  o.shard = {3, 2};
  EXPECT_NE(ErrorOf([&] { o.Validate(); }).find("shard 3/2"), std::string::npos);
  EXPECT_EQ(ResolveJobs(3), 3);
  EXPECT_GE(ResolveJobs(0), 1);
}

// Every trial owns its state: three threads give one thread's results and
// files bit for bit, in the same order.
TEST_F(RunnerTest, ThreadsChangeNothingButWallTime) {
  const ExperimentConfig c = TinyConfig();
  RunnerOptions one, three;
  one.jobs = 1;
  three.jobs = 3;
  int calls = 0, last_done = -1;
  const auto a = RunExperiment(c, dir_ / "a", one, {}, nullptr);
  const auto b = RunExperiment(
      c, dir_ / "b", three,
      [&](const RunProgress& p) {
        ++calls;
        EXPECT_GT(p.done, last_done);
        EXPECT_EQ(p.total, 4);
        EXPECT_LE(p.running, 3);
        last_done = p.done;
      },
      nullptr);
  EXPECT_EQ(calls, 5);  // The start and one per trial.
  ASSERT_EQ(a.size(), 4u);
  ASSERT_EQ(b.size(), 4u);
  EXPECT_EQ(WithoutWallClock(dir_ / "a"), WithoutWallClock(dir_ / "b"));
  for (const auto& r : a) {
    for (const char* f : {"deviations.csv", "cloud.pcd", "deviation_map.csv"}) {
      EXPECT_EQ(ReadFileToString(dir_ / "a" / r.dir / f), ReadFileToString(dir_ / "b" / r.dir / f))
          << r.dir << "/" << f;
    }
  }
  EXPECT_FALSE(fs::exists(dir_ / "a" / kShardFileName));
}

// A shard directory resumes as that shard only; merging the shards gives the
// single run's results.json.
TEST_F(RunnerTest, ShardsResumeAsThemselvesAndMergeIntoTheSingleRun) {
  const ExperimentConfig c = TinyConfig();
  RunnerOptions whole;
  whole.jobs = 2;
  RunExperiment(c, dir_ / "whole", whole, {}, nullptr);
  std::vector<fs::path> shards;
  for (int k = 1; k <= 3; ++k) {
    RunnerOptions o;
    o.jobs = 2;
    o.shard = {k, 3};
    shards.push_back(dir_ / ("s" + std::to_string(k)));
    const auto r = RunExperiment(c, shards.back(), o, {}, nullptr);
    EXPECT_EQ(r.size(), k == 1 ? 2u : 1u);
    EXPECT_EQ(ReadShardFile(shards.back()).index, k);
  }
  RunnerOptions other;
  other.resume = true;
  other.shard = {2, 3};
  const std::string wrong = ErrorOf([&] { RunExperiment(c, shards[0], other, {}, nullptr); });
  EXPECT_NE(wrong.find("holds shard 1/3, not shard 2/3"), std::string::npos) << wrong;
  other.shard = {1, 3};
  const std::string whole_dir =
      ErrorOf([&] { RunExperiment(c, dir_ / "whole", other, {}, nullptr); });
  EXPECT_NE(whole_dir.find("holds a whole run"), std::string::npos) << whole_dir;

  const MergeResult m = MergeShards({shards[2], shards[0], shards[1]}, dir_ / "merged");
  EXPECT_EQ(m.split.count, 3);
  EXPECT_EQ(m.trials.size(), 4u);
  EXPECT_EQ(WithoutWallClock(dir_ / "merged"), WithoutWallClock(dir_ / "whole"));
  const json merged = json::parse(ReadFileToString(dir_ / "merged" / "results.json"));
  for (const auto& t : merged["trials"]) {
    for (const auto& f : t["files"]) {
      EXPECT_EQ(ReadFileToString(dir_ / "merged" / f.get<std::string>()),
                ReadFileToString(dir_ / "whole" / f.get<std::string>()))
          << f;
    }
  }
  EXPECT_FALSE(fs::exists(dir_ / "merged" / kShardFileName));
}

// Hand-written shard directories (no trial files): each refusal names the
// directory at fault and writes nothing.
TEST_F(RunnerTest, MergeRefusesMissingOverlappingMismatchedAndIncompleteShards) {
  const ExperimentConfig c = TinyConfig();  // 4 trials; shard 1/2 and 2/2 hold 2 each.
  auto make = [this](const std::string& name, Shard shard, const ExperimentConfig& config,
                     std::size_t keep) { return MakeShardDir(name, shard, config, keep); };
  const fs::path a = make("a", {1, 2}, c, 2), b = make("b", {2, 2}, c, 2);
  const fs::path out = dir_ / "out";
  auto merge_error = [&](std::vector<fs::path> dirs) {
    return ErrorOf([&] { MergeShards(dirs, out); });
  };
  EXPECT_NE(merge_error({a}).find("shard(s) 2/2 missing"), std::string::npos);
  const std::string overlap = merge_error({a, b, a});
  EXPECT_NE(overlap.find("overlap"), std::string::npos) << overlap;
  EXPECT_NE(overlap.find(a.string()), std::string::npos) << overlap;
  ExperimentConfig seed2 = c;
  seed2.seed = 2;
  const fs::path b2 = make("b2", {2, 2}, seed2, 2);
  const std::string mismatch = merge_error({a, b2});
  EXPECT_NE(mismatch.find(b2.string() + ": written with another config"), std::string::npos)
      << mismatch;
  EXPECT_NE(mismatch.find("'seed'"), std::string::npos) << mismatch;
  const fs::path half = make("half", {2, 2}, c, 1);
  const std::string incomplete = merge_error({a, half});
  EXPECT_NE(incomplete.find(half.string() + ": shard 2/2 is incomplete (1 of 2 trials"),
            std::string::npos)
      << incomplete;
  EXPECT_NE(incomplete.find("rerun it with --shard 2/2 --resume"), std::string::npos) << incomplete;
  const fs::path three = make("three", {2, 3}, c, 1);
  EXPECT_NE(merge_error({a, three}).find("another split"), std::string::npos);
  EXPECT_NE(merge_error({a, b, out}).find(out.string()), std::string::npos);  // Not a directory.
  EXPECT_FALSE(fs::exists(out / "results.json"));
  // A trial of shard 1 placed in shard 2's file is caught as an overlap.
  json moved = json::parse(ReadFileToString(b / "results.json"));
  moved["trials"].push_back(json::parse(ReadFileToString(a / "results.json"))["trials"][0]);
  WriteFileAtomically(b / "results.json", moved.dump());
  const std::string cross = merge_error({a, b});
  EXPECT_NE(cross.find("is in both " + a.string() + " and " + b.string()), std::string::npos)
      << cross;
  EXPECT_FALSE(fs::exists(out / "results.json"));
}

// A malformed shard (marker or results.json) is refused in the wording of
// every reader of ATC's JSON files, naming the file and the field, and the
// merge writes nothing.
TEST_F(RunnerTest, MergeNamesTheMalformedFieldOfAShard) {
  const ExperimentConfig c = TinyConfig();
  const fs::path out = dir_ / "out";
  const fs::path a = MakeShardDir("a", {1, 2}, c, 2);
  // Rewrites b's results.json (or marker) with `edit` applied and merges a and b.
  auto merge_edited = [&](const std::function<void(json&)>& edit, const char* file) {
    const fs::path b = MakeShardDir("b", {2, 2}, c, 2);
    json j = json::parse(ReadFileToString(b / file));
    edit(j);
    WriteFileAtomically(b / file, j.dump());
    return std::make_pair((b / file).string(), ErrorOf([&] { MergeShards({a, b}, out); }));
  };
  const struct {
    std::function<void(json&)> edit;
    const char* file;
    std::string message;  // After "<file>: ".
  } cases[] = {
      {[](json& j) { j["trials"][1].erase("rms_mm"); }, "results.json",
       "missing field 'trials[1].rms_mm'"},
      {[](json& j) { j["trials"][0]["trial"] = "1"; }, "results.json",
       "field 'trials[0].trial': expected an integer in [-2147483648, 2147483647], got '1'"},
      {[](json& j) { j["trials"][0]["trial"] = 1.5; }, "results.json",
       "field 'trials[0].trial': expected an integer in [-2147483648, 2147483647], got 1.5"},
      {[](json& j) { j["trials"][1]["n"] = -3; }, "results.json",
       "field 'trials[1].n': expected an integer >= 0, got -3"},
      {[](json& j) { j["trials"][0]["geometry"] = 7; }, "results.json",
       "field 'trials[0].geometry': expected a string, got 7"},
      {[](json& j) {
         j["trials"][0]["files"] = {{"deviations", "../x.csv"}};
       },
       "results.json",
       "field 'trials[0].files.deviations': expected a path inside the run directory, got "
       "'../x.csv'"},
      {[](json& j) {
         j["trials"][0]["files"] = {{"deviations", 3}};
       },
       "results.json", "field 'trials[0].files.deviations': expected a string, got 3"},
      {[](json& j) { j["trials"][0] = 1; }, "results.json",
       "field 'trials[0]': expected an object, got 1"},
      {[](json& j) { j.erase("config"); }, "results.json", "missing field 'config'"},
      {[](json& j) { j.erase("toolkit_version"); }, "results.json",
       "missing field 'toolkit_version'"},
      {[](json& j) { j = json::array(); }, "results.json",
       "expected a JSON object at the top level, found an array"},
      {[](json& j) { j["index"] = 3; }, kShardFileName,
       "field 'index': expected an integer in [1, 2], got 3"},
      {[](json& j) { j["count"] = "2"; }, kShardFileName,
       "field 'count': expected an integer in [1, 100000], got '2'"},
  };
  for (const auto& k : cases) {
    const auto [file, error] = merge_edited(k.edit, k.file);
    EXPECT_EQ(error, file + ": " + k.message);
    EXPECT_FALSE(fs::exists(out / "results.json")) << k.message;
  }
  // The untouched pair merges: the refusals above came from the edits alone.
  const fs::path b = MakeShardDir("b", {2, 2}, c, 2);
  EXPECT_EQ(MergeShards({a, b}, out).trials.size(), 4u);
}

}  // namespace
}  // namespace atc::experiment
