#pragma once
/// @file
/// First-order position dynamics with velocity and acceleration limits: the
/// motor model shared by the simulated DS402 drive and SimulatedStage.
/// Unit-agnostic (millimetres or counts, per second).

namespace atc::hw {

/// Parameters of MotorDynamics (units of position per second).
struct MotorDynamicsParams {
  double time_constant_s{0.002};   ///< Position loop lag (> 0).
  double max_velocity{877.5};      ///< |v| limit (> 0).
  double max_acceleration{2.0e4};  ///< |a| limit (> 0).
  /// @throws atc::Error naming the field, value and rule.
  void Validate() const;
};

/// x' = target' + (target - x) / tau (velocity feed-forward of the target's
/// motion plus a first-order correction that can always stop before the
/// target), with |x'| <= v_max and |x''| <= a_max, integrated with the step
/// given to Step(). Real-time safe.
class MotorDynamics {
 public:
  explicit MotorDynamics(const MotorDynamicsParams& params = {}, double position = 0.0);
  /// Advances by dt_s (>= 0) towards `target`.
  void Step(double target, double dt_s) noexcept;
  /// Brakes to standstill at `deceleration` (<= 0 or above the limit: the
  /// acceleration limit), no position target.
  void Brake(double dt_s, double deceleration = 0.0) noexcept;
  /// Holds still at once (power stage off: no torque, the axis is assumed not
  /// to move by itself).
  void Stop() noexcept {
    velocity_ = 0.0;
    last_target_ = position_;
  }
  double position() const noexcept { return position_; }
  double velocity() const noexcept { return velocity_; }
  void Reset(double position) noexcept {
    position_ = position;
    velocity_ = 0.0;
    last_target_ = position;
  }
  const MotorDynamicsParams& params() const noexcept { return params_; }

 private:
  MotorDynamicsParams params_;
  double position_{0.0};
  double velocity_{0.0};
  double last_target_{0.0};  ///< Target of the previous Step (for the feed-forward).
};

}  // namespace atc::hw
