#pragma once
// Shared by the runner (parallel_runner.cc) and the merge (shards.cc): the one
// order of the trials in results.json and the checked reading of small JSON
// integers.

#include <cstdint>
#include <string>
#include <tuple>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/experiment/experiment.h"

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

}  // namespace atc::experiment::internal
