#pragma once
/// @file
/// A small CiA 301 master over any CanTransport: NMT, SDO client (expedited
/// download, expedited and segmented upload) with timeouts and abort codes,
/// PDO configuration with read-back, SYNC producer, heartbeat consumer, EMCY
/// consumer, and node identification.
///
/// Threading: one thread uses a master (configuration calls and the cyclic
/// calls alike). Configuration calls block for bounded time and throw
/// atc::Error naming the node and object; the cyclic calls (SendSync,
/// SendPdo, Poll and the accessors) are noexcept and never allocate.
///
/// Identification and the TMLCAN refusal (Identify): Technosoft drives run
/// either CANopen firmware (CiA 301/402; firmware F5xx) or the proprietary
/// TMLCAN protocol, the default of drives "without CANopen", or TechnoCAN
/// (firmware F2xx, 11-bit ids outside the CANopen range). Neither of the
/// latter answers a CANopen SDO. TMLCAN addresses axes with 29-bit (CAN 2.0B)
/// identifiers, which CANopen's pre-defined connection set never uses. So:
///  1. SDO upload of 0x1000. No answer within the SDO timeout: listen a little
///     longer (tmlcan_listen_s); if any 29-bit frame was seen since the
///     identification started, refuse the node as TMLCAN, otherwise report
///     that the node does not answer (and that a TMLCAN drive would not either).
///  2. An answer: the device profile (low 16 bits of 0x1000) must be 402.
///  3. 0x1018 (vendor, product code, revision, serial) and 0x100A (firmware
///     string): a firmware code starting with "F2" is TechnoCAN, refused.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "atc/hw/can_transport.h"
#include "atc/hw/canopen_codec.h"

namespace atc::hw {

/// Options of CanopenMaster.
struct CanopenMasterOptions {
  double sdo_timeout_s{0.02};           ///< Per SDO request (yarp-devices and ros2_canopen: 20 ms).
  int sdo_attempts{2};                  ///< Requests sent before a timeout is reported.
  double tmlcan_listen_s{0.2};          ///< Extra listening after an unanswered identification.
  std::uint32_t expected_vendor_id{0};  ///< 0x1018:01 to insist on; 0 accepts any.
  /// @throws atc::Error naming the field, value and rule.
  void Validate() const;
};

/// Outcome of one SDO transfer.
enum class SdoStatus : std::uint8_t {
  kOk = 0,
  kTimeout,          ///< No reply (after every attempt).
  kMismatchedReply,  ///< Only replies for another index/sub-index came (rejected).
  kAbort,            ///< The server aborted; see abort_code.
  kSizeMismatch,     ///< The reply's size differs from the expected one.
  kProtocolError,    ///< An unexpected command specifier or toggle bit.
  kTransportError,   ///< The request could not be sent.
};
const char* ToString(SdoStatus status) noexcept;

struct SdoResult {
  SdoStatus status{SdoStatus::kOk};
  std::uint32_t abort_code{0};
  std::size_t size{0};     ///< Bytes received (upload).
  int ignored_replies{0};  ///< Replies rejected for a wrong index/sub-index.
  std::uint16_t ignored_index{0};
  std::uint8_t ignored_sub{0};
  bool ok() const { return status == SdoStatus::kOk; }
};

/// "node 2: SDO upload 0x6041:00: abort 0x06020000 (object does not exist ...)".
std::string DescribeSdoFailure(const SdoResult& result, std::uint8_t node, bool upload,
                               std::uint16_t index, std::uint8_t sub);

/// What a node says about itself.
struct NodeIdentity {
  std::uint8_t node{0};
  std::uint32_t device_type{0};   ///< 0x1000; the low 16 bits are the profile (402).
  std::uint32_t vendor_id{0};     ///< 0x1018:01
  std::uint32_t product_code{0};  ///< 0x1018:02
  std::uint32_t revision{0};      ///< 0x1018:03
  std::uint32_t serial{0};        ///< 0x1018:04
  std::string firmware;           ///< 0x100A manufacturer software version.
  std::uint16_t profile() const { return static_cast<std::uint16_t>(device_type & 0xFFFF); }
  /// One line, e.g. "node 1: CiA 402, vendor 0x000001A3, product 0x..., firmware F514K".
  std::string Describe() const;
};

/// One mapped object of a PDO.
struct PdoMapping {
  std::uint16_t index{0};
  std::uint8_t sub{0};
  std::uint8_t bits{0};  ///< 8, 16 or 32.
  bool operator==(const PdoMapping&) const = default;
};

/// Communication and mapping parameters of one PDO.
struct PdoConfig {
  bool rpdo{false};                     ///< true: receive PDO of the node (master -> drive).
  int number{1};                        ///< 1..4.
  bool enabled{true};                   ///< false: only disable it (bit 31 of the COB-ID).
  std::uint32_t cob_id{0};              ///< 0: the pre-defined id for the node.
  std::uint8_t transmission_type{1};    ///< 1..240: every n-th SYNC; 254/255: event.
  std::uint16_t inhibit_time_100us{0};  ///< TPDO only.
  std::uint16_t event_timer_ms{0};      ///< TPDO only.
  std::uint8_t sync_start{0};           ///< TPDO only; written when non-zero.
  std::vector<PdoMapping> mapping;
  int data_bytes() const;
};

/// What the master knows about one node (updated by Poll and by the waits
/// inside configuration calls).
struct NodeMonitor {
  static constexpr int kEmcyQueue = 16;
  struct Tpdo {
    std::array<std::uint8_t, 8> data{};
    std::uint8_t dlc{0};
    std::uint64_t count{0};  ///< Increases with every received frame.
    double stamp_s{0.0};     ///< Master clock when it was taken from the transport.
    /// TPDO1 frames of the node received up to this frame (inclusive for
    /// TPDO1): links a PDO sent at the same SYNC to the TPDO1 before it.
    std::uint64_t tpdo1_count{0};
  };
  bool watched{false};
  double heartbeat_timeout_s{0.0};
  double last_heartbeat_s{0.0};
  bool heartbeat_seen{false};
  bool heartbeat_lost{false};  ///< Latched until WatchHeartbeat() or ClearHeartbeatLost().
  canopen::NmtState nmt_state{canopen::NmtState::kBootUp};
  std::uint64_t heartbeats{0};
  std::uint64_t boot_ups{0};  ///< Boot-up messages seen (a node that rebooted lost its setup).
  std::uint64_t emcy_count{0};
  std::array<canopen::EmcyMessage, kEmcyQueue> emcy{};
  int emcy_head{0};
  int emcy_size{0};
  std::array<Tpdo, canopen::kMaxPdos> tpdo{};
};

/// The master. The transport must outlive it.
class CanopenMaster {
 public:
  /// @throws atc::Error when `options` are invalid.
  CanopenMaster(CanTransport* transport, const CanopenMasterOptions& options = {});

  CanTransport& transport() { return *transport_; }
  const CanopenMasterOptions& options() const { return options_; }

  // --- SDO client (blocking, bounded by the SDO timeout) ---
  /// Uploads into `out` (capacity bytes); expedited or segmented.
  SdoResult Upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint8_t* out,
                   std::size_t capacity);
  /// Expedited download of 1..4 bytes.
  SdoResult Download(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                     const std::uint8_t* data, std::size_t size);
  // Typed access; the reply size must equal the type's size.
  // @throws atc::Error from DescribeSdoFailure.
  std::uint8_t ReadU8(std::uint8_t node, std::uint16_t index, std::uint8_t sub);
  std::uint16_t ReadU16(std::uint8_t node, std::uint16_t index, std::uint8_t sub);
  std::uint32_t ReadU32(std::uint8_t node, std::uint16_t index, std::uint8_t sub);
  std::int8_t ReadI8(std::uint8_t node, std::uint16_t index, std::uint8_t sub);
  std::int32_t ReadI32(std::uint8_t node, std::uint16_t index, std::uint8_t sub);
  std::string ReadString(std::uint8_t node, std::uint16_t index, std::uint8_t sub);
  void WriteU8(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint8_t value);
  void WriteU16(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint16_t value);
  void WriteU32(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint32_t value);
  void WriteI8(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::int8_t value);
  void WriteI16(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::int16_t value);
  void WriteI32(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::int32_t value);

  // --- Identification and PDOs ---
  /// Identifies a node (see the file comment). @throws atc::Error on refusal.
  NodeIdentity Identify(std::uint8_t node);
  /// Writes a PDO: disable, parameters, mapping count 0, entries, count,
  /// enable (CiA 301 §7.4.8 procedure), then reads it back.
  /// @throws atc::Error naming node, object and value on an abort or mismatch.
  void ConfigurePdo(std::uint8_t node, const PdoConfig& config);
  /// Reads a PDO's parameters and mapping. @throws atc::Error on failure.
  PdoConfig ReadPdo(std::uint8_t node, bool rpdo, int number);

  // --- NMT, heartbeat, boot-up ---
  CanIoStatus SendNmt(canopen::NmtCommand command, std::uint8_t node) noexcept;
  /// Supervises the heartbeat of `node`: lost when none arrives for timeout_s.
  /// Restarts the supervision (the loss flag is cleared, the clock starts now).
  void WatchHeartbeat(std::uint8_t node, double timeout_s);
  void UnwatchHeartbeat(std::uint8_t node) noexcept;
  void ClearHeartbeatLost(std::uint8_t node) noexcept;
  /// Waits for a boot-up message of `node` newer than `boot_ups_before`.
  bool WaitForBootUp(std::uint8_t node, std::uint64_t boot_ups_before, double timeout_s);
  /// Waits until a heartbeat of `node` reports `state`.
  bool WaitForNmtState(std::uint8_t node, canopen::NmtState state, double timeout_s);
  /// Receives and dispatches frames for `duration_s` (configuration use).
  void Listen(double duration_s);
  /// Produces the master's own heartbeat (COB-ID 0x700 + own_node, state
  /// operational) every period_s from Poll and from the waits of the
  /// configuration calls; period_s = 0 stops it. The drives' consumer
  /// heartbeat (0x1016) supervises it: when the master hangs, dies or loses the
  /// bus the heartbeat stops and each drive performs its 0x6007 action.
  /// The first heartbeat goes out at the next Poll.
  /// @throws atc::Error when own_node is not in 1..127 or period_s < 0.
  void ProduceHeartbeat(std::uint8_t own_node, double period_s);
  std::uint8_t own_node() const noexcept { return own_node_; }
  double own_heartbeat_period_s() const noexcept { return own_heartbeat_period_s_; }
  std::uint64_t heartbeats_sent() const noexcept { return heartbeats_sent_; }

  // --- cyclic (real-time) ---
  CanIoStatus SendSync() noexcept;
  /// A SYNC carrying the CiA 301 counter byte (1..0x1019 overflow value; 0:
  /// without counter).
  CanIoStatus SendSync(std::uint8_t counter) noexcept;
  /// Sends `size` (<= 8) bytes on `cob_id`.
  CanIoStatus SendPdo(std::uint32_t cob_id, const std::uint8_t* data, std::uint8_t size) noexcept;
  /// Drains the transport, dispatches every frame and checks heartbeat
  /// timeouts. Returns the number of frames taken.
  int Poll() noexcept;
  /// Monotonic master clock in seconds (heartbeat supervision, TPDO stamps).
  static double Now() noexcept;

  const NodeMonitor& node(std::uint8_t id) const noexcept { return nodes_[id & 0x7F]; }
  /// Takes the oldest queued EMCY of `node`; false when none.
  bool PopEmcy(std::uint8_t node, canopen::EmcyMessage* message) noexcept;
  /// A bus-off error frame or a kBusOff send was seen (latched until ClearBusOff).
  bool bus_off() const noexcept { return bus_off_; }
  void ClearBusOff() noexcept { bus_off_ = false; }
  CanBusState bus_state() const noexcept { return bus_state_; }
  std::uint64_t error_frames() const noexcept { return error_frames_; }
  std::uint64_t extended_frames() const noexcept { return extended_frames_; }
  std::uint64_t frames_received() const noexcept { return frames_received_; }

 private:
  void Dispatch(const CanFrame& frame, double now) noexcept;
  CanIoStatus SendFrame(const CanFrame& frame) noexcept;
  /// The next SDO reply of `node` before `deadline` (dispatching everything else).
  bool AwaitSdoReply(std::uint8_t node, double deadline, canopen::SdoReply* reply);
  /// The next SDO reply of `node` for object (index, sub) before `deadline`. Stale upload
  /// segments are skipped; replies for other objects are counted in `r`. False on timeout,
  /// with `r->status` set.
  bool AwaitMatchingSdoReply(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                             double deadline, canopen::SdoReply* reply, SdoResult* r);
  /// Runs `attempt` (one SDO transfer) until it ends other than by timeout, at most
  /// options.sdo_attempts times; after the last timeout aborts the transfer.
  template <typename Attempt>
  SdoResult RetryOnTimeout(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                           Attempt attempt);
  SdoResult UploadOnce(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint8_t* out,
                       std::size_t capacity);
  SdoResult DownloadOnce(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                         const std::uint8_t* data, std::size_t size);
  void ReadExact(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint8_t* out,
                 std::size_t size);
  void WriteExact(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                  const std::uint8_t* data, std::size_t size);
  void CheckHeartbeats(double now) noexcept;
  void ProduceHeartbeatIfDue(double now) noexcept;

  CanTransport* transport_;
  CanopenMasterOptions options_;
  std::array<NodeMonitor, 128> nodes_{};
  // Latest SDO reply, handed from Dispatch to AwaitSdoReply.
  bool sdo_reply_pending_{false};
  std::uint8_t sdo_reply_node_{0};
  CanFrame sdo_reply_frame_{};
  bool bus_off_{false};
  CanBusState bus_state_{CanBusState::kErrorActive};
  std::uint64_t error_frames_{0};
  std::uint64_t extended_frames_{0};
  std::uint64_t frames_received_{0};
  std::uint8_t own_node_{0};
  double own_heartbeat_period_s_{0.0};
  double next_own_heartbeat_s_{0.0};
  std::uint64_t heartbeats_sent_{0};
};

}  // namespace atc::hw
