#include "run_homing.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <utility>

#include "atc/common/error.h"
#include "atc/hw/simulated_stage.h"
#include "atc/pipeline/loop_runner.h"

namespace atc::app {
namespace {

using pipeline::HwStatus;
using pipeline::JointState;

constexpr char kAxisName[3] = {'x', 'y', 'z'};
/// Joint range of the simulated rails, mm (beyond the switches).
constexpr double kSimRailMm = 16.0;
/// The axes count as back home within this distance, mm.
constexpr double kHomeReachedMm = 0.01;
/// Cycles allowed for the axes to settle at home after the last step.
constexpr int kSettleCycles = 1000;

// The simulated stage with negative limit switches: reaching a switch while
// moving down latches kFaultLimitSwitch (edge-triggered, like a drive's
// EMCY), so the stage brakes and disables as it does for any fault. The
// simulated fault of --sim-fault is raised the same way, once.
class SimulatedStageWithSwitches final : public pipeline::MotorBus {
 public:
  SimulatedStageWithSwitches(const hw::SimulatedStageOptions& o, const SimulatedFault& fault)
      : stage_(o), fault_(fault) {
    for (int i = 0; i < 3; ++i) above_[i] = o.initial_position_mm[i] > kSimLimitSwitchMm;
  }
  std::string Describe() const override {
    char buf[48];
    std::snprintf(buf, sizeof(buf), ", limit switches at %.1f mm", kSimLimitSwitchMm);
    return stage_.Describe() + buf;
  }
  void Configure() override { stage_.Configure(); }
  void Activate() override { stage_.Activate(); }
  void Deactivate() noexcept override { stage_.Deactivate(); }
  HwStatus Read(double t_s, JointState* state) noexcept override {
    HwStatus status = stage_.Read(t_s, state);
    bool hit = false;
    for (int i = 0; i < 3; ++i) {
      const bool above = state->position[i] > kSimLimitSwitchMm;
      hit = hit || (above_[i] && !above);
      above_[i] = above;
    }
    std::uint32_t raised = hit ? pipeline::kFaultLimitSwitch : pipeline::kFaultNone;
    if (hit) reason_ = "negative limit switch reached";
    if (fault_.faults != pipeline::kFaultNone && t_s >= fault_.at_s) {
      raised |= fault_.faults;
      reason_ = kSimulatedFaultReason;
      fault_.faults = pipeline::kFaultNone;  // Once.
    }
    if (raised != pipeline::kFaultNone) {
      stage_.InjectFault(raised);
      state->faults |= raised;
      state->enabled = false;
      status = HwStatus::kError;
    }
    return status;
  }
  HwStatus Write(double t_s, const Eigen::Vector3d& q, double rpm) noexcept override {
    return stage_.Write(t_s, q, rpm);
  }
  bool ResetFaults() noexcept override {
    const bool cleared = stage_.ResetFaults();
    if (cleared) reason_ = "";
    return cleared;
  }
  const char* fault_reason() const noexcept override { return reason_; }

 private:
  hw::SimulatedStage stage_;
  SimulatedFault fault_;
  const char* reason_{""};
  bool above_[3]{true, true, true};
};

// Simulated time for the simulated stage, ending before the loop clock's
// present so that the run's first tick lies after the homing.
class SimulatedClock final : public calibration::HomingClock {
 public:
  explicit SimulatedClock(double start_s) : now_(start_s) {}
  double Now() override { return now_; }
  void SleepUntil(double t_s) override { now_ = std::max(now_, t_s); }

 private:
  double now_;
};

// The loop clock (pipeline::MonotonicSeconds), which the stages stamp with.
class LoopClock final : public calibration::HomingClock {
 public:
  double Now() override { return pipeline::MonotonicSeconds(); }
  void SleepUntil(double t_s) override { inner_.SleepUntil(inner_.Now() + (t_s - Now())); }

 private:
  calibration::SteadyHomingClock inner_;
};

[[noreturn]] void Refuse(pipeline::MotorBus& bus, const std::string& what) {
  bus.Deactivate();
  throw Error("homing: " + what);
}

// Step 3: back to the home joints at the homing speed, following checked.
void MoveHome(pipeline::MotorBus& bus, calibration::HomingClock& clock,
              const calibration::HomingOptions& o, const Eigen::Vector3d& from,
              const Eigen::Vector3d& home) {
  const double step = o.speed_mm_per_s * o.period_s;
  Eigen::Vector3d setpoint = from;
  JointState state;
  double t = clock.Now();
  int missed = 0;
  for (int settle = 0;; ++settle) {
    setpoint += (home - setpoint).cwiseMax(-step).cwiseMin(step);
    t += o.period_s;
    if (bus.Write(t, setpoint, 0.0) == HwStatus::kError) {
      Refuse(bus, "bus write error while returning to the home joints");
    }
    clock.SleepUntil(t);
    const HwStatus s = bus.Read(t, &state);
    if (s == HwStatus::kError) {
      const char* reason = bus.fault_reason();
      Refuse(bus, "fault while returning to the home joints (" +
                      pipeline::MotorFaultNames(state.faults) +
                      (*reason != '\0' ? std::string("; ") + reason : std::string()) + ")");
    }
    missed = s == HwStatus::kNoData ? missed + 1 : 0;
    if (missed > o.max_missed_reads) Refuse(bus, "no joint feedback while returning home");
    if (s != HwStatus::kOk) continue;
    const double error = (setpoint - state.position).cwiseAbs().maxCoeff();
    if (error > o.max_following_error_mm) {
      std::ostringstream os;
      os << "the axes do not follow while returning home (following error " << error << " mm)";
      Refuse(bus, os.str());
    }
    if (setpoint == home && (state.position - home).cwiseAbs().maxCoeff() <= kHomeReachedMm) return;
    if (setpoint == home && settle > kSettleCycles) {
      Refuse(bus, "the axes do not settle at the home joints");
    }
    if (setpoint != home) settle = 0;
  }
}

}  // namespace

std::unique_ptr<pipeline::MotorBus> MakeSimulatedStage(const Eigen::Vector3d& start_mm,
                                                       const SimulatedFault& fault) {
  hw::SimulatedStageOptions o;
  o.initial_position_mm = start_mm;
  o.joint_min_mm = Eigen::Vector3d::Constant(-kSimRailMm);
  o.joint_max_mm = Eigen::Vector3d::Constant(kSimRailMm);
  return std::make_unique<SimulatedStageWithSwitches>(o, fault);
}

void CheckHomingRecord(bool simulated, const HomingRecord& record) {
  ATC_THROW_UNLESS(simulated || record.calibration,
                   "homing: the stage is not enabled without a homing record: give the run "
                   "config a \"calibration\" (atc calibrate ... writes one, with "
                   "homing_offsets_mm)");
}

calibration::HomingResult HomeBeforeRun(pipeline::MotorBus& bus, bool simulated,
                                        const HomingRecord& record,
                                        const Eigen::Vector3d& home_joints_mm, double period_s) {
  if (!simulated && !record.calibration) {
    bus.Deactivate();
    CheckHomingRecord(simulated, record);
  }
  calibration::HomingOptions options;
  options.period_s = period_s;
  // Simulated: an hour before the loop clock's present (homing takes seconds).
  SimulatedClock sim_clock(pipeline::MonotonicSeconds() - 3600.0);
  LoopClock loop_clock;
  calibration::HomingClock& clock =
      simulated ? static_cast<calibration::HomingClock&>(sim_clock) : loop_clock;
  const calibration::HomingResult r = calibration::HomeAxes(bus, clock, options);
  std::fprintf(stderr, "atc run: homed, limit switches at [%.3f %.3f %.3f] mm in %.1f s%s\n",
               r.offsets_mm.x(), r.offsets_mm.y(), r.offsets_mm.z(), r.duration_s,
               simulated ? " (simulated time)" : "");
  if (record.calibration) {
    const Eigen::Vector3d& recorded = record.calibration->homing_offsets_mm;
    for (int i = 0; i < 3; ++i) {
      const double d = r.offsets_mm[i] - recorded[i];
      if (std::abs(d) > kHomingToleranceMm) {
        std::ostringstream os;
        os << "axis " << kAxisName[i] << ": limit switch found at " << r.offsets_mm[i]
           << " mm but the calibration " << record.source << " has homing_offsets_mm[" << i
           << "] = " << recorded[i] << " (tolerance " << kHomingToleranceMm
           << " mm): the joint coordinates are not those the calibration was made in; "
              "recalibrate or correct the stage config's axis offsets";
        Refuse(bus, os.str());
      }
    }
  }
  MoveHome(bus, clock, options, r.final_position_mm, home_joints_mm);
  return r;
}

}  // namespace atc::app
