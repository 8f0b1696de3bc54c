// The simulated DS402 drive: its SDO server (expedited and segmented
// transfers, the PDO mapping rules, the side effects of writes).
#include <algorithm>
#include <cstdint>
#include <string>

#include "simulated_ds402_impl.h"
#include "simulated_ds402_od.h"

namespace atc::hw {

namespace {

using sim::DecodeValue;
using sim::EncodeValue;
using sim::Key;
using sim::TypeSize;

}  // namespace

void SimulatedDs402Node::Impl::HandleSdo(const canopen::SdoRequest& r) {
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
        Send(canopen::EncodeSdoAbort(id, segmented_.index, segmented_.sub, canopen::kSdoAbortToggle,
                                     true));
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

void SimulatedDs402Node::Impl::Abort(const canopen::SdoRequest& r, std::uint32_t code) {
  Send(canopen::EncodeSdoAbort(o_.node_id, r.index, r.sub, code, true));
}

bool SimulatedDs402Node::Impl::PdoEnabled(bool rpdo, int n) const {
  return (static_cast<std::uint32_t>(Get(canopen::PdoCommIndex(rpdo, n), 1)) &
          canopen::kPdoCobIdInvalid) == 0;
}

std::uint32_t SimulatedDs402Node::Impl::CheckMapWord(bool rpdo, std::uint32_t w) const {
  if (w == 0) return 0;
  auto it = od_.find(Key(static_cast<std::uint16_t>(w >> 16), static_cast<std::uint8_t>(w >> 8)));
  if (it == od_.end()) return canopen::kSdoAbortNoObject;
  const OdEntry& e = it->second;
  if (!e.mappable || (rpdo && !e.writable) || TypeSize(e.type) * 8 != static_cast<int>(w & 0xFF)) {
    return canopen::kSdoAbortNotMappable;
  }
  return 0;
}

std::uint32_t SimulatedDs402Node::Impl::Download(const canopen::SdoRequest& r) {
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

void SimulatedDs402Node::Impl::WriteObject(std::uint16_t index, std::uint8_t sub, std::int64_t v) {
  if (index == 0x60FE && sub == 1 && outputs_stuck_) return;  // The pins do not follow.
  Set(index, sub, v);
  if (index == 0x6040) ApplyControlword(static_cast<std::uint16_t>(v));
  if (index == 0x6060) Set(0x6061, 0, v);
  if (index == 0x1016 && sub == 1) consumer_.Configure(static_cast<std::uint32_t>(v));
  if ((index >= 0x1800 && index <= 0x1803) && sub == 1) {
    tpdo_[static_cast<std::size_t>(index - 0x1800)] = TpdoRuntime{};
  }
}

}  // namespace atc::hw
