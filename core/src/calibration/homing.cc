#include "atc/calibration/homing.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <string>
#include <thread>
#include <utility>

#include "atc/common/error.h"

namespace atc::calibration {
namespace {

using pipeline::HwStatus;
using pipeline::JointState;

constexpr char kAxisName[3] = {'x', 'y', 'z'};

// Runs the cyclic command/feedback exchange of the procedure; every failure
// deactivates the bus before throwing.
class Homing {
 public:
  Homing(pipeline::MotorBus& bus, HomingClock& clock, const HomingOptions& options)
      : bus_(bus), clock_(clock), options_(options) {}

  HomingResult Run() {
    HomingResult result;
    const double t0 = clock_.Now();
    t_ = t0;
    ReadFeedback("before homing");
    if (!state_.enabled) Fail("the drives are not enabled (activate the bus first)");
    // Every command from here on holds the axes where they are, except the one
    // being homed.
    setpoint_ = state_.position;
    if (state_.faults != pipeline::kFaultNone) {
      if (!bus_.ResetFaults()) {
        Fail("faults present before homing (" + pipeline::MotorFaultNames(state_.faults) +
             ") could not be reset; move the axes off their limit switches");
      }
      Cycle("after the initial fault reset");
      if (state_.faults != pipeline::kFaultNone) {
        Fail("faults present before homing (" + pipeline::MotorFaultNames(state_.faults) +
             ") persist after a reset; move the axes off their limit switches");
      }
    }
    for (int axis : options_.axis_order) {
      result.offsets_mm[axis] = HomeAxis(axis);
    }
    result.final_position_mm = state_.position;
    result.duration_s = clock_.Now() - t0;
    return result;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) {
    bus_.Deactivate();
    throw Error("homing: " + what);
  }
  [[noreturn]] void FailAxis(int axis, const std::string& what) {
    Fail(std::string("axis ") + kAxisName[axis] + ": " + what);
  }

  // Reads until feedback arrives (at most max_missed_reads cycles apart).
  void ReadFeedback(const std::string& context) {
    for (int missed = 0;; ++missed) {
      const HwStatus status = bus_.Read(t_, &state_);
      if (status == HwStatus::kOk) return;
      // The stages report a latched fault as kError with the state filled in
      // (its fault bits say which): that is feedback, judged by the caller.
      if (status == HwStatus::kError && state_.faults != pipeline::kFaultNone) return;
      if (status == HwStatus::kError) Fail("bus read error " + context);
      if (missed >= options_.max_missed_reads) {
        Fail("no joint feedback for " + std::to_string(missed + 1) + " cycles " + context);
      }
      t_ += options_.period_s;
      clock_.SleepUntil(t_);
    }
  }

  // One period: command the current setpoint, wait, read feedback.
  void Cycle(const std::string& context) {
    t_ += options_.period_s;
    // kNoData: accepted while a drive is still re-enabling after a reset.
    if (bus_.Write(t_, setpoint_, 0.0) == HwStatus::kError) Fail("bus write error " + context);
    clock_.SleepUntil(t_);
    ReadFeedback(context);
  }

  void CheckFollowing(int axis) {
    const double error = std::abs(setpoint_[axis] - state_.position[axis]);
    if (error > options_.max_following_error_mm) {
      std::ostringstream os;
      os << "does not follow the homing command (following error " << error
         << " mm > max_following_error_mm = " << options_.max_following_error_mm << ")";
      FailAxis(axis, os.str());
    }
  }

  double HomeAxis(int axis) {
    const double step = options_.speed_mm_per_s * options_.period_s;
    const double start = setpoint_[axis];
    // 1. Towards the negative end until the limit switch reports.
    while (true) {
      setpoint_[axis] -= step;
      if (start - setpoint_[axis] > options_.max_travel_mm) {
        std::ostringstream os;
        os << "no limit switch within max_travel_mm = " << options_.max_travel_mm << " mm";
        FailAxis(axis, os.str());
      }
      Cycle("while seeking the limit switch");
      const std::uint32_t other =
          state_.faults & ~static_cast<std::uint32_t>(pipeline::kFaultLimitSwitch);
      if (other != 0)
        FailAxis(axis, "fault while seeking the limit switch: " + pipeline::MotorFaultNames(other));
      if ((state_.faults & pipeline::kFaultLimitSwitch) != 0) break;
      CheckFollowing(axis);
    }
    const double offset = state_.position[axis];
    // Stop pushing into the switch: hold where the axis is.
    setpoint_[axis] = offset;
    // 2. Reset the limit-switch fault.
    ResetLimitFault(axis, "at the limit switch", /*require_clear=*/false);
    // 3. Back off. The switch may stay active (and re-report) for the first
    // part of the way, so only other faults stop the procedure here.
    const double target = offset + options_.back_off_mm;
    while (setpoint_[axis] < target) {
      setpoint_[axis] = std::min(setpoint_[axis] + step, target);
      Cycle("while backing off");
      const std::uint32_t other =
          state_.faults & ~static_cast<std::uint32_t>(pipeline::kFaultLimitSwitch);
      if (other != 0)
        FailAxis(axis, "fault while backing off: " + pipeline::MotorFaultNames(other));
      CheckFollowing(axis);
    }
    if ((state_.faults & pipeline::kFaultLimitSwitch) != 0) {
      ResetLimitFault(axis, "after backing off", /*require_clear=*/true);
    }
    return offset;
  }

  void ResetLimitFault(int axis, const char* where, bool require_clear) {
    for (int attempt = 0; attempt < options_.reset_attempts; ++attempt) {
      const bool cleared = bus_.ResetFaults();
      Cycle(std::string("during the fault reset ") + where);
      const bool clear = (state_.faults & pipeline::kFaultLimitSwitch) == 0;
      if (cleared && (clear || !require_clear)) return;
    }
    std::ostringstream os;
    os << "limit-switch fault could not be reset " << where << " (" << options_.reset_attempts
       << " attempts)";
    if (require_clear) os << "; the switch is still active " << options_.back_off_mm << " mm off";
    FailAxis(axis, os.str());
  }

  pipeline::MotorBus& bus_;
  HomingClock& clock_;
  const HomingOptions& options_;
  JointState state_{};
  Eigen::Vector3d setpoint_{Eigen::Vector3d::Zero()};
  double t_{0.0};
};

}  // namespace

SteadyHomingClock::SteadyHomingClock()
    : origin_s_(std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
                    .count()) {}

double SteadyHomingClock::Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
             .count() -
         origin_s_;
}

void SteadyHomingClock::SleepUntil(double t_s) {
  const double wait = t_s - Now();
  if (wait > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(wait));
}

void HomingOptions::Validate() const {
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  ATC_THROW_UNLESS(positive(speed_mm_per_s), "HomingOptions: speed_mm_per_s = "
                                                 << speed_mm_per_s << " must be finite and > 0");
  ATC_THROW_UNLESS(positive(period_s) && period_s <= 1.0,
                   "HomingOptions: period_s = " << period_s << " must be in (0, 1]");
  ATC_THROW_UNLESS(positive(max_travel_mm),
                   "HomingOptions: max_travel_mm = " << max_travel_mm << " must be finite and > 0");
  ATC_THROW_UNLESS(std::isfinite(back_off_mm) && back_off_mm >= 0.0,
                   "HomingOptions: back_off_mm = " << back_off_mm << " must be finite and >= 0");
  ATC_THROW_UNLESS(positive(max_following_error_mm),
                   "HomingOptions: max_following_error_mm = " << max_following_error_mm
                                                              << " must be finite and > 0");
  ATC_THROW_UNLESS(max_missed_reads >= 0,
                   "HomingOptions: max_missed_reads = " << max_missed_reads << " must be >= 0");
  ATC_THROW_UNLESS(reset_attempts >= 1,
                   "HomingOptions: reset_attempts = " << reset_attempts << " must be >= 1");
  bool seen[3] = {false, false, false};
  for (int axis : axis_order) {
    ATC_THROW_UNLESS(axis >= 0 && axis <= 2 && !seen[axis],
                     "HomingOptions: axis_order = {" << axis_order[0] << ", " << axis_order[1]
                                                     << ", " << axis_order[2]
                                                     << "} must list 0, 1 and 2 once each");
    seen[axis] = true;
  }
}

HomingResult HomeAxes(pipeline::MotorBus& bus, HomingClock& clock, const HomingOptions& options) {
  options.Validate();
  return Homing(bus, clock, options).Run();
}

}  // namespace atc::calibration
