#pragma once
// Shared by the runner (parallel_runner.cc), the merge (shards.cc) and the
// study merge (study_shards.cc): the one order of the trials in results.json,
// the checked reading of small JSON integers and the two halves of a merge.

#include <cstdint>
#include <filesystem>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/experiment/experiment.h"
#include "atc/experiment/runner.h"

namespace atc::experiment::internal {

/// The canonical order of results.json's trials: geometry, trial, mode (as
/// strings, so EM < PCM < SM), whatever order they finished in.
inline bool TrialBefore(const TrialResult& a, const TrialResult& b) {
  return std::tie(a.geometry, a.trial, a.mode) < std::tie(b.geometry, b.trial, b.mode);
}

/// An integer field of `j` in [lo, hi]. @throws atc::Error "<src>: field '<key>' ...".
inline std::int64_t GetCheckedInt(const nlohmann::json& j, const char* key, std::int64_t lo,
                                  std::int64_t hi, const std::string& src) {
  ATC_THROW_UNLESS(j.is_object() && j.contains(key), src << ": missing field '" << key << "'");
  const nlohmann::json& v = j.at(key);
  ATC_THROW_UNLESS(v.is_number_integer() || v.is_number_unsigned(),
                   src << ": field '" << key << "' = " << v.dump() << " is not an integer");
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    ATC_THROW_UNLESS(u <= static_cast<std::uint64_t>(hi), src << ": field '" << key << "' = " << u
                                                              << " out of [" << lo << ", " << hi
                                                              << "]");
    return static_cast<std::int64_t>(u);
  }
  const auto i = v.get<std::int64_t>();
  ATC_THROW_UNLESS(i >= lo && i <= hi, src << ": field '" << key << "' = " << i << " out of [" << lo
                                           << ", " << hi << "]");
  return i;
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
