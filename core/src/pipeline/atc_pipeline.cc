#include "atc/pipeline/atc_pipeline.h"

#include <algorithm>
#include <cmath>

#include "atc/common/error.h"

#include <time.h>

namespace atc::pipeline {
namespace {

double MonotonicNow() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

void Store(const Eigen::Vector3d& v, double* out) {
  out[0] = v.x();
  out[1] = v.y();
  out[2] = v.z();
}

}  // namespace

const char* ToString(SafeCause cause) {
  switch (cause) {
    case SafeCause::kNone:
      return "none";
    case SafeCause::kNotStarted:
      return "not_started";
    case SafeCause::kStaleTracker:
      return "stale_tracker";
    case SafeCause::kInvalidPose:
      return "invalid_pose";
    case SafeCause::kUnreachable:
      return "unreachable";
    case SafeCause::kFollowingError:
      return "following_error";
    case SafeCause::kMotorFault:
      return "motor_fault";
    case SafeCause::kPenetrating:
      return "penetrating";
    case SafeCause::kDeadlineMiss:
      return "deadline_miss";
    case SafeCause::kJointFeedback:
      return "joint_feedback";
    case SafeCause::kDriveDisabled:
      return "drive_disabled";
  }
  return "unknown";
}

bool IsLatching(SafeCause cause) {
  switch (cause) {
    case SafeCause::kMotorFault:
    case SafeCause::kDeadlineMiss:
    case SafeCause::kJointFeedback:
    case SafeCause::kDriveDisabled:
      return true;
    default:
      return false;
  }
}

void PipelineOptions::Validate() const {
  ATC_THROW_UNLESS(std::isfinite(tracker_timeout_s) && tracker_timeout_s > 0,
                   "pipeline: field 'tracker_timeout_s' = " << tracker_timeout_s << " must be > 0");
  ATC_THROW_UNLESS(std::isfinite(rigid_tolerance) && rigid_tolerance > 0,
                   "pipeline: field 'rigid_tolerance' = " << rigid_tolerance << " must be > 0");
  ATC_THROW_UNLESS(std::isfinite(following_error_limit_mm) && following_error_limit_mm > 0,
                   "pipeline: field 'following_error_limit_mm' = " << following_error_limit_mm
                                                                   << " must be > 0");
  ATC_THROW_UNLESS(std::isfinite(recover_hold_s) && recover_hold_s >= 0,
                   "pipeline: field 'recover_hold_s' = " << recover_hold_s << " must be >= 0");
  auto positive = [](const char* name, double v) {
    ATC_THROW_UNLESS(std::isfinite(v) && v > 0,
                     "pipeline: field '" << name << "' = " << v << " must be > 0");
  };
  auto non_negative = [](const char* name, double v) {
    ATC_THROW_UNLESS(std::isfinite(v) && v >= 0,
                     "pipeline: field '" << name << "' = " << v << " must be >= 0 (0 disables)");
  };
  positive("joint_feedback_timeout_s", joint_feedback_timeout_s);
  positive("enable_timeout_s", enable_timeout_s);
  ATC_THROW_UNLESS(std::isfinite(future_stamp_tolerance_s) && future_stamp_tolerance_s >= 0,
                   "pipeline: field 'future_stamp_tolerance_s' = " << future_stamp_tolerance_s
                                                                   << " must be >= 0");
  positive("max_pose_skew_s", max_pose_skew_s);
  non_negative("frozen_pose_timeout_s", frozen_pose_timeout_s);
  non_negative("max_pose_jump_mm", max_pose_jump_mm);
  non_negative("max_pose_jump_rad", max_pose_jump_rad);
  pcm.Validate();
  speed.Validate();
  smoothing.Validate();
  prediction.Validate();
  controller.Validate();  // With the burr radius, whose home it is.
  if (mode == control::Mode::kSam || sam.enabled()) sam.Validate(controller.radius_mm);
}

AtcPipeline::AtcPipeline(const geometry::CollisionWorld* world,
                         const kinematics::KinematicModel* model, MotorBus* motors,
                         TrackerSource* tracker, const PipelineCalibration& calibration,
                         const PipelineOptions& options)
    : world_(world),
      model_(model),
      motors_(motors),
      tracker_(tracker),
      calibration_(calibration),
      options_((options.Validate(), options)),
      controller_(world, options.controller),
      speed_(options.speed),
      oscillator_(options.smoothing),
      pcm_gate_(options.pcm),
      predictor_(options.prediction) {
  ATC_THROW_UNLESS(model_ != nullptr && motors_ != nullptr && tracker_ != nullptr,
                   "pipeline: model, motors and tracker are required");
  ATC_THROW_UNLESS(calibration_.X_CD.IsRigid(1e-6), "pipeline: calibration X_CD is not rigid");
  ATC_THROW_UNLESS(calibration_.p_DH_D.allFinite(), "pipeline: calibration p_DH_D is not finite");
  if (options_.sam.enabled()) {
    sam_ = std::make_unique<SemiAutomaticMode>(world_, model_, options_.controller.radius_mm,
                                               options_.sam);
  }
}

bool AtcPipeline::set_mode(control::Mode mode) noexcept {
  if (mode == control::Mode::kSam && sam_ == nullptr) return false;
  options_.mode = mode;
  return true;
}

void AtcPipeline::Latch(SafeCause cause, double t_s) noexcept {
  const int i = static_cast<int>(cause);
  if (cause_ != cause) {
    if (safe_stats_.count[i] == 0) safe_stats_.first_time_s[i] = t_s;
    ++safe_stats_.count[i];
    safe_stats_.last_time_s[i] = t_s;
  }
  cause_ = cause;
  clear_since_s_ = -1.0;
  if (IsLatching(cause)) latched_ = true;
}

void AtcPipeline::NoteMotorFault() noexcept {
  result_.latched_faults |= joints_.faults;
  safe_stats_.motor_faults |= joints_.faults;
  const char* reason = motors_->fault_reason();
  if (reason == nullptr || *reason == '\0') return;
  result_.fault_reason = reason;
  if (*safe_stats_.first_fault_reason == '\0') safe_stats_.first_fault_reason = reason;
}

// Joint feedback: faults first, then values and age, then the drives' state.
// A NaN position fails every comparison, so each test is written to fail
// towards the safe state.
SafeCause AtcPipeline::CheckJoints(double t_s, HwStatus read_status) noexcept {
  if (read_status == HwStatus::kError || joints_.faults != kFaultNone) {
    return SafeCause::kMotorFault;
  }
  const double age = t_s - joints_.stamp_s;
  if (!joints_.position.allFinite() || !std::isfinite(joints_.stamp_s) ||
      !(age <= options_.joint_feedback_timeout_s) || !(age >= -options_.future_stamp_tolerance_s)) {
    return SafeCause::kJointFeedback;
  }
  if (!joints_.enabled) return SafeCause::kDriveDisabled;
  return SafeCause::kNone;
}

// Frozen and jumping poses, against the previous frame of the same body.
SafeCause AtcPipeline::CheckHistory(double t_s, const TrackedPose& pose, PoseHistory* h) noexcept {
  if (!h->have) {
    *h = PoseHistory{true, pose.stamp_s, pose.X_WM, t_s};
    return SafeCause::kNone;
  }
  SafeCause c = SafeCause::kNone;
  const bool identical = pose.X_WM.rotation() == h->X_WM.rotation() &&
                         pose.X_WM.translation() == h->X_WM.translation();
  if (!identical) {
    if (pose.stamp_s != h->stamp_s) {
      const double jump_mm = (pose.X_WM.translation() - h->X_WM.translation()).norm();
      const Eigen::Matrix3d dR = h->X_WM.rotation().transpose() * pose.X_WM.rotation();
      const double jump_rad = std::acos(std::clamp(0.5 * (dR.trace() - 1.0), -1.0, 1.0));
      if ((options_.max_pose_jump_mm > 0 && !(jump_mm <= options_.max_pose_jump_mm)) ||
          (options_.max_pose_jump_rad > 0 && !(jump_rad <= options_.max_pose_jump_rad))) {
        c = SafeCause::kInvalidPose;
      }
    }
    h->changed_at_s = t_s;
  } else if (options_.frozen_pose_timeout_s > 0 &&
             t_s - h->changed_at_s > options_.frozen_pose_timeout_s) {
    c = SafeCause::kStaleTracker;
  }
  // The new frame is the reference of the next one, even after a jump: the
  // pipeline stays off for recover_hold_s and re-seeds from the burr.
  h->stamp_s = pose.stamp_s;
  h->X_WM = pose.X_WM;
  return c;
}

SafeCause AtcPipeline::CheckPoses(double t_s, const TrackedPose& device,
                                  const TrackedPose& bone) noexcept {
  if (!device.visible || !bone.visible || !device.X_WM.IsRigid(options_.rigid_tolerance) ||
      !bone.X_WM.IsRigid(options_.rigid_tolerance) || !std::isfinite(device.stamp_s) ||
      !std::isfinite(bone.stamp_s)) {
    return SafeCause::kInvalidPose;
  }
  const double newest = std::max(device.stamp_s, bone.stamp_s);
  if (!(newest <= t_s + options_.future_stamp_tolerance_s)) return SafeCause::kInvalidPose;
  // One rigid pose of the bone relative to the device needs both markers
  // from the same camera frame; otherwise the relative pose mixes two times.
  if (!(std::abs(device.stamp_s - bone.stamp_s) <= options_.max_pose_skew_s)) {
    return SafeCause::kInvalidPose;
  }
  const SafeCause hd = CheckHistory(t_s, device, &pose_history_[0]);
  const SafeCause hb = CheckHistory(t_s, bone, &pose_history_[1]);
  if (hd == SafeCause::kInvalidPose || hb == SafeCause::kInvalidPose) {
    return SafeCause::kInvalidPose;
  }
  if (hd != SafeCause::kNone || hb != SafeCause::kNone) return SafeCause::kStaleTracker;
  return SafeCause::kNone;
}

void AtcPipeline::EnterSafeState(SafeCause cause, double t_s) noexcept { Latch(cause, t_s); }

// 0. The operator's acknowledge: the only place the drives' faults are
// reset, so a fault or an STO never restarts the motors by itself.
void AtcPipeline::TakeAcknowledge(double t_s) noexcept {
  if (ack_requested_.exchange(false, std::memory_order_acq_rel)) {
    ++acknowledges_;
    motors_->ResetFaults();
    latched_ = false;
    result_.latched_faults = kFaultNone;
    result_.fault_reason = "";
    ack_at_s_ = t_s;
  }
}

// 1. Feedback first, so a fault is seen before commanding: the joints, the
// position to hold, and the following error of the last command.
void AtcPipeline::ReadJointFeedback(double t_s, TickState* s) noexcept {
  TelemetryRecord& rec = result_.record;
  const HwStatus read_status = motors_->Read(t_s, &joints_);
  rec.faults = joints_.faults;
  rec.spindle_on = joints_.spindle_on ? 1 : 0;  // The actual state, next to the command.
  Store(joints_.position, rec.q_meas);
  const SafeCause joint_cause = CheckJoints(t_s, read_status);
  if (joint_cause == SafeCause::kMotorFault) NoteMotorFault();
  if (joint_cause == SafeCause::kDriveDisabled && t_s - ack_at_s_ < options_.enable_timeout_s) {
    // The drives re-enable after the acknowledge: off, but not a new fault yet.
    s->Detect(SafeCause::kNotStarted);
  } else if (joint_cause != SafeCause::kNone) {
    s->Detect(joint_cause);
  }
  s->joints_finite = joints_.position.allFinite();
  if (!have_hold_ && s->joints_finite) {
    q_hold_ = joints_.position;
    have_hold_ = true;
  }
  // Without any finite measurement there is nothing to hold: NaN setpoints
  // make both stages keep their current command and refuse power.
  if (!have_hold_) q_hold_.setConstant(NAN);
  s->p_C_meas = model_->Forward(joints_.position);
  const Eigen::Vector3d p_C_cmd_prev = model_->Forward(q_hold_);
  rec.following_error_mm = (s->p_C_meas - p_C_cmd_prev).norm();
  // Written to fail for NaN (a NaN error is no evidence of a small one).
  if (!(rec.following_error_mm <= options_.following_error_limit_mm)) {
    s->Detect(SafeCause::kFollowingError);
  }
}

// 2. The newest poses of both markers; true when they can be used.
bool AtcPipeline::ReadPoses(double t_s, TickState* s, TrackedPose* device,
                            TrackedPose* bone) noexcept {
  TelemetryRecord& rec = result_.record;
  const HwStatus sd = tracker_->Latest(TrackedBody::kDevice, t_s, device);
  const HwStatus sb = tracker_->Latest(TrackedBody::kBone, t_s, bone);
  if (sd != HwStatus::kOk || sb != HwStatus::kOk) {
    s->Detect(SafeCause::kStaleTracker);
    rec.tracker_age_s = INFINITY;
    return false;
  }
  rec.tracker_age_s = t_s - std::min(device->stamp_s, bone->stamp_s);
  const SafeCause pose_cause = CheckPoses(t_s, *device, *bone);
  if (pose_cause != SafeCause::kNone) {
    s->Detect(pose_cause);
    return false;
  }
  if (!(rec.tracker_age_s <= options_.tracker_timeout_s)) {
    s->Detect(SafeCause::kStaleTracker);
    return false;
  }
  return true;
}

// 3. Behaviour controller: the target in K for the home p_KH.
Eigen::Vector3d AtcPipeline::BehaviourTarget(const Eigen::Vector3d& p_KH,
                                             const Eigen::Vector3d& p_K_meas,
                                             TickState* s) noexcept {
  TelemetryRecord& rec = result_.record;
  if (options_.mode == control::Mode::kPcm) {
    // No deflection: power off while the burr at home touches a constraint,
    // back on only beyond the hysteresis band (no chatter at the boundary).
    const double r = options_.controller.radius_mm;
    const double reach = options_.pcm.contact_tolerance_mm + options_.pcm.release_band_mm + 1.0;
    s->pcm_touching = pcm_gate_.Update(world_->Distance(p_KH, r + reach) - r);
    rec.bc_status = static_cast<std::uint8_t>(s->pcm_touching ? control::ControlStatus::kContact
                                                              : control::ControlStatus::kFree);
    // Switching to EM later starts from the burr (no deflection in PCM).
    controller_.Reset();
    need_reseed_ = true;
    return p_KH;
  }
  pcm_gate_.Reset();
  bool seeded = true;
  if (need_reseed_) {
    seeded = controller_.ResetAt(p_K_meas);
    need_reseed_ = false;
  }
  const control::ControlOutput& out = controller_.Step(p_KH);
  rec.bc_status = static_cast<std::uint8_t>(out.status);
  rec.phases = static_cast<std::uint8_t>(out.phases);
  rec.contacts = static_cast<std::uint8_t>(out.num_normals);
  // A burr that penetrates where it really is must not get power back.
  if (out.status == control::ControlStatus::kPenetrating || (s->was_safe && !seeded)) {
    s->Detect(SafeCause::kPenetrating);
    need_reseed_ = true;
  }
  return out.target;
}

// Home in K (with the SM offset), then steps 3 to 5: BC, KC and the speed law.
void AtcPipeline::Control(double t_s, const TrackedPose& device, const TrackedPose& bone,
                          TickState* s) noexcept {
  TelemetryRecord& rec = result_.record;
  geometry::RigidTransform X_KD = bone.X_WM.inverse() * device.X_WM;
  if (options_.prediction.enabled) {
    // The poses passed every check of ReadPoses; both come from one camera
    // frame (max_pose_skew_s), stamped at the device's acquisition.
    predictor_.Update(X_KD, device.stamp_s);
    X_KD = predictor_.Predict(t_s);
  }
  const geometry::RigidTransform X_CK = calibration_.X_CD * X_KD.inverse();
  const geometry::RigidTransform X_KC = X_CK.inverse();
  Eigen::Vector3d p_KH = X_KD * calibration_.p_DH_D;
  const Eigen::Vector3d p_K_meas = X_KC * s->p_C_meas;
  Store(p_K_meas, rec.actual_K);

  if (options_.mode == control::Mode::kSm) {
    if (sm_start_s_ < 0) sm_start_s_ = t_s;
    const Eigen::Vector3d shaft_K = X_KC.rotation() * model_->ShaftAxis(model_->home_joints());
    p_KH += oscillator_.Offset(t_s - sm_start_s_, shaft_K);
  } else {
    sm_start_s_ = -1.0;
  }
  if (options_.mode == control::Mode::kSam) {
    const Eigen::Vector3d shaft_K = X_KC.rotation() * model_->ShaftAxis(model_->home_joints());
    p_KH = sam_->Step(t_s, p_KH, X_CK, p_K_meas, shaft_K);
  }
  Store(p_KH, rec.home_K);

  const Eigen::Vector3d target_K = BehaviourTarget(p_KH, p_K_meas, s);
  Store(target_K, rec.target_K);

  // 4. Kinematic controller.
  const kinematics::IkResult ik = model_->Inverse(X_CK * target_K);
  rec.margin_mm = ik.margin_mm;
  if (!ik.ok()) {
    s->Detect(SafeCause::kUnreachable);
    need_reseed_ = true;
  } else {
    s->q_cmd = ik.q;
  }
  // 5. Speed law (Sec. 2.6).
  s->rpm = ik.ok() ? speed_.Rpm(ik.margin_mm) : 0.0;
}

// Safe-state bookkeeping: latch what this tick found, or count the time
// without a cause towards recover_hold_s.
void AtcPipeline::UpdateSafeState(SafeCause detected, double t_s) noexcept {
  if (detected != SafeCause::kNone) {
    Latch(detected, t_s);
  } else if (cause_ != SafeCause::kNone && !latched_) {
    if (clear_since_s_ < 0) clear_since_s_ = t_s;
    if (t_s - clear_since_s_ >= options_.recover_hold_s) cause_ = SafeCause::kNone;
  }
}

// 6. Motor controller: the command, or hold with the spindle off in the safe
// state; then the tick's result and telemetry.
void AtcPipeline::CommandMotors(double t_s, TickState* s) noexcept {
  TelemetryRecord& rec = result_.record;
  const bool operating = cause_ == SafeCause::kNone;
  if (!operating) {
    s->q_cmd = q_hold_;  // Hold position.
    s->rpm = 0.0;
  }
  if (s->pcm_touching) s->rpm = 0.0;
  const HwStatus write_status = motors_->Write(t_s, s->q_cmd, s->rpm);
  if (write_status == HwStatus::kError) {
    Latch(SafeCause::kMotorFault, t_s);
    NoteMotorFault();
    s->rpm = 0.0;
  } else {
    q_hold_ = s->q_cmd;
  }

  result_.safe_cause = cause_;
  result_.awaiting_acknowledge = latched_;
  result_.powered = s->rpm > 0.0;
  result_.spindle_rpm = s->rpm;
  rec.safe_cause = static_cast<std::uint8_t>(cause_);
  rec.powered = result_.powered ? 1 : 0;
  rec.spindle_rpm = s->rpm;
  Store(s->q_cmd, rec.q_cmd);
}

const TickResult& AtcPipeline::Tick(double t_s) noexcept {
  const double wall_start = MonotonicNow();
  TelemetryRecord& rec = result_.record;
  rec = TelemetryRecord{};
  rec.t_s = t_s;
  rec.mode = static_cast<std::uint8_t>(options_.mode);
  TickState s;
  s.was_safe = cause_ != SafeCause::kNone;
  // While in the safe state the joints do not follow the targets: restart the
  // BC from where the burr really is, and SAM from a hand held still again.
  if (s.was_safe) need_reseed_ = true;
  if (sam_ != nullptr && (s.was_safe || options_.mode != control::Mode::kSam)) sam_->Pause();

  TakeAcknowledge(t_s);
  ReadJointFeedback(t_s, &s);
  TrackedPose device, bone;
  const bool poses_ok = ReadPoses(t_s, &s, &device, &bone);
  // No prediction across refused, stale or missing poses: restart from the
  // next good frame.
  if (!poses_ok) predictor_.Reset();
  s.q_cmd = q_hold_;
  if (poses_ok && s.joints_finite) Control(t_s, device, bone, &s);
  UpdateSafeState(s.detected, t_s);
  CommandMotors(t_s, &s);
  result_.sam_state = options_.mode == control::Mode::kSam && sam_ != nullptr ? sam_->status().state
                                                                              : SamState::kInactive;
  rec.sam_state = static_cast<std::uint8_t>(result_.sam_state);
  rec.exec_us = 1e6 * (MonotonicNow() - wall_start);
  if (telemetry_ != nullptr) telemetry_->Push(rec);
  return result_;
}

}  // namespace atc::pipeline
