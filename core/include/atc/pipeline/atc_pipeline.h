#pragma once
/// @file
/// The Active Tool Control pipeline of Fig. 2: BC -> KC -> MC with the feedback
/// path, driven once per tick. Hardware-independent: the same pipeline drives a
/// simulated stage, the CAN stage, and replays.
///
/// Frames (see docs/frames.md): W tracker camera, K constraint (bone/block)
/// frame, D device marker (the paper's A), C joint frame of the kinematic model
/// (the stage frame; X_CD is the paper's F_CA), H home position of the burr.
///
/// Per tick, with t the loop time:
///  0. joint feedback: a motor fault, non-finite or stale joints, or drives not
///     enabled fall to the safe state;
///  1. newest poses X_WD and X_WK; stale (older than tracker_timeout_s, or
///     re-sent unchanged for frozen_pose_timeout_s), future-stamped, hidden,
///     NaN or non-rigid poses, poses of different camera frames and jumps fall
///     to the safe state;
///  2. home in K: p_KH = X_KD p_DH with X_KD = X_WK^-1 X_WD, or with the
///     latency compensation on (options.prediction, pose_predictor.h) X_KD
///     predicted to the loop time; in SM the oscillation offset is added in
///     the plane normal to the shaft;
///     in SAM the semi-automatic mode replaces the home while the hand is held
///     still (semi_automatic.h);
///  3. BC: PCM powers off while the burr at home touches a constraint (target =
///     home, no deflection); EM/SM/SAM run the position controller;
///  4. target into C, IK and the reachability margin; unreachable -> safe state;
///  5. speed law on the margin; 6. motors: Write(q, rpm); 7. Read feedback,
///     FK, following error over the limit -> safe state.
/// Safe state = spindle off, joints held at the last setpoint. Every cause is
/// counted and its first occurrence logged with its time. Causes of the
/// interaction (tracking, reach, penetration) clear by themselves: once gone
/// for recover_hold_s the BC is re-seeded with the measured burr position and
/// power returns. Faults (motor fault, STO, joint feedback, drives disabled,
/// deadline miss) latch: the safe state stays until an operator calls
/// AcknowledgeFaults(), which resets the drives' faults; power returns only
/// after that and recover_hold_s without a cause (IEC 60204-1: no automatic
/// restart after a fault or a stop).
///
/// Tick() is noexcept and allocation-free.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>

#include <Eigen/Core>

#include "atc/control/modes.h"
#include "atc/control/position_controller.h"
#include "atc/control/speed_law.h"
#include "atc/geometry/collision_world.h"
#include "atc/geometry/rigid_transform.h"
#include "atc/kinematics/kinematic_model.h"
#include "atc/pipeline/hardware.h"
#include "atc/pipeline/pose_predictor.h"
#include "atc/pipeline/semi_automatic.h"
#include "atc/pipeline/telemetry.h"

namespace atc::pipeline {

/// Why the pipeline is in the safe state (power off, hold position).
enum class SafeCause : std::uint8_t {
  kNone = 0,
  kNotStarted = 1,      ///< Before the first complete tick.
  kStaleTracker = 2,    ///< A pose older than tracker_timeout_s (or never seen).
  kInvalidPose = 3,     ///< Hidden marker, NaN or non-rigid pose.
  kUnreachable = 4,     ///< The target is outside what the joints can reach.
  kFollowingError = 5,  ///< Measured burr too far from the command.
  kMotorFault = 6,      ///< The motor bus reported a fault or an error status.
  kPenetrating = 7,     ///< The burr (or the starting home) penetrates a constraint.
  kDeadlineMiss = 8,    ///< Too many consecutive missed deadlines (see LoopRunner).
  kJointFeedback = 9,   ///< Joint feedback non-finite, missing or stale.
  kDriveDisabled = 10,  ///< A drive is not in Operation Enabled.
};
inline constexpr int kNumSafeCauses = 11;
const char* ToString(SafeCause cause);
/// True for the causes that latch until AcknowledgeFaults().
bool IsLatching(SafeCause cause);

/// Options of AtcPipeline (mm, s).
struct PipelineOptions {
  control::Mode mode{control::Mode::kEm};
  double tracker_timeout_s{0.1};  ///< Poses older than this are stale.
  double rigid_tolerance{1e-3};   ///< |R^T R - I| allowed in a tracked pose.
  double following_error_limit_mm{3.0};
  double recover_hold_s{0.05};  ///< Cause must be gone this long before power returns.
  /// Joint feedback whose stamp is older than this (or never came) is stale.
  double joint_feedback_timeout_s{0.02};
  /// After AcknowledgeFaults() the drives have this long to report Operation
  /// Enabled before "drive disabled" latches again.
  double enable_timeout_s{0.5};
  /// Pose or joint stamps later than the loop time by more than this are
  /// refused (a clock error, not a measurement).
  double future_stamp_tolerance_s{1e-3};
  /// Device and bone poses whose stamps differ by more than this come from
  /// different camera frames and are not combined.
  double max_pose_skew_s{5e-3};
  /// A pose re-sent bit-identical for this long counts as stale (a tracker
  /// repeating its last frame; real measurements always carry noise).
  /// 0 disables the check (noise-free simulated cameras repeat poses exactly).
  double frozen_pose_timeout_s{0.0};
  /// A body moving more than this between two consecutive frames is refused
  /// for that frame (marker swap, reflection); 0 disables.
  double max_pose_jump_mm{0.0};
  /// Same for the rotation between consecutive frames (rad); 0 disables.
  double max_pose_jump_rad{0.0};
  /// PCM's power switch with its hysteresis band (control/modes.h): off when
  /// the burr at home comes within `contact_tolerance_mm` of a constraint,
  /// on again only beyond `contact_tolerance_mm + release_band_mm`.
  control::PcmPowerOptions pcm{};
  control::SpeedLawOptions speed{};
  control::SmoothingOscillatorOptions smoothing{};
  /// The controller's options, with the burr radius (controller.radius_mm):
  /// the pipeline reads it from there.
  control::PositionControllerOptions controller{};
  /// Latency compensation: X_KD predicted to the loop time (off by default).
  PosePredictorOptions prediction{};
  /// The semi-automatic mode's plan volume and path (semi_automatic.h);
  /// required (a region) for mode SAM, unused otherwise.
  SemiAutomaticOptions sam{};
  /// @throws atc::Error naming the field.
  void Validate() const;
};

/// Calibration the pipeline needs (from the calibration provider).
struct PipelineCalibration {
  geometry::RigidTransform X_CD{};  ///< Device marker -> joint frame (F_CA).
  Eigen::Vector3d p_DH_D{
      Eigen::Vector3d::Zero()};  ///< Home position H in the marker frame D (the paper's r_A).
};

/// Counters of safe-state causes.
struct SafeStats {
  std::array<std::uint64_t, kNumSafeCauses> count{};  ///< Entries into each cause.
  std::array<double, kNumSafeCauses> first_time_s{};  ///< Loop time of the first entry.
  std::array<double, kNumSafeCauses> last_time_s{};
  /// Every MotorFault bit that latched the motor-fault cause during the run.
  std::uint32_t motor_faults{kFaultNone};
  /// The motor bus's reason (MotorBus::fault_reason()) of the first motor
  /// fault that gave one; "" when none did.
  const char* first_fault_reason{""};
};

/// Outcome of a tick.
struct TickResult {
  SafeCause safe_cause{SafeCause::kNotStarted};
  bool powered{false};
  bool awaiting_acknowledge{false};  ///< A fault latched: power needs AcknowledgeFaults().
  /// MotorFault bits of the motor fault that latched, gathered until the
  /// acknowledge (kFaultNone for the other latching causes, or a Read/Write
  /// error without bits). MotorFaultNames() turns them into words.
  std::uint32_t latched_faults{kFaultNone};
  /// The motor bus's reason for that fault (MotorBus::fault_reason(), a
  /// static string), "" when it gave none; cleared by the acknowledge.
  const char* fault_reason{""};
  double spindle_rpm{0.0};
  SamState sam_state{SamState::kInactive};  ///< What SAM is doing (kInactive outside SAM).
  TelemetryRecord record{};
};

/// The pipeline. Not thread-safe: one loop thread calls Tick().
class AtcPipeline {
 public:
  /// All references must outlive the pipeline.
  /// @throws atc::Error when options are invalid.
  AtcPipeline(const geometry::CollisionWorld* world, const kinematics::KinematicModel* model,
              MotorBus* motors, TrackerSource* tracker, const PipelineCalibration& calibration,
              const PipelineOptions& options);

  /// One cycle at loop time t_s. noexcept, allocation-free.
  const TickResult& Tick(double t_s) noexcept;

  /// Tells the pipeline that the loop missed a deadline policy limit (from
  /// the loop thread).
  void EnterSafeState(SafeCause cause, double t_s) noexcept;

  /// The operator's acknowledge of a latched fault. Thread-safe (e.g. from a
  /// terminal reader); the next Tick() resets the drives' faults
  /// (MotorBus::ResetFaults) and clears the latch. A fault that is still
  /// present latches again. The only path to power after a fault.
  void AcknowledgeFaults() noexcept { ack_requested_.store(true, std::memory_order_release); }
  /// Acknowledges taken by Tick() so far.
  std::uint64_t acknowledges() const { return acknowledges_; }

  /// Streams every tick into `writer` (optional; nullptr to stop).
  void set_telemetry(TelemetryWriter* writer) { telemetry_ = writer; }
  /// Switches mode (takes effect at the next tick). SAM needs the region of
  /// options.sam: without one the mode is left unchanged and false returned.
  bool set_mode(control::Mode mode) noexcept;

  const SafeStats& safe_stats() const { return safe_stats_; }
  const TickResult& last() const { return result_; }
  const PipelineOptions& options() const { return options_; }
  const control::PositionController& controller() const { return controller_; }
  /// The latency compensation's predictor (idle unless options.prediction.enabled).
  const PosePredictor& predictor() const { return predictor_; }
  /// The semi-automatic mode, or nullptr without a region in options.sam.
  const SemiAutomaticMode* semi_automatic() const { return sam_.get(); }

 private:
  void Latch(SafeCause cause, double t_s) noexcept;
  /// Records what the motor bus reports for a motor fault (bits and reason)
  /// in the tick's result and the run's stats.
  void NoteMotorFault() noexcept;
  SafeCause CheckJoints(double t_s, HwStatus read_status) noexcept;
  SafeCause CheckPoses(double t_s, const TrackedPose& device, const TrackedPose& bone) noexcept;

  /// What the previous frames of a body were, for the frozen and jump checks.
  struct PoseHistory {
    bool have{false};
    double stamp_s{0.0};
    geometry::RigidTransform X_WM{};
    double changed_at_s{0.0};  ///< Loop time the pose last changed.
  };
  SafeCause CheckHistory(double t_s, const TrackedPose& pose, PoseHistory* history) noexcept;

  /// What one tick has found so far, passed between its steps.
  struct TickState {
    SafeCause detected{SafeCause::kNone};  ///< The first cause found this tick.
    bool was_safe{false};                  ///< In the safe state when the tick began.
    bool joints_finite{false};
    Eigen::Vector3d p_C_meas{Eigen::Vector3d::Zero()};  ///< FK of the measured joints.
    Eigen::Vector3d q_cmd{Eigen::Vector3d::Zero()};
    double rpm{0.0};
    bool pcm_touching{false};
    void Detect(SafeCause c) noexcept {
      if (detected == SafeCause::kNone) detected = c;
    }
  };
  // The steps of Tick(), in order (see the file comment).
  void TakeAcknowledge(double t_s) noexcept;
  void ReadJointFeedback(double t_s, TickState* s) noexcept;
  bool ReadPoses(double t_s, TickState* s, TrackedPose* device, TrackedPose* bone) noexcept;
  void Control(double t_s, const TrackedPose& device, const TrackedPose& bone,
               TickState* s) noexcept;
  Eigen::Vector3d BehaviourTarget(const Eigen::Vector3d& p_KH, const Eigen::Vector3d& p_K_meas,
                                  TickState* s) noexcept;
  void UpdateSafeState(SafeCause detected, double t_s) noexcept;
  void CommandMotors(double t_s, TickState* s) noexcept;

  const geometry::CollisionWorld* world_;
  const kinematics::KinematicModel* model_;
  MotorBus* motors_;
  TrackerSource* tracker_;
  PipelineCalibration calibration_;
  PipelineOptions options_;
  control::PositionController controller_;
  control::SpeedLaw speed_;
  control::SmoothingOscillator oscillator_;
  control::PcmPowerGate pcm_gate_;
  PosePredictor predictor_;
  std::unique_ptr<SemiAutomaticMode> sam_;
  TelemetryWriter* telemetry_{nullptr};

  TickResult result_{};
  SafeStats safe_stats_{};
  SafeCause cause_{SafeCause::kNotStarted};
  double clear_since_s_{-1.0};
  bool latched_{false};
  double ack_at_s_{-1e300};
  std::atomic<bool> ack_requested_{false};
  std::uint64_t acknowledges_{0};
  std::array<PoseHistory, 2> pose_history_{};  ///< Device, bone.
  double sm_start_s_{-1.0};
  bool need_reseed_{true};
  Eigen::Vector3d q_hold_{Eigen::Vector3d::Zero()};
  bool have_hold_{false};
  JointState joints_{};
};

}  // namespace atc::pipeline
