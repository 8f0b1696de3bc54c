#include "atc/hw/tracking/igtl_tracker_source.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <mutex>
#include <set>
#include <sstream>
#include <string_view>
#include <thread>
#include <utility>

#include <Eigen/Geometry>
#include <sys/eventfd.h>
#include <sys/socket.h>

#include "atc/common/error.h"
#include "atc/hw/tracking/igtl_codec.h"
#include "atc/hw/tracking/igtl_framer.h"
#include "atc/hw/tracking/latest_value.h"
#include "atc/hw/tracking/tracking_common.h"

#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <unistd.h>

namespace atc::hw {
namespace oigtl = openigtlink;
using pipeline::HwStatus;
using pipeline::kNumTrackedBodies;
using pipeline::TrackedBody;

namespace {

// One frame as the slot stores it: plain doubles, trivially copyable.
struct SlotFrame {
  std::array<double, 9> R_WM{};  // column-major
  std::array<double, 3> p_WM{};
  double stamp_s{0.0};
  double receive_time_s{0.0};
  double sender_time_s{0.0};
  std::uint64_t sequence{0};
  std::uint64_t visible{0};
};

// The newest frame and the one before it (see Latest()).
struct SlotPayload {
  SlotFrame newest{};
  SlotFrame previous{};
  std::uint64_t has_previous{0};
};

void ToSample(const SlotFrame& f, IgtlPoseSample* sample) noexcept {
  const Eigen::Map<const Eigen::Matrix3d> R(f.R_WM.data());
  const Eigen::Map<const Eigen::Vector3d> p(f.p_WM.data());
  sample->pose.X_WM = geometry::RigidTransform(R, p);
  sample->pose.stamp_s = f.stamp_s;
  sample->pose.sequence = f.sequence;
  sample->pose.visible = f.visible != 0;
  sample->receive_time_s = f.receive_time_s;
  sample->sender_time_s = f.sender_time_s;
}

std::string ErrnoText(int error) { return std::strerror(error); }

int ToMilliseconds(double seconds) {
  return static_cast<int>(std::clamp(std::ceil(seconds * 1e3), 0.0, 1e9));
}

enum class WaitResult : std::uint8_t { kReady, kTimeout, kStopped, kError };
enum class ReadResult : std::uint8_t { kOk, kClosed, kTruncated, kIdle, kStopped, kError };
enum class SessionEnd : std::uint8_t { kClosed, kError, kStopped };

// Per-message timing shared by every pose of the message.
struct MessageTiming {
  double receive_time_s{0.0};  // loop clock
  double sender_time_s{0.0};   // seconds since 1970, 0 = none
  double stamp_s{0.0};         // acquisition stamp on the loop clock
};

}  // namespace

void IgtlTrackerOptions::Validate() const {
  auto finite = [](double v) { return std::isfinite(v); };
  ATC_THROW_UNLESS(!host.empty(), "IgtlTrackerOptions.host is empty");
  ATC_THROW_UNLESS(port >= 1 && port <= 65535,
                   "IgtlTrackerOptions.port = " << port << ": must be in [1, 65535]");
  ATC_THROW_UNLESS(!bodies.empty(), "IgtlTrackerOptions.bodies is empty: map at least one name");
  std::set<std::string> names;
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    const IgtlBodyName& b = bodies[i];
    ATC_THROW_UNLESS(!b.name.empty() && b.name.find('\0') == std::string::npos,
                     "IgtlTrackerOptions.bodies[" << i << "].name is empty or contains NUL");
    ATC_THROW_UNLESS(IsValidTrackedBody(b.body), "IgtlTrackerOptions.bodies["
                                                     << i << "].body = " << static_cast<int>(b.body)
                                                     << ": not a TrackedBody");
    ATC_THROW_UNLESS(names.insert(b.name).second, "IgtlTrackerOptions.bodies["
                                                      << i << "].name = '" << b.name
                                                      << "': mapped twice");
  }
  ATC_THROW_UNLESS(
      finite(assumed_latency_s) && assumed_latency_s >= 0.0 && assumed_latency_s < 10.0,
      "IgtlTrackerOptions.assumed_latency_s = " << assumed_latency_s << ": must be in [0, 10)");
  ATC_THROW_UNLESS(finite(sender_stamp_tolerance_s) && sender_stamp_tolerance_s > 0.0,
                   "IgtlTrackerOptions.sender_stamp_tolerance_s = " << sender_stamp_tolerance_s
                                                                    << ": must be > 0");
  ATC_THROW_UNLESS(outgoing_header_version == 1 || outgoing_header_version == 2,
                   "IgtlTrackerOptions.outgoing_header_version = " << outgoing_header_version
                                                                   << ": must be 1 or 2");
  ATC_THROW_UNLESS(
      finite(rotation_tolerance) && rotation_tolerance > 0.0 && rotation_tolerance < 0.5,
      "IgtlTrackerOptions.rotation_tolerance = " << rotation_tolerance << ": must be in (0, 0.5)");
  ATC_THROW_UNLESS(
      finite(max_translation_mm) && max_translation_mm > 0.0,
      "IgtlTrackerOptions.max_translation_mm = " << max_translation_mm << ": must be > 0");
  ATC_THROW_UNLESS(
      finite(connect_timeout_s) && connect_timeout_s > 0.0,
      "IgtlTrackerOptions.connect_timeout_s = " << connect_timeout_s << ": must be > 0");
  ATC_THROW_UNLESS(finite(reconnect_min_backoff_s) && reconnect_min_backoff_s > 0.0,
                   "IgtlTrackerOptions.reconnect_min_backoff_s = " << reconnect_min_backoff_s
                                                                   << ": must be > 0");
  ATC_THROW_UNLESS(
      finite(reconnect_max_backoff_s) && reconnect_max_backoff_s >= reconnect_min_backoff_s,
      "IgtlTrackerOptions.reconnect_max_backoff_s = " << reconnect_max_backoff_s
                                                      << ": must be >= reconnect_min_backoff_s ("
                                                      << reconnect_min_backoff_s << ")");
  ATC_THROW_UNLESS(finite(idle_timeout_s) && idle_timeout_s >= 0.0,
                   "IgtlTrackerOptions.idle_timeout_s = " << idle_timeout_s << ": must be >= 0");
  ATC_THROW_UNLESS(max_parsed_body_bytes >= 1024 && max_parsed_body_bytes <= (std::size_t{1} << 26),
                   "IgtlTrackerOptions.max_parsed_body_bytes = " << max_parsed_body_bytes
                                                                 << ": must be in [1024, 2^26]");
  ATC_THROW_UNLESS(max_body_bytes >= max_parsed_body_bytes,
                   "IgtlTrackerOptions.max_body_bytes = " << max_body_bytes
                                                          << ": must be >= max_parsed_body_bytes");
}

struct IgtlTrackerSource::Impl {
  explicit Impl(IgtlTrackerOptions o)
      : options(std::move(o)), framer(options.max_parsed_body_bytes, options.max_body_bytes) {}

  IgtlTrackerOptions options;
  std::array<LatestValue<SlotPayload>, kNumTrackedBodies> slots{};

  // Owner-thread state (Start/Stop).
  std::thread thread{};
  bool running{false};
  int wake_fd{-1};
  std::atomic<bool> stop_requested{false};
  sockaddr_storage address{};
  socklen_t address_size{0};

  // Receive-thread state.
  std::array<SlotPayload, kNumTrackedBodies> history{};
  std::array<std::uint64_t, kNumTrackedBodies> sequence{};
  std::array<bool, kNumTrackedBodies> seen_in_tdata{};
  oigtl::StreamFramer framer;  // reassembles the byte stream; owns the body buffer

  mutable std::mutex stats_mutex{};
  IgtlTrackerStats stats{};

  double Now() const { return options.loop_clock ? options.loop_clock() : MonotonicSeconds(); }

  template <typename F>
  void Update(F&& f) {
    std::lock_guard<std::mutex> lock(stats_mutex);
    f(stats);
  }
  void Count(std::uint64_t IgtlTrackerStats::*field) {
    Update([&](IgtlTrackerStats& s) { ++(s.*field); });
  }
  void Fail(std::uint64_t IgtlTrackerStats::*field, std::string message) {
    Update([&](IgtlTrackerStats& s) {
      if (field != nullptr) ++(s.*field);
      s.last_error = std::move(message);
    });
  }

  void Run();
  bool Sleep(double seconds);
  WaitResult Wait(int fd, short events, int timeout_ms);
  int Connect();
  bool SendAll(int fd, const std::vector<std::uint8_t>& bytes);
  SessionEnd Serve(int fd, bool* delivered);
  ReadResult ReadSome(int fd, std::span<std::uint8_t> data, bool at_message_start,
                      std::size_t* received);
  bool HandleMessage(const oigtl::MessageHeader& header, std::span<const std::uint8_t> body);
  bool HandleTransform(const oigtl::MessageHeader& header, const oigtl::BodyView& view,
                       const MessageTiming& timing);
  bool HandleTdata(const oigtl::MessageHeader& header, const oigtl::BodyView& view,
                   const MessageTiming& timing);
  MessageTiming Timing(const oigtl::MessageHeader& header, double receive_time_s,
                       double realtime_s);
  const IgtlBodyName* Match(std::string_view name) const;
  void Publish(TrackedBody body, const oigtl::Matrix34* matrix, const MessageTiming& timing);
};

// ---------------------------------------------------------------------------
// Receive thread.

void IgtlTrackerSource::Impl::Run() {
  double backoff = options.reconnect_min_backoff_s;
  while (!stop_requested.load(std::memory_order_acquire)) {
    const int fd = Connect();
    if (fd == -2) break;  // stopped
    if (fd < 0) {
      if (!Sleep(backoff)) break;
      backoff = std::min(2.0 * backoff, options.reconnect_max_backoff_s);
      continue;
    }
    Update([](IgtlTrackerStats& s) {
      ++s.connects;
      s.connected = true;
    });
    bool delivered = false;
    const SessionEnd end = Serve(fd, &delivered);
    ::close(fd);
    Update([](IgtlTrackerStats& s) {
      ++s.disconnects;
      s.connected = false;
    });
    if (end == SessionEnd::kStopped) break;
    // A server that accepts and drops us at once must not make us spin: the
    // backoff only resets after a connection that delivered a valid message.
    if (delivered) backoff = options.reconnect_min_backoff_s;
    if (!Sleep(backoff)) break;
    backoff = std::min(2.0 * backoff, options.reconnect_max_backoff_s);
  }
}

bool IgtlTrackerSource::Impl::Sleep(double seconds) {
  pollfd p{wake_fd, POLLIN, 0};
  const int rc = ::poll(&p, 1, ToMilliseconds(seconds));
  (void)rc;  // EINTR just shortens the sleep
  return !stop_requested.load(std::memory_order_acquire);
}

WaitResult IgtlTrackerSource::Impl::Wait(int fd, short events, int timeout_ms) {
  std::array<pollfd, 2> p{pollfd{fd, events, 0}, pollfd{wake_fd, POLLIN, 0}};
  for (;;) {
    const int rc = ::poll(p.data(), p.size(), timeout_ms);
    if (stop_requested.load(std::memory_order_acquire)) return WaitResult::kStopped;
    if (rc > 0) return WaitResult::kReady;  // readiness, or HUP/ERR the next call reports
    if (rc == 0) return WaitResult::kTimeout;
    if (errno != EINTR) return WaitResult::kError;
  }
}

int IgtlTrackerSource::Impl::Connect() {
  const int fd = ::socket(address.ss_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    Fail(&IgtlTrackerStats::connect_failures, "socket(): " + ErrnoText(errno));
    return -1;
  }
  auto fail = [&](const std::string& what) {
    ::close(fd);
    Fail(&IgtlTrackerStats::connect_failures,
         "connect to " + options.host + ":" + std::to_string(options.port) + ": " + what);
    return -1;
  };
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&address), address_size) != 0) {
    if (errno != EINPROGRESS) return fail(ErrnoText(errno));
    const WaitResult w = Wait(fd, POLLOUT, ToMilliseconds(options.connect_timeout_s));
    if (w == WaitResult::kStopped) {
      ::close(fd);
      return -2;
    }
    if (w == WaitResult::kTimeout) return fail("timed out");
    if (w == WaitResult::kError) return fail("poll(): " + ErrnoText(errno));
    int error = 0;
    socklen_t size = sizeof(error);
    if (::getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &size) != 0) error = errno;
    if (error != 0) return fail(ErrnoText(error));
  }
  const int one = 1;
  (void)::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  return fd;
}

bool IgtlTrackerSource::Impl::SendAll(int fd, const std::vector<std::uint8_t>& bytes) {
  std::size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n =
        ::send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      sent += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      if (Wait(fd, POLLOUT, ToMilliseconds(options.connect_timeout_s)) != WaitResult::kReady) {
        Fail(nullptr, "send: timed out or stopped");
        return false;
      }
      continue;
    }
    Fail(nullptr, "send: " + ErrnoText(errno));
    return false;
  }
  return true;
}

// Receives at least one and at most data.size() bytes (the framer's
// ReadBuffer(): never past the current message). at_message_start tells a
// clean end of stream (kClosed) from one in the middle of a message.
ReadResult IgtlTrackerSource::Impl::ReadSome(int fd, std::span<std::uint8_t> data,
                                             bool at_message_start, std::size_t* received) {
  const int idle_ms =
      options.idle_timeout_s > 0.0 ? ToMilliseconds(options.idle_timeout_s) : -1;  // -1: forever
  for (;;) {
    const ssize_t n = ::recv(fd, data.data(), data.size(), MSG_DONTWAIT);
    if (n > 0) {
      *received = static_cast<std::size_t>(n);
      return ReadResult::kOk;
    }
    if (n == 0) return at_message_start ? ReadResult::kClosed : ReadResult::kTruncated;
    if (errno == EINTR) continue;
    if (errno != EAGAIN && errno != EWOULDBLOCK) {
      Fail(nullptr, "recv: " + ErrnoText(errno));
      return at_message_start ? ReadResult::kError : ReadResult::kTruncated;
    }
    switch (Wait(fd, POLLIN, idle_ms)) {
      case WaitResult::kReady:
        break;
      case WaitResult::kStopped:
        return ReadResult::kStopped;
      case WaitResult::kTimeout:
        return ReadResult::kIdle;
      case WaitResult::kError:
        Fail(nullptr, "poll: " + ErrnoText(errno));
        return ReadResult::kError;
    }
  }
}

SessionEnd IgtlTrackerSource::Impl::Serve(int fd, bool* delivered) {
  if (options.start_tdata_resolution_ms.has_value()) {
    const std::vector<std::uint8_t> content =
        oigtl::EncodeStartTdataContent(*options.start_tdata_resolution_ms, "");
    oigtl::OutgoingMessage m;
    m.version = options.outgoing_header_version;
    m.type = "STT_TDATA";
    m.content = content;
    if (!SendAll(fd, oigtl::EncodeMessage(m))) return SessionEnd::kError;
  }
  framer.Reset();
  for (;;) {
    // Returns the session end for a failed read, counting it.
    auto end_of = [&](ReadResult r, bool in_message) {
      switch (r) {
        case ReadResult::kStopped:
          return SessionEnd::kStopped;
        case ReadResult::kClosed:
          Fail(nullptr, "server closed the connection");
          return SessionEnd::kClosed;
        case ReadResult::kTruncated:
          Fail(&IgtlTrackerStats::truncated_messages, "connection lost in the middle of a message");
          return SessionEnd::kClosed;
        case ReadResult::kIdle:
          Update([&](IgtlTrackerStats& s) {
            ++s.idle_timeouts;
            if (in_message) ++s.truncated_messages;
            s.last_error = "no data for idle_timeout_s; reconnecting";
          });
          return SessionEnd::kError;
        case ReadResult::kOk:
        case ReadResult::kError:
          break;
      }
      return SessionEnd::kError;
    };
    std::size_t received = 0;
    const ReadResult r = ReadSome(fd, framer.ReadBuffer(), framer.at_message_start(), &received);
    // Silence in a partial header is not counted as a truncated message.
    if (r != ReadResult::kOk) return end_of(r, framer.in_body());
    const oigtl::FrameEvent event = framer.Commit(received);
    switch (event.kind) {
      case oigtl::FrameKind::kIncomplete:
        break;
      case oigtl::FrameKind::kBadHeader:
        // Without a trustworthy BODY_SIZE the stream cannot be resynchronised.
        Fail(&IgtlTrackerStats::malformed_headers,
             "malformed header (" + std::string(oigtl::ToString(event.status)) + "); reconnecting");
        return SessionEnd::kError;
      case oigtl::FrameKind::kSkipped:
        Count(&IgtlTrackerStats::ignored_messages);
        Count(&IgtlTrackerStats::messages);
        break;
      case oigtl::FrameKind::kOversized:
        Fail(&IgtlTrackerStats::malformed_bodies, std::string(event.header.type) + " body of " +
                                                      std::to_string(event.header.body_size) +
                                                      " bytes exceeds max_parsed_body_bytes");
        Count(&IgtlTrackerStats::messages);
        break;
      case oigtl::FrameKind::kMessage:
        Count(&IgtlTrackerStats::messages);
        if (HandleMessage(event.header, event.body)) *delivered = true;
        break;
    }
  }
}

MessageTiming IgtlTrackerSource::Impl::Timing(const oigtl::MessageHeader& header,
                                              double receive_time_s, double realtime) {
  MessageTiming t;
  t.receive_time_s = receive_time_s;
  t.stamp_s = t.receive_time_s - options.assumed_latency_s;
  if (header.timestamp != 0) {
    t.sender_time_s = oigtl::TimestampToSeconds(header.timestamp);
    const double latency = realtime - t.sender_time_s;
    Update([&](IgtlTrackerStats& s) {
      ++s.latency_samples;
      s.latency_last_s = latency;
      if (s.latency_samples == 1) {
        s.latency_min_s = s.latency_max_s = s.latency_mean_s = latency;
      } else {
        s.latency_min_s = std::min(s.latency_min_s, latency);
        s.latency_max_s = std::max(s.latency_max_s, latency);
        s.latency_mean_s += (latency - s.latency_mean_s) / static_cast<double>(s.latency_samples);
      }
    });
  }
  if (options.stamp_source == IgtlStampSource::kSenderTime) {
    if (t.sender_time_s == 0.0) {
      Fail(&IgtlTrackerStats::clock_mismatches, "message without a time stamp; using receive time");
    } else {
      // Offset between the loop clock and CLOCK_REALTIME, both local clocks
      // read together, so the mapping holds for a sender on realtime time.
      const double mapped = t.sender_time_s + (t.receive_time_s - realtime);
      if (std::abs(mapped - t.receive_time_s) <= options.sender_stamp_tolerance_s) {
        t.stamp_s = mapped;
      } else {
        std::ostringstream m;
        m << "sender stamp " << mapped - t.receive_time_s
          << " s from receive time (clocks not synchronised?); using receive time";
        Fail(&IgtlTrackerStats::clock_mismatches, m.str());
      }
    }
  }
  return t;
}

bool IgtlTrackerSource::Impl::HandleMessage(const oigtl::MessageHeader& header,
                                            std::span<const std::uint8_t> body) {
  // Both clocks are read as soon as the message is complete, before parsing.
  const double receive_time_s = Now();
  const double realtime_s = RealtimeSeconds();
  oigtl::BodyView view;
  const oigtl::CodecStatus s = oigtl::DecodeBody(header, body, options.check_crc, &view);
  if (s != oigtl::CodecStatus::kOk) {
    Fail(s == oigtl::CodecStatus::kBadCrc ? &IgtlTrackerStats::crc_errors
                                          : &IgtlTrackerStats::malformed_bodies,
         std::string(header.type) + " '" + std::string(header.device_name) +
             "': " + std::string(oigtl::ToString(s)));
    return false;
  }
  const MessageTiming timing = Timing(header, receive_time_s, realtime_s);
  if (header.type == "TRANSFORM") return HandleTransform(header, view, timing);
  return HandleTdata(header, view, timing);
}

const IgtlBodyName* IgtlTrackerSource::Impl::Match(std::string_view name) const {
  for (const IgtlBodyName& b : options.bodies) {
    const std::string_view configured = b.name;
    if (name == configured) return &b;
    if (configured.size() > oigtl::kDeviceNameSize && name.size() == oigtl::kDeviceNameSize &&
        configured.substr(0, oigtl::kDeviceNameSize) == name) {
      return &b;
    }
  }
  return nullptr;
}

namespace {
// PLUS status strings (igsioCommon::ConvertToolStatusToString): only "OK" is
// a valid pose; absent metadata means valid (header version 1 senders).
bool StatusSaysVisible(const oigtl::BodyView& view, const std::string& key) {
  std::string_view value;
  if (!oigtl::FindMetadata(view, key, &value)) return true;
  return value == "OK";
}
// PLUS packs TransformValid from a bool through an 8-bit overload, which may
// arrive as "0"/"1" or as the raw byte 0/1.
bool ValidFlagSaysVisible(const oigtl::BodyView& view) {
  std::string_view value;
  if (!oigtl::FindMetadata(view, "TransformValid", &value)) return true;
  return !(value == "0" || value == "false" || value == std::string_view("\0", 1));
}
}  // namespace

bool IgtlTrackerSource::Impl::HandleTransform(const oigtl::MessageHeader& header,
                                              const oigtl::BodyView& view,
                                              const MessageTiming& timing) {
  Count(&IgtlTrackerStats::transform_messages);
  oigtl::Matrix34 matrix;
  const oigtl::CodecStatus s = oigtl::DecodeTransform(view.content, &matrix);
  if (s != oigtl::CodecStatus::kOk) {
    Fail(&IgtlTrackerStats::malformed_bodies,
         "TRANSFORM '" + std::string(header.device_name) + "': " + std::string(oigtl::ToString(s)));
    return false;
  }
  std::string_view name = header.device_name;
  std::string_view long_name;
  if (oigtl::FindMetadata(view, "IGTL_DEVICE_NAME", &long_name) && !long_name.empty()) {
    name = long_name;
  }
  const IgtlBodyName* mapped = Match(name);
  if (mapped == nullptr) {
    Count(&IgtlTrackerStats::unmapped_names);
    return true;
  }
  const bool visible = StatusSaysVisible(view, "TransformStatus") && ValidFlagSaysVisible(view);
  seen_in_tdata[static_cast<int>(mapped->body)] = false;
  Publish(mapped->body, visible ? &matrix : nullptr, timing);
  return true;
}

bool IgtlTrackerSource::Impl::HandleTdata(const oigtl::MessageHeader& header,
                                          const oigtl::BodyView& view,
                                          const MessageTiming& timing) {
  Count(&IgtlTrackerStats::tdata_messages);
  std::size_t count = 0;
  oigtl::CodecStatus s = oigtl::CountTdataElements(view.content, &count);
  // Validate every element before publishing any: a message is used whole or
  // not at all.
  oigtl::TdataElement element;
  for (std::size_t i = 0; s == oigtl::CodecStatus::kOk && i < count; ++i) {
    s = oigtl::DecodeTdataElement(view.content, i, &element);
  }
  if (s != oigtl::CodecStatus::kOk) {
    Fail(&IgtlTrackerStats::malformed_bodies,
         "TDATA '" + std::string(header.device_name) + "': " + std::string(oigtl::ToString(s)));
    return false;
  }
  std::array<bool, kNumTrackedBodies> present{};
  for (std::size_t i = 0; i < count; ++i) {
    (void)oigtl::DecodeTdataElement(view.content, i, &element);
    const IgtlBodyName* mapped = Match(element.name);
    if (mapped == nullptr) {
      Count(&IgtlTrackerStats::unmapped_names);
      continue;
    }
    // PLUS keys the status by the full transform name, which may be longer
    // than the 20-character element name.
    const bool visible = StatusSaysVisible(view, std::string(element.name) + "Status") &&
                         StatusSaysVisible(view, mapped->name + "Status");
    const int b = static_cast<int>(mapped->body);
    present[b] = true;
    seen_in_tdata[b] = true;
    Publish(mapped->body, visible ? &element.matrix : nullptr, timing);
  }
  if (options.tdata_absence_is_occlusion) {
    for (int b = 0; b < kNumTrackedBodies; ++b) {
      if (seen_in_tdata[b] && !present[b]) Publish(static_cast<TrackedBody>(b), nullptr, timing);
    }
  }
  return true;
}

void IgtlTrackerSource::Impl::Publish(TrackedBody body, const oigtl::Matrix34* matrix,
                                      const MessageTiming& timing) {
  const int b = static_cast<int>(body);
  SlotFrame frame;
  if (matrix != nullptr) {
    const Eigen::Matrix3d R = matrix->leftCols<3>();
    const double error = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (!(error <= options.rotation_tolerance) || R.determinant() <= 0.0) {
      std::ostringstream m;
      m << TrackedBodyName(body) << ": rotation is not rigid (|R^T R - I| = " << error
        << ", det = " << R.determinant() << ")";
      Fail(&IgtlTrackerStats::rejected_poses, m.str());
      return;
    }
    const double reach = matrix->col(3).cwiseAbs().maxCoeff();
    if (!(reach <= options.max_translation_mm)) {
      std::ostringstream m;
      m << TrackedBodyName(body) << ": translation component " << reach
        << " mm exceeds max_translation_mm = " << options.max_translation_mm;
      Fail(&IgtlTrackerStats::rejected_poses, m.str());
      return;
    }
    // float32 entries: project onto the nearest rotation (via the quaternion).
    const Eigen::Matrix3d R_WM = Eigen::Quaterniond(R).normalized().toRotationMatrix();
    Eigen::Map<Eigen::Matrix3d>(frame.R_WM.data()) = R_WM;
    Eigen::Map<Eigen::Vector3d>(frame.p_WM.data()) = matrix->col(3);
    frame.visible = 1;
  } else {
    Eigen::Map<Eigen::Matrix3d>(frame.R_WM.data()).setIdentity();
  }
  frame.stamp_s = timing.stamp_s;
  frame.receive_time_s = timing.receive_time_s;
  frame.sender_time_s = timing.sender_time_s;
  frame.sequence = ++sequence[b];
  SlotPayload& h = history[b];
  if (h.newest.sequence != 0) {
    h.previous = h.newest;
    h.has_previous = 1;
  }
  h.newest = frame;
  slots[b].Store(h);
  Count(&IgtlTrackerStats::poses_published);
}

// ---------------------------------------------------------------------------
// Public API.

IgtlTrackerSource::IgtlTrackerSource(IgtlTrackerOptions options) {
  options.Validate();
  impl_ = std::make_unique<Impl>(std::move(options));
}

IgtlTrackerSource::~IgtlTrackerSource() { Stop(); }

std::string IgtlTrackerSource::Describe() const {
  std::ostringstream out;
  out << "openigtlink://" << impl_->options.host << ":" << impl_->options.port << " (";
  for (std::size_t i = 0; i < impl_->options.bodies.size(); ++i) {
    const IgtlBodyName& b = impl_->options.bodies[i];
    out << (i > 0 ? ", " : "") << TrackedBodyName(b.body) << "<-" << b.name;
  }
  out << ")";
  return out.str();
}

void IgtlTrackerSource::Start() {
  Impl& m = *impl_;
  ATC_THROW_UNLESS(!m.running, "IgtlTrackerSource::Start: already started");
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_NUMERICSERV;
  addrinfo* result = nullptr;
  const std::string port = std::to_string(m.options.port);
  const int rc = ::getaddrinfo(m.options.host.c_str(), port.c_str(), &hints, &result);
  ATC_THROW_UNLESS(rc == 0 && result != nullptr, "IgtlTrackerSource: host '"
                                                     << m.options.host
                                                     << "' does not resolve: " << gai_strerror(rc));
  std::memcpy(&m.address, result->ai_addr, result->ai_addrlen);
  m.address_size = result->ai_addrlen;
  ::freeaddrinfo(result);

  m.wake_fd = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  ATC_THROW_UNLESS(m.wake_fd >= 0, "IgtlTrackerSource: eventfd: " << ErrnoText(errno));
  for (auto& slot : m.slots) slot.Reset();
  m.history = {};
  m.seen_in_tdata = {};
  {
    std::lock_guard<std::mutex> lock(m.stats_mutex);
    m.stats = IgtlTrackerStats{};
  }
  m.stop_requested.store(false, std::memory_order_release);
  try {
    m.thread = std::thread([&m] { m.Run(); });
  } catch (...) {  // std::system_error: do not leak the eventfd
    ::close(m.wake_fd);
    m.wake_fd = -1;
    throw;
  }
  m.running = true;
}

void IgtlTrackerSource::Stop() noexcept {
  Impl& m = *impl_;
  if (!m.running) return;
  m.stop_requested.store(true, std::memory_order_release);
  const std::uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(m.wake_fd, &one, sizeof(one));
  m.thread.join();
  ::close(m.wake_fd);
  m.wake_fd = -1;
  m.running = false;
}

HwStatus IgtlTrackerSource::Latest(TrackedBody body, double t_s,
                                   pipeline::TrackedPose* pose) noexcept {
  if (pose == nullptr) return HwStatus::kError;
  IgtlPoseSample sample;
  const HwStatus status = LatestSample(body, t_s, &sample);
  if (status == HwStatus::kOk) *pose = sample.pose;
  return status;
}

HwStatus IgtlTrackerSource::LatestSample(TrackedBody body, double t_s,
                                         IgtlPoseSample* sample) const noexcept {
  if (sample == nullptr || !IsValidTrackedBody(body)) return HwStatus::kError;
  SlotPayload payload;
  if (!impl_->slots[static_cast<int>(body)].Load(&payload)) return HwStatus::kNoData;
  if (payload.newest.stamp_s <= t_s) {
    ToSample(payload.newest, sample);
  } else if (payload.has_previous != 0 && payload.previous.stamp_s <= t_s) {
    ToSample(payload.previous, sample);
  } else {
    return HwStatus::kNoData;
  }
  return HwStatus::kOk;
}

IgtlTrackerStats IgtlTrackerSource::stats() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  return impl_->stats;
}

}  // namespace atc::hw
