#include "atc/hw/technosoft_stage.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "atc/common/error.h"
#include "atc/hw/technosoft_emcy.h"

#include "technosoft_stage_internal.h"

namespace atc::hw {

using canopen::NmtCommand;
using canopen::NmtState;
using pipeline::HwStatus;
using pipeline::JointState;

namespace {

constexpr int kNumAxes = 3;
const char* const kAxisNames[kNumAxes] = {"x", "y", "z"};

// CSP mapping (hardware-anchors §0: 6-byte PDOs each way).
const PdoConfig kRpdo1{true, 1, true, 0, 1, 0, 0, 0, {{0x6040, 0, 16}, {0x607A, 0, 32}}};
const PdoConfig kTpdo1{false, 1, true, 0, 1, 0, 0, 0, {{0x6041, 0, 16}, {0x6064, 0, 32}}};

void SleepUntil(double t_monotonic) {
  const double dt = t_monotonic - CanopenMaster::Now();
  if (dt > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(dt));
}

CanTransport* NonNull(CanTransport* t) {
  ATC_THROW_UNLESS(t != nullptr, "TechnosoftStage: null transport");
  return t;
}

const CanopenMasterOptions& ValidatedMasterOptions(const TechnosoftStageOptions& o) {
  o.Validate();
  return o.master;
}

}  // namespace

BusTraffic StageBusTraffic(const TechnosoftStageOptions& o) {
  BusTraffic t;
  t.bitrate_bps = o.bitrate_bps;
  t.cycle_period_s = o.sync_period_s;
  // With the CiA 301 counter the SYNC carries one byte.
  t.cycle_frames.push_back({"SYNC", o.sync_counter_overflow > 0 ? 1 : 0, 1, false});
  t.cycle_frames.push_back({"RPDO1 controlword+target", kRpdo1.data_bytes(), kNumAxes, false});
  t.cycle_frames.push_back({"TPDO1 statusword+position", kTpdo1.data_bytes(), kNumAxes, false});
  t.background_frames_per_s.push_back(
      {"heartbeat", 1, static_cast<int>(std::ceil(kNumAxes / o.heartbeat_period_s)), false});
  t.background_frames_per_s.push_back(
      {"master heartbeat", 1, static_cast<int>(std::ceil(1.0 / o.master_heartbeat_period_s)),
       false});
  if (o.sync_echo_cycles > 0) {
    // One 1-byte TPDO3 per axis every sync_echo_cycles SYNCs.
    t.background_frames_per_s.push_back(
        {"TPDO3 SYNC counter echo", 1,
         static_cast<int>(std::ceil(kNumAxes / (o.sync_echo_cycles * o.sync_period_s))), false});
  }
  if (o.spindle.enabled) {
    // At most a refresh and an immediate switch-off per refresh window.
    t.background_frames_per_s.push_back(
        {"RPDO2 spindle output", SpindleOutputPdo().data_bytes(),
         static_cast<int>(std::ceil(2.0 / (o.spindle.refresh_cycles * o.sync_period_s))), false});
    // The read-back answers every refresh_cycles-th SYNC.
    t.background_frames_per_s.push_back(
        {"TPDO2 spindle read-back", SpindleReadbackPdo(o.spindle).data_bytes(),
         static_cast<int>(std::ceil(1.0 / (o.spindle.refresh_cycles * o.sync_period_s))), false});
  }
  return t;
}

TechnosoftStage::TechnosoftStage(std::unique_ptr<CanTransport> transport,
                                 const TechnosoftStageOptions& options)
    : transport_(std::move(transport)),
      options_(options),
      master_(NonNull(transport_.get()), ValidatedMasterOptions(options)) {
  for (int i = 0; i < kNumAxes; ++i) {
    Axis& a = axes_[static_cast<std::size_t>(i)];
    a.node = options_.node_ids[static_cast<std::size_t>(i)];
    a.drive = Ds402Axis(options_.state_timeout_s);
  }
  max_step_mm_ = options_.max_speed_mm_per_s * options_.sync_period_s;
  bus_load_ = ComputeBusLoad(StageBusTraffic(options_));
}

TechnosoftStage::~TechnosoftStage() {
  if (active_) Deactivate();
}

std::string TechnosoftStage::Describe() const {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "technosoft: %s, nodes %d,%d,%d, SYNC %.3f ms, bus load %.1f %%",
                transport_->Describe().c_str(), options_.node_ids[0], options_.node_ids[1],
                options_.node_ids[2], 1e3 * options_.sync_period_s,
                100.0 * bus_load_.total_load_worst);
  return buf;
}

std::int64_t TechnosoftStage::answered_sync(int axis) const noexcept {
  if (axis < 0 || axis >= kNumAxes) return 0;
  return axes_[static_cast<std::size_t>(axis)].answered_sync;
}

int TechnosoftStage::feedback_lag(int axis) const noexcept {
  if (axis < 0 || axis >= kNumAxes) return -1;
  return axes_[static_cast<std::size_t>(axis)].feedback_lag;
}

std::uint64_t TechnosoftStage::sync_echoes(int axis) const noexcept {
  if (axis < 0 || axis >= kNumAxes) return 0;
  return axes_[static_cast<std::size_t>(axis)].echoes;
}

Ds402State TechnosoftStage::axis_state(int axis) const noexcept {
  if (axis < 0 || axis >= kNumAxes) return Ds402State::kUnknown;
  return axes_[static_cast<std::size_t>(axis)].drive.state();
}

std::string TechnosoftStage::AxisReport(const Axis& a) const {
  char buf[200];
  std::snprintf(buf, sizeof(buf), "node %d: state %s (statusword 0x%04X, controlword 0x%04X)",
                a.node, ToString(a.drive.state()), a.statusword, a.controlword);
  std::string s = buf;
  if (a.last_emcy != 0) {
    std::snprintf(buf, sizeof(buf), ", last EMCY 0x%04X %s", a.last_emcy,
                  ToString(DriveFaultFromEmcy(a.last_emcy)));
    s += buf;
  }
  return s;
}

// TPDO3: the counter of the SYNC the drive sampled at, every
// sync_echo_cycles-th SYNC (after TPDO1 of the same SYNC: lower priority).
void TechnosoftStage::ConfigureSyncEcho(std::uint8_t node) {
  const PdoConfig echo{false,
                       3,
                       true,
                       0,
                       static_cast<std::uint8_t>(options_.sync_echo_cycles),
                       0,
                       0,
                       0,
                       {{options_.sync_echo_index, 0, 8}}};
  master_.ConfigurePdo(node, echo);
}

void TechnosoftStage::Configure() {
  CheckBusLoad(bus_load_, options_.bus_load_limit);
  configured_ = false;
  active_ = false;
  if (transport_->sending_closed()) {
    ATC_THROW_UNLESS(transport_->Restart(), "TechnosoftStage::Configure: "
                                                << transport_->Describe()
                                                << ": the CAN controller could not be restarted");
  }
  master_.ClearBusOff();
  spindle_out_ = false;
  spindle_actual_ = false;
  readbacks_ = 0;
  spindle_rpm_ = 0.0;
  sync_due_ = false;
  // From now on the master's heartbeat goes out from every Poll and SDO wait.
  master_.ProduceHeartbeat(options_.master_node_id, options_.master_heartbeat_period_s);
  master_.Poll();
  for (int i = 0; i < kNumAxes; ++i) {
    identities_[static_cast<std::size_t>(i)] =
        master_.Identify(axes_[static_cast<std::size_t>(i)].node);
  }
  for (Axis& a : axes_) {
    master_.UnwatchHeartbeat(a.node);
    if (options_.reset_nodes) {
      const std::uint64_t before = master_.node(a.node).boot_ups;
      master_.SendNmt(NmtCommand::kResetNode, a.node);
      ATC_THROW_UNLESS(master_.WaitForBootUp(a.node, before, options_.boot_timeout_s),
                       "node " << int{a.node} << ": no boot-up message within "
                               << 1e3 * options_.boot_timeout_s << " ms after NMT reset node");
    } else {
      master_.SendNmt(NmtCommand::kEnterPreOperational, a.node);
    }
  }
  std::uint8_t ip_value = 0;
  std::int8_t ip_index = 0;
  InterpolationPeriod(options_.sync_period_s, &ip_value, &ip_index);
  for (int i = 0; i < kNumAxes; ++i) {
    Axis& a = axes_[static_cast<std::size_t>(i)];
    const AxisScaling& sc = options_.scaling[static_cast<std::size_t>(i)];
    const std::uint8_t n = a.node;
    master_.WriteU16(n, 0x1017, 0,
                     static_cast<std::uint16_t>(std::lround(1e3 * options_.heartbeat_period_s)));
    master_.WriteI8(n, 0x6060, 0, 8);  // Cyclic synchronous position.
    const std::int8_t mode = master_.ReadI8(n, 0x6061, 0);
    ATC_THROW_UNLESS(mode == 8, "node " << int{n} << ": 0x6061 modes of operation display = "
                                        << int{mode} << " after writing 8 (CSP) to 0x6060");
    master_.WriteU8(n, 0x60C2, 1, ip_value);
    master_.WriteI8(n, 0x60C2, 2, ip_index);
    const std::int32_t c0 =
        sc.MmToCounts(options_.joint_min_mm[i] - options_.drive_limit_margin_mm);
    const std::int32_t c1 =
        sc.MmToCounts(options_.joint_max_mm[i] + options_.drive_limit_margin_mm);
    master_.WriteI32(n, 0x607D, 1, std::min(c0, c1));
    master_.WriteI32(n, 0x607D, 2, std::max(c0, c1));
    for (int p = 2; p <= canopen::kMaxPdos; ++p) {
      PdoConfig off;
      off.enabled = false;
      off.number = p;
      off.rpdo = true;
      master_.ConfigurePdo(n, off);
      off.rpdo = false;
      master_.ConfigurePdo(n, off);
    }
    master_.ConfigurePdo(n, kRpdo1);
    master_.ConfigurePdo(n, kTpdo1);
    if (options_.sync_echo_cycles > 0) ConfigureSyncEcho(n);
    if (options_.spindle.enabled && n == options_.spindle.node) ConfigureSpindleOutput(n);
    ConfigureSupervision(i);
    a.boot_ups_at_configure = master_.node(n).boot_ups;
  }
  for (Axis& a : axes_) {
    master_.WatchHeartbeat(a.node, options_.heartbeat_timeout_s);
    master_.SendNmt(NmtCommand::kStart, a.node);
  }
  const double wait_s = std::max(3.0 * options_.heartbeat_period_s, 0.5);
  for (Axis& a : axes_) {
    ATC_THROW_UNLESS(master_.WaitForNmtState(a.node, NmtState::kOperational, wait_s),
                     "node " << int{a.node} << ": no heartbeat reporting operational within "
                             << 1e3 * wait_s << " ms after NMT start");
    a.have_feedback = false;
    a.offset_known = false;
    a.missed = 0;
    a.last_emcy = 0;
    a.was_enabled = false;
  }
  canopen::EmcyMessage m;
  for (Axis& a : axes_) {
    while (master_.PopEmcy(a.node, &m)) {
    }
  }
  faults_ = pipeline::kFaultNone;
  fault_reason_ = "";
  needs_configure_ = false;
  configured_ = true;
}

void TechnosoftStage::ConfigureSupervision(int axis) {
  const Axis& a = axes_[static_cast<std::size_t>(axis)];
  const std::uint8_t n = a.node;
  auto i16 = [&](std::uint16_t index, std::int16_t value, const char* name) {
    master_.WriteI16(n, index, 0, value);
    const auto back = static_cast<std::int16_t>(master_.ReadU16(n, index, 0));
    ATC_THROW_UNLESS(back == value, "node " << int{n} << ": " << name << " read-back = " << back
                                            << ", wrote " << value);
  };
  auto u32 = [&](std::uint16_t index, std::uint8_t sub, std::uint32_t value, const char* name) {
    master_.WriteU32(n, index, sub, value);
    const std::uint32_t back = master_.ReadU32(n, index, sub);
    ATC_THROW_UNLESS(back == value, "node " << int{n} << ": " << name << " read-back = " << back
                                            << ", wrote " << value);
  };
  // Stop behaviour first, the supervision that triggers it last.
  i16(0x605A, options_.quick_stop_option, "0x605A quick stop option code");
  i16(0x605B, options_.shutdown_option, "0x605B shutdown option code");
  i16(0x605C, options_.disable_operation_option, "0x605C disable operation option code");
  i16(0x605E, options_.fault_reaction_option, "0x605E fault reaction option code");
  const double decel_counts = options_.quick_stop_decel_mm_per_s2 *
                              options_.scaling[static_cast<std::size_t>(axis)].counts_per_mm();
  ATC_THROW_UNLESS(decel_counts >= 1.0 && decel_counts < 4.0e9,
                   "node " << int{n} << ": quick-stop deceleration " << decel_counts
                           << " counts/s^2 does not fit 0x6085");
  u32(0x6085, 0, static_cast<std::uint32_t>(std::lround(decel_counts)),
      "0x6085 quick stop deceleration");
  i16(0x6007, options_.abort_connection_option, "0x6007 abort connection option code");
  const auto time_ms =
      static_cast<std::uint32_t>(std::lround(1e3 * options_.drive_heartbeat_timeout_s));
  u32(0x1016, 1, (static_cast<std::uint32_t>(options_.master_node_id) << 16) | time_ms,
      "0x1016:01 consumer heartbeat");
}

void TechnosoftStage::Latch(std::uint32_t bits, const char* reason) noexcept {
  if ((faults_ & bits) == bits) return;
  const bool first = faults_ == pipeline::kFaultNone;
  faults_ |= bits;
  fault_reason_ = reason;
  spindle_rpm_ = 0.0;
  if (spindle_out_) SendSpindle(false, true);  // The safe state reaches the burr in this cycle.
  if (first) StopAllAxes(CanopenMaster::Now());
}

void TechnosoftStage::StopAllAxes(double now) noexcept {
  stopping_ = true;
  for (Axis& a : axes_) a.drive.RequestQuickStop(now);
}

bool TechnosoftStage::ProcessFeedback(double now) noexcept {
  master_.Poll();
  if (master_.bus_off() || transport_->sending_closed()) {
    if ((faults_ & pipeline::kFaultBusOff) == 0) {
      transport_->FlushTx();  // Belt and braces: the transport dropped its queue already.
      Latch(pipeline::kFaultBusOff, "CAN bus-off");
    }
  }
  // Error passive: frames may stay queued for long; drop them (stale
  // setpoints) and stop, as for a bus-off but without closing the bus.
  const bool passive = master_.bus_state() == CanBusState::kErrorPassive;
  if (passive && !error_passive_) {
    transport_->FlushTx();
    ++error_passive_flushes_;
    Latch(pipeline::kFaultCommunication, "CAN error passive");
  }
  error_passive_ = passive;
  bool all_fresh = true;
  for (Axis& a : axes_) {
    const NodeMonitor& m = master_.node(a.node);
    if (m.heartbeat_lost) {
      needs_configure_ = true;
      Latch(pipeline::kFaultHeartbeatLost, "heartbeat lost");
    }
    if (active_ && m.heartbeats > a.heartbeats_at_active && m.nmt_state != NmtState::kOperational) {
      Latch(pipeline::kFaultCommunication, "a drive left NMT operational");
    }
    if (configured_ && m.boot_ups > a.boot_ups_at_configure) {
      needs_configure_ = true;
      Latch(pipeline::kFaultCommunication, "a node rebooted and lost its configuration");
    }
    canopen::EmcyMessage e;
    while (master_.PopEmcy(a.node, &e)) {
      if (e.code == 0) continue;  // Error reset.
      a.last_emcy = e.code;
      Latch(MotorFaultBitsFromEmcy(e.code), "drive EMCY");
    }
    if (options_.sync_echo_cycles > 0) TakeSyncEcho(a, m.tpdo[2]);
    const NodeMonitor::Tpdo& t = m.tpdo[0];
    if (t.count != a.tpdo_count_seen && t.dlc >= 6) {
      a.tpdo_count_seen = t.count;
      a.statusword = canopen::GetU16(&t.data[0]);
      a.actual_counts = static_cast<std::int32_t>(canopen::GetU32(&t.data[2]));
      const AxisScaling& sc = options_.scaling[static_cast<std::size_t>(&a - axes_.data())];
      const double mm = sc.CountsToMm(a.actual_counts);
      // The drive sampled the position at the SYNC this TPDO answers, which
      // is not always the one before its arrival (a late answer).
      const double stamp = SyncTime(AttributeFeedback(a, t));
      // Velocity over a window of samples: one count per period would
      // quantise a one-step difference to 0 or 37.5 mm/s at 2000 counts/rev.
      if (!a.have_feedback) {
        a.history_size = 0;
        a.history_head = 0;
      }
      const int oldest = a.history_size < Axis::kHistory ? 0 : (a.history_head % Axis::kHistory);
      if (a.history_size > 0) {
        const auto& [p0, t0] = a.history[static_cast<std::size_t>(oldest)];
        if (stamp > t0) a.velocity_mm_per_s = (mm - p0) / (stamp - t0);
      }
      a.history[static_cast<std::size_t>(a.history_head % Axis::kHistory)] = {mm, stamp};
      a.history_head = (a.history_head + 1) % Axis::kHistory;
      a.history_size = std::min(a.history_size + 1, Axis::kHistory);
      a.actual_mm = mm;
      a.sample_stamp_s = stamp;
      a.have_feedback = true;
      // After a fault reset the statusword counts only from the first SYNC that
      // applied the reset's controlwords: the answers before it still show the
      // state before the stop that was in flight (e.g. Operation Enabled).
      if (sync_count_ >= reset_sync_ && t.count > a.reset_count) UpdateDriveState(a, now);
    }
    // Fresh: an answer to the previous SYNC (or to the one just sent). The
    // current SYNC's answers are on their way while the tick computes.
    const bool fresh = a.answered_sync + 1 >= static_cast<std::int64_t>(sync_count_);
    all_fresh = all_fresh && fresh && a.have_feedback;
  }
  CheckSpindleReadback(now);
  return all_fresh;
}

double TechnosoftStage::SyncTime(std::int64_t sync) const noexcept {
  if (sync < 1) return 0.0;
  return sync_times_[static_cast<std::size_t>(sync % kSyncTimes)];
}

std::int64_t TechnosoftStage::SyncBeforeArrival(const Axis& a, std::uint64_t tpdo1) const noexcept {
  // TPDO1 number `tpdo1` arrived after SYNC s when fewer had arrived when s
  // went out (the count is taken by the Poll just before each SYNC).
  const auto syncs = static_cast<std::int64_t>(sync_count_);
  for (std::int64_t s = syncs; s >= 1 && s > syncs - kSyncTimes; --s) {
    if (a.tpdo1_at_sync[static_cast<std::size_t>(s % kSyncTimes)] < tpdo1) return s;
  }
  return 0;  // Before the first SYNC, or older than the ring.
}

std::int64_t TechnosoftStage::AttributeFeedback(Axis& a, const NodeMonitor::Tpdo& t) noexcept {
  const std::int64_t before = SyncBeforeArrival(a, t.count);
  if (before < 1) return 0;
  // One TPDO1 per SYNC: count from the last anchor. A frame cannot answer a
  // SYNC sent after it arrived; a lost frame would make the count lag, so the
  // answer is taken as at most max_feedback_lag_syncs old (the echo checks it).
  std::int64_t answers =
      a.offset_known ? static_cast<std::int64_t>(t.count) + a.sync_offset : before;
  answers = std::clamp(answers, before - options_.max_feedback_lag_syncs, before);
  answers = std::max<std::int64_t>(answers, 1);
  a.sync_offset = answers - static_cast<std::int64_t>(t.count);
  a.offset_known = true;
  a.answered_sync = answers;
  return answers;
}

void TechnosoftStage::TakeSyncEcho(Axis& a, const NodeMonitor::Tpdo& echo) noexcept {
  if (echo.count == a.echo_count_seen || echo.dlc < 1) return;
  a.echo_count_seen = echo.count;
  // The drive sends TPDO1 and TPDO3 of one SYNC back to back: the TPDO1
  // received just before this echo carries the sample the echo names, and
  // its arrival (not the echo's, which may straddle a SYNC) is the lag's.
  const std::int64_t before = SyncBeforeArrival(a, echo.tpdo1_count);
  const int n = options_.sync_counter_overflow;
  const int c = echo.data[0];
  if (before < 1 || c < 1 || c > n) return;  // Not a counter: does not count as an echo.
  const int counter_before = static_cast<int>((before - 1) % n) + 1;
  const int lag = (counter_before - c + n) % n;
  a.feedback_lag = lag;
  ++a.echoes;
  a.echo_missed = 0;
  // That TPDO1 answers SYNC `before - lag`: the count's anchor.
  a.sync_offset = before - lag - static_cast<std::int64_t>(echo.tpdo1_count);
  a.offset_known = true;
  // Judged while following setpoints (in the safe state the joints hold and a
  // fault is latched already), and only for samples taken since: answers that
  // queued up in a drive while the master kept sending SYNCs to a faulted
  // stage are no evidence against the drive.
  const bool judged = active_ && faults_ == pipeline::kFaultNone && !stopping_ &&
                      before - lag >= lag_check_from_sync_;
  if (judged && lag > options_.max_feedback_lag_syncs) {
    Latch(pipeline::kFaultCommunication, "joint feedback several SYNCs old (SYNC counter echo)");
  }
}

void TechnosoftStage::UpdateDriveState(Axis& a, double now) noexcept {
  a.controlword = a.drive.Update(a.statusword, now);
  const bool enabled = a.drive.state() == Ds402State::kOperationEnabled;
  if (a.was_enabled && !enabled && !stopping_ &&
      a.drive.target() == Ds402State::kOperationEnabled) {
    Latch(pipeline::kFaultDriveState, "a drive left Operation Enabled");
  }
  a.was_enabled = enabled;
  // A requested transition (e.g. a fault reset) that never completes.
  if (active_ && !stopping_ && a.drive.timed_out()) {
    Latch(pipeline::kFaultDriveState, "a drive did not reach the requested state in time");
  }
}

void TechnosoftStage::SendSetpoints(const Eigen::Vector3d* goal_mm) noexcept {
  if (master_.bus_off() || transport_->sending_closed()) return;  // Never queue after a bus-off.
  bool refused = false;
  for (int i = 0; i < kNumAxes; ++i) {
    Axis& a = axes_[static_cast<std::size_t>(i)];
    const bool follow = goal_mm != nullptr && faults_ == pipeline::kFaultNone && !stopping_ &&
                        a.have_feedback && a.drive.state() == Ds402State::kOperationEnabled &&
                        a.drive.target() == Ds402State::kOperationEnabled;
    if (follow) {
      commanded_mm_[i] = ClipStep(commanded_mm_[i], (*goal_mm)[i], max_step_mm_);
    } else {
      commanded_mm_[i] = a.actual_mm;  // Hold: the target is the actual position.
    }
    std::uint8_t d[6];
    canopen::PutU16(d, a.controlword);
    canopen::PutU32(
        &d[2], static_cast<std::uint32_t>(
                   options_.scaling[static_cast<std::size_t>(i)].MmToCounts(commanded_mm_[i])));
    if (master_.SendPdo(canopen::RpdoCobId(1, a.node), d, 6) == CanIoStatus::kBusOff)
      refused = true;
  }
  bool spindle = goal_mm != nullptr && spindle_rpm_ > 0.0 && faults_ == pipeline::kFaultNone &&
                 !stopping_ && active_;
  for (const Axis& a : axes_) spindle = spindle && a.drive.state() == Ds402State::kOperationEnabled;
  if (!refused) SendSpindle(spindle, false);
  if (refused) {
    Latch(pipeline::kFaultBusOff, "CAN bus-off");
    return;
  }
  sync_due_ = true;
}

void TechnosoftStage::SendSync(double t_s) noexcept {
  sync_due_ = false;
  if (master_.bus_off() || transport_->sending_closed()) return;  // Never queue after a bus-off.
  // SYNC number n carries the counter ((n - 1) mod overflow) + 1.
  const int n = options_.sync_counter_overflow;
  const auto counter = static_cast<std::uint8_t>(
      n > 0 ? static_cast<int>(sync_count_ % static_cast<unsigned>(n)) + 1 : 0);
  if (master_.SendSync(counter) == CanIoStatus::kBusOff) {
    Latch(pipeline::kFaultBusOff, "CAN bus-off");
    return;
  }
  ++sync_count_;
  sync_times_[static_cast<std::size_t>(sync_count_ % kSyncTimes)] = t_s;
  for (Axis& a : axes_) {
    a.tpdo1_at_sync[static_cast<std::size_t>(sync_count_ % kSyncTimes)] =
        master_.node(a.node).tpdo[0].count;
    if (active_ && options_.sync_echo_cycles > 0 &&
        ++a.echo_missed > 2 * options_.sync_echo_cycles) {
      Latch(pipeline::kFaultCommunication, "no SYNC counter echo from a drive");
    }
    const std::uint64_t count = master_.node(a.node).tpdo[0].count;
    if (count > a.tpdo_count_at_sync || sync_count_ == 1) {
      a.missed = 0;
    } else if (active_ && ++a.missed >= options_.max_missed_feedback) {
      Latch(pipeline::kFaultCommunication, "no TPDO from a drive for several SYNC periods");
    }
    a.tpdo_count_at_sync = count;
    if (sync_count_ == reset_sync_) a.reset_count = count;
  }
}

HwStatus TechnosoftStage::Read(double t_s, JointState* state) noexcept {
  // The SYNC goes out first thing in the tick, at a fixed phase whatever the
  // tick then computes: the drives apply the previous Write's targets and
  // sample their feedback at it (CiA 301/402 synchronous operation). Drained
  // first, so a bus-off already reported keeps it from being queued; once
  // per Write, so a Read repeated within the tick sends no second SYNC.
  if (configured_ && sync_due_) {
    master_.Poll();
    SendSync(t_s);
  }
  const bool fresh = configured_ ? ProcessFeedback(CanopenMaster::Now()) : false;
  bool enabled = active_ && faults_ == pipeline::kFaultNone && !stopping_;
  double stamp = 0.0;
  for (int i = 0; i < kNumAxes; ++i) {
    const Axis& a = axes_[static_cast<std::size_t>(i)];
    state->position[i] = a.actual_mm;
    state->velocity[i] = a.velocity_mm_per_s;
    stamp = std::max(stamp, a.sample_stamp_s);
    enabled = enabled && a.drive.state() == Ds402State::kOperationEnabled;
  }
  state->stamp_s = stamp;
  state->faults = faults_;
  state->enabled = enabled;
  state->spindle_on = spindle_actual_;  // The read-back, not the command.
  if (!configured_ || faults_ != pipeline::kFaultNone) return HwStatus::kError;
  return fresh ? HwStatus::kOk : HwStatus::kNoData;
}

HwStatus TechnosoftStage::Write(double t_s, const Eigen::Vector3d& joint_setpoint,
                                double spindle_rpm) noexcept {
  (void)t_s;  // The next Read's SYNC, stamped with its own t_s, applies these targets.
  if (!configured_ || !active_) {
    spindle_rpm_ = 0.0;
    if (spindle_out_) SendSpindle(false, true);
    return HwStatus::kError;
  }
  // Plausibility (paper §2.3): outside the reachable range the MC switches
  // the end effector off; the axes stay at the limit.
  bool plausible = std::isfinite(spindle_rpm);
  Eigen::Vector3d goal = commanded_mm_;
  for (int i = 0; i < kNumAxes; ++i) {
    const double v = joint_setpoint[i];
    if (!std::isfinite(v)) {
      plausible = false;
      continue;
    }
    goal[i] = std::clamp(v, options_.joint_min_mm[i], options_.joint_max_mm[i]);
    plausible = plausible && goal[i] == v;
  }
  // The spindle command of this cycle goes out with this cycle's setpoints.
  spindle_rpm_ = plausible && faults_ == pipeline::kFaultNone ? std::max(0.0, spindle_rpm) : 0.0;
  SendSetpoints(&goal);
  if (faults_ != pipeline::kFaultNone || !plausible) {
    spindle_rpm_ = 0.0;
    return HwStatus::kError;
  }
  for (const Axis& a : axes_) {
    if (a.drive.state() != Ds402State::kOperationEnabled || stopping_) return HwStatus::kNoData;
  }
  return HwStatus::kOk;
}

bool TechnosoftStage::ResetFaults() noexcept {
  if (!configured_ || !active_) return false;
  const std::uint32_t drive_faults = pipeline::kFaultOverCurrent | pipeline::kFaultVoltage |
                                     pipeline::kFaultTemperature | pipeline::kFaultLimitSwitch |
                                     pipeline::kFaultFollowingError | pipeline::kFaultI2t |
                                     pipeline::kFaultDriveState | pipeline::kFaultSoftwareLimit |
                                     pipeline::kFaultSpindle | pipeline::kFaultOther;
  // Bus-off, heartbeat loss and rebooted nodes need Activate() or Configure().
  if ((faults_ & ~drive_faults) != 0 || needs_configure_) return false;
  const double now = CanopenMaster::Now();
  if (faults_ != pipeline::kFaultNone || stopping_) {
    faults_ = pipeline::kFaultNone;
    fault_reason_ = "";
    stopping_ = false;
    for (Axis& a : axes_) {
      a.drive.RequestState(Ds402State::kOperationEnabled, now);
      a.was_enabled = false;
    }
    // The next Write's controlwords apply at the SYNC after the one that is
    // due (which applies the stop still in flight).
    reset_sync_ = sync_count_ + (sync_due_ ? 2 : 1);
    lag_check_from_sync_ = static_cast<std::int64_t>(sync_count_) + 1;
  }
  // Cleared means healthy again: every drive back in Operation Enabled.
  for (const Axis& a : axes_) {
    if (a.drive.state() != Ds402State::kOperationEnabled) return false;
  }
  return true;
}

void TechnosoftStage::HoldCycle(double* next_tick) noexcept {
  internal_t_s_ += options_.sync_period_s;
  ProcessFeedback(CanopenMaster::Now());
  SendSetpoints(nullptr);
  SendSync(internal_t_s_);  // Blocking cycles apply their targets at once.
  // Wait for this SYNC's TPDOs (bounded), then keep the SYNC period.
  const double deadline = CanopenMaster::Now() + options_.feedback_timeout_s;
  while (CanopenMaster::Now() < deadline) {
    bool all = true;
    for (const Axis& a : axes_)
      all = all && master_.node(a.node).tpdo[0].count > a.tpdo_count_at_sync;
    if (all || master_.bus_off()) break;
    transport_->WaitReadable(std::max(0.0, deadline - CanopenMaster::Now()));
    master_.Poll();
  }
  *next_tick += options_.sync_period_s;
  SleepUntil(*next_tick);
  if (CanopenMaster::Now() > *next_tick + 0.1)
    *next_tick = CanopenMaster::Now();  // Do not catch up.
}

void TechnosoftStage::Activate() {
  ATC_THROW_UNLESS(configured_, "TechnosoftStage::Activate: call Configure() first");
  ATC_THROW_UNLESS(!needs_configure_,
                   "TechnosoftStage::Activate: "
                       << fault_reason_ << ": the nodes need Configure() again before Activate()");
  if (master_.bus_off() || transport_->sending_closed()) {
    ATC_THROW_UNLESS(RecoverBus(), "TechnosoftStage::Activate: "
                                       << transport_->Describe()
                                       << ": the CAN controller could not be restarted");
  }
  for (Axis& a : axes_) master_.SendNmt(NmtCommand::kStart, a.node);
  master_.Poll();
  canopen::EmcyMessage m;
  for (Axis& a : axes_) {
    while (master_.PopEmcy(a.node, &m)) {
    }
  }
  faults_ = pipeline::kFaultNone;
  fault_reason_ = "";
  stopping_ = false;
  active_ = false;
  double now = CanopenMaster::Now();
  for (Axis& a : axes_) {
    a.drive.RequestState(Ds402State::kOperationEnabled, now);
    a.was_enabled = false;
    a.missed = 0;
    a.echo_missed = 0;
  }
  // The state each axis reports must come from TPDOs sent after this request.
  std::array<std::uint64_t, kNumAxes> seen_at_request{};
  for (int i = 0; i < kNumAxes; ++i) {
    seen_at_request[static_cast<std::size_t>(i)] =
        axes_[static_cast<std::size_t>(i)].tpdo_count_seen;
  }
  double tick = now;
  // A deadline on the clock, not on feedback: a drive that sends no TPDO
  // cannot keep Activate waiting.
  const double deadline = now + options_.state_timeout_s + options_.feedback_timeout_s;
  while (true) {
    HoldCycle(&tick);
    if (CanopenMaster::Now() > deadline) ThrowActivateDeadline(seen_at_request);
    // EMCYs during enabling are expected (a fault being reset): keep trying
    // until the state timeout, report them if it passes.
    if ((faults_ & ~(pipeline::kFaultBusOff | pipeline::kFaultHeartbeatLost |
                     pipeline::kFaultCommunication)) != 0) {
      faults_ &=
          pipeline::kFaultBusOff | pipeline::kFaultHeartbeatLost | pipeline::kFaultCommunication;
      stopping_ = false;
      now = CanopenMaster::Now();
      for (Axis& a : axes_) {
        if (a.drive.quick_stop_requested())
          a.drive.RequestState(Ds402State::kOperationEnabled, now);
      }
    }
    ATC_THROW_UNLESS(faults_ == pipeline::kFaultNone,
                     "TechnosoftStage::Activate: " << fault_reason_ << " while enabling");
    bool all = true;
    for (Axis& a : axes_) {
      ATC_THROW_UNLESS(!a.drive.timed_out(), "TechnosoftStage::Activate: axis "
                                                 << kAxisNames[&a - axes_.data()] << ", "
                                                 << AxisReport(a)
                                                 << ": Operation Enabled not reached within "
                                                 << 1e3 * options_.state_timeout_s << " ms");
      const std::size_t i = static_cast<std::size_t>(&a - axes_.data());
      all = all && a.drive.reached() && a.tpdo_count_seen >= seen_at_request[i] + 2;
    }
    if (all) break;
  }
  for (int i = 0; i < kNumAxes; ++i)
    commanded_mm_[i] = axes_[static_cast<std::size_t>(i)].actual_mm;
  for (Axis& a : axes_) {
    a.was_enabled = true;
    // The enabling cycles ran on an internal clock: start the velocity window afresh.
    a.history_size = 0;
    a.history_head = 0;
    // Every drive answered with TPDOs (operational): heartbeats from now on must say so.
    a.heartbeats_at_active = master_.node(a.node).heartbeats;
    a.echo_missed = 0;  // The echo deadline starts now, as the read-back's.
  }
  // The read-back answers the enabling cycles' SYNCs too; its deadline starts now.
  readback_at_s_ = CanopenMaster::Now();
  mismatch_since_s_ = -1.0;
  lag_check_from_sync_ = static_cast<std::int64_t>(sync_count_) + 1;
  active_ = true;
}

void TechnosoftStage::ThrowActivateDeadline(const std::array<std::uint64_t, 3>& seen_at_request) {
  std::string late;
  for (const Axis& a : axes_) {
    const std::size_t i = static_cast<std::size_t>(&a - axes_.data());
    if (a.tpdo_count_seen < seen_at_request[i] + 2 || !a.drive.reached()) {
      late += std::string(late.empty() ? "" : "; ") + "axis " + kAxisNames[i] + ", " +
              AxisReport(a) + (a.tpdo_count_seen < seen_at_request[i] + 2 ? ", no TPDO1" : "");
    }
  }
  StopAllAxes(CanopenMaster::Now());
  ATC_THROW_UNLESS(false, "TechnosoftStage::Activate: not every drive in Operation Enabled within "
                              << 1e3 * (options_.state_timeout_s + options_.feedback_timeout_s)
                              << " ms: " << late);
}

bool TechnosoftStage::RecoverBus() noexcept {
  if (!transport_->Restart()) {
    spindle_out_ = false;
    return false;
  }
  master_.ClearBusOff();
  // The drives may still be enabled, holding the last target, until their
  // consumer heartbeat expires: the first frames after the restart stop them.
  spindle_out_ = true;  // Unknown: make SendSpindle send the off frame.
  SendSpindle(false, true);
  for (int i = 0; i < kNumAxes; ++i) {
    Axis& a = axes_[static_cast<std::size_t>(i)];
    const Ds402State st = a.drive.state();
    a.controlword = (st == Ds402State::kOperationEnabled || st == Ds402State::kQuickStopActive)
                        ? controlword::kQuickStop
                        : controlword::kDisableVoltage;
    std::uint8_t d[6];
    canopen::PutU16(d, a.controlword);
    canopen::PutU32(&d[2], static_cast<std::uint32_t>(a.actual_counts));
    master_.SendPdo(canopen::RpdoCobId(1, a.node), d, 6);
  }
  master_.SendSync();
  return true;
}

void TechnosoftStage::Deactivate() noexcept {
  spindle_rpm_ = 0.0;
  if (!configured_) return;
  // E-stop semantics: whatever is still queued is stale by now.
  transport_->FlushTx();
  active_ = false;
  if (master_.bus_off() || transport_->sending_closed()) {
    if (!RecoverBus()) return;  // The drives stop on their consumer heartbeat.
  }
  SendSpindle(false, true);
  double now = CanopenMaster::Now();
  StopAllAxes(now);
  double tick = now;
  std::array<std::uint64_t, kNumAxes> seen_at_request{};
  auto run_until_reached = [&] {
    for (int i = 0; i < kNumAxes; ++i) {
      seen_at_request[static_cast<std::size_t>(i)] =
          axes_[static_cast<std::size_t>(i)].tpdo_count_seen;
    }
    // Bounded whatever the drives do (no TPDO, no transition).
    const double deadline =
        CanopenMaster::Now() + options_.state_timeout_s + options_.feedback_timeout_s;
    while (true) {
      HoldCycle(&tick);
      if (master_.bus_off() || CanopenMaster::Now() > deadline) return;
      bool all = true;
      bool timed_out = false;
      for (const Axis& a : axes_) {
        // A node without heartbeat cannot be stopped over the bus; stop the others.
        const bool lost = master_.node(a.node).heartbeat_lost;
        const bool fresh =
            a.tpdo_count_seen >= seen_at_request[static_cast<std::size_t>(&a - axes_.data())] + 2;
        all = all && ((a.drive.reached() && fresh) || lost);
        timed_out = timed_out || (a.drive.timed_out() && !lost);
      }
      if (all || timed_out) return;
    }
  };
  run_until_reached();
  now = CanopenMaster::Now();
  for (Axis& a : axes_) a.drive.RequestState(Ds402State::kSwitchOnDisabled, now);
  stopping_ = true;
  run_until_reached();
  for (Axis& a : axes_) master_.SendNmt(NmtCommand::kEnterPreOperational, a.node);
}

}  // namespace atc::hw
