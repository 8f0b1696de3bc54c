#pragma once
/// @file
/// Homing of the stage by `atc run`, before the pipeline's first setpoint
/// (paper Sec. 2.7, step 1). The calibration (X_CD, p_DH_D) was measured in the
/// joint coordinates of a homed stage, so a run uses it only on a stage whose
/// negative limit switches are found where the calibration's
/// `homing_offsets_mm` records them:
///
///   1. calibration::HomeAxes seeks each axis's negative switch and backs off;
///   2. the switch positions found must agree with `homing_offsets_mm` within
///      kHomingToleranceMm, otherwise the drives are disabled and the run is
///      refused (the joint coordinates are not those of the calibration);
///   3. the axes move back to the home joints at the homing speed.
///
/// A run on the real stage without a calibration is refused (no homing
/// record). The simulated stage is homed the same way: MakeSimulatedStage
/// gives it negative limit switches at kSimLimitSwitchMm beyond the software
/// cube, and the procedure runs on a simulated clock (the stage's dynamics
/// advance with the time passed to Read), so it takes no wall time.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "atc/calibration/calibration_file.h"
#include "atc/calibration/homing.h"
#include "atc/pipeline/hardware.h"

namespace atc::app {

/// Largest accepted difference between a switch position found and the
/// homing record, mm. Limit switches repeat within ~0.05 mm and HomeAxes
/// finds them within one step (speed x period = 5 um); a larger difference
/// means other joint coordinates (stage config offsets, a moved switch).
inline constexpr double kHomingToleranceMm = 0.5;
/// Joint position of the simulated stage's negative limit switches, mm
/// (1.5 mm outside the 25 mm software cube around joint zero).
inline constexpr double kSimLimitSwitchMm = -14.0;

/// A motor fault the simulated stage raises once (`atc run --sim-fault`):
/// what the operator sees when a fault latches, without a drive to break.
struct SimulatedFault {
  std::uint32_t faults{pipeline::kFaultNone};  ///< MotorFault bits; kFaultNone: no fault.
  double at_s{0.0};                            ///< Loop time (pipeline::MonotonicSeconds()).
};
/// The reason the simulated stage gives for a SimulatedFault (MotorBus::fault_reason()).
inline constexpr const char* kSimulatedFaultReason = "injected by --sim-fault";

/// The simulated stage of `atc run`: an hw::SimulatedStage with joint range
/// [-16, 16] mm (rails longer than the software cube) starting at
/// `start_mm`, with negative limit switches at kSimLimitSwitchMm that raise
/// kFaultLimitSwitch when an axis reaches them moving down, and `fault`
/// raised (not persistent: the acknowledge resets it) at the first Read at or
/// after its time.
std::unique_ptr<pipeline::MotorBus> MakeSimulatedStage(const Eigen::Vector3d& start_mm,
                                                       const SimulatedFault& fault = {});

/// Where the homing record comes from.
struct HomingRecord {
  std::optional<calibration::CalibrationData> calibration{};
  std::string source{};  ///< Calibration file path (for messages).
};

/// Refuses, before any hardware is opened, a real stage without a homing
/// record. @throws atc::Error saying so.
void CheckHomingRecord(bool simulated, const HomingRecord& record);

/// Homes the activated `bus` and brings it back to `home_joints_mm` (steps
/// 1-3 of the file comment). `simulated` selects the simulated clock.
/// `period_s` is the run's control period: every homing command is one
/// Write/Read, i.e. one SYNC of the CAN stage, so homing keeps the SYNC period
/// the drives interpolate over (0x60C2) and the bus-load budget assumes.
/// Prints one line on stderr with the offsets found.
/// @throws atc::Error naming the calibration file, the axis, the offset found
///         and the recorded one; or when a real stage has no calibration; or
///         any error of HomeAxes. The bus is deactivated before each throw.
calibration::HomingResult HomeBeforeRun(pipeline::MotorBus& bus, bool simulated,
                                        const HomingRecord& record,
                                        const Eigen::Vector3d& home_joints_mm, double period_s);

}  // namespace atc::app
