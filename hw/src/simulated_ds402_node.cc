// The simulated DS402 drive: options, object dictionary, lifecycle and frame
// handling, and the public class; the SDO server and the CiA 402 state machine
// are in simulated_ds402_sdo.cc and simulated_ds402_cia402.cc.
#include "atc/hw/simulated_ds402_node.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "atc/common/error.h"
#include "atc/hw/axis_units.h"

#include "simulated_ds402_impl.h"
#include "simulated_ds402_od.h"
#include "simulated_ds402_supervision.h"

namespace atc::hw {

using canopen::NmtCommand;
using canopen::NmtState;
using S = Ds402State;

SimulatedDs402NodeOptions SimulatedDs402NodeOptions::ForAxis(std::uint8_t node_id,
                                                             const AxisScaling& scaling,
                                                             const MotorDynamicsParams& dyn_mm,
                                                             double initial_position_mm) {
  SimulatedDs402NodeOptions o;
  o.node_id = node_id;
  const double k = scaling.counts_per_mm();
  o.dynamics.time_constant_s = dyn_mm.time_constant_s;
  o.dynamics.max_velocity = dyn_mm.max_velocity * k;
  o.dynamics.max_acceleration = dyn_mm.max_acceleration * k;
  o.initial_position_counts = scaling.MmToCounts(initial_position_mm);
  o.following_error_window_counts = static_cast<std::uint32_t>(std::lround(10.0 * k));
  return o;
}

void SimulatedDs402NodeOptions::Validate() const {
  ATC_THROW_UNLESS(node_id >= 1 && node_id <= 127,
                   "SimulatedDs402NodeOptions.node_id = " << int{node_id} << ": must be in 1..127");
  dynamics.Validate();
  ATC_THROW_UNLESS(
      quick_stop_option >= 0 && quick_stop_option <= 8,
      "SimulatedDs402NodeOptions.quick_stop_option = " << quick_stop_option << ": must be in 0..8");
  ATC_THROW_UNLESS(
      boot_time_s >= 0.0 && boot_time_s <= 10.0,
      "SimulatedDs402NodeOptions.boot_time_s = " << boot_time_s << ": must be in [0, 10] s");
  const bool no_wire = loopback_output_bit == -1 && loopback_input_bit == -1;
  ATC_THROW_UNLESS(no_wire || (loopback_output_bit >= 0 && loopback_output_bit <= 31 &&
                               loopback_input_bit >= 0 && loopback_input_bit <= 31),
                   "SimulatedDs402NodeOptions.loopback_output_bit = "
                       << loopback_output_bit << ", loopback_input_bit = " << loopback_input_bit
                       << ": both -1 (no wire) or both in 0..31");
  ATC_THROW_UNLESS(sync_echo_index >= 0x2000 && sync_echo_index <= 0x5FFF,
                   "SimulatedDs402NodeOptions.sync_echo_index = "
                       << sync_echo_index << ": must be manufacturer-specific (0x2000..0x5FFF)");
  ATC_THROW_UNLESS(tmlcan_frame_period_s > 0.0, "SimulatedDs402NodeOptions.tmlcan_frame_period_s = "
                                                    << tmlcan_frame_period_s << ": must be > 0");
}

namespace {

double SteadyNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

using sim::DecodeValue;
using sim::EncodeValue;
using sim::Key;
using sim::OdEntry;
using sim::OdType;
using sim::TypeSize;

}  // namespace

double SimulatedDs402Node::Impl::Now() const { return o_.clock ? o_.clock() : SteadyNow(); }

// ---------------- object dictionary ----------------

void SimulatedDs402Node::Impl::Add(std::uint16_t index, std::uint8_t sub, OdType type,
                                   bool writable, std::int64_t value, bool mappable) {
  OdEntry e;
  e.type = type;
  e.writable = writable;
  e.mappable = mappable;
  e.value = value;
  od_[Key(index, sub)] = e;
}

void SimulatedDs402Node::Impl::AddString(std::uint16_t index, const std::string& text) {
  OdEntry e;
  e.type = OdType::kString;
  e.text = text;
  od_[Key(index, 0)] = e;
}

std::int64_t SimulatedDs402Node::Impl::Get(std::uint16_t index, std::uint8_t sub) const {
  auto it = od_.find(Key(index, sub));
  return it == od_.end() ? 0 : it->second.value;
}

void SimulatedDs402Node::Impl::Set(std::uint16_t index, std::uint8_t sub, std::int64_t v) {
  auto it = od_.find(Key(index, sub));
  if (it != od_.end()) it->second.value = v;
}

bool SimulatedDs402Node::Impl::HasIndex(std::uint16_t index) const {
  auto it = od_.lower_bound(Key(index, 0));
  return it != od_.end() && (it->first >> 8) == index;
}

void SimulatedDs402Node::Impl::ResetCommunicationObjects() {
  const std::uint8_t id = o_.node_id;
  Add(0x1000, 0, OdType::kU32, false, o_.device_type);
  Add(0x1001, 0, OdType::kU8, false, 0);
  AddString(0x1008, o_.device_name);
  AddString(0x100A, o_.firmware);
  Add(0x1016, 0, OdType::kU8, false, 1);
  Add(0x1016, 1, OdType::kU32, true, 0);
  consumer_.Configure(0);
  Add(0x1017, 0, OdType::kU16, true, 0);
  Add(0x1018, 0, OdType::kU8, false, 4);
  Add(0x1018, 1, OdType::kU32, false, o_.vendor_id);
  Add(0x1018, 2, OdType::kU32, false, o_.product_code);
  Add(0x1018, 3, OdType::kU32, false, o_.revision);
  Add(0x1018, 4, OdType::kU32, false, o_.serial);
  for (int n = 1; n <= canopen::kMaxPdos; ++n) {
    const std::uint16_t rc = canopen::PdoCommIndex(true, n);
    const std::uint16_t rm = canopen::PdoMapIndex(true, n);
    const std::uint16_t tc = canopen::PdoCommIndex(false, n);
    const std::uint16_t tm = canopen::PdoMapIndex(false, n);
    Add(rc, 0, OdType::kU8, false, 2);
    Add(rc, 1, OdType::kU32, true,
        canopen::RpdoCobId(n, id) | (n == 1 ? 0u : canopen::kPdoCobIdInvalid));
    Add(rc, 2, OdType::kU8, true, 255);
    Add(tc, 0, OdType::kU8, false, 6);
    Add(tc, 1, OdType::kU32, true,
        canopen::TpdoCobId(n, id) | (n <= 2 ? 0u : canopen::kPdoCobIdInvalid));
    Add(tc, 2, OdType::kU8, true, 255);
    Add(tc, 3, OdType::kU16, true, 0);
    Add(tc, 5, OdType::kU16, true, n == 2 ? 10 : 0);
    Add(tc, 6, OdType::kU8, true, 0);
    Add(rm, 0, OdType::kU8, true, 0);
    Add(tm, 0, OdType::kU8, true, 0);
    for (std::uint8_t s = 1; s <= 8; ++s) {
      Add(rm, s, OdType::kU32, true, 0);
      Add(tm, s, OdType::kU32, true, 0);
    }
  }
  // Defaults: RPDO1 = controlword; TPDO1 = statusword; TPDO2 = statusword +
  // position on a 10 ms event timer.
  Set(0x1600, 0, 1);
  Set(0x1600, 1, canopen::PdoMapWord(0x6040, 0, 16));
  Set(0x1A00, 0, 1);
  Set(0x1A00, 1, canopen::PdoMapWord(0x6041, 0, 16));
  Set(0x1A01, 0, 2);
  Set(0x1A01, 1, canopen::PdoMapWord(0x6041, 0, 16));
  Set(0x1A01, 2, canopen::PdoMapWord(0x6064, 0, 32));
  for (auto& t : tpdo_) t = TpdoRuntime{};
  for (auto& r : rpdo_) r = RpdoRuntime{};
  lagged_.clear();
}

void SimulatedDs402Node::Impl::ResetApplication() {
  ResetCommunicationObjects();
  Add(0x6040, 0, OdType::kU16, true, 0, true);
  Add(0x6041, 0, OdType::kU16, false, 0, true);
  Add(0x6007, 0, OdType::kI16, true, 0);
  Add(0x605A, 0, OdType::kI16, true, o_.quick_stop_option);
  Add(0x605B, 0, OdType::kI16, true, 0);
  Add(0x605C, 0, OdType::kI16, true, 1);
  Add(0x605E, 0, OdType::kI16, true, 0);
  Add(0x6085, 0, OdType::kU32, true, std::llround(o_.dynamics.max_acceleration));
  Add(0x60FE, 0, OdType::kU8, false, 2);
  Add(0x60FE, 1, OdType::kU32, true, 0, true);
  Add(0x60FE, 2, OdType::kU32, true, 0);
  Add(0x60FD, 0, OdType::kU32, false, 0, true);
  Add(0x6060, 0, OdType::kI8, true, 0, true);
  Add(0x6061, 0, OdType::kI8, false, 0, true);
  Add(0x6063, 0, OdType::kI32, false, 0, true);
  Add(0x6064, 0, OdType::kI32, false, 0, true);
  Add(0x6065, 0, OdType::kU32, true, o_.following_error_window_counts);
  Add(0x606C, 0, OdType::kI32, false, 0, true);
  Add(0x607A, 0, OdType::kI32, true, 0, true);
  Add(0x607D, 0, OdType::kU8, false, 2);
  Add(0x607D, 1, OdType::kI32, true, 0);
  Add(0x607D, 2, OdType::kI32, true, 0);
  Add(o_.sync_echo_index, 0, OdType::kU8, false, 0, true);
  Add(0x60C2, 0, OdType::kU8, false, 2);
  Add(0x60C2, 1, OdType::kU8, true, 1);
  Add(0x60C2, 2, OdType::kI8, true, -3);
  state_ = S::kNotReadyToSwitchOn;
  prev_controlword_ = 0;
  persistent_fault_ = false;
  UpdateFeedbackObjects();
}

// ---------------- lifecycle ----------------

void SimulatedDs402Node::Impl::PowerOnLocked(double now) {
  nmt_ = NmtState::kBootUp;
  booting_ = true;
  boot_due_ = now + o_.boot_time_s;
  state_ = S::kNotReadyToSwitchOn;
  motor_.Stop();
}

void SimulatedDs402Node::Impl::FinishBootLocked(double now) {
  booting_ = false;
  if (o_.protocol == SimulatedDs402NodeOptions::Protocol::kTmlcan) {
    next_tmlcan_ = now;
    return;
  }
  nmt_ = NmtState::kPreOperational;
  Send(canopen::EncodeHeartbeat(o_.node_id, NmtState::kBootUp));
  ++snap_.boot_ups;
  state_ = S::kSwitchOnDisabled;  // Transition 1: initialisation done.
  next_heartbeat_ = now;
  UpdateFeedbackObjects();
}

void SimulatedDs402Node::Impl::Run() {
  while (!stop_) {
    double wait = 0.002;
    {
      std::lock_guard<std::mutex> lock(mu_);
      const double now = Now();
      now_ = now;
      ProcessRequestsLocked(now);
      TimersLocked(now);
      timers_s_ = now;
      if (booting_) wait = std::min(wait, std::max(0.0, boot_due_ - now));
    }
    transport_->WaitReadable(wait);
    std::lock_guard<std::mutex> lock(mu_);
    CanFrame f;
    for (int n = 0; n < 512 && transport_->Receive(&f) == CanIoStatus::kOk; ++n) {
      ++snap_.frames_received;
      if (muted_ || booting_ || f.error) continue;
      if (o_.protocol == SimulatedDs402NodeOptions::Protocol::kTmlcan) continue;
      now_ = Now();
      Handle(f, now_);
    }
  }
}

void SimulatedDs402Node::Impl::ProcessRequestsLocked(double now) {
  if (pending_power_cycle_) {
    pending_power_cycle_ = false;
    ResetApplication();
    PowerOnLocked(now);
  }
  if (pending_fault_) {
    pending_fault_ = false;
    RaiseFault(pending_fault_code_, pending_fault_persistent_);
  }
}

void SimulatedDs402Node::Impl::TimersLocked(double now) {
  if (booting_) {
    if (now >= boot_due_) FinishBootLocked(now);
    return;
  }
  if (state_ == S::kFaultReactionActive) {
    state_ = S::kFault;  // Transition 14 (the reaction is instantaneous here).
    UpdateFeedbackObjects();
  }
  if (o_.protocol == SimulatedDs402NodeOptions::Protocol::kTmlcan) {
    if (!muted_ && now >= next_tmlcan_) {
      // Synthetic 29-bit traffic: only its format matters for the master.
      CanFrame f;
      f.extended = true;
      f.id = 0x00010000u | (static_cast<std::uint32_t>(o_.node_id) << 8);
      f.dlc = 4;
      canopen::PutU32(f.data.data(), tmlcan_counter_++);
      Send(f);
      next_tmlcan_ = now + o_.tmlcan_frame_period_s;
    }
    return;
  }
  SuperviseLocked(now);
  const double hb_period = static_cast<double>(Get(0x1017, 0)) * 1e-3;
  if (hb_period > 0.0 && now >= next_heartbeat_) {
    if (!muted_) Send(canopen::EncodeHeartbeat(o_.node_id, nmt_));
    next_heartbeat_ = std::max(next_heartbeat_ + hb_period, now);
  }
  if (nmt_ == NmtState::kOperational && !muted_) {
    for (int n = 1; n <= canopen::kMaxPdos; ++n) {
      const std::uint16_t tc = canopen::PdoCommIndex(false, n);
      const auto cob = static_cast<std::uint32_t>(Get(tc, 1));
      const auto type = Get(tc, 2);
      const double timer = static_cast<double>(Get(tc, 5)) * 1e-3;
      if ((cob & canopen::kPdoCobIdInvalid) != 0 || type < 254 || timer <= 0.0) continue;
      TpdoRuntime& rt = tpdo_[static_cast<std::size_t>(n - 1)];
      if (now >= rt.next_due) {
        SendTpdo(n);
        rt.next_due = std::max(rt.next_due + timer, now);
      }
    }
  }
}

void SimulatedDs402Node::Impl::Send(const CanFrame& f) {
  if (muted_) return;
  transport_->Send(f);
}

// ---------------- frame handling ----------------

void SimulatedDs402Node::Impl::Handle(const CanFrame& f, double now) {
  if (consumer_.OnFrame(f, now)) return;
  NmtCommand cmd;
  std::uint8_t target = 0;
  if (canopen::DecodeNmt(f, &cmd, &target)) {
    if (target == 0 || target == o_.node_id) HandleNmt(cmd, now);
    return;
  }
  if (f.extended || f.rtr) return;
  if (canopen::IsSync(f)) {
    if (nmt_ == NmtState::kOperational) OnSync(now, canopen::SyncCounter(f));
    return;
  }
  canopen::SdoRequest req;
  if (canopen::DecodeSdoRequest(f, o_.node_id, &req)) {
    if (nmt_ != NmtState::kStopped) HandleSdo(req);
    return;
  }
  if (nmt_ != NmtState::kOperational) return;
  for (int n = 1; n <= canopen::kMaxPdos; ++n) {
    const auto cob = static_cast<std::uint32_t>(Get(canopen::PdoCommIndex(true, n), 1));
    if ((cob & canopen::kPdoCobIdInvalid) == 0 && (cob & 0x7FF) == f.id) {
      HandleRpdo(n, f);
      return;
    }
  }
}

void SimulatedDs402Node::Impl::HandleNmt(NmtCommand cmd, double now) {
  switch (cmd) {
    case NmtCommand::kStart:
      nmt_ = NmtState::kOperational;
      break;
    case NmtCommand::kStop:
      nmt_ = NmtState::kStopped;
      break;
    case NmtCommand::kEnterPreOperational:
      nmt_ = NmtState::kPreOperational;
      break;
    case NmtCommand::kResetNode:
      ResetApplication();
      PowerOnLocked(now);
      break;
    case NmtCommand::kResetCommunication: {
      ResetCommunicationObjects();
      const S keep = state_;
      PowerOnLocked(now);
      state_ = keep == S::kNotReadyToSwitchOn ? S::kSwitchOnDisabled : keep;
      break;
    }
  }
}

int SimulatedDs402Node::Impl::MappedBytes(std::uint16_t map_index) const {
  int bits = 0;
  const auto n = Get(map_index, 0);
  for (std::uint8_t s = 1; s <= n; ++s) bits += static_cast<int>(Get(map_index, s) & 0xFF);
  return (bits + 7) / 8;
}

void SimulatedDs402Node::Impl::HandleRpdo(int n, const CanFrame& f) {
  const std::uint16_t rm = canopen::PdoMapIndex(true, n);
  if (f.dlc < MappedBytes(rm)) {
    canopen::EmcyMessage m;
    m.node = o_.node_id;
    m.code = 0x8210;  // PDO not processed due to length error.
    m.error_register = 0x11;
    Send(canopen::EncodeEmcy(m));
    return;
  }
  ++snap_.rpdos;
  RpdoRuntime& rt = rpdo_[static_cast<std::size_t>(n - 1)];
  rt.data = f.data;
  const auto type = Get(canopen::PdoCommIndex(true, n), 2);
  if (type <= 240) {
    rt.pending = true;  // Takes effect on the next SYNC.
  } else {
    ApplyRpdo(n);
  }
}

void SimulatedDs402Node::Impl::ApplyRpdo(int n) {
  RpdoRuntime& rt = rpdo_[static_cast<std::size_t>(n - 1)];
  rt.pending = false;
  const std::uint16_t rm = canopen::PdoMapIndex(true, n);
  const auto count = Get(rm, 0);
  int offset = 0;
  for (std::uint8_t s = 1; s <= count; ++s) {
    const auto w = static_cast<std::uint32_t>(Get(rm, s));
    const auto index = static_cast<std::uint16_t>(w >> 16);
    const auto sub = static_cast<std::uint8_t>(w >> 8);
    const int bytes = static_cast<int>(w & 0xFF) / 8;
    auto it = od_.find(Key(index, sub));
    if (it != od_.end() && offset + bytes <= 8) {
      WriteObject(index, sub, DecodeValue(it->second.type, rt.data.data() + offset));
    }
    offset += bytes;
  }
}

void SimulatedDs402Node::Impl::SendTpdo(int n) {
  Send(BuildTpdo(n));
  ++snap_.tpdos;
}

CanFrame SimulatedDs402Node::Impl::BuildTpdo(int n) const {
  const std::uint16_t tc = canopen::PdoCommIndex(false, n);
  const std::uint16_t tm = canopen::PdoMapIndex(false, n);
  CanFrame f;
  f.id = static_cast<std::uint32_t>(Get(tc, 1)) & 0x7FF;
  int offset = 0;
  const auto count = Get(tm, 0);
  for (std::uint8_t s = 1; s <= count; ++s) {
    const auto w = static_cast<std::uint32_t>(Get(tm, s));
    const int bytes = static_cast<int>(w & 0xFF) / 8;
    if (offset + bytes > 8) break;
    EncodeValue(Get(static_cast<std::uint16_t>(w >> 16), static_cast<std::uint8_t>(w >> 8)), bytes,
                f.data.data() + offset);
    offset += bytes;
  }
  f.dlc = static_cast<std::uint8_t>(offset);
  return f;
}

SimulatedDs402Node::SimulatedDs402Node(std::unique_ptr<CanTransport> transport,
                                       const SimulatedDs402NodeOptions& options)
    : options_(options) {
  ATC_THROW_UNLESS(transport != nullptr, "SimulatedDs402Node: null transport");
  options_.Validate();
  impl_ = std::make_unique<Impl>(std::move(transport), options_);
}

SimulatedDs402Node::~SimulatedDs402Node() { Stop(); }

void SimulatedDs402Node::Start() { impl_->Start(); }
void SimulatedDs402Node::Stop() noexcept { impl_->Stop(); }
void SimulatedDs402Node::InjectFault(std::uint16_t code, bool persistent) {
  impl_->InjectFault(code, persistent);
}
void SimulatedDs402Node::ClearFaultCondition() { impl_->ClearFaultCondition(); }
void SimulatedDs402Node::SetMuted(bool muted) { impl_->SetMuted(muted); }
void SimulatedDs402Node::StickOutputs(bool stuck) { impl_->StickOutputs(stuck); }
void SimulatedDs402Node::SetFeedbackLag(int syncs) {
  ATC_THROW_UNLESS(syncs >= 0 && syncs <= 1000,
                   "SimulatedDs402Node::SetFeedbackLag: " << syncs << " SYNCs: must be in 0..1000");
  impl_->SetFeedbackLag(syncs);
}
void SimulatedDs402Node::PowerCycle() { impl_->PowerCycle(); }
SimulatedNodeSnapshot SimulatedDs402Node::snapshot() const { return impl_->Snapshot(); }

}  // namespace atc::hw
