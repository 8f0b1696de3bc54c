// The SYNC of TechnosoftStage goes out at a fixed phase of the loop's tick,
// whatever the tick computes. The master's transport is wrapped so that every
// frame it sends is stamped with a test clock: the clock stands at the tick's
// start during Read, advances by the tick's compute time (which varies by a
// factor of 18 between ticks), and stands at the compute's end during Write.
// With the SYNC sent from Write its offset from the tick start would be the
// compute time; sent from Read it is 0 in every tick. Three simulated drives
// on the in-process bus answer the frames.
#include <algorithm>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "atc/hw/canopen_codec.h"
#include "atc/hw/inprocess_can_bus.h"
#include "atc/hw/simulated_ds402_node.h"
#include "atc/hw/technosoft_stage.h"

namespace atc::hw {
namespace {

using pipeline::HwStatus;
using pipeline::JointState;

const Eigen::Vector3d kStart(1.0, -2.0, 3.5);
constexpr double kPeriod = 0.001;

/// The test clock: which tick, and how far into it (exact, no rounding).
struct TestClock {
  int tick{-1};
  double offset_s{0.0};
};

struct SentFrame {
  TestClock at;  ///< Test clock when the stage sent it.
  CanFrame frame;
};

/// Forwards everything to `inner`; records each sent frame with the test clock.
class ClockedTransport final : public CanTransport {
 public:
  ClockedTransport(std::unique_ptr<CanTransport> inner, const TestClock* clock,
                   std::vector<SentFrame>* log)
      : inner_(std::move(inner)), clock_(clock), log_(log) {}
  std::string Describe() const override { return inner_->Describe(); }
  CanIoStatus Send(const CanFrame& frame) noexcept override {
    const CanIoStatus s = inner_->Send(frame);
    if (s == CanIoStatus::kOk && recording) log_->push_back({*clock_, frame});
    return s;
  }
  CanIoStatus Receive(CanFrame* frame) noexcept override { return inner_->Receive(frame); }
  bool WaitReadable(double timeout_s) noexcept override { return inner_->WaitReadable(timeout_s); }
  bool FlushTx() noexcept override { return inner_->FlushTx(); }
  bool Restart() noexcept override { return inner_->Restart(); }
  CanBusState bus_state() const noexcept override { return inner_->bus_state(); }
  bool sending_closed() const noexcept override { return inner_->sending_closed(); }
  CanTransportStats stats() const noexcept override { return inner_->stats(); }
  void SetFilters(const std::vector<CanFilter>& filters) override { inner_->SetFilters(filters); }
  bool recording{false};  ///< Only the ticks under test are logged.

 private:
  std::unique_ptr<CanTransport> inner_;
  const TestClock* clock_;
  std::vector<SentFrame>* log_;
};

class SyncPhaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    TechnosoftStageOptions o;
    // The default drive heartbeat (100 ms): with the spindle output and the
    // SYNC counter echo the bus is at 79.8 %, no room for faster heartbeats.
    o.heartbeat_timeout_s = 0.5;  // Generous against scheduling stalls of a loaded CI machine.
    o.drive_heartbeat_timeout_s = 0.5;
    o.boot_timeout_s = 1.0;
    o.master.sdo_timeout_s = 0.1;
    o.spindle.enabled = true;
    o.spindle.node = 1;
    o.spindle.bit = 16;
    bus_ = std::make_unique<InProcessCanBus>();
    for (int i = 0; i < 3; ++i) {
      const auto k = static_cast<std::size_t>(i);
      nodes_.push_back(std::make_unique<SimulatedDs402Node>(
          bus_->CreateEndpoint("node" + std::to_string(i)),
          SimulatedDs402NodeOptions::ForAxis(o.node_ids[k], o.scaling[k], {0.002, 877.5, 2.0e4},
                                             kStart[i])));
      nodes_.back()->Start();
    }
    auto t = std::make_unique<ClockedTransport>(bus_->CreateEndpoint("master"), &clock_, &log_);
    transport_ = t.get();
    stage_ = std::make_unique<TechnosoftStage>(std::move(t), o);
    ASSERT_NO_THROW(stage_->Configure());
    ASSERT_NO_THROW(stage_->Activate());
  }

  void TearDown() override { stage_.reset(); }

  /// Read at the start of tick `k` (test clock {k, 0}): repeated at the same
  /// instant, at most `max_polls` times, until the drives' answers are in, as
  /// a loop that waits for the bus would.
  HwStatus ReadAtTickStart(int k, JointState* js, int max_polls = 500) {
    clock_ = {k, 0.0};
    HwStatus r = HwStatus::kNoData;
    for (int i = 0; i < max_polls && r == HwStatus::kNoData; ++i) {
      r = stage_->Read(kPeriod * k, js);
      if (r == HwStatus::kNoData) stage_->master().transport().WaitReadable(0.0001);
    }
    return r;
  }

  /// One pipeline tick at the test clock: Read at the tick's start (see
  /// ReadAtTickStart), the compute, then Write.
  HwStatus Tick(int k, double compute_s, const Eigen::Vector3d& setpoint, double rpm) {
    JointState js;
    const HwStatus r = ReadAtTickStart(k, &js);
    clock_.offset_s = compute_s;
    stage_->Write(kPeriod * k, setpoint, rpm);
    return r;
  }

  std::unique_ptr<InProcessCanBus> bus_;
  std::vector<std::unique_ptr<SimulatedDs402Node>> nodes_;
  ClockedTransport* transport_{nullptr};
  std::unique_ptr<TechnosoftStage> stage_;
  TestClock clock_{};
  std::vector<SentFrame> log_;
};

TEST_F(SyncPhaseTest, SyncAtTheTickStartWhateverTheComputeTimeAndSpindleInTheTick) {
  constexpr int kTicks = 200;
  // The compute time alternates between 5 % and 90 % of the period, with a
  // slower drift on top (a sweep that finds contacts in some ticks only).
  std::vector<double> compute(kTicks);
  for (int k = 0; k < kTicks; ++k) {
    compute[static_cast<std::size_t>(k)] =
        kPeriod * ((k % 2 == 0 ? 0.05 : 0.9) - 0.04 * ((k / 7) % 2));
  }
  transport_->recording = true;
  for (int k = 0; k < kTicks; ++k) {
    // Spindle on for ticks 50..149, then off (the safe state's decision).
    const double rpm = (k >= 50 && k < 150) ? 20000.0 : 0.0;
    ASSERT_EQ(Tick(k, compute[static_cast<std::size_t>(k)],
                   kStart + Eigen::Vector3d(0.002 * k, 0.0, -0.001 * k), rpm),
              HwStatus::kOk)
        << k << ": " << stage_->fault_reason();
  }
  transport_->recording = false;
  ASSERT_EQ(stage_->latched_faults(), 0u) << stage_->fault_reason();

  // Per tick: the SYNC offsets, the RPDO1 offsets, the spindle RPDO2 values.
  std::vector<std::vector<double>> syncs(kTicks), rpdo1(kTicks);
  std::vector<std::vector<std::uint32_t>> spindle(kTicks);
  for (const SentFrame& s : log_) {
    const int k = s.at.tick;
    ASSERT_GE(k, 0);
    ASSERT_LT(k, kTicks);
    const double offset = s.at.offset_s;
    const auto i = static_cast<std::size_t>(k);
    if (s.frame.id == 0x080) syncs[i].push_back(offset);
    if (s.frame.id >= 0x201 && s.frame.id <= 0x203) rpdo1[i].push_back(offset);
    if (s.frame.id == 0x301) spindle[i].push_back(canopen::GetU32(s.frame.data.data()));
  }
  double sync_min = 1.0, sync_max = -1.0;
  std::size_t spindle_on_frames = 0;
  for (int k = 0; k < kTicks; ++k) {
    const auto i = static_cast<std::size_t>(k);
    SCOPED_TRACE(k);
    // Exactly one SYNC per tick, although Read may run several times.
    ASSERT_EQ(syncs[i].size(), k == 0 ? 0u : 1u);  // Tick 0's SYNC went out in Activate.
    if (k > 0) {
      sync_min = std::min(sync_min, syncs[i][0]);
      sync_max = std::max(sync_max, syncs[i][0]);
    }
    // The setpoints leave after the compute (so the clock instrumentation
    // would show a SYNC sent with them), the spindle output with them.
    ASSERT_EQ(rpdo1[i].size(), 3u);
    for (double o : rpdo1[i]) EXPECT_DOUBLE_EQ(o, compute[i]);
    // On only while commanded (at the refresh slots); off in the tick of the decision.
    for (std::uint32_t v : spindle[i]) EXPECT_EQ(v, (k >= 50 && k < 150) ? 1u << 16 : 0u);
    if (k >= 50 && k < 150) spindle_on_frames += spindle[i].size();
  }
  EXPECT_GE(spindle_on_frames, 9u);  // 100 ticks, refreshed every 10.
  ASSERT_EQ(spindle[150].size(), 1u);
  EXPECT_EQ(spindle[150][0], 0u);
  const auto [cmin, cmax] = std::minmax_element(compute.begin(), compute.end());
  EXPECT_GT(*cmax - *cmin, 0.8 * kPeriod);  // The compute time varies strongly ...
  EXPECT_EQ(sync_max - sync_min, 0.0);      // ... the SYNC's phase not at all.
  EXPECT_EQ(sync_min, 0.0);
}

TEST_F(SyncPhaseTest, TargetsOfAWriteApplyAtTheNextTicksSyncAndFeedbackIsStampedWithItsSync) {
  // Move node 1 by one step per tick; its feedback, stamped with the SYNC it
  // answers, lags the command by the SYNC delay and the motor's response.
  double stamp_max_age = 0.0;
  for (int k = 0; k < 100; ++k) {
    const double start = kPeriod * k;
    JointState js;
    const HwStatus r = ReadAtTickStart(k, &js);
    ASSERT_EQ(r, HwStatus::kOk) << k;
    if (k > 2) {
      // The answer to this tick's SYNC (stamp = start) or to the previous one.
      EXPECT_LE(js.stamp_s, start) << k;
      stamp_max_age = std::max(stamp_max_age, start - js.stamp_s);
    }
    clock_.offset_s = 0.3 * kPeriod;
    stage_->Write(start, kStart + Eigen::Vector3d(0.01 * k, 0.0, 0.0), 0.0);
  }
  EXPECT_LE(stamp_max_age, kPeriod + 1e-12);
  // Applied at a later SYNC, nothing was lost: the drive reaches the last target.
  const Eigen::Vector3d last = stage_->commanded_mm();
  for (int k = 100; k < 200; ++k) Tick(k, 0.3 * kPeriod, last, 0.0);
  const AxisScaling sc;
  EXPECT_NEAR(sc.CountsToMm(nodes_[0]->snapshot().position_counts), last[0],
              1.0 / sc.counts_per_mm());
}

TEST_F(SyncPhaseTest, LateAnswersAreStampedWithTheSyncTheyAnswer) {
  // Every drive answers each SYNC only after the next SYNC went out (the
  // case of a TPDO that arrives after the master's next SYNC). Counting
  // "the SYNC before the arrival" would stamp it one period too fresh.
  for (auto& n : nodes_) n->SetFeedbackLag(1);
  int checked = 0;
  for (int k = 0; k < 120; ++k) {
    const double start = kPeriod * k;
    JointState js;
    const HwStatus r = ReadAtTickStart(k, &js);
    ASSERT_EQ(r, HwStatus::kOk) << k << ": " << stage_->fault_reason();
    if (k > 3) {
      // This tick's SYNC is number sync_count(); each axis answers the one before.
      for (int a = 0; a < 3; ++a) {
        EXPECT_EQ(stage_->answered_sync(a), static_cast<std::int64_t>(stage_->sync_count()) - 1)
            << k << " axis " << a;
      }
      EXPECT_NEAR(js.stamp_s, start - kPeriod, 1e-12) << k;
      ++checked;
    }
    stage_->Write(start, kStart + Eigen::Vector3d(0.01 * k, 0.0, 0.0), 0.0);
  }
  EXPECT_EQ(checked, 116);
  // A lag of one SYNC is within max_feedback_lag_syncs: measured, not a fault.
  for (int a = 0; a < 3; ++a) {
    EXPECT_GE(stage_->sync_echoes(a), 5u) << a;
    EXPECT_EQ(stage_->feedback_lag(a), 1) << a;
  }
  EXPECT_EQ(stage_->latched_faults(), 0u) << stage_->fault_reason();
}

TEST_F(SyncPhaseTest, FeedbackSeveralSyncsOldIsDetectedByTheSyncCounterEcho) {
  // Healthy first: the echo shows no lag.
  for (int k = 0; k < 60; ++k) {
    ASSERT_EQ(Tick(k, 0.2 * kPeriod, kStart, 0.0), HwStatus::kOk) << k << stage_->fault_reason();
  }
  for (int a = 0; a < 3; ++a) {
    EXPECT_GE(stage_->sync_echoes(a), 2u) << a;
    EXPECT_LE(stage_->feedback_lag(a), 1) << a;
  }
  // Node 2 now answers every SYNC, but with the sample of 3 SYNCs before:
  // fewer SYNCs without answer than max_missed_feedback sees, and a steady
  // lag that counting frames cannot see at all.
  constexpr int kLag = 3;
  const TechnosoftStageOptions defaults;
  ASSERT_LT(kLag, defaults.max_missed_feedback);
  const std::uint64_t syncs_at_injection = stage_->sync_count();
  nodes_[1]->SetFeedbackLag(kLag);
  std::uint64_t syncs_at_latch = 0;
  for (int k = 60; k < 200 && syncs_at_latch == 0; ++k) {
    const double start = kPeriod * k;
    JointState js;
    // Not fresh while it lags: at most ~1 ms of polls per tick, as a 1 kHz
    // loop would wait (longer ticks would let the spindle read-back time out).
    const HwStatus r = ReadAtTickStart(k, &js, /*max_polls=*/10);
    if (r == HwStatus::kError) syncs_at_latch = stage_->sync_count();
    stage_->Write(start, kStart, 0.0);
  }
  ASSERT_NE(syncs_at_latch, 0u) << "the lag was not detected";
  EXPECT_NE(stage_->latched_faults() & pipeline::kFaultCommunication, 0u);
  EXPECT_STREQ(stage_->fault_reason(), "joint feedback several SYNCs old (SYNC counter echo)");
  EXPECT_EQ(stage_->feedback_lag(1), kLag);
  // Within one echo period plus the lag (SYNCs, i.e. ms at 1 kHz), plus the
  // SYNC of the tick that read it.
  EXPECT_LE(syncs_at_latch - syncs_at_injection,
            static_cast<std::uint64_t>(defaults.sync_echo_cycles + kLag + 1));
}

TEST_F(SyncPhaseTest, MissingSyncCounterEchoLatchesACommunicationFault) {
  for (int k = 0; k < 30; ++k) {
    ASSERT_EQ(Tick(k, 0.2 * kPeriod, kStart, 0.0), HwStatus::kOk) << k << stage_->fault_reason();
  }
  // Node 3 stops its echo (TPDO3 disabled), everything else goes on.
  const std::uint8_t node = TechnosoftStageOptions{}.node_ids[2];
  stage_->master().WriteU32(node, 0x1802, 1,
                            canopen::TpdoCobId(3, node) | canopen::kPdoCobIdInvalid);
  const std::uint64_t syncs_at_stop = stage_->sync_count();
  std::uint64_t syncs_at_latch = 0;
  for (int k = 30; k < 200 && syncs_at_latch == 0; ++k) {
    if (Tick(k, 0.2 * kPeriod, kStart, 0.0) == HwStatus::kError)
      syncs_at_latch = stage_->sync_count();
  }
  ASSERT_NE(syncs_at_latch, 0u);
  EXPECT_STREQ(stage_->fault_reason(), "no SYNC counter echo from a drive");
  const int k_echo = TechnosoftStageOptions{}.sync_echo_cycles;
  EXPECT_LE(syncs_at_latch - syncs_at_stop, static_cast<std::uint64_t>(2 * k_echo + 1));
  EXPECT_GT(syncs_at_latch - syncs_at_stop, static_cast<std::uint64_t>(k_echo));
}

}  // namespace
}  // namespace atc::hw
