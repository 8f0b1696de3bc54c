#include "atc/hw/canopen_codec.h"

#include <algorithm>

namespace atc::hw::canopen {
namespace {

CanFrame Frame(std::uint32_t id, std::uint8_t dlc) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  return f;
}

void PutMux(CanFrame* f, std::uint16_t index, std::uint8_t sub) {
  PutU16(&f->data[1], index);
  f->data[3] = sub;
}

bool IsPlainStandard(const CanFrame& f) { return !f.error && !f.extended && !f.rtr; }

}  // namespace

const char* ToString(NmtState state) noexcept {
  switch (state) {
    case NmtState::kBootUp:
      return "boot-up";
    case NmtState::kStopped:
      return "stopped";
    case NmtState::kOperational:
      return "operational";
    case NmtState::kPreOperational:
      return "pre-operational";
  }
  return "unknown";
}

CanFrame EncodeNmt(NmtCommand command, std::uint8_t node) noexcept {
  CanFrame f = Frame(kNmtCobId, 2);
  f.data[0] = static_cast<std::uint8_t>(command);
  f.data[1] = node;
  return f;
}

bool DecodeNmt(const CanFrame& frame, NmtCommand* command, std::uint8_t* node) noexcept {
  if (!IsPlainStandard(frame) || frame.id != kNmtCobId || frame.dlc != 2) return false;
  switch (frame.data[0]) {
    case 0x01:
    case 0x02:
    case 0x80:
    case 0x81:
    case 0x82:
      *command = static_cast<NmtCommand>(frame.data[0]);
      *node = frame.data[1];
      return true;
    default:
      return false;
  }
}

CanFrame EncodeSync() noexcept { return Frame(kSyncCobId, 0); }

CanFrame EncodeSync(std::uint8_t counter) noexcept {
  if (counter == 0) return EncodeSync();
  CanFrame f = Frame(kSyncCobId, 1);
  f.data[0] = counter;
  return f;
}

std::uint8_t SyncCounter(const CanFrame& frame) noexcept {
  return frame.dlc >= 1 ? frame.data[0] : std::uint8_t{0};
}

bool IsSync(const CanFrame& frame) noexcept {
  // A SYNC may carry the optional 1-byte counter (CiA 301 object 0x1019).
  return IsPlainStandard(frame) && frame.id == kSyncCobId && frame.dlc <= 1;
}

CanFrame EncodeHeartbeat(std::uint8_t node, NmtState state) noexcept {
  CanFrame f = Frame(kHeartbeatBase + node, 1);
  f.data[0] = static_cast<std::uint8_t>(state);
  return f;
}

bool DecodeHeartbeat(const CanFrame& frame, std::uint8_t* node, NmtState* state) noexcept {
  if (!IsPlainStandard(frame) || frame.dlc != 1) return false;
  if (frame.id <= kHeartbeatBase || frame.id > kHeartbeatBase + 127) return false;
  const std::uint8_t s = frame.data[0] & 0x7F;  // Bit 7 is the node-guarding toggle.
  if (s != 0x00 && s != 0x04 && s != 0x05 && s != 0x7F) return false;
  *node = static_cast<std::uint8_t>(frame.id - kHeartbeatBase);
  *state = static_cast<NmtState>(s);
  return true;
}

CanFrame EncodeEmcy(const EmcyMessage& message) noexcept {
  CanFrame f = Frame(kEmcyBase + message.node, 8);
  PutU16(&f.data[0], message.code);
  f.data[2] = message.error_register;
  std::copy(message.vendor, message.vendor + 5, f.data.begin() + 3);
  return f;
}

bool DecodeEmcy(const CanFrame& frame, EmcyMessage* message) noexcept {
  if (!IsPlainStandard(frame) || frame.dlc != 8) return false;
  if (frame.id <= kEmcyBase || frame.id > kEmcyBase + 127) return false;
  message->node = static_cast<std::uint8_t>(frame.id - kEmcyBase);
  message->code = GetU16(&frame.data[0]);
  message->error_register = frame.data[2];
  std::copy(frame.data.begin() + 3, frame.data.end(), message->vendor);
  return true;
}

const char* SdoAbortText(std::uint32_t code) noexcept {
  switch (code) {
    case kSdoAbortToggle:
      return "toggle bit not alternated";
    case kSdoAbortTimeout:
      return "SDO protocol timed out";
    case kSdoAbortCommand:
      return "client/server command specifier not valid or unknown";
    case kSdoAbortUnsupportedAccess:
      return "unsupported access to an object";
    case kSdoAbortWriteOnly:
      return "attempt to read a write only object";
    case kSdoAbortReadOnly:
      return "attempt to write a read only object";
    case kSdoAbortNoObject:
      return "object does not exist in the object dictionary";
    case kSdoAbortNotMappable:
      return "object cannot be mapped to the PDO";
    case kSdoAbortPdoLength:
      return "number and length of objects to be mapped would exceed the PDO length";
    case kSdoAbortParamIncompatible:
      return "general parameter incompatibility";
    case kSdoAbortHardware:
      return "access failed due to a hardware error";
    case kSdoAbortLength:
      return "data type does not match, length of service parameter does not match";
    case kSdoAbortLengthHigh:
      return "data type does not match, length of service parameter too high";
    case kSdoAbortLengthLow:
      return "data type does not match, length of service parameter too low";
    case kSdoAbortNoSubindex:
      return "sub-index does not exist";
    case kSdoAbortInvalidValue:
      return "invalid value for parameter";
    case kSdoAbortValueHigh:
      return "value of parameter written too high";
    case kSdoAbortValueLow:
      return "value of parameter written too low";
    case kSdoAbortGeneral:
      return "general error";
    case kSdoAbortStore:
      return "data cannot be transferred or stored to the application";
    case kSdoAbortLocalControl:
      return "data cannot be transferred or stored to the application because of local control";
    case kSdoAbortDeviceState:
      return "data cannot be transferred or stored to the application because of the present "
             "device state";
    default:
      return "unknown abort code";
  }
}

bool DecodeSdoReply(const CanFrame& frame, std::uint8_t node, SdoReply* reply) noexcept {
  if (!IsPlainStandard(frame) || frame.id != kSdoServerToClientBase + node || frame.dlc != 8) {
    return false;
  }
  *reply = SdoReply{};
  const std::uint8_t cmd = frame.data[0];
  const std::uint8_t scs = cmd >> 5;
  auto mux = [&] {
    reply->index = GetU16(&frame.data[1]);
    reply->sub = frame.data[3];
  };
  switch (scs) {
    case 2: {  // Upload initiate response.
      mux();
      const bool expedited = (cmd & 0x02) != 0;
      reply->size_indicated = (cmd & 0x01) != 0;
      if (expedited) {
        reply->kind = SdoReplyKind::kUploadExpedited;
        reply->size =
            reply->size_indicated ? static_cast<std::uint8_t>(4 - ((cmd >> 2) & 0x03)) : 4;
        std::copy(frame.data.begin() + 4, frame.data.begin() + 8, reply->data);
      } else {
        reply->kind = SdoReplyKind::kUploadSegmentedInit;
        if (reply->size_indicated) reply->total_size = GetU32(&frame.data[4]);
      }
      return true;
    }
    case 0: {  // Upload segment response.
      reply->kind = SdoReplyKind::kUploadSegment;
      reply->toggle = (cmd & 0x10) != 0;
      reply->last = (cmd & 0x01) != 0;
      reply->size = static_cast<std::uint8_t>(7 - ((cmd >> 1) & 0x07));
      std::copy(frame.data.begin() + 1, frame.data.begin() + 1 + reply->size, reply->data);
      return true;
    }
    case 3:  // Download initiate response.
      mux();
      reply->kind = SdoReplyKind::kDownloadAck;
      return true;
    case 4:  // Abort.
      mux();
      reply->kind = SdoReplyKind::kAbort;
      reply->abort_code = GetU32(&frame.data[4]);
      return true;
    default:
      reply->kind = SdoReplyKind::kUnknown;
      return true;
  }
}

bool DecodeSdoRequest(const CanFrame& frame, std::uint8_t node, SdoRequest* request) noexcept {
  if (!IsPlainStandard(frame) || frame.id != kSdoClientToServerBase + node || frame.dlc != 8) {
    return false;
  }
  *request = SdoRequest{};
  const std::uint8_t cmd = frame.data[0];
  const std::uint8_t ccs = cmd >> 5;
  auto mux = [&] {
    request->index = GetU16(&frame.data[1]);
    request->sub = frame.data[3];
  };
  switch (ccs) {
    case 2:
      mux();
      request->kind = SdoRequestKind::kUploadInit;
      return true;
    case 3:
      request->kind = SdoRequestKind::kUploadSegment;
      request->toggle = (cmd & 0x10) != 0;
      return true;
    case 1: {
      mux();
      if ((cmd & 0x02) == 0) {
        request->kind = SdoRequestKind::kDownloadSegmentedInit;
        return true;
      }
      request->kind = SdoRequestKind::kDownloadExpedited;
      request->size = (cmd & 0x01) != 0 ? static_cast<std::uint8_t>(4 - ((cmd >> 2) & 0x03)) : 4;
      std::copy(frame.data.begin() + 4, frame.data.begin() + 8, request->data);
      return true;
    }
    case 4:
      mux();
      request->kind = SdoRequestKind::kAbort;
      request->abort_code = GetU32(&frame.data[4]);
      return true;
    default:
      request->kind = SdoRequestKind::kUnknown;
      return true;
  }
}

CanFrame EncodeSdoUploadRequest(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept {
  CanFrame f = Frame(kSdoClientToServerBase + node, 8);
  f.data[0] = 0x40;
  PutMux(&f, index, sub);
  return f;
}

CanFrame EncodeSdoDownload(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                           const std::uint8_t* data, std::uint8_t size) noexcept {
  const std::uint8_t n = std::clamp<std::uint8_t>(size, 1, 4);
  CanFrame f = Frame(kSdoClientToServerBase + node, 8);
  f.data[0] = static_cast<std::uint8_t>(0x23 | ((4 - n) << 2));
  PutMux(&f, index, sub);
  std::copy(data, data + n, f.data.begin() + 4);
  return f;
}

CanFrame EncodeSdoUploadSegmentRequest(std::uint8_t node, bool toggle) noexcept {
  CanFrame f = Frame(kSdoClientToServerBase + node, 8);
  f.data[0] = static_cast<std::uint8_t>(0x60 | (toggle ? 0x10 : 0x00));
  return f;
}

CanFrame EncodeSdoAbort(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                        std::uint32_t code, bool from_server) noexcept {
  CanFrame f = Frame((from_server ? kSdoServerToClientBase : kSdoClientToServerBase) + node, 8);
  f.data[0] = 0x80;
  PutMux(&f, index, sub);
  PutU32(&f.data[4], code);
  return f;
}

CanFrame EncodeSdoUploadReply(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                              const std::uint8_t* data, std::uint8_t size) noexcept {
  const std::uint8_t n = std::clamp<std::uint8_t>(size, 1, 4);
  CanFrame f = Frame(kSdoServerToClientBase + node, 8);
  f.data[0] = static_cast<std::uint8_t>(0x43 | ((4 - n) << 2));
  PutMux(&f, index, sub);
  std::copy(data, data + n, f.data.begin() + 4);
  return f;
}

CanFrame EncodeSdoUploadSegmentedInitReply(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                           std::uint32_t total_size) noexcept {
  CanFrame f = Frame(kSdoServerToClientBase + node, 8);
  f.data[0] = 0x41;
  PutMux(&f, index, sub);
  PutU32(&f.data[4], total_size);
  return f;
}

CanFrame EncodeSdoUploadSegmentReply(std::uint8_t node, bool toggle, const std::uint8_t* data,
                                     std::uint8_t size, bool last) noexcept {
  const std::uint8_t n = std::min<std::uint8_t>(size, 7);
  CanFrame f = Frame(kSdoServerToClientBase + node, 8);
  f.data[0] =
      static_cast<std::uint8_t>((toggle ? 0x10 : 0x00) | ((7 - n) << 1) | (last ? 0x01 : 0x00));
  std::copy(data, data + n, f.data.begin() + 1);
  return f;
}

CanFrame EncodeSdoDownloadAck(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept {
  CanFrame f = Frame(kSdoServerToClientBase + node, 8);
  f.data[0] = 0x60;
  PutMux(&f, index, sub);
  return f;
}

}  // namespace atc::hw::canopen
