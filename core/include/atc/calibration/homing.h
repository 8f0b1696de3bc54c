#pragma once
/// @file
/// Step 1 of the calibration (Sec. 2.7): homing the translation stages. Each
/// axis in turn moves at a homing speed towards its negative end until the bus
/// reports the limit switch (kFaultLimitSwitch); the joint position there is
/// recorded as the axis offset, the fault is reset and the axis backs off.
///
/// This is a blocking, non-real-time procedure on top of the real-time
/// MotorBus calls. Time comes from an injectable HomingClock so that the
/// procedure runs deterministically against a fake bus in tests.

#include <array>

#include <Eigen/Core>

#include "atc/pipeline/hardware.h"

namespace atc::calibration {

/// Time source of the homing procedure, seconds on the loop clock.
class HomingClock {
 public:
  virtual ~HomingClock() = default;
  virtual double Now() = 0;
  /// Blocks until Now() >= t_s (returns at once if that time has passed).
  virtual void SleepUntil(double t_s) = 0;
};

/// HomingClock on std::chrono::steady_clock, starting at 0 on construction.
class SteadyHomingClock final : public HomingClock {
 public:
  SteadyHomingClock();
  double Now() override;
  void SleepUntil(double t_s) override;

 private:
  double origin_s_{0.0};
};

/// Parameters of HomeAxes.
struct HomingOptions {
  /// Speed towards the negative end and while backing off, mm/s.
  double speed_mm_per_s{5.0};
  /// Command period, s.
  double period_s{0.001};
  /// Travel towards the negative end after which homing fails (no switch), mm.
  double max_travel_mm{400.0};
  /// Distance moved back (positive) after the switch, mm.
  double back_off_mm{2.0};
  /// Commanded minus measured travel beyond which the axis counts as not
  /// following (drive disabled, blocked axis), mm.
  double max_following_error_mm{5.0};
  /// Consecutive cycles without feedback (kNoData) tolerated before failing.
  int max_missed_reads{50};
  /// Fault-reset attempts (one period apart) after the switch. A CANopen
  /// drive needs several SYNCs to come back (the fault-reset edge, then
  /// Shutdown, Switch On and Enable Operation, each confirmed by its next
  /// statusword; 5 were too few over SocketCAN in the QEMU test): 100 ms at
  /// the 1 ms period.
  int reset_attempts{100};
  /// Axes in the order they are homed (each of 0, 1, 2 exactly once).
  std::array<int, 3> axis_order{0, 1, 2};

  /// @throws atc::Error naming the field, its value and the rule it breaks.
  void Validate() const;
};

/// Result of HomeAxes.
struct HomingResult {
  /// Joint position (bus units, mm) at which each axis's negative limit switch
  /// triggered; indexed by axis, not by homing order.
  Eigen::Vector3d offsets_mm{Eigen::Vector3d::Zero()};
  /// Joint positions after backing off, mm.
  Eigen::Vector3d final_position_mm{Eigen::Vector3d::Zero()};
  /// Clock time the whole procedure took, s.
  double duration_s{0.0};
};

/// Homes the three axes. The bus must be activated (drives enabled); the
/// spindle is commanded off throughout. Axes not being homed hold their
/// position. Any fault other than the limit switch, a Write or Read error,
/// lost feedback, travel beyond max_travel_mm, or a failed fault reset stops
/// the procedure: the bus is deactivated (safe state) and atc::Error is thrown
/// naming the axis and the cause.
/// @throws atc::Error as above, or when options.Validate() fails.
HomingResult HomeAxes(pipeline::MotorBus& bus, HomingClock& clock,
                      const HomingOptions& options = {});

}  // namespace atc::calibration
