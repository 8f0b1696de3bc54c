#pragma once
// Every option a trial runs with, built in one place from the config, so that
// RunTrial and the "options" record of results.json cannot disagree.

#include <nlohmann/json.hpp>

#include "atc/eval/digitize/digitizer.h"
#include "atc/eval/milling/dexel_block.h"
#include "atc/eval/milling/merged_cut.h"
#include "atc/eval/milling/nominal_surface.h"
#include "atc/eval/operator/burr_spindle.h"
#include "atc/eval/operator/milling_path.h"
#include "atc/experiment/experiment.h"
#include "atc/hw/simulated_stage.h"
#include "atc/hw/tracking/simulated_camera.h"
#include "atc/kinematics/handheld_2r1p.h"
#include "atc/pipeline/atc_pipeline.h"

namespace atc::experiment::internal {

struct TrialSetup {
  pipeline::PipelineOptions pipeline{};
  hw::SimulatedStageOptions stage{};
  hw::SimulatedCameraOptions camera{};  ///< seed: set per trial by RunTrial.
  eval::BurrSpindleOptions spindle{};
  eval::MillingTaskOptions task{};  ///< geometry: set per trial by RunTrial.
  eval::DexelBlockOptions block{};
  eval::MergedCutOptions cut{};  ///< The burr's steps merged before the cut.
  eval::DigitizerOptions digitizer{};
  eval::PocketFloorOptions floor{};
  eval::HemisphereOptions hemisphere{};
  std::string device{"stage"};                 ///< trial_device.h
  kinematics::Handheld2R1POptions handheld{};  ///< For device "handheld_2r1p".
};

/// The options of a trial of `mode` under `config`.
TrialSetup MakeTrialSetup(const ExperimentConfig& config, control::Mode mode);

/// Every field of the setup as JSON, except the per-trial ones (the pipeline
/// mode and the camera seed, which results.json records per trial).
nlohmann::json TrialSetupJson(const TrialSetup& setup);

}  // namespace atc::experiment::internal
