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

class SimulatedDs402Node::Impl {
 public:
  double Now() const { return o_.clock ? o_.clock() : SteadyNow(); }

  Impl(std::unique_ptr<CanTransport> transport, const SimulatedDs402NodeOptions& o)
      : o_(o), transport_(std::move(transport)), motor_(o.dynamics, o.initial_position_counts) {
    ResetApplication();
  }

  ~Impl() { Stop(); }

  void Start() {
    std::lock_guard<std::mutex> lock(mu_);
    if (thread_.joinable()) return;
    stop_ = false;
    PowerOnLocked(Now());
    thread_ = std::thread([this] { Run(); });
  }

  void Stop() noexcept {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }

  // Requests from other threads.
  void InjectFault(std::uint16_t code, bool persistent) {
    std::lock_guard<std::mutex> lock(mu_);
    pending_fault_ = true;
    pending_fault_code_ = code;
    pending_fault_persistent_ = persistent;
  }
  void ClearFaultCondition() {
    std::lock_guard<std::mutex> lock(mu_);
    persistent_fault_ = false;
  }
  void SetMuted(bool muted) {
    std::lock_guard<std::mutex> lock(mu_);
    muted_ = muted;
  }
  void PowerCycle() {
    std::lock_guard<std::mutex> lock(mu_);
    pending_power_cycle_ = true;
  }

  SimulatedNodeSnapshot Snapshot() const {
    std::lock_guard<std::mutex> lock(mu_);
    SimulatedNodeSnapshot s = snap_;
    s.nmt_state = nmt_;
    s.state = state_;
    s.statusword = Statusword();
    s.controlword = static_cast<std::uint16_t>(Get(0x6040, 0));
    s.mode = static_cast<std::int8_t>(Get(0x6061, 0));
    s.position_counts = static_cast<std::int32_t>(std::lround(motor_.position()));
    s.velocity_counts_per_s = motor_.velocity();
    s.target_counts = static_cast<std::int32_t>(Get(0x607A, 0));
    s.heartbeat_ms = static_cast<std::uint16_t>(Get(0x1017, 0));
    s.interpolation_period_value = static_cast<std::uint8_t>(Get(0x60C2, 1));
    s.interpolation_period_index = static_cast<std::int8_t>(Get(0x60C2, 2));
    s.muted = muted_;
    s.clock_s = timers_s_;
    s.digital_outputs = sim::EffectiveOutputs(static_cast<std::uint32_t>(Get(0x60FE, 1)),
                                              static_cast<std::uint32_t>(Get(0x60FE, 2)));
    s.consumer_entry = static_cast<std::uint32_t>(Get(0x1016, 1));
    s.master_supervised = consumer_.running() && !consumer_.lost();
    s.master_heartbeat_s = consumer_.last_heartbeat_s();
    s.master_losses = consumer_.losses();
    s.master_lost_s = consumer_.lost_at_s();
    return s;
  }

 private:
  // ---------------- object dictionary ----------------
  void Add(std::uint16_t index, std::uint8_t sub, OdType type, bool writable, std::int64_t value,
           bool mappable = false) {
    OdEntry e;
    e.type = type;
    e.writable = writable;
    e.mappable = mappable;
    e.value = value;
    od_[Key(index, sub)] = e;
  }
  void AddString(std::uint16_t index, const std::string& text) {
    OdEntry e;
    e.type = OdType::kString;
    e.text = text;
    od_[Key(index, 0)] = e;
  }
  std::int64_t Get(std::uint16_t index, std::uint8_t sub) const {
    auto it = od_.find(Key(index, sub));
    return it == od_.end() ? 0 : it->second.value;
  }
  void Set(std::uint16_t index, std::uint8_t sub, std::int64_t v) {
    auto it = od_.find(Key(index, sub));
    if (it != od_.end()) it->second.value = v;
  }
  bool HasIndex(std::uint16_t index) const {
    auto it = od_.lower_bound(Key(index, 0));
    return it != od_.end() && (it->first >> 8) == index;
  }

  void ResetCommunicationObjects() {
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
  }

  void ResetApplication() {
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
    Add(0x60C2, 0, OdType::kU8, false, 2);
    Add(0x60C2, 1, OdType::kU8, true, 1);
    Add(0x60C2, 2, OdType::kI8, true, -3);
    state_ = S::kNotReadyToSwitchOn;
    prev_controlword_ = 0;
    persistent_fault_ = false;
    UpdateFeedbackObjects();
  }

  // ---------------- lifecycle ----------------
  void PowerOnLocked(double now) {
    nmt_ = NmtState::kBootUp;
    booting_ = true;
    boot_due_ = now + o_.boot_time_s;
    state_ = S::kNotReadyToSwitchOn;
    motor_.Stop();
  }

  void FinishBootLocked(double now) {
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

  void Run() {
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

  void ProcessRequestsLocked(double now) {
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

  void TimersLocked(double now) {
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

  void Send(const CanFrame& f) {
    if (muted_) return;
    transport_->Send(f);
  }

  // ---------------- frame handling ----------------
  void Handle(const CanFrame& f, double now) {
    if (consumer_.OnFrame(f, now)) return;
    NmtCommand cmd;
    std::uint8_t target = 0;
    if (canopen::DecodeNmt(f, &cmd, &target)) {
      if (target == 0 || target == o_.node_id) HandleNmt(cmd, now);
      return;
    }
    if (f.extended || f.rtr) return;
    if (canopen::IsSync(f)) {
      if (nmt_ == NmtState::kOperational) OnSync(now);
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

  void HandleNmt(NmtCommand cmd, double now) {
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

  int MappedBytes(std::uint16_t map_index) const {
    int bits = 0;
    const auto n = Get(map_index, 0);
    for (std::uint8_t s = 1; s <= n; ++s) bits += static_cast<int>(Get(map_index, s) & 0xFF);
    return (bits + 7) / 8;
  }

  void HandleRpdo(int n, const CanFrame& f) {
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

  void ApplyRpdo(int n) {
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

  void SendTpdo(int n) {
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
      EncodeValue(Get(static_cast<std::uint16_t>(w >> 16), static_cast<std::uint8_t>(w >> 8)),
                  bytes, f.data.data() + offset);
      offset += bytes;
    }
    f.dlc = static_cast<std::uint8_t>(offset);
    Send(f);
    ++snap_.tpdos;
  }

  // ---------------- SDO server ----------------
  void HandleSdo(const canopen::SdoRequest& r) {
    ++snap_.sdo_requests;
    const std::uint8_t id = o_.node_id;
    switch (r.kind) {
      case canopen::SdoRequestKind::kUploadInit: {
        segmented_.active = false;
        auto it = od_.find(Key(r.index, r.sub));
        if (it == od_.end()) {
          Abort(r, HasIndex(r.index) ? canopen::kSdoAbortNoSubindex : canopen::kSdoAbortNoObject);
          return;
        }
        const OdEntry& e = it->second;
        if (!e.readable) {
          Abort(r, canopen::kSdoAbortWriteOnly);
          return;
        }
        if (e.type == OdType::kString) {
          if (e.text.size() <= 4 && !e.text.empty()) {
            Send(canopen::EncodeSdoUploadReply(id, r.index, r.sub,
                                               reinterpret_cast<const std::uint8_t*>(e.text.data()),
                                               static_cast<std::uint8_t>(e.text.size())));
          } else {
            segmented_.active = true;
            segmented_.data = e.text;
            segmented_.offset = 0;
            segmented_.toggle = false;
            segmented_.index = r.index;
            segmented_.sub = r.sub;
            Send(canopen::EncodeSdoUploadSegmentedInitReply(
                id, r.index, r.sub, static_cast<std::uint32_t>(e.text.size())));
          }
          return;
        }
        std::uint8_t d[4];
        const int size = TypeSize(e.type);
        EncodeValue(e.value, size, d);
        Send(canopen::EncodeSdoUploadReply(id, r.index, r.sub, d, static_cast<std::uint8_t>(size)));
        return;
      }
      case canopen::SdoRequestKind::kUploadSegment: {
        if (!segmented_.active) {
          Abort(r, canopen::kSdoAbortCommand);
          return;
        }
        if (r.toggle != segmented_.toggle) {
          segmented_.active = false;
          Send(canopen::EncodeSdoAbort(id, segmented_.index, segmented_.sub,
                                       canopen::kSdoAbortToggle, true));
          return;
        }
        const std::size_t left = segmented_.data.size() - segmented_.offset;
        const std::size_t n = std::min<std::size_t>(7, left);
        const bool last = n == left;
        Send(canopen::EncodeSdoUploadSegmentReply(
            id, segmented_.toggle,
            reinterpret_cast<const std::uint8_t*>(segmented_.data.data()) + segmented_.offset,
            static_cast<std::uint8_t>(n), last));
        segmented_.offset += n;
        segmented_.toggle = !segmented_.toggle;
        if (last) segmented_.active = false;
        return;
      }
      case canopen::SdoRequestKind::kDownloadExpedited: {
        segmented_.active = false;
        const std::uint32_t abort = Download(r);
        if (abort != 0) {
          Abort(r, abort);
        } else {
          Send(canopen::EncodeSdoDownloadAck(id, r.index, r.sub));
        }
        return;
      }
      case canopen::SdoRequestKind::kAbort:
        segmented_.active = false;
        return;
      case canopen::SdoRequestKind::kDownloadSegmentedInit:
        Abort(r, canopen::kSdoAbortUnsupportedAccess);
        return;
      case canopen::SdoRequestKind::kUnknown:
        Abort(r, canopen::kSdoAbortCommand);
        return;
    }
  }

  void Abort(const canopen::SdoRequest& r, std::uint32_t code) {
    Send(canopen::EncodeSdoAbort(o_.node_id, r.index, r.sub, code, true));
  }

  bool PdoEnabled(bool rpdo, int n) const {
    return (static_cast<std::uint32_t>(Get(canopen::PdoCommIndex(rpdo, n), 1)) &
            canopen::kPdoCobIdInvalid) == 0;
  }

  /// Validates a mapping word for a PDO direction; 0 or an abort code.
  std::uint32_t CheckMapWord(bool rpdo, std::uint32_t w) const {
    if (w == 0) return 0;
    auto it = od_.find(Key(static_cast<std::uint16_t>(w >> 16), static_cast<std::uint8_t>(w >> 8)));
    if (it == od_.end()) return canopen::kSdoAbortNoObject;
    const OdEntry& e = it->second;
    if (!e.mappable || (rpdo && !e.writable) ||
        TypeSize(e.type) * 8 != static_cast<int>(w & 0xFF)) {
      return canopen::kSdoAbortNotMappable;
    }
    return 0;
  }

  std::uint32_t Download(const canopen::SdoRequest& r) {
    auto it = od_.find(Key(r.index, r.sub));
    if (it == od_.end()) {
      return HasIndex(r.index) ? canopen::kSdoAbortNoSubindex : canopen::kSdoAbortNoObject;
    }
    OdEntry& e = it->second;
    if (!e.writable) return canopen::kSdoAbortReadOnly;
    if (e.type == OdType::kString) return canopen::kSdoAbortUnsupportedAccess;
    const int size = TypeSize(e.type);
    if (r.size > size) return canopen::kSdoAbortLengthHigh;
    if (r.size < size) return canopen::kSdoAbortLengthLow;
    const std::int64_t v = DecodeValue(e.type, r.data);
    // PDO objects: CiA 301 §7.4.8 procedure.
    const std::uint16_t idx = r.index;
    const bool rcomm = idx >= 0x1400 && idx <= 0x1403;
    const bool tcomm = idx >= 0x1800 && idx <= 0x1803;
    const bool rmap = idx >= 0x1600 && idx <= 0x1603;
    const bool tmap = idx >= 0x1A00 && idx <= 0x1A03;
    if (rcomm || tcomm) {
      const int n = (idx & 0xFF) + 1;
      const bool enabled = PdoEnabled(rcomm, n);
      if (r.sub == 1) {
        const auto cob = static_cast<std::uint32_t>(v);
        const bool enable = (cob & canopen::kPdoCobIdInvalid) == 0;
        if (enabled && enable && (cob & 0x7FF) != (static_cast<std::uint32_t>(e.value) & 0x7FF)) {
          return canopen::kSdoAbortInvalidValue;  // The id changes only while disabled.
        }
        if ((cob & 0x7FF) == 0 || (cob & 0x20000000u) != 0) return canopen::kSdoAbortInvalidValue;
      } else if (r.sub == 3 && enabled) {
        return canopen::kSdoAbortParamIncompatible;
      } else if (r.sub == 2 && v > 240 && v < 254) {
        return canopen::kSdoAbortInvalidValue;
      }
    }
    if (rmap || tmap) {
      const int n = (idx & 0xFF) + 1;
      if (PdoEnabled(rmap, n)) return canopen::kSdoAbortParamIncompatible;
      if (r.sub == 0) {
        if (v > 8) return canopen::kSdoAbortValueHigh;
        int bits = 0;
        for (std::uint8_t s = 1; s <= v; ++s) {
          const auto w = static_cast<std::uint32_t>(Get(idx, s));
          if (w == 0) return canopen::kSdoAbortNotMappable;
          const std::uint32_t a = CheckMapWord(rmap, w);
          if (a != 0) return a;
          bits += static_cast<int>(w & 0xFF);
        }
        if (bits > 64) return canopen::kSdoAbortPdoLength;
      } else {
        if (Get(idx, 0) != 0) return canopen::kSdoAbortParamIncompatible;
        const std::uint32_t a = CheckMapWord(rmap, static_cast<std::uint32_t>(v));
        if (a != 0) return a;
      }
    }
    const std::uint32_t range = sim::ValueRangeAbort(idx, r.sub, v);
    if (range != 0) return range;
    if (o_.ack_without_storing != 0 && idx == o_.ack_without_storing) return 0;
    WriteObject(idx, r.sub, v);
    return 0;
  }

  /// Stores a value with the side effects of the object.
  void WriteObject(std::uint16_t index, std::uint8_t sub, std::int64_t v) {
    Set(index, sub, v);
    if (index == 0x6040) ApplyControlword(static_cast<std::uint16_t>(v));
    if (index == 0x6060) Set(0x6061, 0, v);
    if (index == 0x1016 && sub == 1) consumer_.Configure(static_cast<std::uint32_t>(v));
    if ((index >= 0x1800 && index <= 0x1803) && sub == 1) {
      tpdo_[static_cast<std::size_t>(index - 0x1800)] = TpdoRuntime{};
    }
  }

  // ---------------- CiA 402 ----------------
  std::uint16_t Statusword() const {
    std::uint16_t sw = EncodeStatusword(state_, o_.statusword_quick_stop_bit);
    sw |= kStatusRemote;
    if (state_ == S::kOperationEnabled && Get(0x6061, 0) == 8) {
      sw |= kStatusFollowingCommand;
      if (std::abs(static_cast<double>(Get(0x607A, 0)) - motor_.position()) < 1.0) {
        sw |= kStatusTargetReached;
      }
    }
    if (persistent_fault_) sw |= kStatusWarning;
    return sw;
  }

  void UpdateFeedbackObjects() {
    const auto pos = static_cast<std::int64_t>(std::lround(motor_.position()));
    Set(0x6064, 0, pos);
    Set(0x6063, 0, pos);
    Set(0x606C, 0, static_cast<std::int64_t>(std::lround(motor_.velocity())));
    Set(0x6041, 0, Statusword());
  }

  void EnterState(S next) {
    if (next == S::kOperationEnabled && state_ != S::kOperationEnabled) {
      awaiting_first_target_ = true;
      snap_.position_at_enable_counts = static_cast<std::int32_t>(std::lround(motor_.position()));
    }
    if (next != state_) snap_.state_entered_s = now_;
    // Outputs drop with a quick stop or a fault (the spindle enable is wired to one).
    if (next == S::kQuickStopActive || next == S::kFaultReactionActive || next == S::kFault) {
      Set(0x60FE, 1, 0);
    }
    state_ = next;
    UpdateFeedbackObjects();
  }

  bool QuickStopStays() const {
    const auto option = Get(0x605A, 0);
    return option >= 5 && option <= 8;
  }

  void ApplyControlword(std::uint16_t cwv) {
    const bool rising = (cwv & 0x80) != 0 && (prev_controlword_ & 0x80) == 0;
    prev_controlword_ = cwv;
    const Ds402Command cmd = DecodeControlword(cwv);
    switch (state_) {
      case S::kFault:
        if (rising && !persistent_fault_) {
          ++snap_.fault_resets;
          Set(0x1001, 0, 0);
          canopen::EmcyMessage m;  // Error reset.
          m.node = o_.node_id;
          Send(canopen::EncodeEmcy(m));
          EnterState(S::kSwitchOnDisabled);  // Transition 15.
        }
        return;
      case S::kSwitchOnDisabled:
        if (cmd == Ds402Command::kShutdown) EnterState(S::kReadyToSwitchOn);
        return;
      case S::kReadyToSwitchOn:
        if (cmd == Ds402Command::kSwitchOn) EnterState(S::kSwitchedOn);
        if (cmd == Ds402Command::kEnableOperation) EnterState(S::kSwitchedOn);  // 3, then 4.
        if (cmd == Ds402Command::kDisableVoltage || cmd == Ds402Command::kQuickStop) {
          EnterState(S::kSwitchOnDisabled);
        }
        return;
      case S::kSwitchedOn:
        if (cmd == Ds402Command::kEnableOperation) EnterState(S::kOperationEnabled);
        if (cmd == Ds402Command::kShutdown) EnterState(S::kReadyToSwitchOn);
        if (cmd == Ds402Command::kDisableVoltage || cmd == Ds402Command::kQuickStop) {
          EnterState(S::kSwitchOnDisabled);
        }
        return;
      case S::kOperationEnabled:
        if (cmd == Ds402Command::kSwitchOn) EnterState(S::kSwitchedOn);
        if (cmd == Ds402Command::kShutdown) EnterState(S::kReadyToSwitchOn);
        if (cmd == Ds402Command::kDisableVoltage) EnterState(S::kSwitchOnDisabled);
        if (cmd == Ds402Command::kQuickStop) EnterState(S::kQuickStopActive);
        return;
      case S::kQuickStopActive:
        if (cmd == Ds402Command::kDisableVoltage) EnterState(S::kSwitchOnDisabled);
        if (cmd == Ds402Command::kEnableOperation && QuickStopStays()) {
          EnterState(S::kOperationEnabled);  // Transition 16.
        }
        return;
      default:
        return;
    }
  }

  void RaiseFault(std::uint16_t code, bool persistent) {
    persistent_fault_ = persistent_fault_ || persistent;
    std::uint8_t reg = 0x01;
    if ((code & 0xF000) == 0x2000) reg |= 0x02;
    if ((code & 0xF000) == 0x3000) reg |= 0x04;
    if ((code & 0xF000) == 0x4000) reg |= 0x08;
    if ((code & 0xFF00) == 0x8100 || code == 0x7500) reg |= 0x10;
    if ((code & 0xFF00) == 0xFF00) reg |= 0x80;
    Set(0x1001, 0, reg);
    canopen::EmcyMessage m;
    m.node = o_.node_id;
    m.code = code;
    m.error_register = reg;
    Send(canopen::EncodeEmcy(m));
    ++snap_.emcys;
    snap_.last_emcy_code = code;
    if (state_ != S::kFault && state_ != S::kFaultReactionActive) {
      EnterState(S::kFaultReactionActive);  // Transition 13; 14 follows in TimersLocked.
    }
    motor_.Stop();
  }

  double InterpolationPeriod() const {
    const double value = static_cast<double>(Get(0x60C2, 1));
    const double exponent = static_cast<double>(Get(0x60C2, 2));
    const double p = value * std::pow(10.0, exponent);
    return p > 0.0 ? p : 1e-3;
  }

  void OnSync(double now) {
    ++snap_.syncs;
    last_sync_s_ = now;
    for (int n = 1; n <= canopen::kMaxPdos; ++n) {
      if (rpdo_[static_cast<std::size_t>(n - 1)].pending) ApplyRpdo(n);
    }
    // Level-triggered commands act every cycle (e.g. 0x0F from Ready to Switch On: 3 then 4).
    ApplyControlword(static_cast<std::uint16_t>(Get(0x6040, 0)));
    const double dt = InterpolationPeriod();
    if (state_ == S::kOperationEnabled) {
      if (Get(0x6061, 0) == 8) {
        double target = static_cast<double>(Get(0x607A, 0));
        if (awaiting_first_target_) {
          awaiting_first_target_ = false;
          snap_.has_first_enabled_target = true;
          snap_.first_enabled_target_counts = static_cast<std::int32_t>(target);
        }
        const auto lo = Get(0x607D, 1);
        const auto hi = Get(0x607D, 2);
        if (lo < hi && (target < static_cast<double>(lo) || target > static_cast<double>(hi))) {
          RaiseFault(target > static_cast<double>(hi) ? 0xFF06 : 0xFF07, false);
        } else {
          motor_.Step(target, dt);
          const auto window = static_cast<std::uint32_t>(Get(0x6065, 0));
          if (window != 0xFFFFFFFFu &&
              std::abs(target - motor_.position()) > static_cast<double>(window)) {
            RaiseFault(0x8611, false);
          }
        }
      } else {
        motor_.Brake(dt);
      }
    } else if (state_ == S::kQuickStopActive) {
      motor_.Brake(dt, QuickStopDeceleration());
      if (motor_.velocity() == 0.0 && !QuickStopStays()) EnterState(S::kSwitchOnDisabled);  // 12
    } else {
      motor_.Stop();
    }
    UpdateFeedbackObjects();
    for (int n = 1; n <= canopen::kMaxPdos; ++n) {
      if (!PdoEnabled(false, n)) continue;
      const auto type = Get(canopen::PdoCommIndex(false, n), 2);
      if (type > 240) continue;
      TpdoRuntime& rt = tpdo_[static_cast<std::size_t>(n - 1)];
      if (++rt.sync_counter >= std::max<std::int64_t>(1, type)) {
        rt.sync_counter = 0;
        SendTpdo(n);
      }
    }
  }

  double QuickStopDeceleration() const { return static_cast<double>(Get(0x6085, 0)); }

  /// Consumer heartbeat and the quick stop that runs without SYNC.
  void SuperviseLocked(double now) {
    if (consumer_.Expired(now)) OnMasterLost();
    // A quick stop (e.g. after the master vanished) brakes on the node's own
    // clock once the SYNCs stop: a real drive does not need them to stop.
    if (state_ == S::kQuickStopActive && now - last_sync_s_ > 3.0 * InterpolationPeriod()) {
      const double from = std::max(last_sync_s_, last_free_brake_s_);
      motor_.Brake(std::max(0.0, now - from), QuickStopDeceleration());
      last_free_brake_s_ = now;
      if (motor_.velocity() == 0.0 && !QuickStopStays()) EnterState(S::kSwitchOnDisabled);  // 12
      UpdateFeedbackObjects();
    }
  }

  /// The master's heartbeat stopped: EMCY, the 0x6007 action, outputs off.
  void OnMasterLost() {
    Set(0x60FE, 1, 0);
    const sim::AbortConnectionAction action = sim::DecodeAbortConnectionOption(Get(0x6007, 0));
    if (action == sim::AbortConnectionAction::kFault) {
      RaiseFault(sim::kEmcyHeartbeatLost, false);
      return;
    }
    Set(0x1001, 0, 0x11);  // Generic + communication error.
    canopen::EmcyMessage m;
    m.node = o_.node_id;
    m.code = sim::kEmcyHeartbeatLost;
    m.error_register = 0x11;
    Send(canopen::EncodeEmcy(m));
    ++snap_.emcys;
    snap_.last_emcy_code = m.code;
    std::uint16_t command = controlword::kEnableOperation;
    if (action == sim::AbortConnectionAction::kDisableVoltage)
      command = controlword::kDisableVoltage;
    if (action == sim::AbortConnectionAction::kQuickStop) command = controlword::kQuickStop;
    if (action == sim::AbortConnectionAction::kNone) return;
    // The stored controlword becomes the command too, so that a stale RPDO
    // value re-applied at a later SYNC cannot undo the reaction.
    Set(0x6040, 0, command);
    last_free_brake_s_ = now_;
    ApplyControlword(command);
    if (state_ == S::kSwitchOnDisabled || state_ == S::kSwitchedOn ||
        state_ == S::kReadyToSwitchOn) {
      motor_.Stop();
    }
  }

  struct TpdoRuntime {
    std::int64_t sync_counter{0};
    double next_due{0.0};
  };
  struct RpdoRuntime {
    bool pending{false};
    std::array<std::uint8_t, 8> data{};
  };
  struct Segmented {
    bool active{false};
    std::string data;
    std::size_t offset{0};
    bool toggle{false};
    std::uint16_t index{0};
    std::uint8_t sub{0};
  };

  SimulatedDs402NodeOptions o_;
  std::unique_ptr<CanTransport> transport_;
  mutable std::mutex mu_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::map<std::uint32_t, OdEntry> od_;
  std::array<TpdoRuntime, canopen::kMaxPdos> tpdo_{};
  std::array<RpdoRuntime, canopen::kMaxPdos> rpdo_{};
  Segmented segmented_;
  MotorDynamics motor_;
  NmtState nmt_{NmtState::kBootUp};
  S state_{S::kNotReadyToSwitchOn};
  std::uint16_t prev_controlword_{0};
  bool persistent_fault_{false};
  bool awaiting_first_target_{false};
  bool booting_{false};
  double boot_due_{0.0};
  double next_heartbeat_{0.0};
  double next_tmlcan_{0.0};
  std::uint32_t tmlcan_counter_{0};
  bool muted_{false};
  bool pending_fault_{false};
  std::uint16_t pending_fault_code_{0};
  bool pending_fault_persistent_{false};
  bool pending_power_cycle_{false};
  SimulatedNodeSnapshot snap_{};
  sim::HeartbeatConsumer consumer_;
  double now_{0.0};
  double timers_s_{0.0};
  double last_sync_s_{0.0};
  double last_free_brake_s_{0.0};
};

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
void SimulatedDs402Node::PowerCycle() { impl_->PowerCycle(); }
SimulatedNodeSnapshot SimulatedDs402Node::snapshot() const { return impl_->Snapshot(); }

}  // namespace atc::hw
