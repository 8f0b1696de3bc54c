#include "atc/hw/motor_dynamics.h"

#include <algorithm>
#include <cmath>

#include "atc/common/error.h"

namespace atc::hw {

void MotorDynamicsParams::Validate() const {
  ATC_THROW_UNLESS(std::isfinite(time_constant_s) && time_constant_s > 0.0,
                   "MotorDynamicsParams.time_constant_s = " << time_constant_s << ": must be > 0");
  ATC_THROW_UNLESS(std::isfinite(max_velocity) && max_velocity > 0.0,
                   "MotorDynamicsParams.max_velocity = " << max_velocity << ": must be > 0");
  ATC_THROW_UNLESS(
      std::isfinite(max_acceleration) && max_acceleration > 0.0,
      "MotorDynamicsParams.max_acceleration = " << max_acceleration << ": must be > 0");
}

MotorDynamics::MotorDynamics(const MotorDynamicsParams& params, double position)
    : params_(params), position_(position), last_target_(position) {
  params_.Validate();
}

void MotorDynamics::Step(double target, double dt_s) noexcept {
  if (!(dt_s > 0.0)) return;
  // CSP semantics: the target given now is where the axis should be one step
  // later. Feed forward the target's own motion and correct, first order,
  // only the error beyond the one step the target moved ahead; a ramp is then
  // followed without lag at the sample points.
  const double v_target = (target - last_target_) / dt_s;
  last_target_ = target;
  // The lag can never be shorter than the step, or the discrete loop would overshoot.
  const double tau = std::max(params_.time_constant_s, dt_s);
  const double excess = target - position_ - v_target * dt_s;
  // Never correct faster than can be stopped before the target. In discrete
  // time the step itself covers v*dt first: v^2 = 2 a (d - v dt).
  const double a_dt = params_.max_acceleration * dt_s;
  const double v_stop =
      -a_dt + std::sqrt(a_dt * a_dt + 2.0 * params_.max_acceleration * std::abs(excess));
  const double v_correction = std::clamp(excess / tau, -v_stop, v_stop);
  const double v_des =
      std::clamp(v_target + v_correction, -params_.max_velocity, params_.max_velocity);
  velocity_ += std::clamp(v_des - velocity_, -a_dt, a_dt);
  position_ += velocity_ * dt_s;
}

void MotorDynamics::Brake(double dt_s, double deceleration) noexcept {
  if (!(dt_s > 0.0)) return;
  const double a = deceleration > 0.0 && deceleration < params_.max_acceleration
                       ? deceleration
                       : params_.max_acceleration;
  const double dv_max = a * dt_s;
  const double dv = std::clamp(-velocity_, -dv_max, dv_max);
  const double v0 = velocity_;
  velocity_ += dv;
  position_ += 0.5 * (v0 + velocity_) * dt_s;
  last_target_ = position_;
}

}  // namespace atc::hw
