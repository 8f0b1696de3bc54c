#pragma once
/// @file
/// Reassembly of an OpenIGTLink byte stream into messages, as the receive
/// thread of IgtlTrackerSource does it, with no I/O: the transport writes
/// received bytes into ReadBuffer() (any number of them, e.g. what one recv()
/// returned) and reports them with Commit(), which says what they completed.
/// The framer never asks for bytes past the end of the current message, so a
/// read never spans two messages; Feed() copies an arbitrary chunk (several
/// messages, or a fraction of one) through the same two calls.
///
/// Framing rules (the stream has no resynchronisation marker, so BODY_SIZE of
/// a header that passed DecodeHeader is trusted to find the next header):
///  - a header DecodeHeader rejects (bad version, type, name, or BODY_SIZE >
///    max_body_bytes) is kBadHeader and breaks the stream until Reset();
///  - TRANSFORM and TDATA bodies of at most max_parsed_body_bytes are buffered
///    whole and returned as kMessage (not decoded: see igtl_codec.h);
///  - larger TRANSFORM/TDATA bodies (kOversized) and bodies of every other
///    type (kSkipped) are discarded by their declared size, in pieces of at
///    most max_parsed_body_bytes.
/// Allocates its body buffer once, in the constructor; ReadBuffer(), Commit()
/// and Feed() are noexcept and allocation-free.

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "atc/hw/tracking/igtl_codec.h"

namespace atc::hw::openigtlink {

/// What a Commit() completed.
enum class FrameKind : std::uint8_t {
  kIncomplete = 0,  ///< Nothing yet: more bytes are needed.
  kMessage,         ///< A TRANSFORM or TDATA message; FrameEvent::body is its body.
  kSkipped,         ///< A message of another type, discarded by its size.
  kOversized,       ///< A TRANSFORM or TDATA body above max_parsed_body_bytes, discarded.
  kBadHeader,       ///< The header failed DecodeHeader: framing is lost (broken()).
};

/// A Commit() result. header's views and body point into the framer: they are
/// valid until bytes are written into ReadBuffer() again, or Reset().
struct FrameEvent {
  FrameKind kind{FrameKind::kIncomplete};
  /// The decoded header, for kMessage, kSkipped and kOversized.
  MessageHeader header{};
  /// kBadHeader: why DecodeHeader rejected it; kOk otherwise.
  CodecStatus status{CodecStatus::kOk};
  /// kMessage: the header.body_size bytes of the body; empty otherwise.
  std::span<const std::uint8_t> body{};
};

/// Splits an OpenIGTLink byte stream into messages (see the file comment).
class StreamFramer {
 public:
  /// @throws atc::Error when max_parsed_body_bytes is 0 or max_body_bytes is
  ///   smaller than max_parsed_body_bytes.
  StreamFramer(std::size_t max_parsed_body_bytes, std::uint64_t max_body_bytes);

  /// Where the next received bytes go: the rest of the current header, body
  /// or discarded piece, never beyond the current message. Empty only when
  /// broken().
  std::span<std::uint8_t> ReadBuffer() noexcept;

  /// Accounts for the first n bytes written into ReadBuffer(); n must not
  /// exceed its size (aborts otherwise: a caller bug). Completes at most one
  /// event.
  FrameEvent Commit(std::size_t n) noexcept;

  /// Copies `bytes` through ReadBuffer()/Commit() and calls on_event(const
  /// FrameEvent&) for each completed event; stops after a kBadHeader. Returns
  /// the number of bytes consumed (all of them unless the stream broke).
  template <typename F>
  std::size_t Feed(std::span<const std::uint8_t> bytes, F&& on_event) noexcept {
    std::size_t used = 0;
    while (used < bytes.size() && !broken()) {
      const std::span<std::uint8_t> dst = ReadBuffer();
      const std::size_t n = std::min(dst.size(), bytes.size() - used);
      std::copy_n(bytes.data() + used, n, dst.data());
      used += n;
      const FrameEvent event = Commit(n);
      if (event.kind != FrameKind::kIncomplete) on_event(event);
    }
    return used;
  }

  /// True when no byte of the next message has arrived (a stream may end here
  /// cleanly).
  bool at_message_start() const noexcept { return state_ == State::kHeader && got_ == 0; }
  /// True when the header is complete and its body (buffered or discarded) is
  /// still arriving.
  bool in_body() const noexcept { return state_ == State::kBody || state_ == State::kSkip; }
  /// True after kBadHeader, until Reset().
  bool broken() const noexcept { return state_ == State::kBroken; }

  /// Forgets any partial message, e.g. for a new connection.
  void Reset() noexcept;

  std::size_t max_parsed_body_bytes() const noexcept { return buffer_.size(); }
  std::uint64_t max_body_bytes() const noexcept { return max_body_bytes_; }

 private:
  enum class State : std::uint8_t { kHeader, kBody, kSkip, kBroken };

  // The event for a complete header (which may also complete a message).
  FrameEvent HeaderDone() noexcept;

  std::uint64_t max_body_bytes_;
  std::vector<std::uint8_t> buffer_;  // body buffer, max_parsed_body_bytes
  std::array<std::uint8_t, kHeaderSize> header_bytes_{};
  MessageHeader header_{};
  State state_{State::kHeader};
  std::size_t got_{0};          // kHeader, kBody: bytes of header or body so far
  std::uint64_t skip_left_{0};  // kSkip: bytes still to discard
  FrameKind skip_kind_{FrameKind::kSkipped};
};

}  // namespace atc::hw::openigtlink
