#pragma once
// Shared by the runner (parallel_runner.cc), the merge (shards.cc) and the
// study merge (study_shards.cc): the one order of the trials in results.json,
// the config field two runs differ in, the reading of a shard marker's split
// and the two halves of a merge.

#include <filesystem>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/json_fields.h"
#include "atc/experiment/experiment.h"
#include "atc/experiment/runner.h"

namespace atc::experiment::internal {

/// The canonical order of results.json's trials: geometry, trial, mode (as
/// strings, so EM < PCM < SM), whatever order they finished in.
inline bool TrialBefore(const TrialResult& a, const TrialResult& b) {
  return std::tie(a.geometry, a.trial, a.mode) < std::tie(b.geometry, b.trial, b.mode);
}

/// The first top-level field of two JSON objects that differs, in key order
/// ("" if none): what a refused merge or resume names as the config field
/// that differs.
inline std::string FirstDifference(const nlohmann::json& a, const nlohmann::json& b) {
  std::set<std::string> keys;
  for (const auto& item : a.items()) keys.insert(item.key());
  for (const auto& item : b.items()) keys.insert(item.key());
  for (const auto& k : keys) {
    if (!a.contains(k) || !b.contains(k) || a.at(k) != b.at(k)) return k;
  }
  return "";
}

/// The "index" and "count" of a shard marker (the experiment's and the
/// study's): 1 <= index <= count <= Shard::kMaxShards.
/// @throws atc::Error in the wording of JsonFields, naming the field.
inline Shard ReadShardFields(const JsonFields& f) {
  Shard s;
  s.count = static_cast<int>(f.Integer("count", 1, Shard::kMaxShards));
  s.index = static_cast<int>(f.Integer("index", 1, s.count));
  return s;
}

/// How to finish an incomplete shard: the shard's command again with --resume.
/// A rank's directory of `mpirun -n N` (DIR/ranks/K_of_N) is such a shard; it
/// is finished by the same mpirun command with --resume, not by one shard.
inline std::string ResumeHint(const Shard& shard) {
  return "rerun it with --shard " + ToString(shard) +
         " --resume (a rank's directory of mpirun -n " + std::to_string(shard.count) +
         ": rerun that mpirun command with --resume)";
}

/// A checked merge of shard directories, not written yet: a study merges all
/// its replicates' plans before it writes the first, so that a refused merge
/// leaves the output untouched.
struct MergePlan {
  nlohmann::json merged;  ///< The results.json of the merged run.
  /// (shard directory, trial directory relative to it) to copy.
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> copies;
  MergeResult result;
};

/// Every check of MergeShards; nothing is written. @throws atc::Error as MergeShards.
MergePlan PlanMerge(const std::vector<std::filesystem::path>& shard_dirs,
                    const std::filesystem::path& out_dir);

/// Writes a plan into out_dir: the trial files, then results.json.
void WriteMerge(const MergePlan& plan, const std::filesystem::path& out_dir);

}  // namespace atc::experiment::internal
