// atc merge: shard directories (one slice of the trials each, see
// ShardTrials) combined into the results.json of one run. Every check runs
// before anything is written, so a refused merge leaves the output untouched.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <tuple>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"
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

  std::string Source() const { return (dir / "results.json").string(); }
  /// The checked fields of results.json (refers to `results`: not kept past a move).
  JsonFields Fields() const { return JsonFields(results, Source()); }
};

ShardDir LoadShardDir(const fs::path& dir) {
  ATC_THROW_UNLESS(fs::is_directory(dir), dir.string() << ": not a directory");
  ShardDir s{dir, ReadShardFile(dir), {}};
  const fs::path path = dir / "results.json";
  ATC_THROW_UNLESS(fs::exists(path), dir.string()
                                         << ": no results.json: shard " << ToString(s.shard)
                                         << " has not finished a trial; rerun it with --resume");
  s.results = ParseExternalJson<json>(ReadFileToString(path), s.Source());
  // An experiment's results: the fields the merge compares and copies.
  const JsonFields f = s.Fields();
  f.Value("toolkit_version");
  f.Object("config");
  f.Objects("trials");
  return s;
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
  const JsonFields f = s.Fields(), first_f = first.Fields();
  const std::string field = internal::FirstDifference(f.Value("config"), first_f.Value("config"));
  ATC_THROW_UNLESS(field.empty(), s.dir.string()
                                      << ": written with another config than " << first.dir.string()
                                      << " (field '" << field << "' differs)");
  const json& version = f.Value("toolkit_version");
  const json& first_version = first_f.Value("toolkit_version");
  ATC_THROW_UNLESS(version == first_version,
                   s.dir.string() << ": written by toolkit " << version.dump() << ", "
                                  << first.dir.string() << " by " << first_version.dump());
}

using TrialKeyTuple = std::tuple<std::string, int, std::string>;

// geometry, trial, mode; the trial number as ReadFinishedTrials reads it.
TrialKeyTuple TrialKeyOf(const JsonFields& t) {
  return {t.String("geometry"),
          static_cast<int>(t.WholeNumber("trial", std::numeric_limits<int>::min(),
                                         std::numeric_limits<int>::max())),
          t.String("mode")};
}

std::string KeyText(const TrialKeyTuple& k) {
  return std::get<0>(k) + " " + std::get<2>(k) + " " + std::to_string(std::get<1>(k));
}

// Each shard holds exactly its slice; a trial in two shards is an overlap.
void CheckTrials(const std::vector<ShardDir>& shards, const ExperimentConfig& config) {
  std::map<std::string, const ShardDir*> owner;
  for (const auto& s : shards) {
    std::set<std::string> expected;
    for (const auto& k : ShardTrials(config, s.shard)) expected.insert(k.ToString());
    std::set<std::string> found;
    for (const JsonFields& t : s.Fields().Objects("trials")) {
      const std::string key = KeyText(TrialKeyOf(t));
      const auto [it, fresh] = owner.emplace(key, &s);
      ATC_THROW_UNLESS(fresh, "merge: trial " << key << " is in both " << it->second->dir.string()
                                              << " and " << s.dir.string() << " (overlapping)");
      ATC_THROW_UNLESS(expected.count(key) != 0, s.Source()
                                                     << ": trial " << key << " is not one of shard "
                                                     << ToString(s.shard));
      found.insert(key);
    }
    std::string missing;
    for (const auto& k : expected) {
      if (found.count(k) == 0) missing += (missing.empty() ? "" : ", ") + k;
    }
    ATC_THROW_UNLESS(missing.empty(), s.dir.string()
                                          << ": shard " << ToString(s.shard) << " is incomplete ("
                                          << found.size() << " of " << expected.size()
                                          << " trials; missing " << missing << "); "
                                          << internal::ResumeHint(s.shard));
  }
}

// The directories of a trial's files, relative to the run directory.
std::set<fs::path> TrialDirs(const JsonFields& t) {
  std::set<fs::path> dirs;
  const std::optional<JsonFields> files = t.OptionalObject("files");
  if (!files) return dirs;
  for (const auto& item : files->json().items()) {
    const fs::path rel(files->String(item.key()));
    const bool inside =
        rel.is_relative() &&
        std::none_of(rel.begin(), rel.end(), [](const fs::path& part) { return part == ".."; });
    if (!inside) files->Expected(item.key(), "a path inside the run directory", item.value());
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

// The fields of the summary table, read as ReadFinishedTrials reads them.
TrialResult SummaryOf(const JsonFields& t) {
  const FieldRange any = FieldRange::Any();
  TrialResult r;
  std::tie(r.geometry, r.trial, r.mode) = TrialKeyOf(t);
  r.n = static_cast<std::size_t>(t.WholeNumber("n", 0, std::numeric_limits<std::int64_t>::max()));
  r.rms_mm = t.Number("rms_mm", any);
  r.var_mm2 = t.Number("var_mm2", any);
  r.min_mm = t.Number("min_mm", any);
  r.max_mm = t.Number("max_mm", any);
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
  const ExperimentConfig config = ParseExperimentConfig(
      shards.front().Fields().Value("config").dump(), shards.front().Source());
  CheckTrials(shards, config);

  // Trials in the canonical order: geometry, trial, mode, as internal::TrialBefore.
  struct Entry {
    TrialKeyTuple key;
    JsonFields trial;
    const ShardDir* shard;
  };
  std::vector<Entry> trials;
  for (const auto& s : shards) {
    for (const JsonFields& t : s.Fields().Objects("trials")) {
      trials.push_back({TrialKeyOf(t), t, &s});
    }
  }
  std::sort(trials.begin(), trials.end(),
            [](const Entry& a, const Entry& b) { return a.key < b.key; });
  MergePlan plan;
  plan.merged = shards.front().results;
  plan.merged["trials"] = json::array();
  plan.result.split = shards.front().shard;
  for (const Entry& e : trials) {
    for (const auto& rel : TrialDirs(e.trial)) plan.copies.emplace_back(e.shard->dir, rel);
    plan.merged["trials"].push_back(e.trial.json());
    plan.result.trials.push_back(SummaryOf(e.trial));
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
