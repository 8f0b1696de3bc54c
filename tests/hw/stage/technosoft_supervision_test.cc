// TechnosoftStage and the safe state whatever happens to the master: the
// drives' supervision objects, the spindle output, NMT states, deadlines of
// Activate/Deactivate, bus-off recovery and error passive. Three simulated
// drives on the in-process bus.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <thread>

#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/hw/inprocess_can_bus.h"
#include "atc/hw/simulated_ds402_node.h"
#include "atc/hw/technosoft_stage.h"

#include "hw/fake_responder.h"
#include "hw/technosoft_stage_rig.h"

namespace atc::hw {
namespace {

using pipeline::HwStatus;
using pipeline::JointState;
using S = Ds402State;

const Eigen::Vector3d& kStart = testing::kRigStart;
constexpr std::uint32_t kSpindleBit = 1u << 16;

bool SentByMaster(const CanFrame& f) {
  if (f.error) return false;
  return f.id == 0x000 || f.id == 0x080 || (f.id >= 0x200 && f.id < 0x400) ||
         (f.id >= 0x600 && f.id < 0x680) || f.id == 0x77F;
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

class SupervisionTest : public testing::TechnosoftStageRig {
 protected:
  void SetUp() override { Build(Options()); }

  void Build(const TechnosoftStageOptions& options, std::uint16_t node2_ignores = 0,
             int node1_loopback_input = -1) {
    BuildRig(options, [&](int i, SimulatedDs402NodeOptions* n) {
      if (i == 1) n->ack_without_storing = node2_ignores;
      if (i == 0 && node1_loopback_input >= 0) {
        n->loopback_output_bit = 16;  // The spindle enable wired back to an input.
        n->loopback_input_bit = node1_loopback_input;
      }
    });
  }

  static TechnosoftStageOptions Options() {
    TechnosoftStageOptions o = TechnosoftStageRig::Options();
    o.state_timeout_s = 0.5;
    o.spindle.enabled = true;
    o.spindle.node = 1;
    o.spindle.bit = 16;
    // 20 ms drive heartbeats and the spindle output leave no room for the SYNC
    // counter and its echo in the 80 % budget (80.6 %); they are tested with
    // the default heartbeat in technosoft_sync_phase_test.
    o.sync_counter_overflow = 0;
    o.sync_echo_cycles = 0;
    return o;
  }

  /// The rig's wait with a longer bound (3 s) for the supervision scenarios.
  bool WaitForNode(std::size_t i, const NodePredicate& pred) {
    return TechnosoftStageRig::WaitForNode(i, pred, 3000);
  }

  /// Cycles with the spindle on until node 1 drives the output and the
  /// stage's read-back reports it.
  void SpindleOn() {
    for (int i = 0; i < 50 && !stage_->spindle_output(); ++i) Cycle(kStart, 20000.0);
    ASSERT_TRUE(stage_->spindle_output());
    ASSERT_TRUE(WaitForNode(
        0, [](const SimulatedNodeSnapshot& s) { return s.digital_outputs == kSpindleBit; }));
    ASSERT_TRUE(CycleUntilReadback(true, 20000.0));
  }

  /// Cycles until the read-back (JointState::spindle_on) equals `on`; the
  /// read-back answers every refresh_cycles-th SYNC.
  bool CycleUntilReadback(bool on, double rpm, const Eigen::Vector3d& setpoint = kStart) {
    JointState js;
    for (int i = 0; i < 100; ++i) {
      Cycle(setpoint, rpm, &js);
      if (js.spindle_on == on) return true;
    }
    return false;
  }

  /// Cycles at kStart with the spindle command `rpm` until Read reports the
  /// latched fault (at most 3000 cycles); `js` is the last state read and
  /// `ms`, when given, the time from the call to the latch.
  HwStatus CycleUntilLatched(double rpm, JointState* js, double* ms = nullptr) {
    HwStatus r = HwStatus::kOk;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < 3000 && r != HwStatus::kError; ++i) r = Cycle(kStart, rpm, js);
    if (ms != nullptr) *ms = MsSince(t0);
    return r;
  }

  /// Frames the master sent since the monitor was cleared (after they arrived).
  std::vector<CanFrame> MasterFrames(std::size_t at_least) {
    monitor_->WaitFor([at_least](const std::vector<CanFrame>& fs) {
      std::size_t n = 0;
      for (const CanFrame& f : fs) n += SentByMaster(f);
      return n >= at_least;
    });
    std::vector<CanFrame> out;
    for (const CanFrame& f : monitor_->frames())
      if (SentByMaster(f)) out.push_back(f);
    return out;
  }
};

TEST_F(SupervisionTest, ConfigureWritesAndReadsBackTheSupervisionObjects) {
  ASSERT_NO_THROW(stage_->Configure());
  CanopenMaster& m = stage_->master();
  const std::uint32_t decel = static_cast<std::uint32_t>(std::lround(2.0e4 * 2000.0 / 75.0));
  for (std::uint8_t n : {1, 2, 3}) {
    SCOPED_TRACE(int{n});
    EXPECT_EQ(m.ReadU32(n, 0x1016, 1), (127u << 16) | 500u);  // Master 127, 500 ms.
    EXPECT_EQ(m.ReadU16(n, 0x6007, 0), 3);                    // Quick stop.
    EXPECT_EQ(m.ReadU16(n, 0x605A, 0), 2);
    EXPECT_EQ(m.ReadU16(n, 0x605B, 0), 0);
    EXPECT_EQ(m.ReadU16(n, 0x605C, 0), 1);
    EXPECT_EQ(m.ReadU16(n, 0x605E, 0), 2);
    EXPECT_EQ(m.ReadU32(n, 0x6085, 0), decel);
  }
  EXPECT_EQ(m.ReadU32(1, 0x60FE, 2), kSpindleBit);
  EXPECT_EQ(m.ReadU32(1, 0x60FE, 1), 0u);
  // The master's heartbeat runs, so every drive supervises it.
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_TRUE(WaitForNode(i, [](const SimulatedNodeSnapshot& s) { return s.master_supervised; }));
  }
}

TEST_F(SupervisionTest, ConfigureRefusesADriveThatDoesNotKeepWhatWasWritten) {
  for (const auto& [index, name] :
       {std::pair<std::uint16_t, const char*>{0x6007, "0x6007 abort connection option code"},
        {0x1016, "0x1016:01 consumer heartbeat"},
        {0x605E, "0x605E fault reaction option code"},
        {0x6085, "0x6085 quick stop deceleration"}}) {
    SCOPED_TRACE(name);
    TechnosoftStageOptions o = Options();
    o.quick_stop_decel_mm_per_s2 = 1.0e4;  // Differs from the drive's default.
    Build(o, index);                       // Node 2 acknowledges the write but keeps its default.
    try {
      stage_->Configure();
      FAIL() << "expected a throw";
    } catch (const atc::Error& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("node 2: ") + name + " read-back = "),
                std::string::npos)
          << e.what();
    }
    EXPECT_FALSE(stage_->configured());
  }
}

TEST_F(SupervisionTest, HungMasterIsStoppedByTheDrivesAndTheSpindleOutputDrops) {
  ConfigureAndActivate();
  SpindleOn();
  for (int i = 0; i < 30; ++i) Cycle(kStart + Eigen::Vector3d(0.02 * i, 0, 0), 20000.0);
  // The loop hangs (or the process dies): no Read, no Write, no heartbeat.
  for (std::size_t i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    EXPECT_TRUE(WaitForNode(i, [](const SimulatedNodeSnapshot& s) {
      return s.master_losses >= 1 && s.state == S::kSwitchOnDisabled;
    }));
    const SimulatedNodeSnapshot s = nodes_[i]->snapshot();
    EXPECT_EQ(s.last_emcy_code, 0x8130);
    EXPECT_EQ(s.velocity_counts_per_s, 0.0);
    EXPECT_EQ(s.digital_outputs, 0u);
  }
}

TEST_F(SupervisionTest, SpindleOutputFollowsTheCommandAndARefusedSetpointClearsItInTheCycle) {
  ConfigureAndActivate();
  JointState js;
  Cycle(kStart, 0.0, &js);
  EXPECT_FALSE(js.spindle_on);
  SpindleOn();
  Cycle(kStart, 20000.0, &js);
  EXPECT_TRUE(js.spindle_on);
  // Out of range: the off frame goes out in this cycle's Write, after the
  // SYNC that starts the cycle (Read) and before the next one: RPDO2 acts on
  // receipt, so the spindle is off in the tick of the decision.
  const std::uint64_t syncs = stage_->sync_count();
  ASSERT_TRUE(monitor_->WaitFor([syncs](const std::vector<CanFrame>& all) {
    std::uint64_t n = 0;
    for (const CanFrame& f : all) n += !f.error && f.id == 0x080;
    return n >= syncs;  // Every earlier SYNC arrived: the next one is this cycle's.
  }));
  monitor_->Clear();
  HwStatus w;
  Cycle(kStart + Eigen::Vector3d(50.0, 0, 0), 20000.0, nullptr, &w);
  EXPECT_EQ(w, HwStatus::kError);
  EXPECT_FALSE(stage_->spindle_output());
  // The previous Write's RPDOs may arrive after the Clear: wait for the off frame itself.
  auto is_off = [](const CanFrame& f) {
    return !f.error && f.id == 0x301 && f.dlc == 4 && canopen::GetU32(f.data.data()) == 0;
  };
  ASSERT_TRUE(monitor_->WaitFor([&](const std::vector<CanFrame>& all) {
    return std::any_of(all.begin(), all.end(), is_off);
  }));
  const std::vector<CanFrame> fs = MasterFrames(5);  // SYNC, 3 RPDO1, RPDO2.
  int syncs_before_off = -1;
  int seen_syncs = 0;
  for (const CanFrame& f : fs) {
    seen_syncs += f.id == 0x080;
    if (is_off(f)) {
      syncs_before_off = seen_syncs;
      break;
    }
  }
  EXPECT_EQ(syncs_before_off, 1);
  EXPECT_TRUE(
      WaitForNode(0, [](const SimulatedNodeSnapshot& s) { return s.digital_outputs == 0; }));
  // Back in range: on again (at the next refresh slot).
  SpindleOn();
}

TEST_F(SupervisionTest, DriveFaultClearsTheSpindleOutputInTheCycleItIsRead) {
  ConfigureAndActivate();
  SpindleOn();
  nodes_[1]->InjectFault(0x2310);  // Over-current on y.
  JointState js;
  HwStatus r = HwStatus::kOk;
  for (int i = 0; i < 500 && r != HwStatus::kError; ++i) r = Cycle(kStart, 20000.0, &js);
  ASSERT_EQ(r, HwStatus::kError);
  // The Read that latched the fault already sent the off frame; its read-back
  // (js.spindle_on) is a sample from before it, the next samples show it off.
  EXPECT_FALSE(stage_->spindle_output());
  EXPECT_TRUE(CycleUntilReadback(false, 20000.0));
  EXPECT_TRUE(
      WaitForNode(0, [](const SimulatedNodeSnapshot& s) { return s.digital_outputs == 0; }));
  // Deactivate keeps it off.
  stage_->Deactivate();
  EXPECT_FALSE(stage_->spindle_output());
}

TEST_F(SupervisionTest, NmtStateChangeOfADriveLatchesTheSafeState) {
  TechnosoftStageOptions o = Options();
  o.max_missed_feedback = 100000;  // Only the heartbeat's NMT state can tell.
  Build(o);
  ConfigureAndActivate();
  SpindleOn();
  // Someone (a tool, a drive's own logic) puts node 2 in pre-operational.
  auto other = bus_->CreateEndpoint("other");
  other->Send(canopen::EncodeNmt(canopen::NmtCommand::kEnterPreOperational, 2));
  JointState js;
  HwStatus r = HwStatus::kOk;
  for (int i = 0; i < 2000 && r != HwStatus::kError; ++i) r = Cycle(kStart, 20000.0, &js);
  ASSERT_EQ(r, HwStatus::kError);
  EXPECT_NE(js.faults & pipeline::kFaultCommunication, 0u);
  EXPECT_STREQ(stage_->fault_reason(), "a drive left NMT operational");
  EXPECT_FALSE(stage_->spindle_output());
  EXPECT_TRUE(CycleUntilReadback(false, 20000.0));  // Sent off in that Read, then read back.
  Cycle(kStart, 20000.0, &js);
  EXPECT_FALSE(js.enabled);
  EXPECT_FALSE(stage_->ResetFaults());  // Needs Activate (NMT start).
  ASSERT_NO_THROW(stage_->Activate());
  EXPECT_EQ(Cycle(stage_->commanded_mm(), 0.0, &js), HwStatus::kOk);
}

TEST_F(SupervisionTest, DeactivateAndActivateEndWithoutFeedbackFromADrive) {
  ConfigureAndActivate();
  for (int i = 0; i < 10; ++i) Cycle(kStart);
  // Node 2 keeps its heartbeat but its TPDO1 never arrives again.
  bus_->DropNext(1 << 30, CanFilter{0x182, 0x7FF});
  stage_->Deactivate();  // Returns: bounded by state_timeout_s + feedback_timeout_s per phase.
  EXPECT_FALSE(stage_->active());
  for (std::size_t i : {std::size_t{0}, std::size_t{2}}) {
    EXPECT_TRUE(WaitForNode(
        i, [](const SimulatedNodeSnapshot& s) { return s.state == S::kSwitchOnDisabled; }));
  }
  try {
    stage_->Activate();
    FAIL() << "expected a throw";
  } catch (const atc::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("axis y, node 2"), std::string::npos) << what;
    EXPECT_NE(what.find("no TPDO1"), std::string::npos) << what;
    EXPECT_EQ(what.find("axis x"), std::string::npos) << what;
  }
  EXPECT_FALSE(stage_->active());
  bus_->DropNext(0);
}

TEST_F(SupervisionTest, BusOffRecoverySendsTheStopCommandsFirst) {
  ConfigureAndActivate();
  SpindleOn();
  for (int i = 0; i < 10; ++i) Cycle(kStart + Eigen::Vector3d(0.02 * i, 0, 0), 20000.0);
  bus_->InjectBusOff("master");
  JointState js;
  Cycle(kStart, 20000.0, &js);
  EXPECT_EQ(stage_->Read(t_, &js), HwStatus::kError);
  EXPECT_NE(js.faults & pipeline::kFaultBusOff, 0u);
  // Nothing is sent after a bus-off (no SYNC, so no new read-back sample):
  // the output as sent is off and the drive drops it on the heartbeat loss.
  EXPECT_FALSE(stage_->spindle_output());
  bus_->InjectControllerRestart("master");
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  monitor_->Clear();
  stage_->Deactivate();
  // First the spindle off, then a stop controlword per axis, then the SYNC.
  const std::vector<CanFrame> fs = MasterFrames(5);
  ASSERT_GE(fs.size(), 5u);
  EXPECT_EQ(fs[0].id, 0x301u);
  EXPECT_EQ(canopen::GetU32(fs[0].data.data()), 0u);
  for (int i = 1; i <= 3; ++i) {
    EXPECT_EQ(fs[static_cast<std::size_t>(i)].id, 0x200u + static_cast<std::uint32_t>(i));
    const std::uint16_t cw = canopen::GetU16(fs[static_cast<std::size_t>(i)].data.data());
    EXPECT_TRUE(cw == controlword::kQuickStop || cw == controlword::kDisableVoltage) << cw;
  }
  EXPECT_EQ(fs[4].id, 0x080u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_TRUE(WaitForNode(
        i, [](const SimulatedNodeSnapshot& s) { return s.state == S::kSwitchOnDisabled; }));
  }
  EXPECT_EQ(nodes_[0]->snapshot().digital_outputs, 0u);
}

TEST_F(SupervisionTest, ErrorPassiveFlushesTheQueueAndLatchesTheSafeState) {
  ConfigureAndActivate();
  SpindleOn();
  const std::uint64_t flushes = stage_->master().transport().stats().flushes;
  bus_->InjectErrorFrame(MakeErrorFrame(kCanErrController, kCanCtrlTxPassive));
  JointState js;
  HwStatus r = HwStatus::kOk;
  for (int i = 0; i < 100 && r != HwStatus::kError; ++i) r = Cycle(kStart, 20000.0, &js);
  ASSERT_EQ(r, HwStatus::kError);
  EXPECT_STREQ(stage_->fault_reason(), "CAN error passive");
  EXPECT_EQ(stage_->error_passive_flushes(), 1u);
  EXPECT_GT(stage_->master().transport().stats().flushes, flushes);
  EXPECT_FALSE(stage_->spindle_output());
  EXPECT_TRUE(CycleUntilReadback(false, 20000.0));
  Cycle(kStart, 20000.0, &js);
  EXPECT_FALSE(js.enabled);
}

// Spindle read-back. The latency printed is from the first cycle with the
// mismatch to the Read that latched; it cannot be shorter than the timeout
// (the stage measures the mismatch on the clock), which is asserted.

TEST_F(SupervisionTest, StuckSpindleOutputLatchesASpindleFaultAndDisablesTheDrives) {
  TechnosoftStageOptions o = Options();
  // Late TPDOs on a loaded machine would latch a communication fault, which
  // the acknowledge below cannot reset; it is not what this test is about.
  o.max_missed_feedback = 100000;
  Build(o);
  ConfigureAndActivate();
  SpindleOn();
  nodes_[0]->StickOutputs(true);  // A welded relay: the output stays on.
  JointState js;
  double ms = 0.0;
  ASSERT_EQ(CycleUntilLatched(0.0, &js, &ms), HwStatus::kError);
  std::printf("stuck-on spindle output: latched %.1f ms after the command went off\n", ms);
  EXPECT_GE(ms, 1e3 * Options().spindle.mismatch_timeout_s);
  EXPECT_NE(js.faults & pipeline::kFaultSpindle, 0u);
  EXPECT_STREQ(stage_->fault_reason(), "the spindle output does not follow its command");
  EXPECT_TRUE(js.spindle_on);  // The actual state, as telemetry records it.
  EXPECT_FALSE(js.enabled);
  EXPECT_FALSE(stage_->spindle_output());
  // The safe state: every drive quick-stops to Switch On Disabled.
  auto all_disabled = [&] {
    for (const auto& n : nodes_)
      if (n->snapshot().state != S::kSwitchOnDisabled) return false;
    return true;
  };
  for (int i = 0; i < 1000 && !all_disabled(); ++i) Cycle(kStart, 0.0, &js);
  EXPECT_TRUE(all_disabled());
  // An acknowledge while the output is still stuck latches the fault again.
  stage_->ResetFaults();
  ASSERT_EQ(stage_->latched_faults(), pipeline::kFaultNone) << stage_->fault_reason();
  EXPECT_EQ(Cycle(kStart, 0.0, &js), HwStatus::kError);
  EXPECT_NE(js.faults & pipeline::kFaultSpindle, 0u);
  // Repaired: the refresh (every refresh window, also while latched) writes the
  // off state and the read-back follows; then the acknowledge brings the drives back.
  nodes_[0]->StickOutputs(false);
  for (int i = 0; i < 40 && js.spindle_on; ++i) Cycle(stage_->commanded_mm(), 0.0, &js);
  EXPECT_FALSE(js.spindle_on);
  bool cleared = false;
  for (int i = 0; i < 3000 && !cleared; ++i) {
    Cycle(stage_->commanded_mm(), 0.0, &js);
    cleared = stage_->ResetFaults();
  }
  EXPECT_TRUE(cleared) << stage_->fault_reason();
  EXPECT_FALSE(js.spindle_on);
}

TEST_F(SupervisionTest, SpindleOutputThatDoesNotSwitchOnLatchesASpindleFault) {
  ConfigureAndActivate();
  nodes_[0]->StickOutputs(true);  // Stuck off: a drive that does not act on RPDO2.
  JointState js;
  for (int i = 0; i < 50 && !stage_->spindle_output(); ++i) Cycle(kStart, 20000.0, &js);
  ASSERT_TRUE(stage_->spindle_output());
  double ms = 0.0;
  ASSERT_EQ(CycleUntilLatched(20000.0, &js, &ms), HwStatus::kError);
  std::printf("spindle output not switching on: latched %.1f ms after it was sent\n", ms);
  EXPECT_GE(ms, 1e3 * Options().spindle.mismatch_timeout_s);
  EXPECT_NE(js.faults & pipeline::kFaultSpindle, 0u);
  EXPECT_FALSE(js.spindle_on);
  EXPECT_FALSE(stage_->spindle_output());
  EXPECT_FALSE(js.enabled);
}

TEST_F(SupervisionTest, SpindleReadBackFromAWiredInputAnswersEveryRefreshWindow) {
  TechnosoftStageOptions o = Options();
  o.spindle.readback = SpindleOutputOptions::Readback::kDigitalInput;
  o.spindle.readback_bit = 20;
  Build(o, 0, 20);  // Output 16 of node 1 wired to its input 20.
  ConfigureAndActivate();
  EXPECT_EQ(stage_->master().ReadPdo(1, false, 2).mapping,
            (std::vector<PdoMapping>{{0x60FD, 0, 32}}));
  EXPECT_EQ(stage_->master().ReadPdo(1, false, 2).transmission_type, 10);
  SpindleOn();
  EXPECT_EQ(nodes_[0]->snapshot().digital_inputs, 1u << 20);
  // One read-back per refresh_cycles SYNCs, whatever the cycle's duration.
  const std::uint64_t readbacks = stage_->spindle_readbacks();
  const std::uint64_t syncs = stage_->sync_count();
  for (int i = 0; i < 100; ++i) Cycle(kStart, 20000.0);
  const double per_sync = static_cast<double>(stage_->spindle_readbacks() - readbacks) /
                          static_cast<double>(stage_->sync_count() - syncs);
  EXPECT_NEAR(per_sync, 0.1, 0.021);
  EXPECT_TRUE(CycleUntilReadback(false, 0.0));
  // An output that does not switch on is seen at the wired input too.
  nodes_[0]->StickOutputs(true);
  JointState js;
  ASSERT_EQ(CycleUntilLatched(20000.0, &js), HwStatus::kError);
  EXPECT_NE(js.faults & pipeline::kFaultSpindle, 0u);
}

TEST_F(SupervisionTest, MissingSpindleReadBackLatchesASpindleFault) {
  ConfigureAndActivate();
  SpindleOn();
  bus_->DropNext(1 << 30, CanFilter{0x281, 0x7FF});  // TPDO2 of node 1 never arrives.
  JointState js;
  ASSERT_EQ(CycleUntilLatched(20000.0, &js), HwStatus::kError);
  EXPECT_NE(js.faults & pipeline::kFaultSpindle, 0u);
  EXPECT_STREQ(stage_->fault_reason(), "no read-back of the spindle output");
  EXPECT_FALSE(stage_->spindle_output());
  bus_->DropNext(0);
}

TEST(SupervisionOptions, Validate) {
  TechnosoftStageOptions o;
  EXPECT_NO_THROW(o.Validate());
  o.master_node_id = 2;  // A drive's id.
  EXPECT_THROW(o.Validate(), atc::Error);
  o = {};
  o.drive_heartbeat_timeout_s = 1.5 * o.master_heartbeat_period_s;
  EXPECT_THROW(o.Validate(), atc::Error);
  o = {};
  o.abort_connection_option = 0;  // The drives would stay enabled without a master.
  EXPECT_THROW(o.Validate(), atc::Error);
  o = {};
  o.fault_reaction_option = 3;
  EXPECT_THROW(o.Validate(), atc::Error);
  o = {};
  o.spindle.enabled = true;
  o.spindle.node = 9;  // Not an axis.
  EXPECT_THROW(o.Validate(), atc::Error);
  o.spindle.node = 3;
  EXPECT_NO_THROW(o.Validate());
  o.spindle.bit = 32;
  EXPECT_THROW(o.Validate(), atc::Error);
  o.spindle.bit = 16;
  o.spindle.readback_bit = 17;  // The output object reports the output's own bit.
  EXPECT_THROW(o.Validate(), atc::Error);
  o.spindle.readback = SpindleOutputOptions::Readback::kDigitalInput;
  EXPECT_NO_THROW(o.Validate());
  o.spindle.mismatch_timeout_s = 0.021;  // Below 2 x (10 + 1) SYNC periods.
  EXPECT_THROW(o.Validate(), atc::Error);
  o.spindle.mismatch_timeout_s = 0.022;
  EXPECT_NO_THROW(o.Validate());
  o.spindle.refresh_cycles = 241;  // Beyond a SYNC-cyclic transmission type.
  EXPECT_THROW(o.Validate(), atc::Error);
}

}  // namespace
}  // namespace atc::hw
