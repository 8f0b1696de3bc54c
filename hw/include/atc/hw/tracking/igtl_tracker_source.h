#pragma once
/// @file
/// TrackerSource over OpenIGTLink: a TCP client of a PlusServer (port 18944),
/// 3D Slicer's OpenIGTLinkIF or any server that streams TRANSFORM and/or TDATA
/// messages (header version 1 or 2).
///
/// Threads. Start() spawns one receive thread that connects, reconnects with
/// exponential backoff, reads and validates messages and publishes the newest
/// pose of each body into a lock-free slot (LatestValue). Latest() only copies
/// from that slot: noexcept, non-blocking, allocation-free, callable from the
/// control loop.
///
/// Time stamps. Each message gets a receive time t_rx on the loop clock
/// (default CLOCK_MONOTONIC), read when its last byte has arrived. The pose's
/// acquisition stamp is
///  - kReceiveTime (default): stamp_s = t_rx - assumed_latency_s, where
///    assumed_latency_s is the tracker-to-host delay found by temporal
///    calibration (PLUS AlgorithmTemporalCalibration); works with any sender.
///  - kSenderTime: stamp_s = sender stamp mapped to the loop clock through the
///    local offset (loop clock - CLOCK_REALTIME) at t_rx. Correct only when the
///    sender's clock is this host's realtime clock or synchronised with it
///    (same host, NTP/PTP); a mapped stamp farther than
///    sender_stamp_tolerance_s from t_rx is counted as a clock mismatch and
///    falls back to kReceiveTime.
/// The sender's stamp is kept in every sample (IgtlPoseSample::sender_time_s)
/// and the sender-to-receiver delay (CLOCK_REALTIME at t_rx minus the sender
/// stamp) is accumulated in IgtlTrackerStats for latency estimation.
///
/// Visibility. A TRANSFORM or TDATA element is visible unless header-version-2
/// metadata says otherwise (PLUS: "TransformStatus" / "<name>Status" other than
/// "OK", or "TransformValid" = 0). With tdata_absence_is_occlusion, a mapped
/// body that appeared in an earlier TDATA message but is missing from the
/// current one gets an occluded frame (the protocol omits invisible tools). A
/// body that stops arriving in TRANSFORM messages just goes stale: the
/// pipeline's staleness check on stamp_s catches it. The TDATA element TYPE
/// (tracker, 6D, 3D, 5D) is not interpreted: every element needs a rigid matrix.
///
/// Robustness. Malformed input is counted in IgtlTrackerStats and never
/// crashes or stalls the loop: a bad header (lost framing) closes the
/// connection and reconnects; a bad CRC, a wrong content size or a non-finite
/// or non-rigid matrix drops that message only; unknown message types (IMAGE,
/// STATUS, ...) are skipped by their declared size.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "atc/pipeline/hardware.h"

namespace atc::hw {

/// Maps an OpenIGTLink device or tool name to a tracked body.
struct IgtlBodyName {
  /// TRANSFORM device name (or its IGTL_DEVICE_NAME metadata) or TDATA element
  /// name, e.g. PLUS "ReferenceToTracker". Names longer than 20 characters also
  /// match their 20-character truncation, as PLUS sends them.
  std::string name{};
  pipeline::TrackedBody body{pipeline::TrackedBody::kDevice};
};

/// Where a pose's acquisition stamp comes from (see the file comment).
enum class IgtlStampSource : std::uint8_t { kReceiveTime = 0, kSenderTime = 1 };

struct IgtlTrackerOptions {
  std::string host{"127.0.0.1"};  ///< Server host name or address.
  int port{18944};                ///< PlusServer and Slicer default.
  /// Name-to-body map: at least one entry, names unique and non-empty. A body
  /// may have several names (whichever arrives last is its newest frame).
  std::vector<IgtlBodyName> bodies{};

  IgtlStampSource stamp_source{IgtlStampSource::kReceiveTime};
  /// Tracker-to-host delay subtracted from receive times [s], >= 0.
  double assumed_latency_s{0.0};
  /// kSenderTime: largest accepted |mapped sender stamp - receive time| [s].
  double sender_stamp_tolerance_s{0.5};

  /// When set, an STT_TDATA (start TDATA push) with this resolution [ms] is
  /// sent after each connect, for servers that stream TDATA only on request.
  std::optional<std::uint32_t> start_tdata_resolution_ms{};
  /// Header version of messages we send (2 asks PLUS for metadata).
  std::uint16_t outgoing_header_version{1};

  bool check_crc{true};
  bool tdata_absence_is_occlusion{true};
  /// Largest accepted max_ij |R^T R - I| of a received rotation (float32
  /// matrices are re-orthonormalised; larger errors are rejected).
  double rotation_tolerance{1e-3};
  /// Largest accepted |translation| component, mm. float32 carries values up
  /// to 3e38; no tracker measures beyond a few metres, so a larger one is a
  /// corrupt or mis-scaled pose (metres sent as mm would pass, and must be
  /// caught by the registration) and is rejected like a non-rigid one.
  double max_translation_mm{1e4};

  double connect_timeout_s{1.0};
  double reconnect_min_backoff_s{0.05};  ///< First retry delay [s].
  double reconnect_max_backoff_s{2.0};   ///< Delay cap; doubles per failure.
  /// Reconnect when no byte arrived for this long [s] (detects half-open
  /// connections); 0 disables. A server that sends nothing while every tool is
  /// invisible (PLUS SendValidTransformsOnly) causes harmless reconnects.
  double idle_timeout_s{5.0};
  /// Largest TRANSFORM/TDATA body parsed [bytes]; larger ones are skipped and
  /// counted as malformed.
  std::size_t max_parsed_body_bytes{256 * 1024};
  /// Largest BODY_SIZE of any message [bytes]; beyond it the header is taken
  /// for garbage (lost framing) and the connection is reset.
  std::uint64_t max_body_bytes{std::uint64_t{1} << 30};

  /// Loop clock in seconds; empty means MonotonicSeconds(). Called on the
  /// receive thread only.
  std::function<double()> loop_clock{};

  /// @throws atc::Error naming the field, its value and the rule.
  void Validate() const;
};

/// Receive-side counters. Malformed input adds to exactly one of
/// malformed_headers, crc_errors, malformed_bodies, truncated_messages.
struct IgtlTrackerStats {
  bool connected{false};
  std::uint64_t connects{0};          ///< Successful TCP connects.
  std::uint64_t connect_failures{0};  ///< Refused / timed-out attempts.
  std::uint64_t disconnects{0};       ///< Connections that ended.
  std::uint64_t idle_timeouts{0};     ///< Connections dropped for silence.
  std::uint64_t messages{0};          ///< Complete messages with a valid header.
  std::uint64_t transform_messages{0};
  std::uint64_t tdata_messages{0};
  std::uint64_t ignored_messages{0};   ///< Other types, skipped.
  std::uint64_t unmapped_names{0};     ///< Transforms/elements with no body.
  std::uint64_t poses_published{0};    ///< Visible and occluded frames.
  std::uint64_t malformed_headers{0};  ///< Bad version/type/size: reconnect.
  std::uint64_t crc_errors{0};
  std::uint64_t malformed_bodies{0};    ///< Sizes, metadata, NaN, oversize.
  std::uint64_t truncated_messages{0};  ///< Connection closed mid-message.
  std::uint64_t rejected_poses{0};      ///< Non-rigid matrices, implausible translations.
  std::uint64_t clock_mismatches{0};    ///< kSenderTime fallbacks.
  /// Sender-to-receiver delay on CLOCK_REALTIME over messages with a stamp
  /// [s]; meaningful only with synchronised clocks.
  std::uint64_t latency_samples{0};
  double latency_last_s{0.0};
  double latency_min_s{0.0};
  double latency_max_s{0.0};
  double latency_mean_s{0.0};
  std::string last_error{};  ///< Most recent problem, for the operator.

  /// Sum of the four malformed-input counters.
  std::uint64_t malformed_total() const {
    return malformed_headers + crc_errors + malformed_bodies + truncated_messages;
  }
};

/// A pose with its receive-side timing.
struct IgtlPoseSample {
  pipeline::TrackedPose pose{};
  double receive_time_s{0.0};  ///< Loop clock when the message was complete.
  double sender_time_s{0.0};   ///< Sender's stamp, seconds since 1970; 0 if none.
};

/// OpenIGTLink tracker client (see the file comment).
class IgtlTrackerSource final : public pipeline::TrackerSource {
 public:
  /// @throws atc::Error when options.Validate() fails.
  explicit IgtlTrackerSource(IgtlTrackerOptions options);
  ~IgtlTrackerSource() override;
  IgtlTrackerSource(const IgtlTrackerSource&) = delete;
  IgtlTrackerSource& operator=(const IgtlTrackerSource&) = delete;

  /// "openigtlink://host:port (device<-Name, ...)".
  std::string Describe() const override;
  /// Resolves the host and starts the receive thread; does not wait for the
  /// server (it may come up later). Forgets poses of a previous run.
  /// @throws atc::Error when already started or the host does not resolve;
  ///   std::system_error when the thread cannot start. Not thread-safe with
  ///   Stop() (call both from the owner thread).
  void Start() override;
  /// Stops and joins the receive thread, closing the connection. Idempotent.
  void Stop() noexcept override;
  /// Newest pose of `body` with stamp_s <= t_s: the newest received frame, or
  /// the one before it when the newest is stamped after t_s (a frame that
  /// arrived between the caller's clock read and this call). kNoData when no
  /// frame was received (or both are newer than t_s); kError for a null
  /// output or an invalid body. Occluded frames come back as kOk with
  /// visible = false and X_WM = identity. Real-time safe.
  pipeline::HwStatus Latest(pipeline::TrackedBody body, double t_s,
                            pipeline::TrackedPose* pose) noexcept override;
  /// Latest() with the receive and sender times. Real-time safe.
  pipeline::HwStatus LatestSample(pipeline::TrackedBody body, double t_s,
                                  IgtlPoseSample* sample) const noexcept;

  /// Snapshot of the counters. Locks a mutex and copies a string: not for the
  /// real-time loop.
  IgtlTrackerStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace atc::hw
