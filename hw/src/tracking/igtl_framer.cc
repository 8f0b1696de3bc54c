#include "atc/hw/tracking/igtl_framer.h"

#include <algorithm>

#include "atc/common/error.h"

namespace atc::hw::openigtlink {

StreamFramer::StreamFramer(std::size_t max_parsed_body_bytes, std::uint64_t max_body_bytes)
    : max_body_bytes_(max_body_bytes) {
  ATC_THROW_UNLESS(max_parsed_body_bytes > 0,
                   "StreamFramer: max_parsed_body_bytes = 0: must be > 0");
  ATC_THROW_UNLESS(max_body_bytes >= max_parsed_body_bytes,
                   "StreamFramer: max_body_bytes = " << max_body_bytes
                                                     << ": must be >= max_parsed_body_bytes ("
                                                     << max_parsed_body_bytes << ")");
  buffer_.assign(max_parsed_body_bytes, 0);
}

std::span<std::uint8_t> StreamFramer::ReadBuffer() noexcept {
  switch (state_) {
    case State::kHeader:
      return std::span<std::uint8_t>(header_bytes_).subspan(got_);
    case State::kBody:
      // body_size <= buffer_.size() in this state.
      return std::span<std::uint8_t>(buffer_.data() + got_,
                                     static_cast<std::size_t>(header_.body_size) - got_);
    case State::kSkip:
      return std::span<std::uint8_t>(
          buffer_.data(),
          static_cast<std::size_t>(std::min<std::uint64_t>(skip_left_, buffer_.size())));
    case State::kBroken:
      break;
  }
  return {};
}

FrameEvent StreamFramer::Commit(std::size_t n) noexcept {
  ATC_DEMAND(n <= ReadBuffer().size());
  FrameEvent event;
  switch (state_) {
    case State::kHeader:
      got_ += n;
      if (got_ == kHeaderSize) return HeaderDone();
      break;
    case State::kBody:
      got_ += n;
      if (got_ == header_.body_size) {
        event.kind = FrameKind::kMessage;
        event.header = header_;
        event.body = std::span<const std::uint8_t>(buffer_.data(), got_);
        state_ = State::kHeader;
        got_ = 0;
      }
      break;
    case State::kSkip:
      skip_left_ -= n;
      if (skip_left_ == 0) {
        event.kind = skip_kind_;
        event.header = header_;
        state_ = State::kHeader;
        got_ = 0;
      }
      break;
    case State::kBroken:
      break;
  }
  return event;
}

FrameEvent StreamFramer::HeaderDone() noexcept {
  FrameEvent event;
  got_ = 0;
  const CodecStatus s = DecodeHeader(header_bytes_, max_body_bytes_, &header_);
  if (s != CodecStatus::kOk) {
    // Without a trustworthy BODY_SIZE the next header cannot be found.
    state_ = State::kBroken;
    event.kind = FrameKind::kBadHeader;
    event.status = s;
    return event;
  }
  const bool parsed = header_.type == "TRANSFORM" || header_.type == "TDATA";
  if (parsed && header_.body_size <= buffer_.size()) {
    state_ = State::kBody;
    if (header_.body_size > 0) return event;
    event.kind = FrameKind::kMessage;
    event.header = header_;
    event.body = std::span<const std::uint8_t>(buffer_.data(), 0);
  } else {
    skip_kind_ = parsed ? FrameKind::kOversized : FrameKind::kSkipped;
    skip_left_ = header_.body_size;
    state_ = State::kSkip;
    if (skip_left_ > 0) return event;
    event.kind = skip_kind_;
    event.header = header_;
  }
  state_ = State::kHeader;
  return event;
}

void StreamFramer::Reset() noexcept {
  state_ = State::kHeader;
  got_ = 0;
  skip_left_ = 0;
  header_ = MessageHeader{};
}

}  // namespace atc::hw::openigtlink
