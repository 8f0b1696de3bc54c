#include "trial_device.h"

#include "atc/common/error.h"
#include "atc/hw/simulated_stage.h"
#include "atc/kinematics/xyz_stage.h"

namespace atc::experiment::internal {
namespace {

using Eigen::Vector3d;

// Joint scale of the handheld's drives: mm at the burr per joint unit.
Vector3d HandheldJointScale(const kinematics::Handheld2R1POptions& o) {
  return Vector3d(o.shaft_length_mm, o.shaft_length_mm, 1.0);
}

// A SimulatedStage driving joints in their own units: joint i is stage axis i
// divided by scale[i], so the stage's motor model (time constant, speed and
// acceleration limits, setpoint clip, limits with the spindle forced off
// outside them) applies at the burr.
class ScaledJointBus final : public pipeline::MotorBus {
 public:
  ScaledJointBus(const hw::SimulatedStageOptions& options, const Vector3d& scale)
      : stage_(options), scale_(scale) {}
  std::string Describe() const override { return stage_.Describe() + " (scaled joints)"; }
  void Configure() override { stage_.Configure(); }
  void Activate() override { stage_.Activate(); }
  void Deactivate() noexcept override { stage_.Deactivate(); }
  pipeline::HwStatus Read(double t_s, pipeline::JointState* state) noexcept override {
    const pipeline::HwStatus s = stage_.Read(t_s, state);
    state->position = state->position.cwiseQuotient(scale_);
    state->velocity = state->velocity.cwiseQuotient(scale_);
    return s;
  }
  pipeline::HwStatus Write(double t_s, const Vector3d& q, double spindle_rpm) noexcept override {
    return stage_.Write(t_s, q.cwiseProduct(scale_), spindle_rpm);
  }
  bool ResetFaults() noexcept override { return stage_.ResetFaults(); }

 private:
  hw::SimulatedStage stage_;
  Vector3d scale_;
};

}  // namespace

kinematics::Handheld2R1POptions TrialHandheldOptions() {
  kinematics::Handheld2R1POptions o;
  o.X_CJ = geometry::RigidTransform::Translation(Vector3d(0, 0, -o.shaft_length_mm));
  return o;
}

TrialDevice MakeTrialDevice(const TrialSetup& setup) {
  TrialDevice d;
  if (setup.device == "stage") {
    d.model = std::make_unique<kinematics::XyzStage>(kinematics::XyzStageOptions{});
    d.bus = std::make_unique<hw::SimulatedStage>(setup.stage);
  } else if (setup.device == "handheld_2r1p") {
    auto model = std::make_unique<kinematics::Handheld2R1P>(setup.handheld);
    const Vector3d scale = HandheldJointScale(setup.handheld);
    hw::SimulatedStageOptions stage = setup.stage;
    stage.joint_min_mm = model->joint_limits().lower.cwiseProduct(scale);
    stage.joint_max_mm = model->joint_limits().upper.cwiseProduct(scale);
    stage.initial_position_mm = model->home_joints().cwiseProduct(scale);
    d.bus = std::make_unique<ScaledJointBus>(stage, scale);
    d.model = std::move(model);
  } else {
    ATC_THROW_UNLESS(false, "experiment: field 'device' = '"
                                << setup.device << "' (expected stage or handheld_2r1p)");
  }
  d.bus->Configure();
  d.bus->Activate();
  return d;
}

nlohmann::json TrialDeviceJson(const TrialSetup& setup) {
  nlohmann::json j = {{"name", setup.device}};
  if (setup.device == "handheld_2r1p") {
    const kinematics::Handheld2R1POptions& h = setup.handheld;
    const Vector3d p = h.X_CJ.translation();
    j["handheld_2r1p"] = {
        {"pivot_C_mm", {p.x(), p.y(), p.z()}},    {"shaft_length_mm", h.shaft_length_mm},
        {"q1_rad", {h.q1_min_rad, h.q1_max_rad}}, {"q2_rad", {h.q2_min_rad, h.q2_max_rad}},
        {"d_mm", {h.d_min_mm, h.d_max_mm}},       {"joint_scale_mm", HandheldJointScale(h).x()}};
  }
  return j;
}

}  // namespace atc::experiment::internal
