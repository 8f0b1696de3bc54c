#include "milling_rig.h"

#include <algorithm>
#include <cmath>

namespace atc::experiment::internal {
namespace {

using Eigen::Vector3d;

// Whether the sphere at p touches uncut material, and the direction out of it.
bool TouchesMaterial(const eval::DexelBlock& block, const Vector3d& p, double r, Vector3d* normal) {
  static const std::vector<Vector3d> dirs = [] {
    std::vector<Vector3d> d;
    for (int x = -1; x <= 1; ++x)
      for (int y = -1; y <= 1; ++y)
        for (int z = -1; z <= 1; ++z)
          if (x != 0 || y != 0 || z != 0) d.push_back(Vector3d(x, y, z).normalized());
    return d;
  }();
  Vector3d sum = Vector3d::Zero();
  bool hit = false;
  for (const auto& u : dirs) {
    if (block.IsMaterial(p + 0.98 * r * u)) {
      sum -= u;
      hit = true;
    }
  }
  if (hit) *normal = sum.norm() > 1e-9 ? Vector3d(sum.normalized()) : Vector3d::UnitZ();
  return hit;
}

hw::SimulatedCameraOptions CameraOptions(const TrialSetup& setup, std::uint64_t seed) {
  hw::SimulatedCameraOptions o = setup.camera;
  o.seed = seed ^ 0x5eedull;
  return o;
}

}  // namespace

std::optional<geometry::RigidTransform> HandHistory::At(double t) const {
  if (poses_.empty() || !std::isfinite(t)) return std::nullopt;
  const double u = std::max(0.0, t / dt_);
  const std::size_t i = std::min(poses_.size() - 1, static_cast<std::size_t>(u));
  if (i + 1 >= poses_.size()) return poses_.back();
  const double f = u - static_cast<double>(i);
  const auto& a = poses_[i];
  const auto& b = poses_[i + 1];
  // Orientation changes slowly (< 1 deg per tick): nearest is enough for R.
  return geometry::RigidTransform(f < 0.5 ? a.rotation() : b.rotation(),
                                  (1 - f) * a.translation() + f * b.translation());
}

// Kinematics: device frame D = stage frame C; the home position is the origin
// of D, the shaft its z axis (X_CD = identity, p_DH_D = 0).
MillingRig::MillingRig(const ExperimentConfig& config, const TrialGeometry& geometry,
                       const TrialSetup& setup, const pipeline::PipelineOptions& pipeline,
                       std::uint64_t seed, eval::DexelBlock* block)
    : dt_(1.0 / config.rate_hz),
      radius_mm_(config.burr_radius_mm),
      world_(ConstraintMesh(geometry)),
      device_(MakeTrialDevice(setup)),
      history_(dt_),
      camera_(
          CameraOptions(setup, seed),
          [this](pipeline::TrackedBody body, double t) -> std::optional<geometry::RigidTransform> {
            if (body == pipeline::TrackedBody::kBone) return geometry::RigidTransform();
            return history_.At(t);
          }),
      atc_(&world_, device_.model.get(), device_.bus.get(), &camera_,
           pipeline::PipelineCalibration{}, pipeline),
      spindle_(setup.spindle),
      block_(block),
      cut_(block, setup.cut) {
  camera_.Start();
  spindle_.Reset(0.0);
}

const pipeline::TickResult& MillingRig::Tick(std::int64_t k, const eval::HandPose& hand,
                                             eval::HandFeedback* feedback, TrialResult* res) {
  const double t = static_cast<double>(k) * dt_;
  if (k == 0) prev_burr_K_ = hand.home_K();
  history_.Push(hand.X_KD);
  const pipeline::TickResult& tick = atc_.Tick(t);
  device_.bus->Read(t, &joints_);
  const Vector3d burr = hand.X_KD * device_.model->Forward(joints_.position);
  const bool cutting = spindle_.Step(dt_, tick.spindle_rpm);
  // A step that does not cut flushes the merged cut, so the block is current
  // where the hand feels the material.
  cut_.Step(prev_burr_K_, burr, radius_mm_, cutting);
  prev_burr_K_ = burr;
  if (feedback != nullptr) {
    feedback->blocked = false;
    if (!cutting) {
      Vector3d n;
      if (TouchesMaterial(*block_, burr, radius_mm_, &n)) {
        feedback->blocked = true;
        feedback->normal_K = n;
      }
    }
  }
  ++res->ticks;
  res->powered_ticks += tick.powered;
  res->safe_ticks += tick.safe_cause != pipeline::SafeCause::kNone;
  return tick;
}

}  // namespace atc::experiment::internal
