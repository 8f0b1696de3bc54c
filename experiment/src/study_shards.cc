// Study shards: the K-th of N slices of a study's flat list of trials, run
// into a directory of replicate shards, and the merge of N such directories
// into the replicates and study.json of one run. See study.h for why a study
// shard's replicate directory is an ordinary experiment shard directory.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"
#include "atc/common/version.h"
#include "atc/experiment/study.h"

#include "runner_internal.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string Describe(const StudyShardMarker& m) {
  return "study shard " + ToString(m.shard) + " of " + std::to_string(m.replicates) + " replicates";
}

bool SameDirectory(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  return fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec);
}

// A resumed directory must hold what is asked: another shard's (or a whole
// study's) trials would be kept and this slice's never run, or run twice.
void CheckResumedStudy(const ExperimentConfig& config, const fs::path& out_dir,
                       const StudyOptions& options) {
  const Shard& shard = options.runner.shard;
  const std::optional<StudyShardMarker> found = ReadStudyShardFile(out_dir);
  const std::string src = (out_dir / kStudyShardFileName).string();
  if (!found) {
    const bool has_study =
        fs::exists(out_dir / "study.json") || fs::exists(ReplicateDir(out_dir, 1));
    ATC_THROW_UNLESS(shard.IsWhole() || !has_study,
                     out_dir.string() << ": cannot resume: it holds a whole study, not study shard "
                                      << ToString(shard) << "; use another --out");
    return;
  }
  ATC_THROW_UNLESS(!shard.IsWhole(), out_dir.string()
                                         << ": cannot resume: it holds " << Describe(*found)
                                         << ", not a whole study; add --shard "
                                         << ToString(found->shard) << " or use "
                                         << "another --out");
  const bool same = found->shard.index == shard.index && found->shard.count == shard.count &&
                    found->replicates == options.replicates;
  ATC_THROW_UNLESS(same, out_dir.string() << ": cannot resume: it holds " << Describe(*found)
                                          << ", not study shard " << ToString(shard) << " of "
                                          << options.replicates
                                          << " replicates; use the same --shard and "
                                             "--replicates or another --out");
  const std::string field = internal::FirstDifference(json::parse(found->config_json),
                                                      json::parse(ExperimentConfigToJson(config)));
  ATC_THROW_UNLESS(field.empty(), src << ": cannot resume, it was written with another config "
                                         "(field '"
                                      << field << "' differs); use another --out");
}

struct LoadedShard {
  fs::path dir;
  StudyShardMarker marker;
};

// One split (one count, every index once) of one study: the same replicate
// count, config and toolkit in every shard.
void CheckStudySplit(const std::vector<LoadedShard>& shards) {
  const LoadedShard& first = shards.front();
  const json first_config = json::parse(first.marker.config_json);
  std::map<int, const LoadedShard*> by_index;
  for (const auto& s : shards) {
    const StudyShardMarker& m = s.marker;
    ATC_THROW_UNLESS(m.shard.count == first.marker.shard.count,
                     s.dir.string() << ": study shard " << ToString(m.shard)
                                    << " is of another split than " << first.dir.string()
                                    << " (study shard " << ToString(first.marker.shard) << ")");
    ATC_THROW_UNLESS(m.replicates == first.marker.replicates,
                     s.dir.string() << ": " << m.replicates << " replicates, " << first.dir.string()
                                    << " " << first.marker.replicates
                                    << " (run every shard with the same --replicates)");
    const std::string field = internal::FirstDifference(json::parse(m.config_json), first_config);
    ATC_THROW_UNLESS(field.empty(), s.dir.string() << ": written with another config than "
                                                   << first.dir.string() << " (field '" << field
                                                   << "' differs)");
    ATC_THROW_UNLESS(m.toolkit_version == first.marker.toolkit_version,
                     s.dir.string()
                         << ": written by toolkit " << m.toolkit_version << ", "
                         << first.dir.string() << " by " << first.marker.toolkit_version);
    const auto [it, fresh] = by_index.emplace(m.shard.index, &s);
    ATC_THROW_UNLESS(fresh, s.dir.string()
                                << " and " << it->second->dir.string()
                                << " overlap: both are study shard " << ToString(m.shard));
  }
  std::string missing;
  for (int k = 1; k <= first.marker.shard.count; ++k) {
    if (by_index.count(k) == 0)
      missing += (missing.empty() ? "" : ", ") + ToString({k, first.marker.shard.count});
  }
  ATC_THROW_UNLESS(missing.empty(), "merge: study shard(s) "
                                        << missing << " missing (given: " << shards.size() << " of "
                                        << first.marker.shard.count << ")");
}

// Every replicate of the shard holds its whole slice; says which do not.
void CheckStudyShardComplete(const LoadedShard& s, const ExperimentConfig& config) {
  const std::size_t per_replicate = EnumerateTrials(config).size();
  std::string missing;
  for (int k = 1; k <= s.marker.replicates; ++k) {
    const fs::path dir = ReplicateDir(s.dir, k);
    const Shard part = ReplicateShard(s.marker.shard, k, per_replicate);
    const std::size_t expected = ShardTrials(config, part).size();
    std::size_t found = 0;
    if (fs::exists(dir / "results.json")) {
      const Shard marked = ReadShardFile(dir);
      ATC_THROW_UNLESS(marked.index == part.index && marked.count == part.count,
                       dir.string()
                           << ": holds shard " << ToString(marked) << " of replicate " << k
                           << ", expected " << ToString(part) << " for " << Describe(s.marker));
      const fs::path path = dir / "results.json";
      const json r = ParseExternalJson<json>(ReadFileToString(path), path.string());
      found = JsonFields(r, path.string()).Objects("trials").size();
    }
    if (found < expected) {
      missing += (missing.empty() ? "" : ", ") + ReplicateDir("", k).string() + ": " +
                 std::to_string(found) + " of " + std::to_string(expected) + " trials";
    }
  }
  ATC_THROW_UNLESS(missing.empty(), s.dir.string() << ": " << Describe(s.marker)
                                                   << " is incomplete (" << missing << "); "
                                                   << internal::ResumeHint(s.marker.shard));
}

std::vector<LoadedShard> LoadStudyShards(const std::vector<fs::path>& shard_dirs,
                                         const fs::path& out_dir) {
  ATC_THROW_UNLESS(!shard_dirs.empty(), "merge: no shard directories given");
  std::vector<LoadedShard> shards;
  for (const auto& d : shard_dirs) {
    ATC_THROW_UNLESS(!SameDirectory(d, out_dir),
                     d.string() << ": --out must be another directory than the shards");
    ATC_THROW_UNLESS(fs::is_directory(d), d.string() << ": not a directory");
    std::optional<StudyShardMarker> m = ReadStudyShardFile(d);
    ATC_THROW_UNLESS(m, d.string() << ": not a study shard (no " << kStudyShardFileName << ")");
    shards.push_back({d, *m});
  }
  std::stable_sort(shards.begin(), shards.end(), [](const LoadedShard& a, const LoadedShard& b) {
    return a.marker.shard.index < b.marker.shard.index;
  });
  return shards;
}

void RemoveIfPresent(const fs::path& path) {
  std::error_code ec;
  fs::remove(path, ec);
  ATC_THROW_UNLESS(!ec, path.string() << ": cannot remove: " << ec.message());
}

}  // namespace

std::vector<std::pair<int, TrialKey>> StudyShardTrials(const ExperimentConfig& config,
                                                       int replicates, const Shard& shard) {
  shard.Validate();
  std::vector<std::pair<int, TrialKey>> flat;
  for (int k = 1; k <= replicates; ++k) {
    for (const auto& key : EnumerateTrials(config)) flat.emplace_back(k, key);
  }
  std::vector<std::pair<int, TrialKey>> out;
  for (std::size_t i = static_cast<std::size_t>(shard.index - 1); i < flat.size();
       i += static_cast<std::size_t>(shard.count)) {
    out.push_back(flat[i]);
  }
  return out;
}

Shard ReplicateShard(const Shard& study_shard, int replicate, std::size_t trials_per_replicate) {
  study_shard.Validate();
  ATC_THROW_UNLESS(replicate >= 1, "study: replicate " << replicate << " out of range");
  const auto n = static_cast<std::uint64_t>(study_shard.count);
  // (K-1 - (k-1)T) mod N, kept non-negative.
  const std::uint64_t offset =
      (static_cast<std::uint64_t>(replicate - 1) % n) * (trials_per_replicate % n) % n;
  const std::uint64_t index = (static_cast<std::uint64_t>(study_shard.index - 1) + n - offset) % n;
  return Shard{static_cast<int>(index) + 1, study_shard.count};
}

std::optional<StudyShardMarker> ReadStudyShardFile(const fs::path& dir) {
  const fs::path path = dir / kStudyShardFileName;
  if (!fs::exists(path)) return std::nullopt;
  const std::string src = path.string();
  const json j = ParseExternalJson<json>(ReadFileToString(path), src);
  const JsonFields f(j, src);
  StudyShardMarker m;
  m.shard = internal::ReadShardFields(f);
  m.replicates = static_cast<int>(f.Integer("replicates", 2, StudyOptions::kMaxReplicates));
  m.trials =
      static_cast<std::size_t>(f.Integer("trials", 0, std::numeric_limits<std::int32_t>::max()));
  m.toolkit_version = f.String("toolkit_version");
  m.config_json = f.Object("config").json().dump();
  return m;
}

void PrepareStudyDirectory(const ExperimentConfig& config, const fs::path& out_dir,
                           const StudyOptions& options) {
  const Shard& shard = options.runner.shard;
  if (options.runner.resume) CheckResumedStudy(config, out_dir, options);
  if (shard.IsWhole()) {
    RemoveIfPresent(out_dir / kStudyShardFileName);
    return;
  }
  // Written before any replicate: a shard killed at once still resumes as itself.
  const json j = {{"index", shard.index},
                  {"count", shard.count},
                  {"replicates", options.replicates},
                  {"trials", StudyShardTrials(config, options.replicates, shard).size()},
                  {"toolkit_version", kVersion},
                  {"config", json::parse(ExperimentConfigToJson(config))}};
  WriteFileAtomically(out_dir / kStudyShardFileName, j.dump(2) + "\n");
}

bool AreStudyShards(const std::vector<fs::path>& dirs) {
  const fs::path* study = nullptr;
  const fs::path* other = nullptr;
  for (const auto& d : dirs) {
    const bool is_study = fs::exists(d / kStudyShardFileName);
    if (is_study && study == nullptr) study = &d;
    if (!is_study && other == nullptr) other = &d;
  }
  if (study == nullptr || other == nullptr) return study != nullptr;
  const bool experiment_shard = fs::exists(*other / kShardFileName);
  ATC_THROW_UNLESS(false,
                   "merge: " << study->string() << " is a study shard (" << kStudyShardFileName
                             << ") but " << other->string()
                             << (experiment_shard ? " is an experiment shard (" : " is not (no ")
                             << (experiment_shard ? kShardFileName : kStudyShardFileName)
                             << "); merge study shards and experiment shards separately");
  return false;
}

StudyMergeResult MergeStudyShards(const std::vector<fs::path>& shard_dirs, const fs::path& out_dir,
                                  const std::string& reference_dir) {
  const std::vector<LoadedShard> shards = LoadStudyShards(shard_dirs, out_dir);
  CheckStudySplit(shards);
  const LoadedShard& first = shards.front();
  StudyMergeResult out;
  out.split = first.marker.shard;
  out.config =
      ParseExperimentConfig(first.marker.config_json, (first.dir / kStudyShardFileName).string());
  const auto paper = LoadPaperTables(out.config.geometries, reference_dir);
  for (const auto& s : shards) CheckStudyShardComplete(s, out.config);
  // Every replicate checked before the first is written.
  const int replicates = first.marker.replicates;
  std::vector<internal::MergePlan> plans;
  for (int k = 1; k <= replicates; ++k) {
    std::vector<fs::path> dirs;
    for (const auto& s : shards) dirs.push_back(ReplicateDir(s.dir, k));
    plans.push_back(internal::PlanMerge(dirs, ReplicateDir(out_dir, k)));
  }
  // study.json last: out_dir never looks complete before it is.
  RemoveIfPresent(out_dir / "study.json");
  RemoveIfPresent(out_dir / kStudyShardFileName);
  for (int k = 1; k <= replicates; ++k) {
    internal::WriteMerge(plans[static_cast<std::size_t>(k - 1)], ReplicateDir(out_dir, k));
    // Read back as a resumed study reads a finished replicate: the same trials, the same summary.
    out.replicates.push_back(
        ReadFinishedTrials(ReplicateConfig(out.config, k), ReplicateDir(out_dir, k)));
  }
  out.summary = SummarizeStudy(out.config, out.replicates, paper);
  WriteStudy(out.config, out.summary, out_dir);
  return out;
}

}  // namespace atc::experiment
