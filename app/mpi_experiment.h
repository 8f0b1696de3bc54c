#pragma once
/// @file `mpirun -n N atc experiment|study ...`: the trials distributed over
/// the ranks. Rank r (0-based) runs shard r+1/N of the trials (of a study:
/// study shard r+1/N) into DIR/ranks/<r+1>_of_<N>/ (an ordinary shard
/// directory, so a killed rank loses only its unfinished trials and --resume
/// with the same N reruns exactly those); rank 0 then merges the ranks'
/// directories into DIR, whose results.json (of a study: replicate
/// directories and study.json) is the one a single process writes.

#include <atomic>
#include <optional>
#include <string>
#include <vector>

#include "atc/experiment/experiment.h"
#include "atc/experiment/runner.h"
#include "atc/experiment/study.h"

namespace atc::app {

/// The number of ranks the launcher started (OpenMPI's mpirun, or a PMI
/// launcher such as srun), read from its environment before MPI_Init; 1 when
/// not started by one.
int LauncherWorldSize();

/// Runs the experiment on the MPI ranks (options.shard must be whole). On
/// rank 0, returns the merged trials (for the tables and the report); on the
/// other ranks, nullopt.
/// @throws WorkFailed when a rank failed or was interrupted (the finished
/// trials are kept), or when this atc was built without MPI.
std::optional<std::vector<experiment::TrialResult>> RunExperimentOnRanks(
    const experiment::ExperimentConfig& config, const std::string& out_dir,
    experiment::RunnerOptions options, std::atomic<bool>* stop);

/// Runs the study on the MPI ranks (options.runner.shard must be whole). On
/// rank 0, returns the merge (study.json written); on the other ranks, nullopt.
/// @throws WorkFailed as RunExperimentOnRanks.
std::optional<experiment::StudyMergeResult> RunStudyOnRanks(
    const experiment::ExperimentConfig& config, const std::string& out_dir,
    experiment::StudyOptions options, const std::string& reference_dir, std::atomic<bool>* stop);

}  // namespace atc::app
