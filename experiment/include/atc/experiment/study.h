#pragma once
/// @file
/// A study: N independent replicates of the whole experiment (`atc study`).
/// Replicate k (1-based) is the experiment with the config's seed replaced by
/// ReplicateSeed(seed, k), run into DIR/replicate-<k>/ (results.json and
/// trials/ as `atc experiment` writes them). Every trial of every replicate
/// comes from one flat list run by the experiment's pool (runner.h
/// RunExperiments), so --jobs keeps every core busy across replicates and
/// changes nothing in the results but wall-clock fields.
///
/// The paper reports three trials per mode (Tables 1 and 2); one run of the
/// simulated experiment is one draw of those three. A study asks how the mean
/// delta_rms of a mode varies between draws, and whether the paper's intervals
/// and ordering (PCM > EM > SM) hold across them. DIR/study.json holds the
/// summary (contract in README.md): "cells" per geometry and mode,
/// "orderings" per geometry and "trials" per geometry, mode and trial.
///
/// A study shard (--shard K/N, a task of a Slurm job array or an MPI rank)
/// runs the K-th of N round-robin slices of the flat list of every
/// replicate's trials; MergeStudyShards combines the N shard directories into
/// the replicate directories and study.json of one run.

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "atc/datasets/reference_tables.h"
#include "atc/experiment/experiment.h"
#include "atc/experiment/runner.h"

namespace atc::experiment {

/// Options of RunStudy beyond the config.
struct StudyOptions {
  /// Independent replicates; at least 2, so that a sample SD exists.
  int replicates{3};
  /// jobs, resume and the study shard (a slice of the flat list of all
  /// replicates' trials, see StudyShardTrials).
  RunnerOptions runner;
  /// @throws atc::Error naming the field.
  void Validate() const;
  static constexpr int kMaxReplicates = 10000;
};

/// The seed of replicate k (1-based): a SplitMix64 mix of (seed, k), so that
/// neighbouring replicates (and the seeds of neighbouring configs) share no
/// trial seed. Replicate 1 is not the config's own run: the shipped seed was
/// chosen while tuning, a replicate must be a fresh draw.
std::uint64_t ReplicateSeed(std::uint64_t config_seed, int replicate);

/// The config of replicate k: `config` with seed ReplicateSeed(config.seed, k).
ExperimentConfig ReplicateConfig(const ExperimentConfig& config, int replicate);

/// DIR/replicate-<k>.
std::filesystem::path ReplicateDir(const std::filesystem::path& study_dir, int replicate);

/// The config's modes that the paper's tables have, in the tables' order,
/// worst first (PCM, EM, SM); SAM, outside the paper's ordering, is left out.
/// The order the study's orderings and the operator fit's cells follow.
std::vector<std::string> ModesInPaperOrder(const ExperimentConfig& config);

/// A paired comparison of two modes over the replicates (higher - lower).
struct OrderingStep {
  std::string higher, lower;  ///< Modes, e.g. "PCM" and "EM".
  double fraction{0.0};       ///< Replicates with higher's mean > lower's.
  double mean_difference_mm{0.0};
  double sd_difference_mm{0.0};
  double t{0.0};                 ///< Paired t statistic.
  int df{0};                     ///< replicates - 1.
  double p_value{1.0};           ///< Two-sided, paired t.
  double wilcoxon_p_value{1.0};  ///< Two-sided, Wilcoxon signed-rank.
};

/// Whether the paper's ordering of the modes holds, per geometry.
struct StudyOrdering {
  std::string geometry;
  std::string order;  ///< The modes compared, "PCM > EM > SM" (those configured).
  int replicates{0};
  double fraction{0.0};  ///< Replicates whose means are strictly in that order.
  std::vector<OrderingStep> steps;
};

/// One geometry and mode of a study.
struct StudyCell {
  std::string geometry, mode;
  /// Per replicate (in replicate order) the mean delta_rms over its trials.
  std::vector<double> replicate_means_mm;
  double mean_rms_mm{0.0}, sd_rms_mm{0.0};     ///< Of replicate_means_mm (sample SD).
  double ci95_low_mm{0.0}, ci95_high_mm{0.0};  ///< Student t over the replicates.
  /// The paper's mean and t interval over its trials; absent when the paper
  /// has no rows for the cell.
  std::optional<double> paper_mean_mm, paper_ci95_low_mm, paper_ci95_high_mm;
  /// Replicates whose mean is within 0.05 mm of paper_mean_mm.
  std::optional<double> within_0_05_fraction;
  int unconverged_trials{0};  ///< Trials whose fit did not converge (still counted).
};

/// One trial (one user) of a geometry and mode across the replicates.
struct StudyTrialSpread {
  std::string geometry, mode, operator_name;
  int trial{0};
  std::vector<double> rms_mm;  ///< Per replicate.
  double mean_rms_mm{0.0}, sd_rms_mm{0.0}, min_rms_mm{0.0}, max_rms_mm{0.0};
  std::optional<double> paper_rms_mm;
};

struct StudySummary {
  int replicates{0};
  std::vector<StudyCell> cells;          ///< Geometries as configured, modes PCM, EM, SM.
  std::vector<StudyOrdering> orderings;  ///< Per geometry.
  std::vector<StudyTrialSpread> trials;  ///< Geometry, mode, trial.
};

/// The paper's tables of `geometries`: from reference_dir (the file names of
/// datasets::ReferenceTableFileName) when not empty, else compiled in.
/// @throws atc::Error naming the file.
std::map<std::string, datasets::ReferenceTable> LoadPaperTables(
    const std::vector<std::string>& geometries, const std::string& reference_dir);

/// The summary of complete replicates (each every trial of `config`).
/// @throws atc::Error when fewer than 2 replicates or one lacks a trial.
StudySummary SummarizeStudy(const ExperimentConfig& config,
                            const std::vector<std::vector<TrialResult>>& replicates,
                            const std::map<std::string, datasets::ReferenceTable>& paper);

/// Writes DIR/study.json atomically: toolkit_version, git_describe, config,
/// replicates, replicate_seeds, replicate_dirs, cells, orderings, trials. No
/// wall-clock field: the file is the same whatever ran the trials.
void WriteStudy(const ExperimentConfig& config, const StudySummary& summary,
                const std::filesystem::path& out_dir);

/// The trials of study shard `shard` as (replicate, trial), in the order of
/// the study's flat list: replicate 1's EnumerateTrials, then replicate 2's,
/// ...; the shard takes positions K, K+N, K+2N, ... of it (as ShardTrials cuts
/// an experiment), so slices differ by one trial at most.
std::vector<std::pair<int, TrialKey>> StudyShardTrials(const ExperimentConfig& config,
                                                       int replicates, const Shard& shard);

/// The part of replicate k that study shard K/N runs, as an experiment shard:
/// with T trials per replicate, replicate k's trial j sits at flat position
/// (k-1)T + j, so the part is the experiment shard K'/N with
/// K' = ((K-1 - (k-1)T) mod N) + 1. A study shard's replicate directory is
/// therefore an ordinary experiment shard directory, and for each k the N
/// study shards hold the N distinct shards of replicate k.
Shard ReplicateShard(const Shard& study_shard, int replicate, std::size_t trials_per_replicate);

/// The marker a study shard leaves in its directory before any replicate:
/// {"index", "count", "replicates", "trials", "toolkit_version", "config"}.
/// A whole study has none; experiment shards have shard.json instead.
inline constexpr const char* kStudyShardFileName = "study-shard.json";

struct StudyShardMarker {
  Shard shard;
  int replicates{0};
  std::size_t trials{0};        ///< Of the shard (all replicates).
  std::string toolkit_version;  ///< Of the atc that wrote it.
  std::string config_json;      ///< ExperimentConfigToJson of the study's config.
};

/// DIR/study-shard.json, or nullopt when DIR has none.
/// @throws atc::Error naming the file when it is malformed.
std::optional<StudyShardMarker> ReadStudyShardFile(const std::filesystem::path& dir);

/// Before a study's first trial: with resume, checks that DIR holds the same
/// study shard (or whole study) of the same config and replicate count; then
/// writes the marker of a shard (or removes a whole study's). @throws atc::Error.
void PrepareStudyDirectory(const ExperimentConfig& config, const std::filesystem::path& out_dir,
                           const StudyOptions& options);

/// Whether every directory is a study shard (true) or none is (false).
/// @throws atc::Error naming two directories when study shards and other
/// directories (experiment shards) are mixed.
bool AreStudyShards(const std::vector<std::filesystem::path>& dirs);

/// What MergeStudyShards wrote.
struct StudyMergeResult {
  Shard split;  ///< count: the number of shards merged.
  ExperimentConfig config;
  std::vector<std::vector<TrialResult>> replicates;
  StudySummary summary;
};

/// Combines study shard directories (every shard K/N of one split once, each
/// complete, all of one config, replicate count and toolkit version) into
/// out_dir: replicate-<k>/ as MergeShards writes a run, then study.json, the
/// files of one `atc study` (but wall-clock fields). Every check runs before
/// anything is written. @throws atc::Error naming the offending directory.
StudyMergeResult MergeStudyShards(const std::vector<std::filesystem::path>& shard_dirs,
                                  const std::filesystem::path& out_dir,
                                  const std::string& reference_dir);

/// Runs (or, with options.runner.resume, completes) every replicate, then
/// writes study.json. With a study shard, runs only the shard's trials (each
/// replicate directory an experiment shard directory) and writes no
/// study.json. @returns the replicates' trials; when `stop` ended the run
/// early, those finished so far and no study.json. @throws atc::Error.
std::vector<std::vector<TrialResult>> RunStudy(const ExperimentConfig& config,
                                               const std::filesystem::path& out_dir,
                                               const StudyOptions& options,
                                               const std::string& reference_dir,
                                               const RunProgressCallback& progress,
                                               std::atomic<bool>* stop);

}  // namespace atc::experiment
