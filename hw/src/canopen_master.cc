#include "atc/hw/canopen_master.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>

#include "atc/common/error.h"

namespace atc::hw {

using canopen::EmcyMessage;
using canopen::NmtState;
using canopen::SdoReply;
using canopen::SdoReplyKind;

namespace {

std::string Hex(std::uint32_t v, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%0*X", digits, static_cast<unsigned>(v));
  return buf;
}

std::string Mux(std::uint16_t index, std::uint8_t sub) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%04X:%02X", index, sub);
  return buf;
}

bool MuxMatches(const SdoReply& r, std::uint16_t index, std::uint8_t sub) {
  return r.index == index && r.sub == sub;
}

}  // namespace

void CanopenMasterOptions::Validate() const {
  ATC_THROW_UNLESS(
      sdo_timeout_s > 0.0 && sdo_timeout_s <= 10.0,
      "CanopenMasterOptions.sdo_timeout_s = " << sdo_timeout_s << ": must be in (0, 10] s");
  ATC_THROW_UNLESS(
      sdo_attempts >= 1 && sdo_attempts <= 10,
      "CanopenMasterOptions.sdo_attempts = " << sdo_attempts << ": must be in [1, 10]");
  ATC_THROW_UNLESS(
      tmlcan_listen_s >= 0.0 && tmlcan_listen_s <= 10.0,
      "CanopenMasterOptions.tmlcan_listen_s = " << tmlcan_listen_s << ": must be in [0, 10] s");
}

const char* ToString(SdoStatus status) noexcept {
  switch (status) {
    case SdoStatus::kOk:
      return "ok";
    case SdoStatus::kTimeout:
      return "timeout";
    case SdoStatus::kMismatchedReply:
      return "reply for another object";
    case SdoStatus::kAbort:
      return "abort";
    case SdoStatus::kSizeMismatch:
      return "size mismatch";
    case SdoStatus::kProtocolError:
      return "protocol error";
    case SdoStatus::kTransportError:
      return "transport error";
  }
  return "unknown";
}

std::string DescribeSdoFailure(const SdoResult& r, std::uint8_t node, bool upload,
                               std::uint16_t index, std::uint8_t sub) {
  std::string s = "node " + std::to_string(node) + ": SDO " + (upload ? "upload " : "download ") +
                  Mux(index, sub) + ": " + ToString(r.status);
  switch (r.status) {
    case SdoStatus::kAbort:
      s += " " + Hex(r.abort_code, 8) + " (" + canopen::SdoAbortText(r.abort_code) + ")";
      break;
    case SdoStatus::kMismatchedReply:
      s += " (" + std::to_string(r.ignored_replies) + " reply(ies) for " +
           Mux(r.ignored_index, r.ignored_sub) + " rejected)";
      break;
    case SdoStatus::kSizeMismatch:
      s += " (" + std::to_string(r.size) + " bytes received)";
      break;
    default:
      break;
  }
  return s;
}

std::string NodeIdentity::Describe() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "node %u: CiA %u (device type 0x%08X), vendor 0x%08X, product 0x%08X (%u), "
                "revision 0x%08X, serial %u, firmware '%s'",
                node, profile(), device_type, vendor_id, product_code, product_code, revision,
                serial, firmware.c_str());
  return buf;
}

int PdoConfig::data_bytes() const {
  int bits = 0;
  for (const PdoMapping& m : mapping) bits += m.bits;
  return (bits + 7) / 8;
}

CanopenMaster::CanopenMaster(CanTransport* transport, const CanopenMasterOptions& options)
    : transport_(transport), options_(options) {
  ATC_THROW_UNLESS(transport_ != nullptr, "CanopenMaster: null transport");
  options_.Validate();
}

double CanopenMaster::Now() noexcept {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

CanIoStatus CanopenMaster::SendFrame(const CanFrame& frame) noexcept {
  const CanIoStatus s = transport_->Send(frame);
  if (s == CanIoStatus::kBusOff) bus_off_ = true;
  return s;
}

CanIoStatus CanopenMaster::SendNmt(canopen::NmtCommand command, std::uint8_t node) noexcept {
  return SendFrame(canopen::EncodeNmt(command, node));
}

CanIoStatus CanopenMaster::SendSync() noexcept { return SendFrame(canopen::EncodeSync()); }

CanIoStatus CanopenMaster::SendSync(std::uint8_t counter) noexcept {
  return SendFrame(canopen::EncodeSync(counter));
}

CanIoStatus CanopenMaster::SendPdo(std::uint32_t cob_id, const std::uint8_t* data,
                                   std::uint8_t size) noexcept {
  CanFrame f;
  f.id = cob_id & 0x7FF;
  f.dlc = std::min<std::uint8_t>(size, 8);
  std::memcpy(f.data.data(), data, f.dlc);
  return SendFrame(f);
}

void CanopenMaster::Dispatch(const CanFrame& f, double now) noexcept {
  ++frames_received_;
  if (f.error) {
    ++error_frames_;
    const CanErrorInfo info = DecodeErrorFrame(f);
    bus_state_ = NextBusState(bus_state_, info);
    if (info.bus_off) bus_off_ = true;
    return;
  }
  if (f.extended) {
    ++extended_frames_;
    return;
  }
  if (f.rtr) return;
  const std::uint32_t id = f.id;
  std::uint8_t node = 0;
  NmtState state{};
  if (canopen::DecodeHeartbeat(f, &node, &state)) {
    NodeMonitor& m = nodes_[node];
    m.last_heartbeat_s = now;
    m.heartbeat_seen = true;
    m.nmt_state = state;
    ++m.heartbeats;
    if (state == NmtState::kBootUp) ++m.boot_ups;
    return;
  }
  EmcyMessage emcy;
  if (canopen::DecodeEmcy(f, &emcy)) {
    NodeMonitor& m = nodes_[emcy.node];
    ++m.emcy_count;
    const int slot = (m.emcy_head + m.emcy_size) % NodeMonitor::kEmcyQueue;
    m.emcy[static_cast<std::size_t>(slot)] = emcy;
    if (m.emcy_size < NodeMonitor::kEmcyQueue) {
      ++m.emcy_size;
    } else {
      m.emcy_head = (m.emcy_head + 1) % NodeMonitor::kEmcyQueue;  // Overwrite the oldest.
    }
    return;
  }
  const std::uint32_t fn = id >> 7;  // Function code (4 bits).
  node = static_cast<std::uint8_t>(id & 0x7F);
  if (node == 0) return;
  if (fn == 3 || fn == 5 || fn == 7 || fn == 9) {  // TPDO1..4: 0x180, 0x280, 0x380, 0x480.
    NodeMonitor::Tpdo& t = nodes_[node].tpdo[static_cast<std::size_t>((fn - 3) / 2)];
    t.data = f.data;
    t.dlc = f.dlc;
    ++t.count;
    t.stamp_s = now;
    t.tpdo1_count = nodes_[node].tpdo[0].count;
    return;
  }
  if (fn == 0xB) {  // 0x580: SDO server -> client.
    sdo_reply_pending_ = true;
    sdo_reply_node_ = node;
    sdo_reply_frame_ = f;
  }
}

void CanopenMaster::CheckHeartbeats(double now) noexcept {
  for (NodeMonitor& m : nodes_) {
    if (m.watched && !m.heartbeat_lost && now - m.last_heartbeat_s > m.heartbeat_timeout_s) {
      m.heartbeat_lost = true;
    }
  }
}

int CanopenMaster::Poll() noexcept {
  int n = 0;
  CanFrame f;
  const double now = Now();
  while (transport_->Receive(&f) == CanIoStatus::kOk) {
    Dispatch(f, now);
    ++n;
    if (n >= 4096) break;  // Bounded even on a flooded bus.
  }
  const double after = Now();
  CheckHeartbeats(after);
  ProduceHeartbeatIfDue(after);
  return n;
}

void CanopenMaster::ProduceHeartbeat(std::uint8_t own_node, double period_s) {
  ATC_THROW_UNLESS(own_node >= 1 && own_node <= 127,
                   "ProduceHeartbeat: node id " << int{own_node} << " not in 1..127");
  ATC_THROW_UNLESS(period_s >= 0.0 && period_s <= 65.535,
                   "ProduceHeartbeat: period " << period_s << " s not in [0, 65.535]");
  own_node_ = own_node;
  own_heartbeat_period_s_ = period_s;
  next_own_heartbeat_s_ = 0.0;  // Due at once.
}

void CanopenMaster::ProduceHeartbeatIfDue(double now) noexcept {
  if (own_heartbeat_period_s_ <= 0.0 || now < next_own_heartbeat_s_) return;
  // Not while sending is closed after a bus-off: the first frames after a
  // restart belong to the caller (the stop commands), and the consumers must
  // see the loss of the bus as a loss of the master.
  if (bus_off_ || transport_->sending_closed()) return;
  if (SendFrame(canopen::EncodeHeartbeat(own_node_, NmtState::kOperational)) == CanIoStatus::kOk) {
    ++heartbeats_sent_;
  }
  // No catching up after a stall: one heartbeat, then the period again.
  const double planned = next_own_heartbeat_s_ + own_heartbeat_period_s_;
  next_own_heartbeat_s_ = planned > now ? planned : now + own_heartbeat_period_s_;
}

void CanopenMaster::Listen(double duration_s) {
  const double deadline = Now() + duration_s;
  while (true) {
    Poll();
    const double left = deadline - Now();
    if (left <= 0.0) break;
    transport_->WaitReadable(left);
  }
}

bool CanopenMaster::PopEmcy(std::uint8_t node, EmcyMessage* message) noexcept {
  NodeMonitor& m = nodes_[node & 0x7F];
  if (m.emcy_size == 0) return false;
  *message = m.emcy[static_cast<std::size_t>(m.emcy_head)];
  m.emcy_head = (m.emcy_head + 1) % NodeMonitor::kEmcyQueue;
  --m.emcy_size;
  return true;
}

void CanopenMaster::WatchHeartbeat(std::uint8_t node, double timeout_s) {
  ATC_THROW_UNLESS(node >= 1 && node <= 127,
                   "WatchHeartbeat: node id " << int{node} << " not in 1..127");
  ATC_THROW_UNLESS(timeout_s > 0.0, "WatchHeartbeat: timeout " << timeout_s << " s must be > 0");
  NodeMonitor& m = nodes_[node];
  m.watched = true;
  m.heartbeat_timeout_s = timeout_s;
  m.last_heartbeat_s = Now();  // Grace period: the clock starts now.
  m.heartbeat_lost = false;
}

void CanopenMaster::UnwatchHeartbeat(std::uint8_t node) noexcept {
  nodes_[node & 0x7F].watched = false;
  nodes_[node & 0x7F].heartbeat_lost = false;
}

void CanopenMaster::ClearHeartbeatLost(std::uint8_t node) noexcept {
  NodeMonitor& m = nodes_[node & 0x7F];
  m.heartbeat_lost = false;
  m.last_heartbeat_s = Now();
}

bool CanopenMaster::WaitForBootUp(std::uint8_t node, std::uint64_t boot_ups_before,
                                  double timeout_s) {
  const double deadline = Now() + timeout_s;
  while (true) {
    Poll();
    if (nodes_[node & 0x7F].boot_ups > boot_ups_before) return true;
    const double left = deadline - Now();
    if (left <= 0.0) return false;
    transport_->WaitReadable(left);
  }
}

bool CanopenMaster::WaitForNmtState(std::uint8_t node, NmtState state, double timeout_s) {
  const NodeMonitor& m = nodes_[node & 0x7F];
  const std::uint64_t before = m.heartbeats;
  const double deadline = Now() + timeout_s;
  while (true) {
    Poll();
    if (m.heartbeats > before && m.nmt_state == state) return true;
    const double left = deadline - Now();
    if (left <= 0.0) return false;
    transport_->WaitReadable(left);
  }
}

bool CanopenMaster::AwaitSdoReply(std::uint8_t node, double deadline, SdoReply* reply) {
  while (true) {
    CanFrame f;
    while (transport_->Receive(&f) == CanIoStatus::kOk) {
      sdo_reply_pending_ = false;
      Dispatch(f, Now());
      if (sdo_reply_pending_ && sdo_reply_node_ == node) {
        sdo_reply_pending_ = false;
        if (canopen::DecodeSdoReply(sdo_reply_frame_, node, reply)) return true;
      }
    }
    const double now = Now();
    CheckHeartbeats(now);
    ProduceHeartbeatIfDue(now);
    const double left = deadline - now;
    if (left <= 0.0) return false;
    // Wake up for the own heartbeat too.
    const double until_hb =
        own_heartbeat_period_s_ > 0.0 ? std::max(0.0, next_own_heartbeat_s_ - now) : left;
    transport_->WaitReadable(std::min(left, until_hb));
  }
}

bool CanopenMaster::AwaitMatchingSdoReply(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                          double deadline, SdoReply* reply, SdoResult* r) {
  while (true) {
    if (!AwaitSdoReply(node, deadline, reply)) {
      r->status = r->ignored_replies > 0 ? SdoStatus::kMismatchedReply : SdoStatus::kTimeout;
      return false;
    }
    if (reply->kind == SdoReplyKind::kUploadSegment) continue;  // Stale segment of an old transfer.
    if (MuxMatches(*reply, index, sub)) return true;
    ++r->ignored_replies;
    r->ignored_index = reply->index;
    r->ignored_sub = reply->sub;
  }
}

template <typename Attempt>
SdoResult CanopenMaster::RetryOnTimeout(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                        Attempt attempt) {
  SdoResult r;
  for (int i = 0; i < options_.sdo_attempts; ++i) {
    r = attempt();
    if (r.status != SdoStatus::kTimeout) return r;
  }
  // CiA 301: the client aborts a transfer it gives up on.
  SendFrame(canopen::EncodeSdoAbort(node, index, sub, canopen::kSdoAbortTimeout, false));
  return r;
}

SdoResult CanopenMaster::UploadOnce(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                    std::uint8_t* out, std::size_t capacity) {
  SdoResult r;
  if (SendFrame(canopen::EncodeSdoUploadRequest(node, index, sub)) != CanIoStatus::kOk) {
    r.status = SdoStatus::kTransportError;
    return r;
  }
  double deadline = Now() + options_.sdo_timeout_s;
  SdoReply reply;
  if (!AwaitMatchingSdoReply(node, index, sub, deadline, &reply, &r)) return r;
  switch (reply.kind) {
    case SdoReplyKind::kAbort:
      r.status = SdoStatus::kAbort;
      r.abort_code = reply.abort_code;
      return r;
    case SdoReplyKind::kUploadExpedited:
      r.size = reply.size;
      if (reply.size > capacity) {
        r.status = SdoStatus::kSizeMismatch;
        return r;
      }
      std::memcpy(out, reply.data, reply.size);
      return r;
    case SdoReplyKind::kUploadSegmentedInit:
      break;
    default:
      SendFrame(canopen::EncodeSdoAbort(node, index, sub, canopen::kSdoAbortCommand, false));
      r.status = SdoStatus::kProtocolError;
      return r;
  }
  // Segmented upload (e.g. 0x100A strings longer than 4 bytes).
  if (reply.size_indicated && reply.total_size > capacity) {
    SendFrame(canopen::EncodeSdoAbort(node, index, sub, canopen::kSdoAbortLengthHigh, false));
    r.status = SdoStatus::kSizeMismatch;
    r.size = reply.total_size;
    return r;
  }
  const std::uint32_t expected = reply.size_indicated ? reply.total_size : 0;
  bool toggle = false;
  std::size_t got = 0;
  while (true) {
    if (SendFrame(canopen::EncodeSdoUploadSegmentRequest(node, toggle)) != CanIoStatus::kOk) {
      r.status = SdoStatus::kTransportError;
      return r;
    }
    deadline = Now() + options_.sdo_timeout_s;
    SdoReply seg;
    if (!AwaitSdoReply(node, deadline, &seg)) {
      SendFrame(canopen::EncodeSdoAbort(node, index, sub, canopen::kSdoAbortTimeout, false));
      r.status = SdoStatus::kTimeout;
      r.size = got;
      return r;
    }
    if (seg.kind == SdoReplyKind::kAbort) {
      r.status = SdoStatus::kAbort;
      r.abort_code = seg.abort_code;
      return r;
    }
    if (seg.kind != SdoReplyKind::kUploadSegment || seg.toggle != toggle) {
      SendFrame(canopen::EncodeSdoAbort(node, index, sub,
                                        seg.kind == SdoReplyKind::kUploadSegment
                                            ? canopen::kSdoAbortToggle
                                            : canopen::kSdoAbortCommand,
                                        false));
      r.status = SdoStatus::kProtocolError;
      return r;
    }
    if (got + seg.size > capacity) {
      SendFrame(canopen::EncodeSdoAbort(node, index, sub, canopen::kSdoAbortLengthHigh, false));
      r.status = SdoStatus::kSizeMismatch;
      r.size = got + seg.size;
      return r;
    }
    std::memcpy(out + got, seg.data, seg.size);
    got += seg.size;
    if (seg.last) break;
    toggle = !toggle;
  }
  r.size = got;
  if (expected != 0 && got != expected) r.status = SdoStatus::kSizeMismatch;
  return r;
}

SdoResult CanopenMaster::Upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                std::uint8_t* out, std::size_t capacity) {
  return RetryOnTimeout(node, index, sub,
                        [&] { return UploadOnce(node, index, sub, out, capacity); });
}

SdoResult CanopenMaster::DownloadOnce(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                      const std::uint8_t* data, std::size_t size) {
  SdoResult r;
  const CanFrame request =
      canopen::EncodeSdoDownload(node, index, sub, data, static_cast<std::uint8_t>(size));
  if (SendFrame(request) != CanIoStatus::kOk) {
    r.status = SdoStatus::kTransportError;
    return r;
  }
  const double deadline = Now() + options_.sdo_timeout_s;
  SdoReply reply;
  if (!AwaitMatchingSdoReply(node, index, sub, deadline, &reply, &r)) return r;
  if (reply.kind == SdoReplyKind::kAbort) {
    r.status = SdoStatus::kAbort;
    r.abort_code = reply.abort_code;
  } else if (reply.kind != SdoReplyKind::kDownloadAck) {
    r.status = SdoStatus::kProtocolError;
  }
  return r;
}

SdoResult CanopenMaster::Download(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                  const std::uint8_t* data, std::size_t size) {
  SdoResult r;
  if (size < 1 || size > 4) {
    r.status = SdoStatus::kSizeMismatch;
    r.size = size;
    return r;
  }
  return RetryOnTimeout(node, index, sub,
                        [&] { return DownloadOnce(node, index, sub, data, size); });
}

void CanopenMaster::ReadExact(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                              std::uint8_t* out, std::size_t size) {
  std::uint8_t buf[8] = {};
  SdoResult r = Upload(node, index, sub, buf, sizeof(buf));
  if (r.ok() && r.size != size) r.status = SdoStatus::kSizeMismatch;
  ATC_THROW_UNLESS(r.ok(), DescribeSdoFailure(r, node, true, index, sub)
                               << (r.status == SdoStatus::kSizeMismatch
                                       ? " (expected " + std::to_string(size) + ")"
                                       : std::string()));
  std::memcpy(out, buf, size);
}

void CanopenMaster::WriteExact(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                               const std::uint8_t* data, std::size_t size) {
  const SdoResult r = Download(node, index, sub, data, size);
  ATC_THROW_UNLESS(r.ok(), DescribeSdoFailure(r, node, false, index, sub));
}

std::uint8_t CanopenMaster::ReadU8(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  std::uint8_t b[1];
  ReadExact(node, index, sub, b, 1);
  return b[0];
}
std::uint16_t CanopenMaster::ReadU16(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  std::uint8_t b[2];
  ReadExact(node, index, sub, b, 2);
  return canopen::GetU16(b);
}
std::uint32_t CanopenMaster::ReadU32(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  std::uint8_t b[4];
  ReadExact(node, index, sub, b, 4);
  return canopen::GetU32(b);
}
std::int8_t CanopenMaster::ReadI8(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  return static_cast<std::int8_t>(ReadU8(node, index, sub));
}
std::int32_t CanopenMaster::ReadI32(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  return static_cast<std::int32_t>(ReadU32(node, index, sub));
}

std::string CanopenMaster::ReadString(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  std::uint8_t buf[256];
  const SdoResult r = Upload(node, index, sub, buf, sizeof(buf));
  ATC_THROW_UNLESS(r.ok(), DescribeSdoFailure(r, node, true, index, sub));
  std::string s(reinterpret_cast<const char*>(buf), r.size);
  // Visible strings may be padded with NULs or blanks.
  while (!s.empty() && (s.back() == '\0' || s.back() == ' ')) s.pop_back();
  return s;
}

void CanopenMaster::WriteU8(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                            std::uint8_t value) {
  WriteExact(node, index, sub, &value, 1);
}
void CanopenMaster::WriteU16(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                             std::uint16_t value) {
  std::uint8_t b[2];
  canopen::PutU16(b, value);
  WriteExact(node, index, sub, b, 2);
}
void CanopenMaster::WriteU32(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                             std::uint32_t value) {
  std::uint8_t b[4];
  canopen::PutU32(b, value);
  WriteExact(node, index, sub, b, 4);
}
void CanopenMaster::WriteI8(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                            std::int8_t value) {
  WriteU8(node, index, sub, static_cast<std::uint8_t>(value));
}
void CanopenMaster::WriteI16(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                             std::int16_t value) {
  WriteU16(node, index, sub, static_cast<std::uint16_t>(value));
}
void CanopenMaster::WriteI32(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                             std::int32_t value) {
  WriteU32(node, index, sub, static_cast<std::uint32_t>(value));
}

NodeIdentity CanopenMaster::Identify(std::uint8_t node) {
  ATC_THROW_UNLESS(node >= 1 && node <= 127, "Identify: node id " << int{node} << " not in 1..127");
  const std::uint64_t extended_before = extended_frames_;
  NodeIdentity id;
  id.node = node;
  std::uint8_t buf[8] = {};
  SdoResult r = Upload(node, 0x1000, 0, buf, sizeof(buf));
  if (r.status == SdoStatus::kTimeout) {
    Listen(options_.tmlcan_listen_s);
    const std::uint64_t extended_seen = extended_frames_ - extended_before;
    const int timeout_ms =
        static_cast<int>(1e3 * options_.sdo_timeout_s * options_.sdo_attempts + 0.5);
    ATC_THROW_UNLESS(extended_seen == 0,
                     "node " << int{node} << ": no answer to the CANopen SDO upload of 0x1000 ("
                             << options_.sdo_attempts << " x " << 1e3 * options_.sdo_timeout_s
                             << " ms), but the bus carries " << extended_seen
                             << " 29-bit (CAN 2.0B) frame(s): the drive runs Technosoft TMLCAN "
                                "firmware, not CANopen. Refusing it; flash the CANopen firmware "
                                "(F5xx) with EasySetUp, or use drives ordered with CANopen");
    ATC_THROW_UNLESS(false, "node " << int{node}
                                    << ": no answer to the CANopen SDO upload of "
                                       "0x1000 within "
                                    << timeout_ms
                                    << " ms: check power, wiring, termination, node id and bit "
                                       "rate (a Technosoft drive with TMLCAN firmware does not "
                                       "answer CANopen either)");
  }
  if (r.ok() && r.size != 4) r.status = SdoStatus::kSizeMismatch;
  ATC_THROW_UNLESS(r.ok(), DescribeSdoFailure(r, node, true, 0x1000, 0));
  id.device_type = canopen::GetU32(buf);
  ATC_THROW_UNLESS(id.profile() == 402, "node " << int{node} << ": device type "
                                                << Hex(id.device_type, 8) << " (profile "
                                                << id.profile()
                                                << ") is not a CiA 402 drive: refusing it");
  const std::uint8_t identity_entries = ReadU8(node, 0x1018, 0);
  ATC_THROW_UNLESS(identity_entries >= 1,
                   "node " << int{node} << ": 0x1018:00 reports no identity entries");
  id.vendor_id = ReadU32(node, 0x1018, 1);
  if (identity_entries >= 2) id.product_code = ReadU32(node, 0x1018, 2);
  if (identity_entries >= 3) id.revision = ReadU32(node, 0x1018, 3);
  if (identity_entries >= 4) id.serial = ReadU32(node, 0x1018, 4);
  ATC_THROW_UNLESS(options_.expected_vendor_id == 0 || id.vendor_id == options_.expected_vendor_id,
                   "node " << int{node} << ": vendor id " << Hex(id.vendor_id, 8)
                           << " differs from the expected " << Hex(options_.expected_vendor_id, 8));
  id.firmware = ReadString(node, 0x100A, 0);
  const bool technocan = id.firmware.size() >= 3 && id.firmware[0] == 'F' &&
                         id.firmware[1] == '2' && id.firmware[2] >= '0' && id.firmware[2] <= '9';
  ATC_THROW_UNLESS(!technocan, "node " << int{node} << ": firmware '" << id.firmware
                                       << "' is Technosoft TechnoCAN (F2xx), not CANopen: "
                                          "refusing it; flash the CANopen firmware (F5xx)");
  return id;
}

void CanopenMaster::ConfigurePdo(std::uint8_t node, const PdoConfig& c) {
  ATC_THROW_UNLESS(c.number >= 1 && c.number <= canopen::kMaxPdos,
                   "node " << int{node} << ": PDO number " << c.number << " not in 1..4");
  ATC_THROW_UNLESS(c.mapping.size() <= 8, "node " << int{node} << ": " << c.mapping.size()
                                                  << " mapped objects, at most 8");
  ATC_THROW_UNLESS(c.data_bytes() <= 8, "node " << int{node} << ": PDO mapping of "
                                                << c.data_bytes() << " bytes exceeds 8");
  for (const PdoMapping& m : c.mapping) {
    ATC_THROW_UNLESS(m.bits == 8 || m.bits == 16 || m.bits == 32,
                     "node " << int{node} << ": PDO mapping of " << Mux(m.index, m.sub) << " with "
                             << int{m.bits} << " bits (8, 16 or 32)");
  }
  const std::uint16_t comm = canopen::PdoCommIndex(c.rpdo, c.number);
  const std::uint16_t map = canopen::PdoMapIndex(c.rpdo, c.number);
  const std::uint32_t cob = c.cob_id != 0 ? c.cob_id
                                          : (c.rpdo ? canopen::RpdoCobId(c.number, node)
                                                    : canopen::TpdoCobId(c.number, node));
  // 1. Disable (bit 31), 2. parameters, 3. mapping count 0, 4. entries,
  // 5. count, 6. enable. Parameters and mapping may only change while disabled.
  WriteU32(node, comm, 1, cob | canopen::kPdoCobIdInvalid);
  if (c.enabled) {
    WriteU8(node, comm, 2, c.transmission_type);
    if (!c.rpdo) {
      WriteU16(node, comm, 3, c.inhibit_time_100us);
      WriteU16(node, comm, 5, c.event_timer_ms);
      if (c.sync_start != 0) WriteU8(node, comm, 6, c.sync_start);
    }
    WriteU8(node, map, 0, 0);
    for (std::size_t i = 0; i < c.mapping.size(); ++i) {
      const PdoMapping& m = c.mapping[i];
      WriteU32(node, map, static_cast<std::uint8_t>(i + 1),
               canopen::PdoMapWord(m.index, m.sub, m.bits));
    }
    WriteU8(node, map, 0, static_cast<std::uint8_t>(c.mapping.size()));
    WriteU32(node, comm, 1, cob);
  }
  // Read-back.
  const std::uint32_t cob_back = ReadU32(node, comm, 1);
  const std::string what = std::string(c.rpdo ? "RPDO" : "TPDO") + std::to_string(c.number);
  ATC_THROW_UNLESS(
      (cob_back & canopen::kPdoCobIdInvalid) == (c.enabled ? 0u : canopen::kPdoCobIdInvalid) &&
          (cob_back & 0x7FF) == (cob & 0x7FF),
      "node " << int{node} << ": " << what << " read-back of " << Mux(comm, 1) << " = "
              << Hex(cob_back, 8) << ", expected "
              << Hex(c.enabled ? cob : (cob | canopen::kPdoCobIdInvalid), 8));
  if (!c.enabled) return;
  const PdoConfig back = ReadPdo(node, c.rpdo, c.number);
  ATC_THROW_UNLESS(back.transmission_type == c.transmission_type,
                   "node " << int{node} << ": " << what << " read-back transmission type "
                           << int{back.transmission_type} << ", expected "
                           << int{c.transmission_type});
  ATC_THROW_UNLESS(back.mapping == c.mapping, "node " << int{node} << ": " << what
                                                      << " read-back mapping differs ("
                                                      << back.mapping.size() << " entries, "
                                                      << c.mapping.size() << " expected)");
  if (!c.rpdo) {
    ATC_THROW_UNLESS(
        back.inhibit_time_100us == c.inhibit_time_100us && back.event_timer_ms == c.event_timer_ms,
        "node " << int{node} << ": " << what << " read-back inhibit time / event timer differ");
  }
}

PdoConfig CanopenMaster::ReadPdo(std::uint8_t node, bool rpdo, int number) {
  ATC_THROW_UNLESS(number >= 1 && number <= canopen::kMaxPdos,
                   "node " << int{node} << ": PDO number " << number << " not in 1..4");
  PdoConfig c;
  c.rpdo = rpdo;
  c.number = number;
  const std::uint16_t comm = canopen::PdoCommIndex(rpdo, number);
  const std::uint16_t map = canopen::PdoMapIndex(rpdo, number);
  const std::uint32_t cob = ReadU32(node, comm, 1);
  c.enabled = (cob & canopen::kPdoCobIdInvalid) == 0;
  c.cob_id = cob & 0x1FFFFFFF;
  c.transmission_type = ReadU8(node, comm, 2);
  if (!rpdo) {
    c.inhibit_time_100us = ReadU16(node, comm, 3);
    c.event_timer_ms = ReadU16(node, comm, 5);
  }
  const std::uint8_t n = ReadU8(node, map, 0);
  ATC_THROW_UNLESS(n <= 8, "node " << int{node} << ": " << Mux(map, 0) << " = " << int{n}
                                   << " mapped objects, at most 8");
  for (std::uint8_t i = 1; i <= n; ++i) {
    const std::uint32_t w = ReadU32(node, map, i);
    c.mapping.push_back(PdoMapping{static_cast<std::uint16_t>(w >> 16),
                                   static_cast<std::uint8_t>(w >> 8),
                                   static_cast<std::uint8_t>(w)});
  }
  return c;
}

}  // namespace atc::hw
