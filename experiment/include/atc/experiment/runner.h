#pragma once
/// @file
/// How an experiment's trials are run: on N threads of one machine (--jobs),
/// one deterministic slice of them (--shard K/N, e.g. one task of a Slurm job
/// array), and the merge of shard directories into the results.json of one
/// run (atc merge).
///
/// Every trial is a pure function of (config, geometry, mode, trial): it owns
/// its operator, RNGs, constraint world, stage, camera, pipeline, dexel block
/// and fits, and writes only under its own trials/<geometry>_<mode>_<trial>/.
/// So the order or the thread in which trials run changes nothing but their
/// wall_time_s, and results.json lists the trials in one canonical order
/// (geometry, trial, mode) whatever ran them.

#include <atomic>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "atc/control/modes.h"
#include "atc/experiment/experiment.h"

namespace atc::experiment {

/// The index-th (1-based) of `count` slices of an experiment's trials.
struct Shard {
  int index{1};
  int count{1};
  bool IsWhole() const { return count == 1; }
  /// 1 <= index <= count <= kMaxShards. @throws atc::Error.
  void Validate() const;
  static constexpr int kMaxShards = 100000;
};

/// Parses "K/N" (decimal integers, 1 <= K <= N). @throws atc::Error quoting the text.
Shard ParseShard(std::string_view text);
/// "K/N".
std::string ToString(const Shard& shard);

/// Options of RunExperiment beyond the config.
struct RunnerOptions {
  /// Trials run at once (threads); 0: std::thread::hardware_concurrency().
  int jobs{0};
  Shard shard;
  /// Keep the trials already finished in the run directory and run the others.
  bool resume{false};
  /// jobs in [0, kMaxJobs], shard valid. @throws atc::Error naming the field.
  void Validate() const;
  static constexpr int kMaxJobs = 1024;
};

/// The worker count for `jobs` (0: the number of cores, at least 1).
int ResolveJobs(int jobs);

/// One trial of an experiment.
struct TrialKey {
  std::string geometry;
  control::Mode mode{control::Mode::kPcm};
  int trial{0};
  /// "cuboid EM 2", for messages.
  std::string ToString() const;
};

/// Every trial of `config` in the order the slices are cut from: geometries
/// as configured, then trial, then mode.
std::vector<TrialKey> EnumerateTrials(const ExperimentConfig& config);

/// The trials of `shard`: every count-th trial of EnumerateTrials, starting at
/// the index-th. Round robin, so that each slice gets a mix of geometries and
/// modes (the half sphere's trials are slower than the cuboid's) and the
/// slices of N shards differ in size by one trial at most.
std::vector<TrialKey> ShardTrials(const ExperimentConfig& config, const Shard& shard);

/// Where a run stands, for a progress line.
struct RunProgress {
  int done{0};                       ///< Finished trials of this run (kept ones included).
  int total{0};                      ///< Trials of this run (of its shard).
  int kept{0};                       ///< Of `done`, kept from an earlier run (--resume).
  int running{0};                    ///< Trials in flight.
  int jobs{1};                       ///< Worker threads.
  const TrialResult* last{nullptr};  ///< The trial just finished; null at the start.
};
using RunProgressCallback = std::function<void(const RunProgress&)>;

/// The shard marker a shard run leaves beside results.json ({"index", "count",
/// "trials"}); a whole run has none.
inline constexpr const char* kShardFileName = "shard.json";

/// Reads DIR/shard.json; a directory without one holds a whole run (1/1).
/// @throws atc::Error naming the file when it is malformed.
Shard ReadShardFile(const std::filesystem::path& dir);

/// Runs the trials of options.shard not finished yet, on ResolveJobs(jobs)
/// threads, rewriting results.json (trials in the canonical order) after each.
/// With resume, DIR must hold the same shard of the same config. `progress`
/// is called at the start and after each trial, one call at a time. `stop`
/// (optional) ends the run after the trials in flight. A failed trial stops
/// the run after the trials in flight and is rethrown.
/// @throws atc::Error on failure.
std::vector<TrialResult> RunExperiment(const ExperimentConfig& config,
                                       const std::filesystem::path& out_dir,
                                       const RunnerOptions& options,
                                       const RunProgressCallback& progress,
                                       std::atomic<bool>* stop);

/// One experiment of a batch (a replicate of a study): its config, directory
/// and the slice of its trials to run (a study shard's part of the replicate).
struct RunSpec {
  ExperimentConfig config;
  std::filesystem::path out_dir;
  Shard shard;
};

/// Runs every trial of several whole experiments, each in its own directory
/// (results.json as RunExperiment writes it), from one flat list of trials on
/// one pool of ResolveJobs(jobs) threads: the threads stay busy across the
/// experiments, and the list is run experiment by experiment, so an
/// interrupted batch leaves its first experiments complete. options.shard must
/// be whole (each run's slice is its RunSpec::shard, a shard directory when not
/// whole); resume applies to every directory. `progress` sums all trials.
/// @returns per run its finished trials (canonical order). @throws atc::Error.
std::vector<std::vector<TrialResult>> RunExperiments(const std::vector<RunSpec>& runs,
                                                     const RunnerOptions& options,
                                                     const RunProgressCallback& progress,
                                                     std::atomic<bool>* stop);

/// What MergeShards found.
struct MergeResult {
  Shard split;                      ///< count: the number of shards merged.
  std::vector<TrialResult> trials;  ///< Summary fields only (for the tables).
};

/// Combines the results of shard directories (every shard K/N of one split,
/// each complete, all of one config and toolkit version) into out_dir:
/// results.json is the one a single run writes (up to wall_time_s), with the
/// trials in the canonical order, and each trial's files are copied.
/// results.json is written last, so out_dir never looks complete before it is.
/// @throws atc::Error naming the offending directory (overlapping, missing,
/// incomplete or mismatched shards) before anything is written.
MergeResult MergeShards(const std::vector<std::filesystem::path>& shard_dirs,
                        const std::filesystem::path& out_dir);

}  // namespace atc::experiment
