#pragma once
// The closed-loop rig of the pipeline tests: constraints in the bone frame K,
// the bone marker at a fixed non-trivial pose in W, a device D tilted about
// K's y axis whose home follows a scripted path in K, a calibrated xyz stage
// C turned against K, a fake tracker and fake motors: every frame letter is
// exercised. Oracle geometry: a brute-force checker over the same mesh.

#include <functional>
#include <memory>

#include <Eigen/Core>

#include "atc/control/modes.h"
#include "atc/geometry/collision_world.h"
#include "atc/geometry/rigid_transform.h"
#include "atc/geometry/triangle_mesh.h"
#include "atc/kinematics/xyz_stage.h"
#include "atc/pipeline/atc_pipeline.h"
#include "atc/pipeline/fakes.h"
#include "atc/pipeline/semi_automatic.h"

#include "utils/brute_force.h"

namespace atc::testing {

/// What differs between the rigs of the tests; the rest of the geometry is
/// fixed (see PipelineRig), so each test's numbers keep their meaning.
struct PipelineRigOptions {
  /// Tilt of the device D about K's y axis [rad] (D's shaft off K's z).
  double device_tilt_rad{0.2};
  control::Mode mode{control::Mode::kEm};
  /// The SAM options (read only in control::Mode::kSam).
  pipeline::SemiAutomaticOptions sam{};
  /// Adds a 1 µm wobble to the bone marker, as a real camera's noise: no two
  /// frames of the bone marker are then equal.
  bool bone_wobble{false};
};

class PipelineRig {
 public:
  /// The burr radius of every rig [mm].
  static constexpr double kRadiusMm = 2.5;

  /// `home_K(t)`: the device's home position in K at time t [mm].
  PipelineRig(geometry::TriangleMesh mesh, std::function<Eigen::Vector3d(double)> home_K,
              const PipelineRigOptions& options = {});
  PipelineRig(const PipelineRig&) = delete;
  PipelineRig& operator=(const PipelineRig&) = delete;

  /// The tracker's script: X_WK for the bone, X_WD = X_WK X_KD(t) for the device.
  geometry::RigidTransform Pose(pipeline::TrackedBody body, double t) const;
  /// The device's pose in K at time t.
  geometry::RigidTransform X_KD(double t) const;
  /// X_CK at time t (what the pipeline computes from the poses).
  geometry::RigidTransform X_CK(double t) const;

  /// The pipeline, built on first call from options() as they are then.
  pipeline::AtcPipeline& pipeline();
  pipeline::PipelineOptions& options() { return options_; }
  pipeline::FakeMotorBus& motors() { return motors_; }
  pipeline::FakeTracker& tracker() { return tracker_; }
  const BruteForce& brute() const { return brute_; }
  const kinematics::XyzStage& model() const { return *model_; }

 private:
  geometry::TriangleMesh mesh_;
  geometry::CollisionWorld world_;
  BruteForce brute_;
  std::function<Eigen::Vector3d(double)> home_K_;
  geometry::RigidTransform X_WK_;
  Eigen::Matrix3d R_KD_;
  bool bone_wobble_{false};
  pipeline::FakeTracker tracker_;
  pipeline::FakeMotorBus motors_;
  pipeline::PipelineCalibration calibration_;
  std::unique_ptr<kinematics::XyzStage> model_;
  pipeline::PipelineOptions options_;
  std::unique_ptr<pipeline::AtcPipeline> pipeline_;
};

}  // namespace atc::testing
