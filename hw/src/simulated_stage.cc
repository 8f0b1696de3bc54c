#include "atc/hw/simulated_stage.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "atc/common/error.h"

namespace atc::hw {

using pipeline::HwStatus;
using pipeline::JointState;

void SimulatedStageOptions::Validate() const {
  dynamics.Validate();
  for (int i = 0; i < 3; ++i) {
    ATC_THROW_UNLESS(joint_min_mm[i] < joint_max_mm[i],
                     "SimulatedStageOptions.joint_min_mm["
                         << i << "] = " << joint_min_mm[i]
                         << " must be below joint_max_mm = " << joint_max_mm[i]);
    ATC_THROW_UNLESS(std::isfinite(initial_position_mm[i]),
                     "SimulatedStageOptions.initial_position_mm[" << i << "] is not finite");
  }
  ATC_THROW_UNLESS(max_speed_mm_per_s > 0.0 && max_speed_mm_per_s <= kStageMaxSpeedMmPerS,
                   "SimulatedStageOptions.max_speed_mm_per_s = "
                       << max_speed_mm_per_s << ": must be in (0, " << kStageMaxSpeedMmPerS << "]");
  ATC_THROW_UNLESS(spindle_mismatch_timeout_s > 0.0 && spindle_mismatch_timeout_s <= 1.0,
                   "SimulatedStageOptions.spindle_mismatch_timeout_s = "
                       << spindle_mismatch_timeout_s << ": must be in (0, 1] s");
  ATC_THROW_UNLESS(
      cycle_period_s > 0.0 && cycle_period_s <= 0.1,
      "SimulatedStageOptions.cycle_period_s = " << cycle_period_s << ": must be in (0, 0.1] s");
}

SimulatedStage::SimulatedStage(const SimulatedStageOptions& options) : options_(options) {
  options_.Validate();
  for (int i = 0; i < 3; ++i) {
    motors_[static_cast<std::size_t>(i)] =
        MotorDynamics(options_.dynamics, options_.initial_position_mm[i]);
  }
  commanded_mm_ = options_.initial_position_mm;
}

std::string SimulatedStage::Describe() const {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "simulated stage (3 axes, %.3f ms cycle, %.1f mm/s)",
                1e3 * options_.cycle_period_s, options_.max_speed_mm_per_s);
  return buf;
}

void SimulatedStage::Configure() { configured_ = true; }

void SimulatedStage::Activate() {
  ATC_THROW_UNLESS(configured_, "SimulatedStage::Activate: call Configure() first");
  ATC_THROW_UNLESS(!persistent_, "SimulatedStage::Activate: an injected fault persists (faults 0x"
                                     << std::hex << faults_ << ")");
  faults_ = pipeline::kFaultNone;
  for (int i = 0; i < 3; ++i) commanded_mm_[i] = motors_[static_cast<std::size_t>(i)].position();
  active_ = true;
}

void SimulatedStage::Deactivate() noexcept {
  active_ = false;
  spindle_rpm_ = 0.0;
}

void SimulatedStage::Advance(double t_s) noexcept {
  if (!have_time_) {
    have_time_ = true;
    t_s_ = t_s;
    return;
  }
  double dt = t_s - t_s_;
  if (!(dt > 0.0)) return;
  // A long pause (debugger, first call after a while) is not simulated in full.
  dt = std::min(dt, 1.0);
  t_s_ = t_s;
  const bool powered = active_ && faults_ == pipeline::kFaultNone;
  while (dt > 0.0) {
    const double h = std::min(dt, options_.cycle_period_s);
    for (int i = 0; i < 3; ++i) {
      MotorDynamics& m = motors_[static_cast<std::size_t>(i)];
      if (powered) {
        m.Step(commanded_mm_[i], h);
      } else {
        m.Brake(h);
      }
    }
    dt -= h;
  }
}

void SimulatedStage::CheckSpindle() noexcept {
  if (!spindle_stuck_) spindle_actual_ = spindle_on();
  if (spindle_actual_ == spindle_on()) {
    mismatch_since_s_ = -1.0;
    return;
  }
  if (mismatch_since_s_ < 0.0) mismatch_since_s_ = t_s_;
  if (t_s_ - mismatch_since_s_ > options_.spindle_mismatch_timeout_s) {
    InjectFault(pipeline::kFaultSpindle);
  }
}

HwStatus SimulatedStage::Read(double t_s, JointState* state) noexcept {
  Advance(t_s);
  CheckSpindle();
  for (int i = 0; i < 3; ++i) {
    state->position[i] = motors_[static_cast<std::size_t>(i)].position();
    state->velocity[i] = motors_[static_cast<std::size_t>(i)].velocity();
  }
  state->stamp_s = t_s_;
  state->faults = faults_;
  state->enabled = active_ && faults_ == pipeline::kFaultNone;
  state->spindle_on = spindle_actual_;  // The read-back, not the command.
  if (!configured_ || faults_ != pipeline::kFaultNone) return HwStatus::kError;
  const bool fresh = t_s_ != last_read_t_s_;
  last_read_t_s_ = t_s_;
  return fresh ? HwStatus::kOk : HwStatus::kNoData;
}

HwStatus SimulatedStage::Write(double t_s, const Eigen::Vector3d& joint_setpoint,
                               double spindle_rpm) noexcept {
  (void)t_s;
  spindle_commanded_ = spindle_rpm > 0.0;
  if (!configured_ || !active_ || faults_ != pipeline::kFaultNone) {
    spindle_rpm_ = 0.0;
    for (int i = 0; i < 3; ++i) commanded_mm_[i] = motors_[static_cast<std::size_t>(i)].position();
    return HwStatus::kError;
  }
  const double max_step = options_.max_speed_mm_per_s * options_.cycle_period_s;
  bool plausible = std::isfinite(spindle_rpm);
  for (int i = 0; i < 3; ++i) {
    const double v = joint_setpoint[i];
    if (!std::isfinite(v)) {
      plausible = false;
      continue;
    }
    const double goal = std::clamp(v, options_.joint_min_mm[i], options_.joint_max_mm[i]);
    plausible = plausible && goal == v;
    commanded_mm_[i] = ClipStep(commanded_mm_[i], goal, max_step);
  }
  if (!plausible) {
    spindle_rpm_ = 0.0;
    return HwStatus::kError;
  }
  spindle_rpm_ = std::max(0.0, spindle_rpm);
  return HwStatus::kOk;
}

bool SimulatedStage::ResetFaults() noexcept {
  if (persistent_) return false;
  if (faults_ != pipeline::kFaultNone) {
    faults_ = pipeline::kFaultNone;
    for (int i = 0; i < 3; ++i) commanded_mm_[i] = motors_[static_cast<std::size_t>(i)].position();
  }
  return true;
}

void SimulatedStage::InjectFault(std::uint32_t faults, bool persistent) noexcept {
  faults_ |= faults;
  persistent_ = persistent_ || persistent;
  spindle_rpm_ = 0.0;
}

}  // namespace atc::hw
