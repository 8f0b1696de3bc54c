#include "atc/hw/simulated_stage.h"

#include <cmath>

#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/alloc_counter.h"

namespace atc::hw {
namespace {

using pipeline::HwStatus;
using pipeline::JointState;

SimulatedStageOptions Options() {
  SimulatedStageOptions o;
  o.initial_position_mm = Eigen::Vector3d(1.0, -2.0, 3.0);
  return o;
}

TEST(SimulatedStage, LifecycleAndFirstSetpointIsTheActualPosition) {
  SimulatedStage stage(Options());
  JointState js;
  EXPECT_EQ(stage.Read(0.0, &js), HwStatus::kError);  // Not configured.
  EXPECT_THROW(stage.Activate(), atc::Error);
  stage.Configure();
  EXPECT_EQ(stage.Write(0.0, Eigen::Vector3d::Zero(), 0.0), HwStatus::kError);  // Not active.
  stage.Activate();
  EXPECT_TRUE(stage.commanded_mm().isApprox(Options().initial_position_mm));
  EXPECT_EQ(stage.Read(0.0, &js), HwStatus::kOk);
  EXPECT_TRUE(js.enabled);
  EXPECT_TRUE(js.position.isApprox(Options().initial_position_mm));
  EXPECT_NE(stage.Describe().find("simulated stage"), std::string::npos);
}

TEST(SimulatedStage, FollowsATrajectoryAndClipsSteps) {
  SimulatedStage stage(Options());
  stage.Configure();
  stage.Activate();
  JointState js;
  double t = 0.0;
  double max_error = 0.0;
  const Eigen::Vector3d p0 = Options().initial_position_mm;
  for (int k = 0; k < 2000; ++k) {
    t = 0.001 * k;
    ASSERT_EQ(stage.Read(t, &js), HwStatus::kOk);
    if (k > 5) max_error = std::max(max_error, (js.position - stage.commanded_mm()).norm());
    const Eigen::Vector3d sp = p0 + 4.0 * (1.0 - std::cos(M_PI * t)) * Eigen::Vector3d(1, -1, 0.5);
    ASSERT_EQ(stage.Write(t, sp, 25000.0), HwStatus::kOk);
  }
  EXPECT_LT(max_error, 0.05);
  EXPECT_DOUBLE_EQ(stage.spindle_rpm(), 25000.0);
  // A jump is clipped to 0.8775 mm per cycle.
  const Eigen::Vector3d before = stage.commanded_mm();
  stage.Write(t, before + Eigen::Vector3d(5.0, 0.0, 0.0), 0.0);
  EXPECT_NEAR(stage.commanded_mm()[0] - before[0], 0.8775, 1e-12);
  // The motor never exceeds the speed limit.
  for (int k = 0; k < 50; ++k) {
    t += 0.001;
    stage.Read(t, &js);
    EXPECT_LE(std::abs(js.velocity[0]), 877.5 + 1e-9);
    stage.Write(t, before + Eigen::Vector3d(5.0, 0.0, 0.0), 0.0);
  }
  EXPECT_NEAR(js.position[0], before[0] + 5.0, 0.05);
}

TEST(SimulatedStage, OutOfRangeTurnsTheSpindleOff) {
  SimulatedStage stage(Options());
  stage.Configure();
  stage.Activate();
  EXPECT_EQ(stage.Write(0.0, Eigen::Vector3d(30.0, 0.0, 0.0), 20000.0), HwStatus::kError);
  EXPECT_DOUBLE_EQ(stage.spindle_rpm(), 0.0);
  EXPECT_EQ(stage.Write(0.001, Eigen::Vector3d(NAN, 0.0, 0.0), 20000.0), HwStatus::kError);
  EXPECT_EQ(stage.Write(0.002, Options().initial_position_mm, 20000.0), HwStatus::kOk);
  EXPECT_DOUBLE_EQ(stage.spindle_rpm(), 20000.0);
}

TEST(SimulatedStage, SpindleCommandedAndActualStateAndTheSafeState) {
  SimulatedStage stage(Options());
  stage.Configure();
  stage.Activate();
  const Eigen::Vector3d p0 = Options().initial_position_mm;
  JointState js;
  ASSERT_EQ(stage.Write(0.0, p0, 20000.0), HwStatus::kOk);
  EXPECT_TRUE(stage.spindle_commanded());
  EXPECT_TRUE(stage.spindle_on());
  stage.Read(0.001, &js);
  EXPECT_TRUE(js.spindle_on);
  // A refused setpoint: commanded on, actual off in the same cycle.
  EXPECT_EQ(stage.Write(0.001, p0 + Eigen::Vector3d(30.0, 0, 0), 20000.0), HwStatus::kError);
  EXPECT_TRUE(stage.spindle_commanded());
  EXPECT_FALSE(stage.spindle_on());
  ASSERT_EQ(stage.Write(0.002, p0, 20000.0), HwStatus::kOk);
  EXPECT_TRUE(stage.spindle_on());
  // A fault drops the actual state at once, before any Write.
  stage.InjectFault(pipeline::kFaultOverCurrent);
  EXPECT_FALSE(stage.spindle_on());
  stage.Read(0.003, &js);
  EXPECT_FALSE(js.spindle_on);
  ASSERT_TRUE(stage.ResetFaults());
  ASSERT_EQ(stage.Write(0.004, p0, 20000.0), HwStatus::kOk);
  EXPECT_TRUE(stage.spindle_on());
  stage.Deactivate();
  EXPECT_FALSE(stage.spindle_on());
  stage.Read(0.005, &js);
  EXPECT_FALSE(js.spindle_on);
  // Commanded off is off.
  stage.Activate();
  ASSERT_EQ(stage.Write(0.006, p0, 0.0), HwStatus::kOk);
  EXPECT_FALSE(stage.spindle_commanded());
  EXPECT_FALSE(stage.spindle_on());
}

TEST(SimulatedStage, StuckSpindleOutputLatchesASpindleFaultAfterTheTimeout) {
  SimulatedStageOptions o = Options();
  o.spindle_mismatch_timeout_s = 0.05;
  SimulatedStage stage(o);
  stage.Configure();
  stage.Activate();
  const Eigen::Vector3d p0 = o.initial_position_mm;
  JointState js;
  double t = 0.0;
  ASSERT_EQ(stage.Write(t, p0, 20000.0), HwStatus::kOk);
  stage.Read(t += 0.001, &js);
  EXPECT_TRUE(js.spindle_on);
  stage.StickSpindleOutput(true);  // A welded relay.
  // Commanded off: the actual state stays on; 50 ms of mismatch are tolerated.
  double latched_at = -1.0;
  for (int k = 0; k < 200 && latched_at < 0.0; ++k) {
    stage.Write(t, p0, 0.0);
    if (stage.Read(t += 0.001, &js) == HwStatus::kError) latched_at = t;
  }
  ASSERT_GT(latched_at, 0.0);
  // The mismatch starts at the first Read after the off command (t = 0.002).
  EXPECT_GT(latched_at - 0.002, 0.05 - 1e-9);
  EXPECT_LE(latched_at - 0.002, 0.05 + 0.001 + 1e-9);
  EXPECT_NE(js.faults & pipeline::kFaultSpindle, 0u);
  EXPECT_TRUE(js.spindle_on);  // The actual state.
  EXPECT_FALSE(js.enabled);
  // Acknowledged while still stuck: latched again at the next Read.
  EXPECT_TRUE(stage.ResetFaults());
  EXPECT_EQ(stage.Read(t += 0.001, &js), HwStatus::kError);
  stage.StickSpindleOutput(false);
  EXPECT_TRUE(stage.ResetFaults());
  stage.Write(t, p0, 0.0);
  EXPECT_EQ(stage.Read(t += 0.001, &js), HwStatus::kOk);
  EXPECT_FALSE(js.spindle_on);
  o.spindle_mismatch_timeout_s = 0.0;
  EXPECT_THROW(o.Validate(), atc::Error);
}

TEST(SimulatedStage, InjectedFaultsStopAndReset) {
  SimulatedStage stage(Options());
  stage.Configure();
  stage.Activate();
  JointState js;
  double t = 0.0;
  for (int k = 0; k < 100; ++k, t += 0.001) {
    stage.Read(t, &js);
    stage.Write(t, Options().initial_position_mm + Eigen::Vector3d(0.1 * k, 0, 0), 10000.0);
  }
  ASSERT_GT(std::abs(js.velocity[0]), 10.0);
  stage.InjectFault(pipeline::kFaultOverCurrent);
  EXPECT_DOUBLE_EQ(stage.spindle_rpm(), 0.0);
  for (int k = 0; k < 200; ++k, t += 0.001) {
    EXPECT_EQ(stage.Read(t, &js), HwStatus::kError);
    EXPECT_EQ(stage.Write(t, Eigen::Vector3d::Zero(), 10000.0), HwStatus::kError);
  }
  EXPECT_EQ(js.faults, pipeline::kFaultOverCurrent);
  EXPECT_FALSE(js.enabled);
  EXPECT_EQ(js.velocity[0], 0.0);  // Braked to standstill.
  ASSERT_TRUE(stage.ResetFaults());
  // Re-enabled where it stands: no jump towards the old setpoint.
  EXPECT_TRUE(stage.commanded_mm().isApprox(js.position));
  EXPECT_EQ(stage.Read(t, &js), HwStatus::kOk);
  EXPECT_TRUE(js.enabled);
  stage.InjectFault(pipeline::kFaultHeartbeatLost, /*persistent=*/true);
  EXPECT_FALSE(stage.ResetFaults());
  EXPECT_THROW(stage.Activate(), atc::Error);
  stage.ClearFaultCondition();
  EXPECT_TRUE(stage.ResetFaults());
  stage.Deactivate();
  EXPECT_EQ(stage.Write(t, js.position, 1.0), HwStatus::kError);
}

TEST(SimulatedStage, DeterministicInTime) {
  auto run = [] {
    SimulatedStage stage(Options());
    stage.Configure();
    stage.Activate();
    JointState js;
    for (int k = 0; k < 500; ++k) {
      stage.Read(0.001 * k, &js);
      stage.Write(0.001 * k, Eigen::Vector3d(std::sin(0.01 * k), 0.0, 0.0), 0.0);
    }
    return js.position;
  };
  EXPECT_EQ(run(), run());
}

TEST(SimulatedStage, CyclicReadWriteNoAlloc) {
  SimulatedStage stage(Options());
  stage.Configure();
  stage.Activate();
  JointState js;
  std::size_t n = 0;
  {
    atc::testing::AllocationCounter counter;
    for (int k = 0; k < 1000; ++k) {
      stage.Read(0.001 * k, &js);
      stage.Write(0.001 * k, Eigen::Vector3d(0.001 * k, 0.0, 0.0), 1000.0);
      stage.ResetFaults();
    }
    n = counter.count();
  }
  EXPECT_EQ(n, 0u);
}

TEST(SimulatedStage, Validate) {
  SimulatedStageOptions o;
  o.joint_min_mm[1] = 20.0;
  EXPECT_THROW(SimulatedStage{o}, atc::Error);
  o = SimulatedStageOptions{};
  o.max_speed_mm_per_s = 2000.0;
  EXPECT_THROW(SimulatedStage{o}, atc::Error);
}

}  // namespace
}  // namespace atc::hw
