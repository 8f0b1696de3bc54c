#include "atc/calibration/homing.h"

#include <algorithm>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc::calibration {
namespace {

using ::atc::testing::CompareMatrices;
using pipeline::HwStatus;
using pipeline::JointState;
using ::testing::HasSubstr;

// Simulated time: SleepUntil jumps ahead instead of waiting.
class FakeClock final : public HomingClock {
 public:
  double Now() override { return now_; }
  void SleepUntil(double t_s) override { now_ = std::max(now_, t_s); }

 private:
  double now_{100.0};
};

// Three ideal axes (position follows the setpoint at once) with a negative
// limit switch each; faults and misbehaviour can be injected.
class FakeMotorBus final : public pipeline::MotorBus {
 public:
  Eigen::Vector3d position{Eigen::Vector3d(40.0, 55.0, 30.0)};
  Eigen::Vector3d switch_mm{Eigen::Vector3d(-3.0, 7.25, 12.0)};
  bool enabled{true};
  std::uint32_t latched{pipeline::kFaultNone};
  // The switch fault re-asserts while the switch is pressed (some drives);
  // the switch releases only this far above its trigger point.
  bool fault_while_pressed{false};
  double release_extra_mm{0.0};
  bool reset_fails{false};
  bool switch_missing[3]{false, false, false};
  bool axis_blocked[3]{false, false, false};
  int overcurrent_after_writes{-1};
  int no_data_after_writes{-1};
  int write_error_after_writes{-1};
  // Like SimulatedStage and TechnosoftStage: while a fault is latched, Read
  // returns kError (state filled in) and Write refuses the setpoint.
  bool error_status_while_faulted{false};

  // Records.
  int writes{0};
  int resets{0};
  bool deactivated{false};
  double max_spindle_rpm{0.0};
  std::vector<Eigen::Vector3d> setpoints;
  std::vector<double> write_times;

  std::string Describe() const override { return "fake"; }
  void Configure() override {}
  void Activate() override {}
  void Deactivate() noexcept override { deactivated = true; }

  HwStatus Read(double t_s, JointState* state) noexcept override {
    if (no_data_after_writes >= 0 && writes >= no_data_after_writes) return HwStatus::kNoData;
    state->position = position;
    state->velocity.setZero();
    state->stamp_s = t_s;
    state->faults = latched;
    state->enabled = enabled;
    if (error_status_while_faulted && latched != pipeline::kFaultNone) return HwStatus::kError;
    return HwStatus::kOk;
  }

  HwStatus Write(double t_s, const Eigen::Vector3d& setpoint,
                 double spindle_rpm) noexcept override {
    ++writes;
    if (write_error_after_writes >= 0 && writes > write_error_after_writes) return HwStatus::kError;
    if (error_status_while_faulted && latched != pipeline::kFaultNone) return HwStatus::kError;
    setpoints.push_back(setpoint);
    write_times.push_back(t_s);
    max_spindle_rpm = std::max(max_spindle_rpm, spindle_rpm);
    for (int i = 0; i < 3; ++i) {
      if (axis_blocked[i]) continue;
      double target = setpoint[i];
      if (!switch_missing[i] && target <= switch_mm[i]) {
        // The hard stop a little past the switch.
        target = std::max(target, switch_mm[i] - 0.5);
        // Edge-triggered in the stages' mode (the drive reports the switch once).
        if (!(error_status_while_faulted && pressed[i])) latched |= pipeline::kFaultLimitSwitch;
        pressed[i] = true;
      }
      position[i] = target;
      if (position[i] > switch_mm[i] + release_extra_mm) pressed[i] = false;
    }
    if (fault_while_pressed && Pressed()) latched |= pipeline::kFaultLimitSwitch;
    if (overcurrent_after_writes >= 0 && writes >= overcurrent_after_writes) {
      latched |= pipeline::kFaultOverCurrent;
    }
    return HwStatus::kOk;
  }

  bool ResetFaults() noexcept override {
    ++resets;
    if (reset_fails) return false;
    latched = pipeline::kFaultNone;
    if (fault_while_pressed && Pressed()) latched |= pipeline::kFaultLimitSwitch;
    return true;
  }

  bool Pressed() const { return pressed[0] || pressed[1] || pressed[2]; }
  bool pressed[3]{false, false, false};
};

std::string ErrorOf(FakeMotorBus& bus, const HomingOptions& options = {}) {
  FakeClock clock;
  return ::atc::testing::ErrorOf([&] { HomeAxes(bus, clock, options); });
}

TEST(Homing, FindsEverySwitchAndBacksOff) {
  for (double release_extra_mm : {-1.0, 0.0, 1.5}) {
    FakeMotorBus bus;
    bus.fault_while_pressed = release_extra_mm >= 0.0;
    bus.release_extra_mm = std::max(release_extra_mm, 0.0);
    FakeClock clock;
    const HomingOptions options;  // 5 mm/s, 1 ms, 2 mm back-off
    const HomingResult r = HomeAxes(bus, clock, options);
    const double step = options.speed_mm_per_s * options.period_s;
    // The switch triggers within one step of its position.
    EXPECT_TRUE(CompareMatrices(r.offsets_mm, bus.switch_mm, step + 1e-12));
    EXPECT_TRUE(
        CompareMatrices(r.final_position_mm, r.offsets_mm + Eigen::Vector3d::Constant(2.0), 1e-12));
    EXPECT_TRUE(CompareMatrices(bus.position, r.final_position_mm, 0.0));
    EXPECT_EQ(bus.latched, pipeline::kFaultNone);
    EXPECT_FALSE(bus.deactivated);
    EXPECT_EQ(bus.max_spindle_rpm, 0.0);
    // Travel (43 + 47.75 + 18 mm down, 3 x 2 mm back) at 5 mm/s, a few reset cycles.
    EXPECT_NEAR(r.duration_s, (43.0 + 47.75 + 18.0 + 6.0) / 5.0, 0.05);
    // Commands are one period apart on the injected clock.
    for (std::size_t i = 1; i < bus.write_times.size(); ++i) {
      ASSERT_NEAR(bus.write_times[i] - bus.write_times[i - 1], 0.001, 1e-9);
    }
  }
}

TEST(Homing, AxesMoveOneAtATimeInTheConfiguredOrder) {
  FakeMotorBus bus;
  const Eigen::Vector3d start = bus.position;
  FakeClock clock;
  HomingOptions options;
  options.axis_order = {2, 0, 1};
  HomeAxes(bus, clock, options);
  // Which axis moved in each command, in order of first motion.
  std::vector<int> order;
  Eigen::Vector3d previous = start;
  for (const auto& s : bus.setpoints) {
    int moving = 0;
    for (int i = 0; i < 3; ++i) moving += s[i] != previous[i];
    ASSERT_LE(moving, 1);  // the others hold
    for (int i = 0; i < 3; ++i) {
      if (s[i] != previous[i] && std::find(order.begin(), order.end(), i) == order.end()) {
        order.push_back(i);
      }
    }
    previous = s;
  }
  EXPECT_EQ(order, (std::vector<int>{2, 0, 1}));
}

TEST(Homing, MissingSwitchStopsAtTheTravelLimit) {
  FakeMotorBus bus;
  bus.switch_missing[1] = true;
  // x needs 43 mm to its switch, y has none.
  const std::string message = ErrorOf(bus, {.max_travel_mm = 50.0});
  EXPECT_THAT(message, HasSubstr("homing: axis y: no limit switch within max_travel_mm = 50"));
  EXPECT_TRUE(bus.deactivated);
  EXPECT_GE(bus.position.y(), 55.0 - 50.0 - 1e-9);  // never beyond the travel limit
}

TEST(Homing, OtherFaultsAbortAndNameTheFault) {
  FakeMotorBus bus;
  bus.overcurrent_after_writes = 100;
  const std::string message = ErrorOf(bus);
  EXPECT_THAT(message, HasSubstr("axis x: fault while seeking the limit switch: over-current"));
  EXPECT_TRUE(bus.deactivated);
}

TEST(Homing, FailedResetAborts) {
  FakeMotorBus bus;
  bus.reset_fails = true;
  EXPECT_THAT(ErrorOf(bus, {.reset_attempts = 3}),
              HasSubstr("axis x: limit-switch fault could not be reset at the limit switch (3 "
                        "attempts)"));
  EXPECT_EQ(bus.resets, 3);
  EXPECT_TRUE(bus.deactivated);
}

TEST(Homing, SwitchStillPressedAfterBackOffAborts) {
  FakeMotorBus bus;
  bus.fault_while_pressed = true;
  bus.release_extra_mm = 1.0;
  // Backing off 0.2 mm does not release a switch with 1 mm of hysteresis.
  const std::string message = ErrorOf(bus, {.back_off_mm = 0.2});
  EXPECT_THAT(message,
              HasSubstr("axis x: limit-switch fault could not be reset after backing off"));
  EXPECT_THAT(message, HasSubstr("the switch is still active 0.2 mm off"));
  EXPECT_TRUE(bus.deactivated);
}

TEST(Homing, LostFeedbackAborts) {
  FakeMotorBus bus;
  bus.no_data_after_writes = 50;
  EXPECT_THAT(ErrorOf(bus, {.max_missed_reads = 10}),
              HasSubstr("no joint feedback for 11 cycles while seeking the limit switch"));
  EXPECT_TRUE(bus.deactivated);
}

TEST(Homing, WriteErrorAborts) {
  FakeMotorBus bus;
  bus.write_error_after_writes = 20;
  EXPECT_THAT(ErrorOf(bus), HasSubstr("bus write error while seeking the limit switch"));
  EXPECT_TRUE(bus.deactivated);
}

TEST(Homing, BlockedAxisIsAFollowingError) {
  FakeMotorBus bus;
  bus.axis_blocked[0] = true;
  EXPECT_THAT(ErrorOf(bus, {.max_following_error_mm = 1.0}),
              HasSubstr("axis x: does not follow the homing command"));
  EXPECT_TRUE(bus.deactivated);
}

TEST(Homing, RequiresEnabledDrivesAndNoStandingFaults) {
  FakeMotorBus disabled;
  disabled.enabled = false;
  EXPECT_THAT(ErrorOf(disabled), HasSubstr("drives are not enabled"));
  EXPECT_TRUE(disabled.deactivated);

  // Starting on a switch that re-asserts: cannot tell which axis.
  FakeMotorBus on_switch;
  on_switch.fault_while_pressed = true;
  on_switch.position.z() = 11.0;
  on_switch.pressed[2] = true;
  on_switch.latched = pipeline::kFaultLimitSwitch;
  EXPECT_THAT(ErrorOf(on_switch), HasSubstr("faults present before homing (limit switch) persist"));

  // A stale fault that resets is fine.
  FakeMotorBus stale;
  stale.latched = pipeline::kFaultVoltage;
  EXPECT_EQ(ErrorOf(stale), "no error");
}

TEST(Homing, SteadyClockAdvances) {
  SteadyHomingClock clock;
  const double t0 = clock.Now();
  clock.SleepUntil(t0 + 0.002);
  EXPECT_GE(clock.Now(), t0 + 0.002);
  clock.SleepUntil(t0);  // in the past: returns at once
}

TEST(Homing, OptionsValidateNamesTheField) {
  const auto expect_error = [](const HomingOptions& o, const char* text) {
    EXPECT_THAT(::atc::testing::ErrorOf([&] { o.Validate(); }), HasSubstr(text));
  };
  expect_error({.speed_mm_per_s = 0.0}, "speed_mm_per_s = 0");
  expect_error({.period_s = 2.0}, "period_s = 2");
  expect_error({.max_travel_mm = -1.0}, "max_travel_mm = -1");
  expect_error({.back_off_mm = -1.0}, "back_off_mm = -1");
  expect_error({.max_following_error_mm = 0.0}, "max_following_error_mm = 0");
  expect_error({.max_missed_reads = -1}, "max_missed_reads = -1");
  expect_error({.reset_attempts = 0}, "reset_attempts = 0");
  expect_error({.axis_order = {0, 0, 2}}, "axis_order = {0, 0, 2}");
  expect_error({.axis_order = {0, 1, 3}}, "must list 0, 1 and 2 once each");
  FakeMotorBus bus;
  EXPECT_THAT(ErrorOf(bus, {.speed_mm_per_s = -5.0}), HasSubstr("speed_mm_per_s"));
  EXPECT_EQ(bus.writes, 0);  // nothing moved
}

// The real stages answer Read with kError while a fault is latched (the fault
// bits filled in) and refuse Write until the reset: the limit-switch fault is
// still the switch, not a read error.
TEST(Homing, HomesABusThatReportsLatchedFaultsAsErrors) {
  FakeMotorBus bus;
  bus.error_status_while_faulted = true;
  FakeClock clock;
  const HomingOptions options;
  const HomingResult r = HomeAxes(bus, clock, options);
  const double step = options.speed_mm_per_s * options.period_s;
  EXPECT_TRUE(CompareMatrices(r.offsets_mm, bus.switch_mm, step + 1e-12));
  EXPECT_TRUE(
      CompareMatrices(r.final_position_mm, r.offsets_mm + Eigen::Vector3d::Constant(2.0), 1e-12));
  EXPECT_FALSE(bus.deactivated);
  // Any other latched fault still stops the procedure in the safe state.
  FakeMotorBus overcurrent;
  overcurrent.error_status_while_faulted = true;
  overcurrent.overcurrent_after_writes = 10;
  EXPECT_THAT(ErrorOf(overcurrent), HasSubstr("over-current"));
  EXPECT_TRUE(overcurrent.deactivated);
}

}  // namespace
}  // namespace atc::calibration
