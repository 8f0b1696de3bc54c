#include "atc/hw/tracking/igtl_framer.h"

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/hw/tracking/igtl_codec.h"

#include "utils/alloc_counter.h"
#include "utils/test_meshes.h"

// StreamFramer: the reassembly of IgtlTrackerSource's receive thread, fed
// here with every way a TCP stream can be cut into reads.

namespace atc::hw::openigtlink {
namespace {

using Bytes = std::vector<std::uint8_t>;

constexpr std::size_t kMaxParsed = 1024;
constexpr std::uint64_t kMaxBody = 1 << 20;

Bytes Message(std::string_view type, std::size_t content_size, std::uint16_t version = 1,
              std::uint8_t fill = 0x11) {
  const Bytes content(content_size, fill);
  const std::pair<std::string_view, std::string_view> meta[] = {{"TransformStatus", "OK"}};
  OutgoingMessage m;
  m.version = version;
  m.type = type;
  m.device_name = "DeviceToTracker";
  m.content = content;
  if (version == 2) m.metadata = meta;
  return EncodeMessage(m);
}

// What one event says, copied (the framer's views die with the next read).
struct Seen {
  FrameKind kind;
  std::string type;
  std::uint64_t body_size;
  Bytes body;
  CodecStatus status;
  bool operator==(const Seen&) const = default;
};

Seen Copy(const FrameEvent& e) {
  return {e.kind, std::string(e.header.type), e.header.body_size,
          Bytes(e.body.begin(), e.body.end()), e.status};
}

// Feeds `stream` read by read, each read of the size next_size(max) returns.
template <typename NextSize>
std::vector<Seen> ReadAll(StreamFramer& framer, const Bytes& stream, NextSize next_size) {
  std::vector<Seen> seen;
  std::size_t used = 0;
  while (used < stream.size() && !framer.broken()) {
    const std::span<std::uint8_t> dst = framer.ReadBuffer();
    const std::size_t n = std::min({next_size(dst.size()), dst.size(), stream.size() - used});
    std::memcpy(dst.data(), stream.data() + used, n);
    used += n;
    const FrameEvent e = framer.Commit(n);
    if (e.kind != FrameKind::kIncomplete) seen.push_back(Copy(e));
  }
  return seen;
}

// A stream of every kind of event: v1 and v2 messages, an empty body, a
// skipped type, an oversized TDATA, a skipped body larger than the buffer.
Bytes MixedStream(std::vector<Seen>* expected) {
  Bytes stream;
  auto add = [&](const Bytes& message, FrameKind kind, std::string type) {
    stream.insert(stream.end(), message.begin(), message.end());
    const std::uint64_t body_size = message.size() - kHeaderSize;
    Bytes body;
    if (kind == FrameKind::kMessage) body.assign(message.begin() + kHeaderSize, message.end());
    expected->push_back({kind, std::move(type), body_size, body, CodecStatus::kOk});
  };
  add(Message("TRANSFORM", kTransformSize), FrameKind::kMessage, "TRANSFORM");
  add(Message("TDATA", 2 * kTdataElementSize, 2), FrameKind::kMessage, "TDATA");
  add(Message("STATUS", 30), FrameKind::kSkipped, "STATUS");
  add(Message("GET_TDATA", 0), FrameKind::kSkipped, "GET_TDATA");
  add(Message("TRANSFORM", 0), FrameKind::kMessage, "TRANSFORM");
  add(Message("TDATA", 20 * kTdataElementSize), FrameKind::kOversized, "TDATA");  // 1400 > 1024
  add(Message("IMAGE", 3000, 1, 0x55), FrameKind::kSkipped, "IMAGE");
  add(Message("TDATA", kMaxParsed), FrameKind::kMessage, "TDATA");  // exactly the limit
  add(Message("TRANSFORM", kTransformSize, 2, 0x22), FrameKind::kMessage, "TRANSFORM");
  return stream;
}

TEST(IgtlFramer, SplitsAStreamTheSameAtEveryChunking) {
  std::vector<Seen> expected;
  const Bytes stream = MixedStream(&expected);
  StreamFramer framer(kMaxParsed, kMaxBody);
  // Whole reads, single bytes, and random short reads (partial headers and bodies).
  EXPECT_EQ(ReadAll(framer, stream, [](std::size_t max) { return max; }), expected);
  EXPECT_TRUE(framer.at_message_start());
  EXPECT_EQ(ReadAll(framer, stream, [](std::size_t) { return std::size_t{1}; }), expected);
  std::mt19937_64 rng = testing::MakeRng(21);
  for (int round = 0; round < 50; ++round) {
    EXPECT_EQ(ReadAll(framer, stream,
                      [&](std::size_t max) { return 1 + static_cast<std::size_t>(rng() % max); }),
              expected)
        << "round " << round;
  }
  // Feed(): chunks that hold several messages or end anywhere.
  for (int round = 0; round < 50; ++round) {
    std::vector<Seen> seen;
    std::size_t at = 0;
    while (at < stream.size()) {
      const std::size_t n = std::min<std::size_t>(stream.size() - at, 1 + rng() % 5000);
      const std::size_t used = framer.Feed(std::span<const std::uint8_t>(stream).subspan(at, n),
                                           [&](const FrameEvent& e) { seen.push_back(Copy(e)); });
      ASSERT_EQ(used, n);
      at += n;
    }
    EXPECT_EQ(seen, expected) << "round " << round;
  }
}

TEST(IgtlFramer, ReadBufferNeverPassesTheMessageEnd) {
  const Bytes first = Message("TRANSFORM", kTransformSize);
  const Bytes skipped = Message("IMAGE", 2500);
  StreamFramer framer(kMaxParsed, kMaxBody);
  EXPECT_EQ(framer.ReadBuffer().size(), kHeaderSize);
  std::memcpy(framer.ReadBuffer().data(), first.data(), 10);
  EXPECT_EQ(framer.Commit(10).kind, FrameKind::kIncomplete);
  EXPECT_FALSE(framer.at_message_start());
  EXPECT_FALSE(framer.in_body());
  EXPECT_EQ(framer.ReadBuffer().size(), kHeaderSize - 10);
  std::memcpy(framer.ReadBuffer().data(), first.data() + 10, kHeaderSize - 10);
  EXPECT_EQ(framer.Commit(kHeaderSize - 10).kind, FrameKind::kIncomplete);
  EXPECT_TRUE(framer.in_body());
  EXPECT_EQ(framer.ReadBuffer().size(), kTransformSize);  // the body, not a byte more
  std::memcpy(framer.ReadBuffer().data(), first.data() + kHeaderSize, kTransformSize);
  const FrameEvent e = framer.Commit(kTransformSize);
  ASSERT_EQ(e.kind, FrameKind::kMessage);
  EXPECT_EQ(e.header.type, "TRANSFORM");
  EXPECT_EQ(e.header.device_name, "DeviceToTracker");
  EXPECT_TRUE(std::equal(e.body.begin(), e.body.end(), first.begin() + kHeaderSize));
  EXPECT_TRUE(framer.at_message_start());

  // A skipped body is read in pieces of at most max_parsed_body_bytes.
  std::memcpy(framer.ReadBuffer().data(), skipped.data(), kHeaderSize);
  EXPECT_EQ(framer.Commit(kHeaderSize).kind, FrameKind::kIncomplete);
  std::vector<std::size_t> pieces;
  FrameEvent last;
  while (last.kind == FrameKind::kIncomplete) {
    pieces.push_back(framer.ReadBuffer().size());
    last = framer.Commit(pieces.back());
  }
  EXPECT_EQ(pieces, (std::vector<std::size_t>{1024, 1024, 452}));
  EXPECT_EQ(last.kind, FrameKind::kSkipped);
  EXPECT_EQ(last.header.body_size, 2500u);
  EXPECT_TRUE(last.body.empty());
}

TEST(IgtlFramer, BadHeaderBreaksTheStreamUntilReset) {
  StreamFramer framer(kMaxParsed, kMaxBody);
  Bytes garbage = Message("TRANSFORM", kTransformSize);
  garbage[0] = 0x47;  // version 0x4700
  const Bytes valid = Message("TRANSFORM", kTransformSize);
  Bytes stream = garbage;
  stream.insert(stream.end(), valid.begin(), valid.end());
  std::vector<Seen> seen;
  const std::size_t used =
      framer.Feed(stream, [&](const FrameEvent& e) { seen.push_back(Copy(e)); });
  EXPECT_EQ(used, kHeaderSize);  // nothing after the bad header is taken
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].kind, FrameKind::kBadHeader);
  EXPECT_EQ(seen[0].status, CodecStatus::kBadVersion);
  EXPECT_TRUE(framer.broken());
  EXPECT_TRUE(framer.ReadBuffer().empty());
  EXPECT_EQ(framer.Feed(valid, [](const FrameEvent&) { FAIL() << "event from a broken stream"; }),
            0u);
  framer.Reset();  // a new connection
  EXPECT_FALSE(framer.broken());
  seen.clear();
  framer.Feed(valid, [&](const FrameEvent& e) { seen.push_back(Copy(e)); });
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].kind, FrameKind::kMessage);
}

TEST(IgtlFramer, BodySizeAboveTheLimitIsABadHeader) {
  StreamFramer framer(kMaxParsed, kMaxBody);
  Bytes m = Message("IMAGE", 0);
  const std::uint64_t huge = kMaxBody + 1;
  for (int i = 0; i < 8; ++i) m[42 + i] = static_cast<std::uint8_t>(huge >> (56 - 8 * i));
  std::vector<Seen> seen;
  framer.Feed(m, [&](const FrameEvent& e) { seen.push_back(Copy(e)); });
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].kind, FrameKind::kBadHeader);
  EXPECT_EQ(seen[0].status, CodecStatus::kBodyTooLarge);
  // At the limit the body is skipped by its size (here: the stream ends first).
  framer.Reset();
  for (int i = 0; i < 8; ++i) m[42 + i] = static_cast<std::uint8_t>(kMaxBody >> (56 - 8 * i));
  seen.clear();
  framer.Feed(m, [&](const FrameEvent& e) { seen.push_back(Copy(e)); });
  EXPECT_TRUE(seen.empty());
  EXPECT_TRUE(framer.in_body());
}

TEST(IgtlFramer, ResetForgetsAPartialMessage) {
  StreamFramer framer(kMaxParsed, kMaxBody);
  const Bytes m = Message("TDATA", kTdataElementSize);
  framer.Feed(std::span<const std::uint8_t>(m).first(kHeaderSize + 5), [](const FrameEvent&) {});
  EXPECT_TRUE(framer.in_body());
  framer.Reset();
  EXPECT_TRUE(framer.at_message_start());
  std::vector<Seen> seen;
  framer.Feed(m, [&](const FrameEvent& e) { seen.push_back(Copy(e)); });
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].kind, FrameKind::kMessage);
  EXPECT_EQ(seen[0].body, Bytes(m.begin() + kHeaderSize, m.end()));
}

TEST(IgtlFramer, ValidatesLimits) {
  EXPECT_THROW(StreamFramer(0, kMaxBody), atc::Error);
  try {
    StreamFramer framer(2048, 1024);
    ADD_FAILURE() << "no throw";
  } catch (const atc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("max_body_bytes = 1024"), std::string::npos) << e.what();
  }
  const StreamFramer framer(kMaxParsed, kMaxBody);
  EXPECT_EQ(framer.max_parsed_body_bytes(), kMaxParsed);
  EXPECT_EQ(framer.max_body_bytes(), kMaxBody);
}

TEST(IgtlFramerDeathTest, CommitPastTheReadBufferAborts) {
  StreamFramer framer(kMaxParsed, kMaxBody);
  EXPECT_DEATH(framer.Commit(kHeaderSize + 1), "ReadBuffer");
}

TEST(IgtlFramer, FeedNoAlloc) {
  std::vector<Seen> expected;
  const Bytes stream = MixedStream(&expected);
  StreamFramer framer(kMaxParsed, kMaxBody);
  std::size_t events = 0;
  std::uint64_t body_bytes = 0;
  {
    testing::AllocationCounter counter;
    framer.Feed(stream, [&](const FrameEvent& e) {
      ++events;
      body_bytes += e.body.size();
    });
    EXPECT_EQ(counter.count(), 0u);
  }
  EXPECT_EQ(events, expected.size());
  std::uint64_t want = 0;
  for (const Seen& s : expected) want += s.body.size();
  EXPECT_EQ(body_bytes, want);
}

}  // namespace
}  // namespace atc::hw::openigtlink
