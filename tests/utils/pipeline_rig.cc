#include "utils/pipeline_rig.h"

#include <cmath>
#include <utility>

#include <Eigen/Geometry>

namespace atc::testing {

using Eigen::Vector3d;
using geometry::RigidTransform;

PipelineRig::PipelineRig(geometry::TriangleMesh mesh, std::function<Vector3d(double)> home_K,
                         const PipelineRigOptions& options)
    : mesh_(std::move(mesh)),
      world_(mesh_),
      brute_(mesh_),
      home_K_(std::move(home_K)),
      X_WK_(Eigen::AngleAxisd(0.3, Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
            Vector3d(100, -50, 900)),
      R_KD_(Eigen::AngleAxisd(options.device_tilt_rad, Vector3d(0, 1, 0)).toRotationMatrix()),
      bone_wobble_(options.bone_wobble),
      tracker_([this](pipeline::TrackedBody b, double t) { return Pose(b, t); }) {
  calibration_.X_CD = RigidTransform(Eigen::AngleAxisd(-0.5, Vector3d(0, 0, 1)).toRotationMatrix(),
                                     Vector3d(5, 6, 7));
  calibration_.p_DH_D = Vector3d(10, 20, -150);
  // The stage's model from the same calibration: its home H in C, its shaft
  // along K's z, in C.
  kinematics::XyzStageOptions stage;
  stage.p_CH_C = calibration_.X_CD * calibration_.p_DH_D;
  stage.shaft_axis_C = calibration_.X_CD.rotation() * (R_KD_.transpose() * Vector3d(0, 0, 1));
  model_ = std::make_unique<kinematics::XyzStage>(stage);
  motors_.set_position(model_->home_joints());
  options_.mode = options.mode;
  options_.controller.radius_mm = kRadiusMm;
  options_.sam = options.sam;
}

RigidTransform PipelineRig::Pose(pipeline::TrackedBody body, double t) const {
  if (body == pipeline::TrackedBody::kBone) {
    if (!bone_wobble_) return X_WK_;
    return RigidTransform(X_WK_.rotation(),
                          X_WK_.translation() + Vector3d(1e-3 * std::sin(40 * t), 0, 0));
  }
  return X_WK_ * X_KD(t);
}

RigidTransform PipelineRig::X_KD(double t) const {
  // The device's home H is at p_DH_D in D and at home_K(t) in K.
  return RigidTransform(R_KD_, home_K_(t) - R_KD_ * calibration_.p_DH_D);
}

RigidTransform PipelineRig::X_CK(double t) const { return calibration_.X_CD * X_KD(t).inverse(); }

pipeline::AtcPipeline& PipelineRig::pipeline() {
  if (!pipeline_) {
    pipeline_ = std::make_unique<pipeline::AtcPipeline>(&world_, model_.get(), &motors_, &tracker_,
                                                        calibration_, options_);
  }
  return *pipeline_;
}

}  // namespace atc::testing
