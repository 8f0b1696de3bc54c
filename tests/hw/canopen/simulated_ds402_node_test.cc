// The simulated Technosoft drive, driven through the master (SDO, NMT, PDO, SYNC).
#include "atc/hw/simulated_ds402_node.h"

#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/hw/axis_units.h"
#include "atc/hw/canopen_master.h"
#include "atc/hw/inprocess_can_bus.h"

#include "hw/csp_pdo_helpers.h"

namespace atc::hw {
namespace {

using canopen::NmtCommand;
using canopen::NmtState;
using S = Ds402State;

constexpr std::uint8_t kNode = 2;

class SimulatedNodeTest : public ::testing::Test {
 protected:
  void Start(SimulatedDs402NodeOptions o = {}) {
    o.node_id = kNode;
    node_ = std::make_unique<SimulatedDs402Node>(bus_.CreateEndpoint("node"), o);
    node_->Start();
    ASSERT_TRUE(master_.WaitForBootUp(kNode, 0, 1.0));
  }
  std::uint32_t AbortOfWrite(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                             std::uint8_t size) {
    std::uint8_t d[4];
    canopen::PutU32(d, value);
    const SdoResult r = master_.Download(kNode, index, sub, d, size);
    return r.status == SdoStatus::kAbort ? r.abort_code : 0;
  }
  std::uint32_t AbortOfRead(std::uint16_t index, std::uint8_t sub) {
    std::uint8_t d[8];
    const SdoResult r = master_.Upload(kNode, index, sub, d, sizeof(d));
    return r.status == SdoStatus::kAbort ? r.abort_code : 0;
  }
  /// Waits (bounded) until the node has handled `n` SYNCs.
  bool WaitForSyncs(std::uint64_t n) {
    for (int i = 0; i < 1000 && node_->snapshot().syncs < n; ++i) endpoint_->WaitReadable(0.002);
    return node_->snapshot().syncs >= n;
  }
  S StateViaSdo() { return DecodeStatusword(master_.ReadU16(kNode, 0x6041, 0)); }
  void Controlword(std::uint16_t c) { master_.WriteU16(kNode, 0x6040, 0, c); }

  /// Makes the node operational with RPDO1 = cw + target, TPDO1 = sw + position (SYNC).
  void SetUpCsp() {
    testing::MapCspPdos(master_, kNode);
    master_.SendNmt(NmtCommand::kStart, kNode);
  }
  /// One cycle: RPDO, SYNC, wait for the TPDO; returns (statusword, position).
  std::pair<std::uint16_t, std::int32_t> Cycle(std::uint16_t cw, std::int32_t target) {
    EXPECT_TRUE(testing::CspCycle(master_, *endpoint_, kNode, cw, target));
    const auto& t = master_.node(kNode).tpdo[0];
    return {canopen::GetU16(&t.data[0]), static_cast<std::int32_t>(canopen::GetU32(&t.data[2]))};
  }

  InProcessCanBus bus_;
  std::unique_ptr<CanTransport> endpoint_{bus_.CreateEndpoint("master")};
  CanopenMaster master_{endpoint_.get(), CanopenMasterOptions{0.1, 2, 0.05, 0}};
  std::unique_ptr<SimulatedDs402Node> node_;
};

TEST_F(SimulatedNodeTest, ObjectDictionaryAborts) {
  Start();
  EXPECT_EQ(master_.ReadU32(kNode, 0x1000, 0), 0x00020192u);
  EXPECT_EQ(AbortOfRead(0x1234, 0), canopen::kSdoAbortNoObject);
  EXPECT_EQ(AbortOfRead(0x1018, 9), canopen::kSdoAbortNoSubindex);
  EXPECT_EQ(AbortOfWrite(0x6041, 0, 0, 2), canopen::kSdoAbortReadOnly);
  EXPECT_EQ(AbortOfWrite(0x6040, 0, 6, 4), canopen::kSdoAbortLengthHigh);
  EXPECT_EQ(AbortOfWrite(0x607A, 0, 6, 2), canopen::kSdoAbortLengthLow);
  EXPECT_EQ(AbortOfWrite(0x6060, 0, 99, 1), canopen::kSdoAbortInvalidValue);
  EXPECT_EQ(AbortOfWrite(0x60C2, 2, 5, 1), canopen::kSdoAbortInvalidValue);
  EXPECT_EQ(AbortOfWrite(0x1008, 0, 0, 4), canopen::kSdoAbortReadOnly);
  EXPECT_EQ(master_.ReadString(kNode, 0x1008, 0), "ATC simulated Technosoft drive");
  master_.WriteI8(kNode, 0x6060, 0, 8);
  EXPECT_EQ(master_.ReadI8(kNode, 0x6061, 0), 8);
  master_.WriteU8(kNode, 0x60C2, 1, 1);
  master_.WriteI8(kNode, 0x60C2, 2, -3);
  EXPECT_EQ(node_->snapshot().interpolation_period_value, 1);
  EXPECT_EQ(node_->snapshot().interpolation_period_index, -3);
}

TEST_F(SimulatedNodeTest, SyncCounterIsEchoedAndAFeedbackLagDelaysTheSyncTpdos) {
  Start();
  // TPDO3: the echo object, every 4th SYNC.
  master_.ConfigurePdo(kNode, PdoConfig{false, 3, true, 0, 4, 0, 0, 0, {{0x2F00, 0, 8}}});
  SetUpCsp();
  /// Sends SYNC `counter`, waits for its TPDO1 (and TPDO3 when one is due).
  auto sync = [&](std::uint8_t counter, bool echo_due) {
    const std::uint64_t t1 = master_.node(kNode).tpdo[0].count;
    const std::uint64_t t3 = master_.node(kNode).tpdo[2].count;
    master_.SendSync(counter);
    for (int i = 0; i < 1000; ++i) {
      const auto& m = master_.node(kNode);
      if (m.tpdo[0].count > t1 && (!echo_due || m.tpdo[2].count > t3)) break;
      endpoint_->WaitReadable(0.002);
      master_.Poll();
    }
    return master_.node(kNode).tpdo[2].count - t3;
  };
  std::vector<int> echoes;
  for (std::uint8_t c = 1; c <= 12; ++c) {
    if (sync(c, c % 4 == 0) > 0) echoes.push_back(master_.node(kNode).tpdo[2].data[0]);
  }
  // The echo of a SYNC is that SYNC's counter; TPDO3 follows its TPDO1.
  EXPECT_EQ(echoes, (std::vector<int>{4, 8, 12}));
  EXPECT_EQ(master_.node(kNode).tpdo[2].dlc, 1);
  EXPECT_EQ(master_.node(kNode).tpdo[2].tpdo1_count, master_.node(kNode).tpdo[0].count);
  // Lag 2: after the next SYNC (no answer yet, the queue fills), each SYNC is
  // answered by the TPDOs built two SYNCs before.
  node_->SetFeedbackLag(2);
  const std::uint64_t syncs = node_->snapshot().syncs;
  const std::uint64_t t1 = master_.node(kNode).tpdo[0].count;
  master_.SendSync(13);
  master_.SendSync(14);
  ASSERT_TRUE(WaitForSyncs(syncs + 2));
  master_.Listen(0.01);
  EXPECT_EQ(master_.node(kNode).tpdo[0].count, t1);  // Two SYNCs without answer ...
  std::vector<int> late;
  for (std::uint8_t c = 15; c <= 24; ++c) {
    if (sync(c, c % 4 == 2) > 0) late.push_back(master_.node(kNode).tpdo[2].data[0]);
  }
  // ... then one answer per SYNC, the echo 2 behind the SYNC it came after.
  EXPECT_EQ(master_.node(kNode).tpdo[0].count, t1 + 10);
  EXPECT_EQ(late, (std::vector<int>{16, 20}));
  EXPECT_THROW(node_->SetFeedbackLag(-1), atc::Error);
}

TEST_F(SimulatedNodeTest, StateMachineThroughTheControlword) {
  Start();
  EXPECT_EQ(StateViaSdo(), S::kSwitchOnDisabled);
  Controlword(controlword::kSwitchOn);  // Not allowed from Switch On Disabled: no change.
  EXPECT_EQ(StateViaSdo(), S::kSwitchOnDisabled);
  Controlword(controlword::kShutdown);
  EXPECT_EQ(StateViaSdo(), S::kReadyToSwitchOn);
  Controlword(controlword::kSwitchOn);
  EXPECT_EQ(StateViaSdo(), S::kSwitchedOn);
  Controlword(controlword::kEnableOperation);
  EXPECT_EQ(StateViaSdo(), S::kOperationEnabled);
  Controlword(controlword::kShutdown);  // Transition 8.
  EXPECT_EQ(StateViaSdo(), S::kReadyToSwitchOn);
  Controlword(controlword::kDisableVoltage);
  EXPECT_EQ(StateViaSdo(), S::kSwitchOnDisabled);
}

TEST_F(SimulatedNodeTest, QuickStopOptionStaysInQuickStopActive) {
  SimulatedDs402NodeOptions o;
  o.quick_stop_option = 6;
  Start(o);
  SetUpCsp();
  std::int32_t pos = 0;
  for (std::uint16_t c : {controlword::kShutdown, controlword::kSwitchOn,
                          controlword::kEnableOperation, controlword::kEnableOperation}) {
    pos = Cycle(c, 0).second;
  }
  EXPECT_EQ(DecodeStatusword(Cycle(controlword::kEnableOperation, pos).first),
            S::kOperationEnabled);
  EXPECT_EQ(DecodeStatusword(Cycle(controlword::kQuickStop, pos).first), S::kQuickStopActive);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(DecodeStatusword(Cycle(controlword::kQuickStop, pos).first), S::kQuickStopActive);
  }
  // Transition 16 is allowed with options 5..8.
  EXPECT_EQ(DecodeStatusword(Cycle(controlword::kEnableOperation, pos).first),
            S::kOperationEnabled);
}

TEST_F(SimulatedNodeTest, QuickStopOptionEndsInSwitchOnDisabled) {
  SimulatedDs402NodeOptions o;
  o.quick_stop_option = 2;
  o.statusword_quick_stop_bit = true;
  Start(o);
  SetUpCsp();
  for (std::uint16_t c :
       {controlword::kShutdown, controlword::kSwitchOn, controlword::kEnableOperation}) {
    Cycle(c, 0);
  }
  // Move, then quick-stop while moving: the drive brakes, then disables itself.
  // Accelerate within the model's 5.4e5 counts/s^2 to 20 counts per cycle.
  std::int32_t target = 0;
  for (int i = 0; i < 80; ++i) {
    target += std::min(20, i / 2);
    Cycle(controlword::kEnableOperation, target);
  }
  ASSERT_GT(node_->snapshot().velocity_counts_per_s, 15000.0);
  S s = S::kUnknown;
  std::uint16_t sw = 0;
  int cycles = 0;
  do {
    sw = Cycle(controlword::kQuickStop, target).first;
    s = DecodeStatusword(sw);
    ++cycles;
  } while (s == S::kQuickStopActive && cycles < 100);
  EXPECT_EQ(s, S::kSwitchOnDisabled)
      << "last EMCY 0x" << std::hex << node_->snapshot().last_emcy_code;
  EXPECT_NE(sw & 0x20, 0);  // This drive reports bit 5 set in Switch On Disabled.
  EXPECT_EQ(node_->snapshot().velocity_counts_per_s, 0.0);
}

TEST_F(SimulatedNodeTest, CspFollowsTargetsPerSyncAndRecordsTheFirstTarget) {
  SimulatedDs402NodeOptions o;
  o.initial_position_counts = 1234;
  Start(o);
  SetUpCsp();
  std::int32_t pos = 0;
  for (std::uint16_t c : {controlword::kShutdown, controlword::kSwitchOn})
    pos = Cycle(c, 1234).second;
  EXPECT_EQ(pos, 1234);
  const auto enabled = Cycle(controlword::kEnableOperation, 1234);
  EXPECT_EQ(DecodeStatusword(enabled.first), S::kOperationEnabled);
  const SimulatedNodeSnapshot s = node_->snapshot();
  ASSERT_TRUE(s.has_first_enabled_target);
  EXPECT_EQ(s.first_enabled_target_counts, 1234);
  EXPECT_EQ(s.position_at_enable_counts, 1234);
  // Targets are followed within the lag of the motor model.
  std::int32_t target = 1234;
  for (int i = 0; i < 200; ++i) {
    target += 10;
    pos = Cycle(controlword::kEnableOperation, target).second;
  }
  EXPECT_NEAR(pos, target, 15);
  EXPECT_GE(node_->snapshot().syncs, 203u);
}

TEST_F(SimulatedNodeTest, FollowingErrorRaisesEmcy8611) {
  Start();
  SetUpCsp();
  for (std::uint16_t c :
       {controlword::kShutdown, controlword::kSwitchOn, controlword::kEnableOperation}) {
    Cycle(c, 0);
  }
  // A jump far beyond the following-error window (267 counts by default).
  const auto r = Cycle(controlword::kEnableOperation, 100000);
  master_.Listen(0.01);
  const S s = DecodeStatusword(Cycle(controlword::kEnableOperation, 100000).first);
  EXPECT_TRUE(s == S::kFault || s == S::kFaultReactionActive) << ToString(s);
  (void)r;
  canopen::EmcyMessage m;
  ASSERT_TRUE(master_.PopEmcy(kNode, &m));
  EXPECT_EQ(m.code, 0x8611);
}

TEST_F(SimulatedNodeTest, InjectedFaultSendsEmcyAndResetsOnlyOnARisingEdge) {
  Start();
  node_->InjectFault(0x3210, /*persistent=*/true);
  for (int i = 0; i < 100 && StateViaSdo() != S::kFault; ++i) master_.Listen(0.002);
  EXPECT_EQ(StateViaSdo(), S::kFault);
  canopen::EmcyMessage m;
  ASSERT_TRUE(master_.PopEmcy(kNode, &m));
  EXPECT_EQ(m.code, 0x3210);
  EXPECT_EQ(master_.ReadU8(kNode, 0x1001, 0) & 0x05, 0x05);  // Generic + voltage.
  // Persistent: the edge is ignored while the condition lasts.
  Controlword(0x0000);
  Controlword(controlword::kFaultReset);
  EXPECT_EQ(StateViaSdo(), S::kFault);
  node_->ClearFaultCondition();
  master_.Listen(0.01);
  // Holding bit 7 high is not an edge.
  Controlword(controlword::kFaultReset);
  EXPECT_EQ(StateViaSdo(), S::kFault);
  Controlword(0x0000);
  Controlword(controlword::kFaultReset);
  EXPECT_EQ(StateViaSdo(), S::kSwitchOnDisabled);
  EXPECT_EQ(node_->snapshot().fault_resets, 1u);
  // An "error reset" EMCY (code 0) follows the reset.
  master_.Listen(0.01);
  ASSERT_TRUE(master_.PopEmcy(kNode, &m));
  EXPECT_EQ(m.code, 0x0000);
}

TEST_F(SimulatedNodeTest, DefaultTpdo2FloodsUntilDisabled) {
  Start();
  master_.SendNmt(NmtCommand::kStart, kNode);
  master_.Listen(0.06);
  EXPECT_GE(master_.node(kNode).tpdo[1].count, 3u);  // 10 ms event timer.
  PdoConfig off;
  off.number = 2;
  off.enabled = false;
  master_.ConfigurePdo(kNode, off);
  const std::uint64_t n = master_.node(kNode).tpdo[1].count;
  master_.Listen(0.05);
  EXPECT_EQ(master_.node(kNode).tpdo[1].count, n);
}

TEST_F(SimulatedNodeTest, PowerCycleRestoresDefaultsAndSendsBootUp) {
  Start();
  master_.WriteU16(kNode, 0x1017, 0, 50);
  master_.WriteI8(kNode, 0x6060, 0, 8);
  const std::uint64_t boots = master_.node(kNode).boot_ups;
  node_->PowerCycle();
  ASSERT_TRUE(master_.WaitForBootUp(kNode, boots, 1.0));
  EXPECT_EQ(master_.ReadU16(kNode, 0x1017, 0), 0);
  EXPECT_EQ(master_.ReadI8(kNode, 0x6061, 0), 0);
  EXPECT_EQ(node_->snapshot().nmt_state, NmtState::kPreOperational);
}

TEST_F(SimulatedNodeTest, MutedNodeIsSilent) {
  Start();
  node_->SetMuted(true);
  std::uint8_t d[4];
  EXPECT_EQ(master_.Upload(kNode, 0x1000, 0, d, 4).status, SdoStatus::kTimeout);
  node_->SetMuted(false);
  EXPECT_EQ(master_.ReadU32(kNode, 0x1000, 0), 0x00020192u);
}

TEST_F(SimulatedNodeTest, DigitalInputsSeeTheWiredOutputAndStuckOutputsKeepTheirLevel) {
  SimulatedDs402NodeOptions o;
  o.loopback_output_bit = 16;
  o.loopback_input_bit = 20;
  Start(o);
  SetUpCsp();
  // TPDO2 answering every 2nd SYNC: outputs object and inputs.
  master_.ConfigurePdo(
      kNode, PdoConfig{false, 2, true, 0, 2, 0, 0, 0, {{0x60FE, 1, 32}, {0x60FD, 0, 32}}});
  master_.WriteU32(kNode, 0x60FE, 2, 1u << 16);
  auto sample = [&](std::uint32_t* outputs, std::uint32_t* inputs) {
    const std::uint64_t before = master_.node(kNode).tpdo[1].count;
    for (int k = 0; k < 2; ++k) Cycle(0x06, 0);
    for (int i = 0; i < 500 && master_.node(kNode).tpdo[1].count == before; ++i) {
      endpoint_->WaitReadable(0.002);
      master_.Poll();
    }
    ASSERT_EQ(master_.node(kNode).tpdo[1].count, before + 1);  // One per 2 SYNCs.
    *outputs = canopen::GetU32(&master_.node(kNode).tpdo[1].data[0]);
    *inputs = canopen::GetU32(&master_.node(kNode).tpdo[1].data[4]);
  };
  std::uint32_t out = 0, in = 0;
  master_.WriteU32(kNode, 0x60FE, 1, 1u << 16);
  sample(&out, &in);
  EXPECT_EQ(out, 1u << 16);
  EXPECT_EQ(in, 1u << 20);
  EXPECT_EQ(master_.ReadU32(kNode, 0x60FD, 0), 1u << 20);
  // Stuck: neither a write nor a quick stop changes the pins.
  node_->StickOutputs(true);
  master_.WriteU32(kNode, 0x60FE, 1, 0);
  sample(&out, &in);
  EXPECT_EQ(out, 1u << 16);
  EXPECT_EQ(in, 1u << 20);
  EXPECT_EQ(node_->snapshot().digital_outputs, 1u << 16);
  node_->StickOutputs(false);
  master_.WriteU32(kNode, 0x60FE, 1, 0);
  sample(&out, &in);
  EXPECT_EQ(out, 0u);
  EXPECT_EQ(in, 0u);
  EXPECT_EQ(AbortOfWrite(0x60FD, 0, 1, 4), canopen::kSdoAbortReadOnly);
}

TEST(SimulatedNodeOptions, ForAxisConvertsMillimetres) {
  AxisScaling s;
  const auto o = SimulatedDs402NodeOptions::ForAxis(3, s, {0.002, 877.5, 2e4}, 1.5);
  EXPECT_EQ(o.node_id, 3);
  EXPECT_NEAR(o.dynamics.max_velocity, 877.5 * 2000 / 75, 1e-9);
  EXPECT_EQ(o.initial_position_counts, 40);
  SimulatedDs402NodeOptions bad;
  bad.node_id = 0;
  EXPECT_THROW(bad.Validate(), atc::Error);
}

}  // namespace
}  // namespace atc::hw
