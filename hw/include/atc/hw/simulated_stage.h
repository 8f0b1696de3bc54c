#pragma once
/// @file
/// An in-process stage without CAN: the default MotorBus backend of `atc`
/// runs and tests. Three axes with the same motor model as the simulated
/// drive (MotorDynamics in millimetres), the same setpoint rules as
/// TechnosoftStage (first setpoint = actual position, per-cycle step clip,
/// joint limits with the spindle forced off outside them) and fault injection.
///
/// Time: the dynamics advance with the t_s passed to Read (fixed sub-steps of
/// cycle_period_s), so runs are deterministic and independent of wall time.

#include <array>
#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "atc/hw/axis_units.h"
#include "atc/hw/motor_dynamics.h"
#include "atc/pipeline/hardware.h"

namespace atc::hw {

/// Options of SimulatedStage.
struct SimulatedStageOptions {
  MotorDynamicsParams dynamics{0.002, kStageMaxSpeedMmPerS, 2.0e4};  ///< mm, mm/s, mm/s^2.
  Eigen::Vector3d initial_position_mm{Eigen::Vector3d::Zero()};
  Eigen::Vector3d joint_min_mm{-12.5, -12.5, -12.5};
  Eigen::Vector3d joint_max_mm{12.5, 12.5, 12.5};
  double max_speed_mm_per_s{kStageMaxSpeedMmPerS};  ///< Setpoint step limit per cycle.
  double cycle_period_s{0.001};                     ///< Setpoint cycle and integration step.
  /// The modelled read-back of the spindle enable: differing from the output
  /// for longer than this latches kFaultSpindle (as TechnosoftStage).
  double spindle_mismatch_timeout_s{0.05};
  /// @throws atc::Error naming the field, value and rule.
  void Validate() const;
};

/// The simulated stage.
class SimulatedStage final : public pipeline::MotorBus {
 public:
  /// @throws atc::Error when the options are invalid.
  explicit SimulatedStage(const SimulatedStageOptions& options = {});

  std::string Describe() const override;
  void Configure() override;
  /// @throws atc::Error before Configure() or while a persistent fault is injected.
  void Activate() override;
  void Deactivate() noexcept override;
  pipeline::HwStatus Read(double t_s, pipeline::JointState* state) noexcept override;
  pipeline::HwStatus Write(double t_s, const Eigen::Vector3d& joint_setpoint,
                           double spindle_rpm) noexcept override;
  bool ResetFaults() noexcept override;

  // --- fault injection (same thread as the loop) ---
  /// Latches `faults` (MotorFault bits): the axes brake to standstill and are
  /// disabled, the spindle goes off. A persistent fault survives ResetFaults()
  /// until ClearFaultCondition().
  void InjectFault(std::uint32_t faults, bool persistent = false) noexcept;
  void ClearFaultCondition() noexcept { persistent_ = false; }
  /// Stuck spindle enable (a welded relay): the actual state keeps its level
  /// whatever the output does; false repairs it.
  void StickSpindleOutput(bool stuck) noexcept { spindle_stuck_ = stuck; }

  double spindle_rpm() const noexcept { return spindle_rpm_; }
  /// What the last Write asked for (rpm > 0), accepted or not.
  bool spindle_commanded() const noexcept { return spindle_commanded_; }
  /// The modelled enable output: on only while commanded, accepted, active and
  /// fault-free; a fault or Deactivate() drops it at once.
  bool spindle_on() const noexcept {
    return spindle_rpm_ > 0.0 && active_ && faults_ == pipeline::kFaultNone;
  }
  /// The actual state as read back at the last Read (JointState::spindle_on):
  /// the output, unless it is stuck.
  bool spindle_actual() const noexcept { return spindle_actual_; }
  Eigen::Vector3d commanded_mm() const noexcept { return commanded_mm_; }
  bool active() const noexcept { return active_; }

 private:
  void Advance(double t_s) noexcept;
  /// Samples the actual spindle state and latches kFaultSpindle on a mismatch
  /// older than spindle_mismatch_timeout_s.
  void CheckSpindle() noexcept;

  SimulatedStageOptions options_;
  std::array<MotorDynamics, 3> motors_;
  Eigen::Vector3d commanded_mm_{Eigen::Vector3d::Zero()};
  double spindle_rpm_{0.0};
  bool spindle_commanded_{false};
  bool spindle_stuck_{false};
  bool spindle_actual_{false};
  double mismatch_since_s_{-1.0};
  std::uint32_t faults_{pipeline::kFaultNone};
  bool persistent_{false};
  bool configured_{false};
  bool active_{false};
  bool have_time_{false};
  double t_s_{0.0};
  double last_read_t_s_{-1.0};
};

}  // namespace atc::hw
