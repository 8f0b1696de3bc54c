#pragma once
/// @file
/// In-memory fakes of the hardware seams, for tests and examples (after
/// ros2_control's mock_components): a motor bus that mirrors commands into
/// feedback, and a tracker that reports scripted poses.

#include <cmath>
#include <functional>

#include "atc/pipeline/hardware.h"

namespace atc::pipeline {

/// Mirrors each setpoint into the feedback of the next Read (optionally
/// through a first-order lag). Faults can be injected.
class FakeMotorBus final : public MotorBus {
 public:
  /// @param lag_s time constant of the first-order lag (0 = exact mirror).
  /// Starts in Operation Enabled (like an activated bus), so a test or a
  /// benchmark that never calls Activate() still drives it.
  explicit FakeMotorBus(double lag_s = 0.0) : lag_s_(lag_s) { state_.enabled = true; }
  std::string Describe() const override { return "fake motor bus"; }
  void Configure() override {}
  void Activate() override { state_.enabled = true; }
  void Deactivate() noexcept override {
    state_.enabled = false;
    rpm_ = 0.0;
  }
  HwStatus Read(double t_s, JointState* state) noexcept override {
    if (lag_s_ > 0.0 && last_t_s_ >= 0.0 && t_s > last_t_s_) {
      const double a = 1.0 - std::exp(-(t_s - last_t_s_) / lag_s_);
      state_.position += a * (setpoint_ - state_.position);
    } else if (lag_s_ <= 0.0) {
      state_.position = setpoint_;
    }
    last_t_s_ = t_s;
    if (!feedback_frozen_) state_.stamp_s = t_s;
    state_.faults = injected_faults_;
    *state = state_;
    state->position += position_error_;
    state->enabled = state_.enabled && !drive_disabled_;
    // The output as the last Write left it (a stuck output stays off).
    state->spindle_on = rpm_ > 0.0 && state->enabled && !spindle_stuck_off_;
    return read_error_ ? HwStatus::kError : HwStatus::kOk;
  }
  HwStatus Write(double, const Eigen::Vector3d& q, double spindle_rpm) noexcept override {
    setpoint_ = q;
    rpm_ = spindle_rpm;
    ++writes_;
    return HwStatus::kOk;
  }
  bool ResetFaults() noexcept override {
    ++resets_;
    injected_faults_ = kFaultNone;
    fault_reason_ = "";
    return true;
  }
  const char* fault_reason() const noexcept override { return fault_reason_; }

  void InjectFaults(std::uint32_t faults) { injected_faults_ = faults; }
  /// The backend's reason for its fault (a static string), until ResetFaults.
  void set_fault_reason(const char* reason) { fault_reason_ = reason; }
  void set_read_error(bool error) { read_error_ = error; }
  /// Feedback stamps stop advancing (a drive that stops its feedback PDO).
  void set_feedback_frozen(bool frozen) { feedback_frozen_ = frozen; }
  /// Reports the drives as not in Operation Enabled (e.g. STO, disabled).
  void set_drive_disabled(bool disabled) { drive_disabled_ = disabled; }
  /// The spindle output does not switch on whatever is commanded (a drive
  /// whose output does not follow its command).
  void set_spindle_stuck_off(bool stuck) { spindle_stuck_off_ = stuck; }
  /// Sets the measured joints (initial position).
  void set_position(const Eigen::Vector3d& q) {
    state_.position = q;
    setpoint_ = q;
  }
  /// Adds an error to the reported joints until cleared (a following error).
  void InjectPositionError(const Eigen::Vector3d& dq) { position_error_ = dq; }
  const Eigen::Vector3d& setpoint() const { return setpoint_; }
  double rpm() const { return rpm_; }
  long writes() const { return writes_; }
  long resets() const { return resets_; }

 private:
  double lag_s_;
  double last_t_s_{-1.0};
  JointState state_{};
  Eigen::Vector3d setpoint_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d position_error_{Eigen::Vector3d::Zero()};
  double rpm_{0.0};
  std::uint32_t injected_faults_{kFaultNone};
  const char* fault_reason_{""};
  bool read_error_{false};
  bool feedback_frozen_{false};
  bool drive_disabled_{false};
  bool spindle_stuck_off_{false};
  long writes_{0};
  long resets_{0};
};

/// Reports poses from a script: pose(body, t) -> X_WM. The acquisition stamp
/// is t - latency_s; bodies can be hidden, frozen (stale) or corrupted.
class FakeTracker final : public TrackerSource {
 public:
  using Script = std::function<geometry::RigidTransform(TrackedBody, double t_s)>;
  explicit FakeTracker(Script script, double latency_s = 0.0)
      : script_(std::move(script)), latency_s_(latency_s) {}
  std::string Describe() const override { return "fake tracker"; }
  void Start() override {}
  void Stop() noexcept override {}
  HwStatus Latest(TrackedBody body, double t_s, TrackedPose* pose) noexcept override {
    const double stamp = (frozen_ ? frozen_at_s_ : t_s - latency_s_) + stamp_offset_s_ +
                         (body == TrackedBody::kBone ? bone_stamp_offset_s_ : 0.0);
    // A held pose is the script at the hold time, re-sent with a new stamp.
    pose->X_WM = script_(body, held_ ? held_at_s_ : stamp);
    if (body == TrackedBody::kDevice) {
      pose->X_WM = geometry::RigidTransform(pose->X_WM.rotation() * device_rotation_,
                                            pose->X_WM.translation() + device_offset_mm_);
    }
    if (corrupt_) {
      pose->X_WM = geometry::RigidTransform(2.0 * pose->X_WM.rotation(), pose->X_WM.translation());
    }
    pose->stamp_s = stamp;
    pose->visible = !hidden_;
    ++pose->sequence;
    return HwStatus::kOk;
  }
  void set_hidden(bool hidden) { hidden_ = hidden; }
  void set_corrupt(bool corrupt) { corrupt_ = corrupt; }
  /// Freezes the stamp at t (the camera stops delivering frames).
  void Freeze(double t_s) {
    frozen_ = true;
    frozen_at_s_ = t_s;
  }
  void Unfreeze() { frozen_ = false; }
  /// Re-sends the poses of time t unchanged with advancing stamps (a tracker
  /// repeating its last frame); false to release.
  void HoldPose(bool hold, double t_s = 0.0) {
    held_ = hold;
    held_at_s_ = t_s;
  }
  /// Adds `dt` to every stamp (a clock ahead of the loop's when > 0).
  void set_stamp_offset(double dt) { stamp_offset_s_ = dt; }
  /// Adds `dt` to the bone's stamps only (the poses of different frames).
  void set_bone_stamp_offset(double dt) { bone_stamp_offset_s_ = dt; }
  /// Moves the device marker by `d` in W (a jump when set suddenly).
  void set_device_offset(const Eigen::Vector3d& d) { device_offset_mm_ = d; }
  /// Turns the device marker by R about its own origin (R_DD').
  void set_device_rotation(const Eigen::Matrix3d& R) { device_rotation_ = R; }

 private:
  Script script_;
  double latency_s_;
  bool hidden_{false}, corrupt_{false}, frozen_{false}, held_{false};
  double frozen_at_s_{0.0}, held_at_s_{0.0};
  double stamp_offset_s_{0.0}, bone_stamp_offset_s_{0.0};
  Eigen::Vector3d device_offset_mm_{Eigen::Vector3d::Zero()};
  Eigen::Matrix3d device_rotation_{Eigen::Matrix3d::Identity()};
};

}  // namespace atc::pipeline
