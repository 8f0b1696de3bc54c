// The drives supervise the master: the master's heartbeat producer, and the
// simulated drive's consumer heartbeat (0x1016) with its abort connection
// reaction (0x6007), timed on the drive's own (manual) clock.
#include <atomic>
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/hw/canopen_master.h"
#include "atc/hw/inprocess_can_bus.h"
#include "atc/hw/simulated_ds402_node.h"

#include "hw/csp_pdo_helpers.h"
#include "hw/fake_responder.h"

namespace atc::hw {
namespace {

using canopen::NmtCommand;
using canopen::NmtState;
using S = Ds402State;

constexpr std::uint8_t kNode = 2;
constexpr std::uint8_t kMaster = 127;
constexpr std::uint32_t kSpindleBit = 1u << 16;

TEST(MasterHeartbeat, ProducedFromPollAtItsPeriod) {
  InProcessCanBus bus;
  testing::FakeResponder monitor(bus.CreateEndpoint("monitor"), nullptr);
  auto endpoint = bus.CreateEndpoint("master");
  CanopenMaster master(endpoint.get());
  EXPECT_THROW(master.ProduceHeartbeat(0, 0.01), atc::Error);
  EXPECT_THROW(master.ProduceHeartbeat(128, 0.01), atc::Error);
  EXPECT_THROW(master.ProduceHeartbeat(kMaster, -1.0), atc::Error);
  master.Poll();
  EXPECT_EQ(master.heartbeats_sent(), 0u);  // Off until asked for.
  master.ProduceHeartbeat(kMaster, 10.0);   // Long period: exactly one within this test.
  master.Poll();
  master.Poll();
  EXPECT_EQ(master.heartbeats_sent(), 1u);
  ASSERT_TRUE(monitor.WaitFor([](const std::vector<CanFrame>& fs) { return !fs.empty(); }));
  const std::vector<CanFrame> hb = monitor.FramesWithId(0x700 + kMaster);
  ASSERT_EQ(hb.size(), 1u);
  EXPECT_EQ(hb[0].dlc, 1);
  EXPECT_EQ(hb[0].data[0], 0x05);  // Operational.
  // Not while sending is closed after a bus-off.
  master.ProduceHeartbeat(kMaster, 0.001);
  bus.InjectBusOff("master");
  for (int i = 0; i < 20; ++i) {
    endpoint->WaitReadable(0.001);
    master.Poll();
  }
  EXPECT_TRUE(master.bus_off());
  const std::uint64_t sent = master.heartbeats_sent();
  for (int i = 0; i < 5; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    master.Poll();
  }
  EXPECT_EQ(master.heartbeats_sent(), sent);
}

/// A drive on a manual clock: every time below is the drive's simulated time.
class ConsumerHeartbeatTest : public ::testing::Test {
 protected:
  void Start(std::int16_t abort_option) {
    SimulatedDs402NodeOptions o;
    o.node_id = kNode;
    o.boot_time_s = 0.0;
    o.clock = [this] { return clock_.load(); };
    node_ = std::make_unique<SimulatedDs402Node>(bus_.CreateEndpoint("node"), o);
    node_->Start();
    ASSERT_TRUE(master_.WaitForBootUp(kNode, 0, 1.0));
    testing::MapCspPdos(master_, kNode);
    master_.WriteI16(kNode, 0x6007, 0, abort_option);
    master_.WriteI16(kNode, 0x605A, 0, 2);
    master_.WriteU32(kNode, 0x6085, 0, kDecel);
    master_.WriteU32(kNode, 0x60FE, 2, kSpindleBit);
    master_.WriteU32(kNode, 0x60FE, 1, kSpindleBit);
    master_.WriteU32(kNode, 0x1016, 1, (std::uint32_t{kMaster} << 16) | 100);  // 100 ms.
    EXPECT_EQ(master_.ReadU32(kNode, 0x1016, 1), (std::uint32_t{kMaster} << 16) | 100);
    master_.SendNmt(NmtCommand::kStart, kNode);
    for (std::uint16_t c :
         {controlword::kShutdown, controlword::kSwitchOn, controlword::kEnableOperation}) {
      Cycle(c, 0);
    }
    // Accelerate to 20 counts per SYNC (20000 counts/s).
    for (int i = 0; i < 80; ++i) {
      target_ += std::min(20, i / 2);
      Cycle(controlword::kEnableOperation, target_);
    }
  }
  void Cycle(std::uint16_t cw, std::int32_t target) {
    ASSERT_TRUE(testing::CspCycle(master_, *endpoint_, kNode, cw, target));
  }
  /// Sets the drive's clock and waits until its timers ran at that time.
  SimulatedNodeSnapshot AdvanceTo(double t) {
    clock_.store(t);
    SimulatedNodeSnapshot s = node_->snapshot();
    for (int i = 0; i < 5000 && s.clock_s < t; ++i) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      s = node_->snapshot();
    }
    EXPECT_GE(s.clock_s, t);
    return s;
  }
  void SendMasterHeartbeat() {
    const std::uint64_t before = node_->snapshot().frames_received;
    endpoint_->Send(canopen::EncodeHeartbeat(kMaster, NmtState::kOperational));
    for (int i = 0; i < 5000 && node_->snapshot().frames_received == before; ++i) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }

  static constexpr std::uint32_t kDecel = 400000;  // counts/s^2: 50 ms from 20000 counts/s.
  std::atomic<double> clock_{100.0};
  InProcessCanBus bus_;
  std::unique_ptr<CanTransport> endpoint_{bus_.CreateEndpoint("master")};
  CanopenMaster master_{endpoint_.get(), CanopenMasterOptions{0.1, 2, 0.05, 0}};
  std::unique_ptr<SimulatedDs402Node> node_;
  std::int32_t target_{0};
};

TEST_F(ConsumerHeartbeatTest, HungMasterQuickStopsTheDriveAndDropsItsOutputsInTime) {
  Start(3);
  SimulatedNodeSnapshot s = node_->snapshot();
  ASSERT_EQ(s.state, S::kOperationEnabled);
  ASSERT_EQ(s.digital_outputs, kSpindleBit);
  const double v0 = s.velocity_counts_per_s;
  ASSERT_GT(v0, 15000.0);
  // CiA 301: no supervision before the first heartbeat.
  s = AdvanceTo(100.5);
  EXPECT_FALSE(s.master_supervised);
  EXPECT_EQ(s.state, S::kOperationEnabled);
  SendMasterHeartbeat();
  s = node_->snapshot();
  ASSERT_TRUE(s.master_supervised);
  EXPECT_DOUBLE_EQ(s.master_heartbeat_s, 100.5);
  // The master hangs: no more heartbeats (nor SYNCs). At the consumer time the
  // drive still runs ...
  s = AdvanceTo(100.6);
  EXPECT_EQ(s.state, S::kOperationEnabled);
  EXPECT_EQ(s.master_losses, 0u);
  EXPECT_EQ(s.digital_outputs, kSpindleBit);
  // ... and 1 ms later it reacts: EMCY 0x8130, quick stop, outputs off.
  s = AdvanceTo(100.601);
  EXPECT_EQ(s.master_losses, 1u);
  EXPECT_DOUBLE_EQ(s.master_lost_s, 100.601);
  EXPECT_EQ(s.last_emcy_code, 0x8130);
  EXPECT_TRUE(s.state == S::kQuickStopActive || s.state == S::kSwitchOnDisabled)
      << ToString(s.state);
  EXPECT_EQ(s.digital_outputs, 0u);
  // It brakes on its own clock at 0x6085 and ends in Switch On Disabled (0x605A = 2).
  double t = 100.601;
  while (s.state == S::kQuickStopActive && t < 101.0) {
    t += 0.001;
    s = AdvanceTo(t);
  }
  EXPECT_EQ(s.state, S::kSwitchOnDisabled);
  EXPECT_EQ(s.velocity_counts_per_s, 0.0);
  // Standstill within the consumer time, one tick and the braking time v0 / 0x6085.
  EXPECT_LE(s.state_entered_s - 100.5, 0.1 + 0.001 + v0 / kDecel + 0.001);
  // Braking took the ramp, not an instant stop.
  EXPECT_GE(s.state_entered_s - 100.601, v0 / kDecel - 0.002);
}

TEST_F(ConsumerHeartbeatTest, AbortOptionDisableVoltageSwitchesOffAtOnce) {
  Start(2);
  AdvanceTo(100.0);
  SendMasterHeartbeat();
  SimulatedNodeSnapshot s = AdvanceTo(100.101);
  EXPECT_EQ(s.master_losses, 1u);
  EXPECT_EQ(s.state, S::kSwitchOnDisabled);
  EXPECT_EQ(s.velocity_counts_per_s, 0.0);
  EXPECT_EQ(s.digital_outputs, 0u);
}

TEST_F(ConsumerHeartbeatTest, AbortOptionNoneLeavesTheDriveEnabled) {
  // Why the stage refuses 0x6007 = 0: the drive notices, reports and keeps going.
  Start(0);
  AdvanceTo(100.0);
  SendMasterHeartbeat();
  SimulatedNodeSnapshot s = AdvanceTo(100.2);
  EXPECT_EQ(s.master_losses, 1u);
  EXPECT_EQ(s.last_emcy_code, 0x8130);
  EXPECT_EQ(s.state, S::kOperationEnabled);
  // Outputs drop on any loss of the master, whatever 0x6007 says.
  EXPECT_EQ(s.digital_outputs, 0u);
}

TEST_F(ConsumerHeartbeatTest, StopObjectsRefuseValuesOutsideTheirRange) {
  Start(3);
  auto abort_of = [this](std::uint16_t index, std::int16_t v) {
    std::uint8_t d[2];
    canopen::PutU16(d, static_cast<std::uint16_t>(v));
    const SdoResult r = master_.Download(kNode, index, 0, d, 2);
    return r.status == SdoStatus::kAbort ? r.abort_code : 0u;
  };
  EXPECT_EQ(abort_of(0x6007, 4), canopen::kSdoAbortInvalidValue);
  EXPECT_EQ(abort_of(0x605B, 2), canopen::kSdoAbortInvalidValue);
  EXPECT_EQ(abort_of(0x605C, -1), canopen::kSdoAbortInvalidValue);
  EXPECT_EQ(abort_of(0x605E, 3), canopen::kSdoAbortInvalidValue);
  EXPECT_EQ(abort_of(0x605E, 1), 0u);
  EXPECT_EQ(master_.ReadU16(kNode, 0x605E, 0), 1);
}

}  // namespace
}  // namespace atc::hw
