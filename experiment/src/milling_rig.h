#pragma once
// The simulated lab of one trial around the hand: the constraints, the device
// in the hand (kinematics and drives), the camera that sees the hand, the ATC
// pipeline and the burr's spindle. Tick() advances them by one tick and cuts
// the stock; the hand's pose comes from the caller (the freehand operator or
// the SAM user).

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "atc/eval/milling/dexel_block.h"
#include "atc/eval/milling/merged_cut.h"
#include "atc/eval/operator/burr_spindle.h"
#include "atc/eval/operator/operator.h"
#include "atc/experiment/experiment.h"
#include "atc/geometry/collision_world.h"
#include "atc/hw/tracking/simulated_camera.h"
#include "atc/pipeline/atc_pipeline.h"

#include "trial_device.h"
#include "trial_geometry.h"
#include "trial_setup.h"

namespace atc::experiment::internal {

// Pose history of the hand for the camera (which asks for past acquisition
// times): one pose per tick, linear interpolation in between.
class HandHistory {
 public:
  explicit HandHistory(double dt) : dt_(dt) {}
  void Push(const geometry::RigidTransform& X_KD) { poses_.push_back(X_KD); }
  std::optional<geometry::RigidTransform> At(double t) const;

 private:
  double dt_;
  std::vector<geometry::RigidTransform> poses_;
};

class MillingRig {
 public:
  /// `pipeline`: the trial's pipeline options (setup.pipeline, with SAM's
  /// region for SAM trials). The camera's noise is seeded from `seed`. The
  /// burr cuts `block`, which must outlive the rig, through setup.cut.
  MillingRig(const ExperimentConfig& config, const TrialGeometry& geometry, const TrialSetup& setup,
             const pipeline::PipelineOptions& pipeline, std::uint64_t seed,
             eval::DexelBlock* block);
  MillingRig(const MillingRig&) = delete;
  MillingRig& operator=(const MillingRig&) = delete;

  /// Tick k with the hand at `hand`: the pipeline, the stage, the spindle and
  /// the cut of the block from the burr's last position to its new one; counts
  /// the tick in `res`. With `feedback` it receives what the material does to
  /// the hand (eval::HandFeedback, the PCM hold-back).
  const pipeline::TickResult& Tick(std::int64_t k, const eval::HandPose& hand,
                                   eval::HandFeedback* feedback, TrialResult* res);

  /// Cuts what the merged cut still holds (setup.cut): call before reading
  /// the block after the last tick.
  void FinishCut() { cut_.Flush(); }

  const geometry::CollisionWorld& world() const { return world_; }
  const kinematics::KinematicModel& model() const { return *device_.model; }
  const pipeline::AtcPipeline& pipeline() const { return atc_; }

 private:
  double dt_;
  double radius_mm_;
  geometry::CollisionWorld world_;
  TrialDevice device_;
  HandHistory history_;
  hw::SimulatedCamera camera_;
  pipeline::AtcPipeline atc_;
  eval::BurrSpindle spindle_;
  eval::DexelBlock* block_;
  eval::MergedCut cut_;
  Eigen::Vector3d prev_burr_K_{Eigen::Vector3d::Constant(NAN)};
  pipeline::JointState joints_{};
};

}  // namespace atc::experiment::internal
