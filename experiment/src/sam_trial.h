#pragma once
// A trial in the semi-automatic mode: the simulated user (sam_operator.h)
// holds the device at stations laid over the plan's volume and moves on only
// when SAM says it is done; the pipeline's SAM mills what each station
// reaches (pipeline/semi_automatic.h).

#include <random>

#include "atc/eval/milling/dexel_block.h"
#include "atc/experiment/experiment.h"

#include "trial_geometry.h"
#include "trial_setup.h"

namespace atc::experiment::internal {

/// SAM's region for a trial: the axis-aligned box of the trial's stock in K
/// (StockOptions); the constraints cut it to the plan's volume.
void SamRegion(const TrialGeometry& geometry, const TrialSetup& setup, Eigen::Vector3d* min_K,
               Eigen::Vector3d* max_K);

/// Runs the SAM user and the pipeline until SAM is done at the last station
/// (plus config.settle_s) or config.sam_max_time_s, cutting `block`. Draws the
/// user's hand from `rng`; fills the tick counters, milling_time_s and `sam`
/// of `res`.
void SimulateSamMilling(const ExperimentConfig& config, const TrialGeometry& geometry,
                        const TrialSetup& setup, std::mt19937_64& rng, eval::DexelBlock* block,
                        TrialResult* res);

}  // namespace atc::experiment::internal
