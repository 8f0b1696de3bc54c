// atc merge: shard directories (one slice of the trials each, see
// ShardTrials) combined into the results.json of one run. Every check runs
// before anything is written, so a refused merge leaves the output untouched.
#include <algorithm>
#include <filesystem>
#include <map>
#include <set>
#include <tuple>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/experiment/runner.h"

#include "runner_internal.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct ShardDir {
  fs::path dir;
  Shard shard;
  json results;
};

ShardDir LoadShardDir(const fs::path& dir) {
  ATC_THROW_UNLESS(fs::is_directory(dir), dir.string() << ": not a directory");
  ShardDir s{dir, ReadShardFile(dir), {}};
  const fs::path path = dir / "results.json";
  ATC_THROW_UNLESS(fs::exists(path), dir.string()
                                         << ": no results.json: shard " << ToString(s.shard)
                                         << " has not finished a trial; rerun it with --resume");
  const std::string src = path.string();
  s.results = ParseExternalJson<json>(ReadFileToString(path), src);
  ATC_THROW_UNLESS(s.results.is_object() && s.results.contains("config") &&
                       s.results.at("config").is_object() && s.results.contains("trials") &&
                       s.results.at("trials").is_array() && s.results.contains("toolkit_version"),
                   src << ": not an experiment's results (expected 'toolkit_version', 'config' "
                          "and 'trials')");
  return s;
}

// The first top-level field of two JSON objects that differs ("" if none).
std::string FirstDifference(const json& a, const json& b) {
  std::set<std::string> keys;
  for (const auto& item : a.items()) keys.insert(item.key());
  for (const auto& item : b.items()) keys.insert(item.key());
  for (const auto& k : keys) {
    if (!a.contains(k) || !b.contains(k) || a.at(k) != b.at(k)) return k;
  }
  return "";
}

// The split: one count, every index once.
void CheckSplit(const std::vector<ShardDir>& shards) {
  const ShardDir& first = shards.front();
  std::map<int, const ShardDir*> by_index;
  for (const auto& s : shards) {
    ATC_THROW_UNLESS(s.shard.count == first.shard.count,
                     s.dir.string()
                         << ": shard " << ToString(s.shard) << " is of another split than "
                         << first.dir.string() << " (shard " << ToString(first.shard) << ")");
    const auto [it, fresh] = by_index.emplace(s.shard.index, &s);
    ATC_THROW_UNLESS(fresh, s.dir.string() << " and " << it->second->dir.string()
                                           << " overlap: both are shard " << ToString(s.shard));
  }
  std::string missing;
  for (int k = 1; k <= first.shard.count; ++k) {
    if (by_index.count(k) == 0)
      missing += (missing.empty() ? "" : ", ") + ToString({k, first.shard.count});
  }
  ATC_THROW_UNLESS(missing.empty(), "merge: shard(s) "
                                        << missing << " missing (given: " << shards.size() << " of "
                                        << first.shard.count << ")");
}

// Same config and toolkit version as the first shard.
void CheckSameRun(const ShardDir& s, const ShardDir& first) {
  const std::string field = FirstDifference(s.results.at("config"), first.results.at("config"));
  ATC_THROW_UNLESS(field.empty(), s.dir.string()
                                      << ": written with another config than " << first.dir.string()
                                      << " (field '" << field << "' differs)");
  ATC_THROW_UNLESS(
      s.results.at("toolkit_version") == first.results.at("toolkit_version"),
      s.dir.string() << ": written by toolkit " << s.results.at("toolkit_version").dump() << ", "
                     << first.dir.string() << " by " << first.results.at("toolkit_version").dump());
}

std::tuple<std::string, int, std::string> TrialKeyOf(const json& t, const std::string& src) {
  try {
    return {t.at("geometry").get<std::string>(), t.at("trial").get<int>(),
            t.at("mode").get<std::string>()};
  } catch (const json::exception& e) {
    ATC_THROW_UNLESS(false, src << ": a trial without geometry, trial or mode: " << e.what());
  }
}

std::string KeyText(const std::tuple<std::string, int, std::string>& k) {
  return std::get<0>(k) + " " + std::get<2>(k) + " " + std::to_string(std::get<1>(k));
}

// Each shard holds exactly its slice; a trial in two shards is an overlap.
void CheckTrials(const std::vector<ShardDir>& shards, const ExperimentConfig& config) {
  std::map<std::string, const ShardDir*> owner;
  for (const auto& s : shards) {
    const std::string src = (s.dir / "results.json").string();
    std::set<std::string> expected;
    for (const auto& k : ShardTrials(config, s.shard)) expected.insert(k.ToString());
    std::set<std::string> found;
    for (const auto& t : s.results.at("trials")) {
      const std::string key = KeyText(TrialKeyOf(t, src));
      const auto [it, fresh] = owner.emplace(key, &s);
      ATC_THROW_UNLESS(fresh, "merge: trial " << key << " is in both " << it->second->dir.string()
                                              << " and " << s.dir.string() << " (overlapping)");
      ATC_THROW_UNLESS(expected.count(key) != 0,
                       src << ": trial " << key << " is not one of shard " << ToString(s.shard));
      found.insert(key);
    }
    std::string missing;
    for (const auto& k : expected) {
      if (found.count(k) == 0) missing += (missing.empty() ? "" : ", ") + k;
    }
    ATC_THROW_UNLESS(missing.empty(), s.dir.string() << ": shard " << ToString(s.shard)
                                                     << " is incomplete (" << found.size() << " of "
                                                     << expected.size() << " trials; missing "
                                                     << missing << "); rerun it with --shard "
                                                     << ToString(s.shard) << " --resume");
  }
}

// The directories of a trial's files, relative to the run directory.
std::set<fs::path> TrialDirs(const json& t, const std::string& src) {
  std::set<fs::path> dirs;
  if (!t.contains("files")) return dirs;
  ATC_THROW_UNLESS(t.at("files").is_object(), src << ": field 'files' is not an object");
  for (const auto& item : t.at("files").items()) {
    ATC_THROW_UNLESS(item.value().is_string(), src << ": files." << item.key() << " is not a path");
    const fs::path rel(item.value().get<std::string>());
    const bool inside =
        rel.is_relative() &&
        std::none_of(rel.begin(), rel.end(), [](const fs::path& part) { return part == ".."; });
    ATC_THROW_UNLESS(inside, src << ": files." << item.key() << " = " << rel
                                 << " is not inside the run directory");
    dirs.insert(rel.parent_path());
  }
  return dirs;
}

// Copies the visible regular files of a trial directory (the hidden ones are
// temporaries of a killed write).
void CopyTrialDir(const fs::path& from_root, const fs::path& rel, const fs::path& to_root) {
  const fs::path from = from_root / rel;
  ATC_THROW_UNLESS(fs::is_directory(from), from.string() << ": missing trial directory");
  for (const auto& entry : fs::directory_iterator(from)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_regular_file() || name.empty() || name.front() == '.') continue;
    WriteFileAtomically(to_root / rel / name, ReadFileToString(entry.path()));
  }
}

// The fields of the summary table.
TrialResult SummaryOf(const json& t, const std::string& src) {
  TrialResult r;
  try {
    r.geometry = t.at("geometry").get<std::string>();
    r.mode = t.at("mode").get<std::string>();
    r.trial = t.at("trial").get<int>();
    r.n = t.at("n").get<std::size_t>();
    r.rms_mm = t.at("rms_mm").get<double>();
    r.var_mm2 = t.at("var_mm2").get<double>();
    r.min_mm = t.at("min_mm").get<double>();
    r.max_mm = t.at("max_mm").get<double>();
  } catch (const json::exception& e) {
    ATC_THROW_UNLESS(false, src << ": trial " << KeyText(TrialKeyOf(t, src)) << ": " << e.what());
  }
  return r;
}

bool SameDirectory(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  return fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec);
}

}  // namespace

namespace internal {

MergePlan PlanMerge(const std::vector<fs::path>& shard_dirs, const fs::path& out_dir) {
  ATC_THROW_UNLESS(!shard_dirs.empty(), "merge: no shard directories given");
  std::vector<ShardDir> shards;
  for (const auto& d : shard_dirs) {
    ATC_THROW_UNLESS(!SameDirectory(d, out_dir),
                     d.string() << ": --out must be another directory than the shards");
    shards.push_back(LoadShardDir(d));
  }
  std::stable_sort(shards.begin(), shards.end(), [](const ShardDir& a, const ShardDir& b) {
    return a.shard.index < b.shard.index;
  });
  CheckSplit(shards);
  for (const auto& s : shards) CheckSameRun(s, shards.front());
  const std::string first_src = (shards.front().dir / "results.json").string();
  const ExperimentConfig config =
      ParseExperimentConfig(shards.front().results.at("config").dump(), first_src);
  CheckTrials(shards, config);

  // Trials in the canonical order.
  std::vector<std::pair<json, const ShardDir*>> trials;
  for (const auto& s : shards) {
    for (const auto& t : s.results.at("trials")) trials.emplace_back(t, &s);
  }
  std::sort(trials.begin(), trials.end(), [&](const auto& a, const auto& b) {
    const auto ka = TrialKeyOf(a.first, first_src);
    const auto kb = TrialKeyOf(b.first, first_src);
    // geometry, trial, mode: as internal::TrialBefore.
    return std::tie(std::get<0>(ka), std::get<1>(ka), std::get<2>(ka)) <
           std::tie(std::get<0>(kb), std::get<1>(kb), std::get<2>(kb));
  });
  MergePlan plan;
  plan.merged = shards.front().results;
  plan.merged["trials"] = json::array();
  plan.result.split = shards.front().shard;
  for (const auto& [t, s] : trials) {
    const std::string src = (s->dir / "results.json").string();
    for (const auto& rel : TrialDirs(t, src)) plan.copies.emplace_back(s->dir, rel);
    plan.merged["trials"].push_back(t);
    plan.result.trials.push_back(SummaryOf(t, src));
  }
  return plan;
}

void WriteMerge(const MergePlan& plan, const fs::path& out_dir) {
  // Files copied first, results.json last: out_dir never looks complete before it is.
  for (const auto& [from_root, rel] : plan.copies) CopyTrialDir(from_root, rel, out_dir);
  std::error_code ec;
  fs::remove(out_dir / kShardFileName, ec);
  ATC_THROW_UNLESS(!ec, (out_dir / kShardFileName).string() << ": cannot remove: " << ec.message());
  WriteFileAtomically(out_dir / "results.json", plan.merged.dump(2) + "\n");
}

}  // namespace internal

MergeResult MergeShards(const std::vector<fs::path>& shard_dirs, const fs::path& out_dir) {
  const internal::MergePlan plan = internal::PlanMerge(shard_dirs, out_dir);
  internal::WriteMerge(plan, out_dir);
  return plan.result;
}

}  // namespace atc::experiment
