// TechnosoftStage end to end against three simulated drives on the in-process bus.
#include "atc/hw/technosoft_stage.h"

#include <chrono>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/hw/inprocess_can_bus.h"
#include "atc/hw/simulated_ds402_node.h"

#include "hw/fake_responder.h"
#include "hw/technosoft_stage_rig.h"
#include "utils/alloc_counter.h"

namespace atc::hw {
namespace {

using pipeline::HwStatus;
using pipeline::JointState;
using S = Ds402State;

const Eigen::Vector3d& kStart = testing::kRigStart;

class TechnosoftStageTest : public testing::TechnosoftStageRig {
 protected:
  void SetUp() override { Build(); }

  void Build(SimulatedDs402NodeOptions extra = {}, TechnosoftStageOptions options = Options()) {
    BuildRig(options, [&extra](int i, SimulatedDs402NodeOptions* o) {
      o->quick_stop_option = extra.quick_stop_option;
      o->statusword_quick_stop_bit = extra.statusword_quick_stop_bit;
      o->protocol = (i == 1) ? extra.protocol : SimulatedDs402NodeOptions::Protocol::kCanopen;
    });
  }

  /// Waits until the monitor has seen every SYNC the stage sent.
  void SyncMonitor() {
    const std::size_t n = stage_->sync_count() - monitor_sync_base_;
    ASSERT_TRUE(monitor_->WaitFor([n](const std::vector<CanFrame>& fs) {
      std::size_t syncs = 0;
      for (const CanFrame& f : fs) syncs += !f.error && f.id == 0x080;
      return syncs >= n;
    }));
  }

  /// Waits until the monitor has seen the RPDOs of the last Write (they
  /// follow its SYNC, so SyncMonitor alone may not wait for them).
  void SyncMonitorAfterWrite() {
    SyncMonitor();
    ASSERT_TRUE(monitor_->WaitFor([](const std::vector<CanFrame>& fs) {
      bool rpdo_after_sync = false;
      for (const CanFrame& f : fs) {
        if (f.error) continue;
        if (f.id == 0x080) rpdo_after_sync = false;
        if (f.id == 0x203) rpdo_after_sync = true;
      }
      return rpdo_after_sync;
    }));
  }

  /// Forgets the frames seen so far (after they all arrived).
  void ClearMonitor() {
    SyncMonitor();
    monitor_->Clear();
    monitor_sync_base_ = stage_->sync_count();
  }

  JointState ReadNow() {
    JointState s;
    stage_->Read(t_, &s);
    return s;
  }

  /// Runs hold cycles until `pred` or `max_cycles`.
  bool CycleUntil(const std::function<bool(const JointState&, HwStatus)>& pred,
                  int max_cycles = 2000) {
    JointState s;
    for (int i = 0; i < max_cycles; ++i) {
      const HwStatus r = Cycle(stage_->commanded_mm(), 0.0, &s);
      if (pred(s, r)) return true;
    }
    // Diagnostics for the failing assertion.
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
      const SimulatedNodeSnapshot n = nodes_[i]->snapshot();
      std::fprintf(stderr,
                   "node %zu: %s (NMT %s), controlword 0x%04X, frames %llu, syncs %llu, rpdos "
                   "%llu; stage axis %s\n",
                   i + 1, ToString(n.state), canopen::ToString(n.nmt_state), n.controlword,
                   static_cast<unsigned long long>(n.frames_received),
                   static_cast<unsigned long long>(n.syncs),
                   static_cast<unsigned long long>(n.rpdos),
                   ToString(stage_->axis_state(static_cast<int>(i))));
    }
    std::fprintf(stderr, "stage faults 0x%X (%s), %llu SYNCs, bus delivered %llu\n",
                 stage_->latched_faults(), stage_->fault_reason(),
                 static_cast<unsigned long long>(stage_->sync_count()),
                 static_cast<unsigned long long>(bus_->delivered_frames()));
    return false;
  }

  Eigen::Vector3d CountsToMm(const std::array<std::int32_t, 3>& c) const {
    AxisScaling s;
    return {s.CountsToMm(c[0]), s.CountsToMm(c[1]), s.CountsToMm(c[2])};
  }

  std::uint64_t monitor_sync_base_{0};
};

TEST_F(TechnosoftStageTest, ConfiguresEnablesAndTheFirstSetpointIsTheActualPosition) {
  ConfigureAndActivate();
  EXPECT_TRUE(stage_->configured());
  EXPECT_TRUE(stage_->active());
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(stage_->identities()[static_cast<std::size_t>(i)].profile(), 402);
    EXPECT_EQ(stage_->axis_state(i), S::kOperationEnabled);
    const SimulatedNodeSnapshot s = nodes_[static_cast<std::size_t>(i)]->snapshot();
    EXPECT_EQ(s.state, S::kOperationEnabled);
    EXPECT_EQ(s.mode, 8);
    EXPECT_EQ(s.heartbeat_ms, 20);
    EXPECT_EQ(s.interpolation_period_value, 1);
    EXPECT_EQ(s.interpolation_period_index, -3);
    ASSERT_TRUE(s.has_first_enabled_target);
    EXPECT_EQ(s.first_enabled_target_counts, s.position_at_enable_counts);
    EXPECT_EQ(s.first_enabled_target_counts, AxisScaling{}.MmToCounts(kStart[i]));
  }
  JointState js;
  EXPECT_EQ(Cycle(stage_->commanded_mm(), 0.0, &js), HwStatus::kOk);
  EXPECT_TRUE(js.enabled);
  EXPECT_EQ(js.faults, 0u);
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(js.position[i], kStart[i], 0.5 / AxisScaling{}.counts_per_mm());
  // 75.5 % cycle (SYNC with its counter) + 1.0 % heartbeats (3 nodes every 20
  // ms in this test) + 1.0 % SYNC counter echo.
  EXPECT_NE(stage_->Describe().find("nodes 1,2,3, SYNC 1.000 ms, bus load 77.8 %"),
            std::string::npos)
      << stage_->Describe();
  // Unused PDOs were disabled: no TPDO2 (the drive's 10 ms default) any more.
  const std::size_t tpdo2 = monitor_->FramesWithId(0x281).size();
  for (int i = 0; i < 30; ++i) Cycle(stage_->commanded_mm());
  EXPECT_EQ(monitor_->FramesWithId(0x281).size(), tpdo2);
}

TEST_F(TechnosoftStageTest, FollowsATrajectoryWithinTolerance) {
  ConfigureAndActivate();
  const double amplitude = 5.0, omega = 2.0 * M_PI * 0.5;
  double max_error = 0.0;
  JointState js;
  Eigen::Vector3d previous = kStart;
  for (int k = 0; k < 1500; ++k) {
    const double t = 0.001 * k;
    Eigen::Vector3d sp;
    for (int i = 0; i < 3; ++i) {
      sp[i] =
          kStart[i] + amplitude * (1.0 - std::cos(omega * t + i)) - amplitude * (1.0 - std::cos(i));
    }
    ASSERT_EQ(Cycle(sp, 30000.0, &js), HwStatus::kOk) << k;
    // The feedback of this Read answers this Read's SYNC (which applied the
    // previous Write) or the one before.
    if (k > 20) max_error = std::max(max_error, (js.position - previous).cwiseAbs().maxCoeff());
    previous = stage_->commanded_mm();
  }
  EXPECT_LT(max_error, 0.1) << "max tracking error " << max_error << " mm";
  EXPECT_DOUBLE_EQ(stage_->spindle_rpm(), 30000.0);
  EXPECT_TRUE(js.enabled);
  // Moving, with a velocity estimate close to the derivative of the setpoint.
  const double t_end = 0.001 * 1499;
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(js.velocity[i], amplitude * omega * std::sin(omega * t_end + i), 3.0) << i;
  }
}

TEST_F(TechnosoftStageTest, SetpointStepsAreClippedToTheStageSpeed) {
  ConfigureAndActivate();
  const Eigen::Vector3d far = kStart + Eigen::Vector3d(8.0, -8.0, 8.0);
  Eigen::Vector3d last = stage_->commanded_mm();
  const double max_step = 877.5 * 0.001;
  int cycles = 0;
  ClearMonitor();
  while ((stage_->commanded_mm() - far).norm() > 1e-9 && cycles < 100) {
    Cycle(far);
    const Eigen::Vector3d now = stage_->commanded_mm();
    EXPECT_LE((now - last).cwiseAbs().maxCoeff(), max_step + 1e-12);
    last = now;
    ++cycles;
  }
  EXPECT_EQ(cycles, static_cast<int>(std::ceil(8.0 / max_step)));
  SyncMonitorAfterWrite();
  // On the wire too: RPDO targets of node 1 never jump more than one step (+1 count rounding).
  std::int32_t prev = AxisScaling{}.MmToCounts(kStart[0]);
  const double max_counts = max_step * AxisScaling{}.counts_per_mm() + 1.0;
  for (const CanFrame& f : monitor_->FramesWithId(0x201)) {
    const auto target = static_cast<std::int32_t>(canopen::GetU32(&f.data[2]));
    EXPECT_LE(std::abs(target - prev), max_counts);
    prev = target;
  }
  EXPECT_EQ(prev, AxisScaling{}.MmToCounts(far[0]));
}

TEST_F(TechnosoftStageTest, OutOfRangeSetpointSwitchesTheSpindleOff) {
  ConfigureAndActivate();
  HwStatus w;
  Cycle(kStart, 20000.0, nullptr, &w);
  EXPECT_EQ(w, HwStatus::kOk);
  EXPECT_DOUBLE_EQ(stage_->spindle_rpm(), 20000.0);
  Cycle(Eigen::Vector3d(100.0, 0.0, 0.0), 20000.0, nullptr, &w);
  EXPECT_EQ(w, HwStatus::kError);
  EXPECT_DOUBLE_EQ(stage_->spindle_rpm(), 0.0);
  Cycle(Eigen::Vector3d(std::nan(""), 0.0, 0.0), 20000.0, nullptr, &w);
  EXPECT_EQ(w, HwStatus::kError);
  // The axes keep working towards the clamped goal; the stage stays healthy.
  for (int i = 0; i < 30; ++i) Cycle(Eigen::Vector3d(100.0, 0.0, 0.0));
  EXPECT_NEAR(stage_->commanded_mm()[0], 12.5, 1e-12);
  EXPECT_EQ(stage_->latched_faults(), 0u);
}

TEST_F(TechnosoftStageTest, HeartbeatLossStopsEverythingAndNeedsReconfiguration) {
  ConfigureAndActivate();
  for (int i = 0; i < 20; ++i) Cycle(kStart, 10000.0);
  nodes_[1]->SetMuted(true);
  ASSERT_TRUE(CycleUntil([](const JointState& s, HwStatus r) {
    return r == HwStatus::kError && (s.faults & pipeline::kFaultHeartbeatLost) != 0;
  }));
  EXPECT_DOUBLE_EQ(stage_->spindle_rpm(), 0.0);
  EXPECT_FALSE(ReadNow().enabled);
  // The others are quick-stopped.
  ASSERT_TRUE(CycleUntil(
      [this](const JointState&, HwStatus) {
        return nodes_[0]->snapshot().state != S::kOperationEnabled &&
               nodes_[2]->snapshot().state != S::kOperationEnabled;
      },
      500));
  EXPECT_FALSE(stage_->ResetFaults());
  EXPECT_THROW(stage_->Activate(), atc::Error);
  // The drive comes back after a power cycle: configure and enable again.
  nodes_[1]->SetMuted(false);
  nodes_[1]->PowerCycle();
  stage_->Deactivate();
  ASSERT_NO_THROW(stage_->Configure());
  ASSERT_NO_THROW(stage_->Activate());
  JointState js;
  EXPECT_EQ(Cycle(stage_->commanded_mm(), 0.0, &js), HwStatus::kOk);
  EXPECT_TRUE(js.enabled);
}

TEST_F(TechnosoftStageTest, EmcyLatchesItsFaultAndResetReEnablesAtTheActualPosition) {
  ConfigureAndActivate();
  for (int i = 0; i < 20; ++i) Cycle(kStart + Eigen::Vector3d(0.01 * i, 0, 0), 10000.0);
  nodes_[2]->InjectFault(0x2310);
  ASSERT_TRUE(CycleUntil([](const JointState& s, HwStatus r) {
    return r == HwStatus::kError && (s.faults & pipeline::kFaultOverCurrent) != 0;
  }));
  EXPECT_STREQ(stage_->fault_reason(), "drive EMCY");
  EXPECT_DOUBLE_EQ(stage_->spindle_rpm(), 0.0);
  ASSERT_TRUE(CycleUntil(
      [this](const JointState&, HwStatus) {
        return nodes_[0]->snapshot().state != S::kOperationEnabled &&
               nodes_[1]->snapshot().state != S::kOperationEnabled;
      },
      500));
  // ResetFaults every cycle until it reports success, then the drives re-enable.
  int tries = 0;
  while (!stage_->ResetFaults() && tries < 500) {
    Cycle(stage_->commanded_mm());
    ++tries;
  }
  ASSERT_LT(tries, 500);
  ASSERT_TRUE(
      CycleUntil([](const JointState& s, HwStatus r) { return r == HwStatus::kOk && s.enabled; }));
  EXPECT_GE(nodes_[2]->snapshot().fault_resets, 1u);
  for (const auto& n : nodes_) {
    const SimulatedNodeSnapshot s = n->snapshot();
    EXPECT_EQ(s.state, S::kOperationEnabled);
    EXPECT_EQ(s.first_enabled_target_counts, s.position_at_enable_counts);
  }
}

TEST_F(TechnosoftStageTest, EmcyCategoriesReachTheMotorFaultBits) {
  ConfigureAndActivate();
  const std::vector<std::pair<std::uint16_t, std::uint32_t>> codes = {
      {0x3210, pipeline::kFaultVoltage},     {0x4310, pipeline::kFaultTemperature},
      {0x5443, pipeline::kFaultLimitSwitch}, {0x8611, pipeline::kFaultFollowingError},
      {0x8331, pipeline::kFaultI2t},         {0x7500, pipeline::kFaultCommunication},
  };
  for (const auto& [code, bit] : codes) {
    SCOPED_TRACE(code);
    nodes_[0]->InjectFault(code);
    const std::uint32_t expected = bit;
    ASSERT_TRUE(CycleUntil(
        [expected](const JointState& s, HwStatus) { return (s.faults & expected) != 0; }));
    if (bit == pipeline::kFaultCommunication) {
      EXPECT_FALSE(stage_->ResetFaults());  // Needs an explicit Activate().
      stage_->Activate();
    } else {
      int tries = 0;
      while (!stage_->ResetFaults() && tries++ < 500) Cycle(stage_->commanded_mm());
    }
    ASSERT_TRUE(CycleUntil(
        [](const JointState& s, HwStatus r) { return r == HwStatus::kOk && s.enabled; }));
  }
}

TEST_F(TechnosoftStageTest, PersistentFaultBlocksTheResetUntilCleared) {
  ConfigureAndActivate();
  nodes_[0]->InjectFault(0x4280, /*persistent=*/true);
  ASSERT_TRUE(CycleUntil(
      [](const JointState& s, HwStatus) { return (s.faults & pipeline::kFaultTemperature) != 0; }));
  for (int i = 0; i < 50; ++i) {
    stage_->ResetFaults();
    Cycle(stage_->commanded_mm());
  }
  EXPECT_FALSE(stage_->ResetFaults());
  EXPECT_EQ(nodes_[0]->snapshot().state, S::kFault);
  nodes_[0]->ClearFaultCondition();
  int tries = 0;
  while (!stage_->ResetFaults() && tries++ < 500) Cycle(stage_->commanded_mm());
  ASSERT_TRUE(
      CycleUntil([](const JointState& s, HwStatus r) { return r == HwStatus::kOk && s.enabled; }));
}

TEST_F(TechnosoftStageTest, BusOffStopsSetpointsFlushesTxAndRequiresExplicitReEnable) {
  ConfigureAndActivate();
  for (int i = 0; i < 20; ++i) Cycle(kStart + Eigen::Vector3d(0.02 * i, 0, 0));
  // The controller goes bus-off; the next Write still queues (nobody has read
  // the error frame yet): those frames must never reach the bus. The last
  // Write's RPDOs are forgotten only once they arrived.
  SyncMonitorAfterWrite();
  ClearMonitor();
  bus_->InjectBusOff("master");
  HwStatus w;
  JointState js;
  stage_->Write(t_, kStart + Eigen::Vector3d(5.0, 0, 0), 10000.0);
  const std::uint64_t syncs_before = stage_->sync_count();
  EXPECT_EQ(stage_->Read(t_, &js), HwStatus::kError);
  // The Read drains the error frame before its SYNC would go out: no SYNC queued.
  EXPECT_EQ(stage_->sync_count(), syncs_before);
  EXPECT_NE(js.faults & pipeline::kFaultBusOff, 0u);
  EXPECT_STREQ(stage_->fault_reason(), "CAN bus-off");
  // The same through the seam the pipeline reads it from.
  const pipeline::MotorBus& seam = *stage_;
  EXPECT_STREQ(seam.fault_reason(), "CAN bus-off");
  EXPECT_DOUBLE_EQ(stage_->spindle_rpm(), 0.0);
  const CanTransportStats stats = stage_->master().transport().stats();
  EXPECT_GE(stats.tx_flushed, 3u);  // The 3 RPDOs were dropped (the SYNC is sent by Read).
  EXPECT_TRUE(stage_->master().transport().sending_closed());
  // No setpoint and no SYNC leaves any more; ResetFaults cannot clear a bus-off.
  const std::uint64_t syncs = stage_->sync_count();
  for (int i = 0; i < 10; ++i) {
    Cycle(kStart + Eigen::Vector3d(5.0, 0, 0), 10000.0, nullptr, &w);
    EXPECT_EQ(w, HwStatus::kError);
    EXPECT_FALSE(stage_->ResetFaults());
  }
  EXPECT_EQ(stage_->sync_count(), syncs);
  // The kernel-style automatic controller restart finds nothing stale.
  bus_->InjectControllerRestart("master");
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  for (const CanFrame& f : monitor_->frames()) {
    EXPECT_TRUE(f.error || f.id >= 0x700 || (f.id >= 0x181 && f.id <= 0x1FF))
        << "stale frame after bus-off: " << ToString(f);
  }
  // Explicit re-enable: the first target every drive follows is its actual position.
  const Eigen::Vector3d before = ReadNow().position;
  ASSERT_NO_THROW(stage_->Activate());
  EXPECT_FALSE(stage_->master().transport().sending_closed());
  for (int i = 0; i < 3; ++i) {
    const SimulatedNodeSnapshot s = nodes_[static_cast<std::size_t>(i)]->snapshot();
    EXPECT_EQ(s.state, S::kOperationEnabled);
    EXPECT_EQ(s.first_enabled_target_counts, s.position_at_enable_counts);
    EXPECT_NEAR(AxisScaling{}.CountsToMm(s.first_enabled_target_counts), before[i], 0.05);
  }
  EXPECT_EQ(Cycle(stage_->commanded_mm(), 0.0, &js), HwStatus::kOk);
  EXPECT_TRUE(js.enabled);
}

TEST_F(TechnosoftStageTest, ShutdownQuickStopsThenDisablesEveryDrive) {
  ConfigureAndActivate();
  for (int i = 0; i < 50; ++i) Cycle(kStart + Eigen::Vector3d(0.05 * i, 0, 0), 20000.0);
  stage_->Deactivate();
  EXPECT_FALSE(stage_->active());
  EXPECT_DOUBLE_EQ(stage_->spindle_rpm(), 0.0);
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    EXPECT_TRUE(WaitForNode(i, [](const SimulatedNodeSnapshot& s) {
      return s.nmt_state == canopen::NmtState::kPreOperational;
    }));
    const SimulatedNodeSnapshot s = nodes_[i]->snapshot();
    EXPECT_EQ(s.state, S::kSwitchOnDisabled);
    EXPECT_EQ(s.velocity_counts_per_s, 0.0);
  }
  HwStatus w;
  Cycle(kStart, 1000.0, nullptr, &w);
  EXPECT_EQ(w, HwStatus::kError);
  EXPECT_FALSE(ReadNow().enabled);
  // And it can be enabled again.
  ASSERT_NO_THROW(stage_->Activate());
  EXPECT_EQ(Cycle(stage_->commanded_mm()), HwStatus::kOk);
}

TEST_F(TechnosoftStageTest, DrivesThatStayInQuickStopActiveAndReportBit5) {
  SimulatedDs402NodeOptions extra;
  extra.quick_stop_option = 6;
  extra.statusword_quick_stop_bit = true;
  // Configure() writes the stage's 0x605A over the drive's default.
  TechnosoftStageOptions options = Options();
  options.quick_stop_option = 6;
  Build(extra, options);
  ConfigureAndActivate();
  for (int i = 0; i < 20; ++i) Cycle(kStart + Eigen::Vector3d(0.05 * i, 0, 0));
  stage_->Deactivate();
  for (const auto& n : nodes_) EXPECT_EQ(n->snapshot().state, S::kSwitchOnDisabled);
}

TEST_F(TechnosoftStageTest, MissingFeedbackHoldsThenFaults) {
  ConfigureAndActivate();
  for (int i = 0; i < 10; ++i) Cycle(kStart);
  // A few lost TPDOs of node 2: the commanded path does not jump.
  bus_->DropNext(3, CanFilter{0x182, 0x7FF});
  Eigen::Vector3d last = stage_->commanded_mm();
  for (int i = 0; i < 10; ++i) {
    Cycle(kStart + Eigen::Vector3d(0, 2.0, 0));
    EXPECT_LE((stage_->commanded_mm() - last).cwiseAbs().maxCoeff(), 0.8775 + 1e-12);
    last = stage_->commanded_mm();
  }
  EXPECT_EQ(stage_->latched_faults(), 0u);
  // Many lost TPDOs: a communication fault.
  bus_->DropNext(1000, CanFilter{0x182, 0x7FF});
  ASSERT_TRUE(CycleUntil(
      [](const JointState& s, HwStatus) { return (s.faults & pipeline::kFaultCommunication) != 0; },
      100));
  bus_->DropNext(0);
}

TEST_F(TechnosoftStageTest, CyclicReadWriteNoAlloc) {
  ConfigureAndActivate();
  JointState js;
  for (int i = 0; i < 10; ++i) Cycle(kStart);
  std::size_t allocations = 0;
  {
    atc::testing::AllocationCounter counter;
    for (int k = 0; k < 300; ++k) {
      HwStatus r = HwStatus::kNoData;
      for (int i = 0; i < 500 && r == HwStatus::kNoData; ++i) {
        r = stage_->Read(t_, &js);
        if (r == HwStatus::kNoData) stage_->master().transport().WaitReadable(0.0001);
      }
      t_ += 0.001;
      const Eigen::Vector3d sp = kStart + Eigen::Vector3d(0.001 * k, 0.0, -0.001 * k);
      stage_->Write(t_, sp, 25000.0);
      stage_->ResetFaults();
    }
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(js.enabled);
}

TEST_F(TechnosoftStageTest, RefusesATmlcanDrive) {
  SimulatedDs402NodeOptions extra;
  extra.protocol = SimulatedDs402NodeOptions::Protocol::kTmlcan;
  Build(extra);
  try {
    stage_->Configure();
    FAIL() << "expected a throw";
  } catch (const atc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("node 2: no answer to the CANopen SDO upload of 0x1000"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("TMLCAN"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(stage_->configured());
  EXPECT_THROW(stage_->Activate(), atc::Error);
}

TEST_F(TechnosoftStageTest, RefusesABusLoadAboveTheLimit) {
  TechnosoftStageOptions options = Options();
  options.sync_period_s = 0.0005;
  Build({}, options);
  try {
    stage_->Configure();
    FAIL() << "expected a throw";
  } catch (const atc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("exceeds the limit of 80.0 %"), std::string::npos)
        << e.what();
  }
  // Nothing was sent to the drives.
  for (const auto& n : nodes_) EXPECT_EQ(n->snapshot().sdo_requests, 0u);
}

TEST(TechnosoftStageOptions, Validate) {
  TechnosoftStageOptions o;
  EXPECT_NO_THROW(o.Validate());
  o.node_ids = {1, 1, 3};
  EXPECT_THROW(o.Validate(), atc::Error);
  o = TechnosoftStageOptions{};
  o.max_speed_mm_per_s = 1000.0;  // Above 11.7 rev/s x 75 mm.
  EXPECT_THROW(o.Validate(), atc::Error);
  o = TechnosoftStageOptions{};
  o.sync_period_s = 0.0013333;  // Not expressible in 0x60C2.
  EXPECT_THROW(o.Validate(), atc::Error);
  o = TechnosoftStageOptions{};
  o.heartbeat_timeout_s = o.heartbeat_period_s;
  EXPECT_THROW(o.Validate(), atc::Error);
  EXPECT_THROW(TechnosoftStage(nullptr, TechnosoftStageOptions{}), atc::Error);
}

}  // namespace
}  // namespace atc::hw
