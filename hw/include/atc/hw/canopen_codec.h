#pragma once
/// @file
/// CiA 301 frame codec: COB-IDs, NMT, SYNC, heartbeat, EMCY, SDO (expedited
/// transfers and segmented upload) and PDO mapping words. Pure functions,
/// real-time safe (no allocation, noexcept).
///
/// Byte order on the wire is little-endian (CiA 301 §7.1).

#include <cstdint>

#include "atc/hw/can_frame.h"

namespace atc::hw::canopen {

// --- COB-IDs (pre-defined connection set, CiA 301 §7.3.3) ---
inline constexpr std::uint32_t kNmtCobId = 0x000;
inline constexpr std::uint32_t kSyncCobId = 0x080;
inline constexpr std::uint32_t kEmcyBase = 0x080;
inline constexpr std::uint32_t kSdoServerToClientBase = 0x580;  ///< "TSDO", replies.
inline constexpr std::uint32_t kSdoClientToServerBase = 0x600;  ///< "RSDO", requests.
inline constexpr std::uint32_t kHeartbeatBase = 0x700;
inline constexpr int kMaxPdos = 4;

/// TPDO n (1..4) of `node`: 0x180/0x280/0x380/0x480 + node.
constexpr std::uint32_t TpdoCobId(int n, std::uint8_t node) {
  return 0x180u + 0x100u * static_cast<std::uint32_t>(n - 1) + node;
}
/// RPDO n (1..4) of `node`: 0x200/0x300/0x400/0x500 + node.
constexpr std::uint32_t RpdoCobId(int n, std::uint8_t node) {
  return 0x200u + 0x100u * static_cast<std::uint32_t>(n - 1) + node;
}
/// PDO communication parameter objects: RPDO 0x1400+n-1, TPDO 0x1800+n-1.
constexpr std::uint16_t PdoCommIndex(bool rpdo, int n) {
  return static_cast<std::uint16_t>((rpdo ? 0x1400 : 0x1800) + n - 1);
}
/// PDO mapping objects: RPDO 0x1600+n-1, TPDO 0x1A00+n-1.
constexpr std::uint16_t PdoMapIndex(bool rpdo, int n) {
  return static_cast<std::uint16_t>((rpdo ? 0x1600 : 0x1A00) + n - 1);
}
inline constexpr std::uint32_t kPdoCobIdInvalid = 0x80000000u;  ///< Bit 31: PDO disabled.

/// One PDO mapping entry (index<<16 | sub<<8 | bits, CiA 301 §7.4.8).
constexpr std::uint32_t PdoMapWord(std::uint16_t index, std::uint8_t sub, std::uint8_t bits) {
  return (static_cast<std::uint32_t>(index) << 16) | (static_cast<std::uint32_t>(sub) << 8) | bits;
}

// --- little-endian helpers ---
inline void PutU16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void PutU32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline std::uint16_t GetU16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t GetU32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

// --- NMT ---
enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kEnterPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};
/// NMT state as a heartbeat reports it.
enum class NmtState : std::uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
};
const char* ToString(NmtState state) noexcept;

/// NMT command frame [cmd, node]; node 0 addresses every node.
CanFrame EncodeNmt(NmtCommand command, std::uint8_t node) noexcept;
/// Decodes an NMT command; false when `frame` is not one.
bool DecodeNmt(const CanFrame& frame, NmtCommand* command, std::uint8_t* node) noexcept;

/// SYNC (0x080, no data).
CanFrame EncodeSync() noexcept;
/// A SYNC with the CiA 301 counter byte (0x1019 > 0 at the producer): 1..overflow.
CanFrame EncodeSync(std::uint8_t counter) noexcept;
/// The counter byte of a SYNC; 0 for a SYNC without one.
std::uint8_t SyncCounter(const CanFrame& frame) noexcept;
bool IsSync(const CanFrame& frame) noexcept;

/// Heartbeat / boot-up (0x700+node, [state]).
CanFrame EncodeHeartbeat(std::uint8_t node, NmtState state) noexcept;
/// False when `frame` is not a heartbeat (wrong id range, RTR or DLC != 1).
bool DecodeHeartbeat(const CanFrame& frame, std::uint8_t* node, NmtState* state) noexcept;

// --- EMCY ---
/// An emergency message (0x080+node, 8 bytes: code u16, error register 0x1001 u8,
/// 5 manufacturer bytes). Code 0x0000 means "error reset / no error".
struct EmcyMessage {
  std::uint8_t node{0};
  std::uint16_t code{0};
  std::uint8_t error_register{0};
  std::uint8_t vendor[5]{};
};
CanFrame EncodeEmcy(const EmcyMessage& message) noexcept;
/// False when `frame` is not an EMCY (ids 0x081..0x0FF with 8 bytes).
bool DecodeEmcy(const CanFrame& frame, EmcyMessage* message) noexcept;

// --- SDO ---
/// SDO abort codes (CiA 301 §7.2.4.3.17) used by the master and the simulated drive.
enum SdoAbortCode : std::uint32_t {
  kSdoAbortToggle = 0x05030000,
  kSdoAbortTimeout = 0x05040000,
  kSdoAbortCommand = 0x05040001,
  kSdoAbortUnsupportedAccess = 0x06010000,
  kSdoAbortWriteOnly = 0x06010001,
  kSdoAbortReadOnly = 0x06010002,
  kSdoAbortNoObject = 0x06020000,
  kSdoAbortNotMappable = 0x06040041,
  kSdoAbortPdoLength = 0x06040042,
  kSdoAbortParamIncompatible = 0x06040043,
  kSdoAbortHardware = 0x06060000,
  kSdoAbortLength = 0x06070010,
  kSdoAbortLengthHigh = 0x06070012,
  kSdoAbortLengthLow = 0x06070013,
  kSdoAbortNoSubindex = 0x06090011,
  kSdoAbortInvalidValue = 0x06090030,
  kSdoAbortValueHigh = 0x06090031,
  kSdoAbortValueLow = 0x06090032,
  kSdoAbortGeneral = 0x08000000,
  kSdoAbortStore = 0x08000020,
  kSdoAbortLocalControl = 0x08000021,
  kSdoAbortDeviceState = 0x08000022,
};
/// The CiA 301 text of an abort code ("object does not exist in the object dictionary").
const char* SdoAbortText(std::uint32_t code) noexcept;

/// What a server (drive) sent on 0x580+node.
enum class SdoReplyKind : std::uint8_t {
  kUploadExpedited,      ///< Data in bytes 4..7 (size when indicated).
  kUploadSegmentedInit,  ///< A segmented upload starts; total size when indicated.
  kUploadSegment,        ///< 1..7 bytes of a segmented upload.
  kDownloadAck,
  kAbort,
  kUnknown,
};
struct SdoReply {
  SdoReplyKind kind{SdoReplyKind::kUnknown};
  std::uint16_t index{0};  ///< Not carried by segments.
  std::uint8_t sub{0};
  std::uint8_t data[7]{};
  std::uint8_t size{0};  ///< Bytes in data.
  bool size_indicated{false};
  std::uint32_t total_size{0};  ///< kUploadSegmentedInit with size_indicated.
  bool toggle{false};           ///< kUploadSegment.
  bool last{false};             ///< kUploadSegment: no more segments.
  std::uint32_t abort_code{0};
};
/// Decodes a reply from `node`; false when `frame` is not 0x580+node with 8 bytes.
bool DecodeSdoReply(const CanFrame& frame, std::uint8_t node, SdoReply* reply) noexcept;

/// What a client (the master) sent on 0x600+node.
enum class SdoRequestKind : std::uint8_t {
  kUploadInit,
  kUploadSegment,
  kDownloadExpedited,
  kDownloadSegmentedInit,  ///< Not supported by the simulated drive (aborted).
  kAbort,
  kUnknown,
};
struct SdoRequest {
  SdoRequestKind kind{SdoRequestKind::kUnknown};
  std::uint16_t index{0};
  std::uint8_t sub{0};
  std::uint8_t data[4]{};
  std::uint8_t size{0};  ///< kDownloadExpedited: bytes in data (4 when not indicated).
  bool toggle{false};
  std::uint32_t abort_code{0};
};
bool DecodeSdoRequest(const CanFrame& frame, std::uint8_t node, SdoRequest* request) noexcept;

// Client side.
CanFrame EncodeSdoUploadRequest(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept;
/// Expedited download of 1..4 bytes (0x2F/0x2B/0x27/0x23).
CanFrame EncodeSdoDownload(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                           const std::uint8_t* data, std::uint8_t size) noexcept;
CanFrame EncodeSdoUploadSegmentRequest(std::uint8_t node, bool toggle) noexcept;
// Either side: `from_server` picks 0x580+node instead of 0x600+node.
CanFrame EncodeSdoAbort(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                        std::uint32_t code, bool from_server) noexcept;
// Server side.
/// Expedited upload reply of 1..4 bytes (0x4F/0x4B/0x47/0x43).
CanFrame EncodeSdoUploadReply(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                              const std::uint8_t* data, std::uint8_t size) noexcept;
CanFrame EncodeSdoUploadSegmentedInitReply(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                           std::uint32_t total_size) noexcept;
CanFrame EncodeSdoUploadSegmentReply(std::uint8_t node, bool toggle, const std::uint8_t* data,
                                     std::uint8_t size, bool last) noexcept;
CanFrame EncodeSdoDownloadAck(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept;

}  // namespace atc::hw::canopen
