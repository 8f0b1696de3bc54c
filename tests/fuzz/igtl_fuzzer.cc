// OpenIGTLink tracker input (hw/include/atc/hw/tracking/igtl_codec.h and
// igtl_framer.h): the bytes a tracker sends to IgtlTrackerSource over TCP,
// untrusted input of the control loop. Decoded the way the source's receive
// thread does it (hw/src/tracking/igtl_tracker_source.cc):
//  1. as one message: DecodeHeader on the first 58 bytes, DecodeBody on the
//     header.body_size bytes after them (or on the shorter rest, which must be
//     refused), then DecodeTransform or the TDATA element decoders and the
//     metadata look-ups the source makes;
//  2. as a byte stream through StreamFramer, once fed whole and once in read
//     sizes that vary as recv() returns them; both must produce the same
//     messages, and each message is decoded as in 1.
// The decoders never throw; nothing here may crash, read out of bounds or
// fail a FUZZ_CHECK.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "atc/hw/tracking/igtl_codec.h"
#include "atc/hw/tracking/igtl_framer.h"

#include "fuzz_util.h"

namespace {

namespace oigtl = atc::hw::openigtlink;
using Bytes = std::span<const std::uint8_t>;

// IgtlTrackerOptions: the smallest max_parsed_body_bytes it accepts (so that
// oversized bodies are reachable with small inputs) and the default
// max_body_bytes.
constexpr std::size_t kMaxParsedBodyBytes = 1024;
constexpr std::uint64_t kMaxBodyBytes = std::uint64_t{1} << 30;

bool Within(Bytes inner, Bytes outer) {
  if (inner.empty()) return true;
  return inner.data() >= outer.data() && inner.data() + inner.size() <= outer.data() + outer.size();
}

bool Within(std::string_view inner, Bytes outer) {
  return Within(Bytes(reinterpret_cast<const std::uint8_t*>(inner.data()), inner.size()), outer);
}

// A name field as the codec documents it: no control characters.
bool PrintableName(std::string_view name, std::size_t max_size) {
  if (name.size() > max_size) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u >= 0x20 && u != 0x7F;
  });
}

std::uint32_t BigEndianU32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

// The matrix holds exactly the 12 big-endian float32 of `p`, all finite.
void CheckMatrix(const oigtl::Matrix34& m, const std::uint8_t* p) {
  FUZZ_CHECK(m.allFinite());
  for (int col = 0; col < 4; ++col) {
    for (int row = 0; row < 3; ++row) {
      float wire;
      const std::uint32_t bits = BigEndianU32(p + 4 * (3 * col + row));
      std::memcpy(&wire, &bits, sizeof(wire));
      FUZZ_CHECK(m(row, col) == static_cast<double>(wire));
    }
  }
}

void CheckHeader(const oigtl::MessageHeader& h, Bytes header_bytes, std::uint64_t max_body) {
  FUZZ_CHECK(h.version == 1 || h.version == 2);
  FUZZ_CHECK(!h.type.empty() && h.type.size() <= oigtl::kTypeSize);
  FUZZ_CHECK(
      std::all_of(h.type.begin(), h.type.end(), [](char c) { return c >= 0x20 && c <= 0x7E; }));
  FUZZ_CHECK(PrintableName(h.device_name, oigtl::kDeviceNameSize));
  FUZZ_CHECK(Within(h.type, header_bytes) && Within(h.device_name, header_bytes));
  FUZZ_CHECK(h.body_size <= max_body);
}

// FindMetadata as the source calls it; a value found lies in the metadata.
void LookUp(const oigtl::BodyView& view, std::string_view key) {
  std::string_view value;
  if (oigtl::FindMetadata(view, key, &value)) FUZZ_CHECK(Within(value, view.metadata));
}

// What HandleMessage, HandleTransform and HandleTdata do with a body.
void DecodeMessage(const oigtl::MessageHeader& header, Bytes body) {
  oigtl::BodyView view;
  const oigtl::CodecStatus with_crc = oigtl::DecodeBody(header, body, true, &view);
  // Mutated bodies rarely keep their CRC: decode them unchecked as well, as
  // the source does with check_crc = false.
  oigtl::BodyView unchecked;
  const oigtl::CodecStatus without_crc = oigtl::DecodeBody(header, body, false, &unchecked);
  if (with_crc == oigtl::CodecStatus::kOk) {
    FUZZ_CHECK(without_crc == oigtl::CodecStatus::kOk);
    FUZZ_CHECK(view.content.data() == unchecked.content.data() &&
               view.content.size() == unchecked.content.size() &&
               view.metadata.size() == unchecked.metadata.size());
  } else {
    FUZZ_CHECK(with_crc == oigtl::CodecStatus::kBadCrc || with_crc == without_crc);
  }
  if (without_crc != oigtl::CodecStatus::kOk) return;
  view = unchecked;
  FUZZ_CHECK(Within(view.content, body) && Within(view.metadata_header, body) &&
             Within(view.metadata, body));
  FUZZ_CHECK(view.content.size() + view.metadata_header.size() + view.metadata.size() <=
             body.size());
  if (header.version == 1) {
    FUZZ_CHECK(view.content.size() == body.size() && view.metadata.empty() &&
               view.metadata_header.empty());
  }

  if (header.type == "TRANSFORM") {
    oigtl::Matrix34 matrix;
    if (oigtl::DecodeTransform(view.content, &matrix) == oigtl::CodecStatus::kOk) {
      FUZZ_CHECK(view.content.size() == oigtl::kTransformSize);
      CheckMatrix(matrix, view.content.data());
    }
    LookUp(view, "IGTL_DEVICE_NAME");
    LookUp(view, "TransformStatus");
    LookUp(view, "TransformValid");
  } else if (header.type == "TDATA") {
    std::size_t count = 0;
    if (oigtl::CountTdataElements(view.content, &count) != oigtl::CodecStatus::kOk) return;
    FUZZ_CHECK(count * oigtl::kTdataElementSize == view.content.size());
    oigtl::TdataElement element;
    for (std::size_t i = 0; i < count; ++i) {
      if (oigtl::DecodeTdataElement(view.content, i, &element) != oigtl::CodecStatus::kOk) continue;
      const std::uint8_t* p = view.content.data() + i * oigtl::kTdataElementSize;
      FUZZ_CHECK(!element.name.empty() && PrintableName(element.name, oigtl::kTdataNameSize));
      FUZZ_CHECK(Within(element.name,
                        view.content.subspan(i * oigtl::kTdataElementSize, oigtl::kTdataNameSize)));
      FUZZ_CHECK(element.type == p[oigtl::kTdataNameSize]);
      CheckMatrix(element.matrix, p + oigtl::kTdataNameSize + 2);
      LookUp(view, std::string(element.name) + "Status");
    }
    // An index past the count is refused, never read.
    FUZZ_CHECK(oigtl::DecodeTdataElement(view.content, count, &element) ==
               oigtl::CodecStatus::kBadContentSize);
  }
}

// Path 1: the input as one message. Returns DecodeHeader's status (kOk also
// when the input is shorter than a header) and the header.
oigtl::CodecStatus DecodeOneMessage(Bytes input, oigtl::MessageHeader* header) {
  if (input.size() < oigtl::kHeaderSize) return oigtl::CodecStatus::kOk;
  const std::span<const std::uint8_t, oigtl::kHeaderSize> header_bytes(input.data(),
                                                                       oigtl::kHeaderSize);
  const oigtl::CodecStatus s = oigtl::DecodeHeader(header_bytes, kMaxBodyBytes, header);
  if (s != oigtl::CodecStatus::kOk) return s;
  CheckHeader(*header, header_bytes, kMaxBodyBytes);
  const Bytes rest = input.subspan(oigtl::kHeaderSize);
  if (rest.size() < header->body_size) {
    // A body cut short (the connection closed mid-message) is refused.
    oigtl::BodyView view;
    FUZZ_CHECK(oigtl::DecodeBody(*header, rest, false, &view) ==
               oigtl::CodecStatus::kBadContentSize);
    return s;
  }
  DecodeMessage(*header, rest.first(static_cast<std::size_t>(header->body_size)));
  return s;
}

// A framer event, copied out of the framer (its views die with the next read).
struct Event {
  oigtl::FrameKind kind;
  oigtl::CodecStatus status;
  std::string type;
  std::string device_name;
  std::uint64_t timestamp;
  std::uint64_t body_size;
  std::uint64_t crc;
  std::vector<std::uint8_t> body;
  bool operator==(const Event&) const = default;
};

Event Record(const oigtl::FrameEvent& e) {
  return {e.kind,
          e.status,
          std::string(e.header.type),
          std::string(e.header.device_name),
          e.header.timestamp,
          e.header.body_size,
          e.header.crc,
          std::vector<std::uint8_t>(e.body.begin(), e.body.end())};
}

// The framing rules of igtl_framer.h, checked on each event.
void CheckEvent(const oigtl::FrameEvent& e) {
  const bool parsed = e.header.type == "TRANSFORM" || e.header.type == "TDATA";
  switch (e.kind) {
    case oigtl::FrameKind::kIncomplete:
      FUZZ_CHECK(false);  // never reported
      break;
    case oigtl::FrameKind::kBadHeader:
      FUZZ_CHECK(e.status != oigtl::CodecStatus::kOk && e.body.empty());
      break;
    case oigtl::FrameKind::kMessage:
      FUZZ_CHECK(parsed && e.header.body_size <= kMaxParsedBodyBytes);
      FUZZ_CHECK(e.body.size() == e.header.body_size);
      break;
    case oigtl::FrameKind::kOversized:
      FUZZ_CHECK(parsed && e.header.body_size > kMaxParsedBodyBytes && e.body.empty());
      break;
    case oigtl::FrameKind::kSkipped:
      FUZZ_CHECK(!parsed && e.body.empty());
      break;
  }
}

// Path 2: the input as a TCP stream, fed whole.
std::vector<Event> FeedWhole(oigtl::StreamFramer& framer, Bytes input) {
  std::vector<Event> events;
  framer.Reset();
  const std::size_t used = framer.Feed(input, [&](const oigtl::FrameEvent& e) {
    CheckEvent(e);
    if (e.kind == oigtl::FrameKind::kMessage) DecodeMessage(e.header, e.body);
    events.push_back(Record(e));
  });
  FUZZ_CHECK(used == input.size() || framer.broken());
  FUZZ_CHECK(!framer.broken() ||
             (!events.empty() && events.back().kind == oigtl::FrameKind::kBadHeader));
  return events;
}

// Path 2 again, read by read as the receive thread does, with read sizes from
// a generator seeded by the input (short reads, single bytes, whole buffers).
std::vector<Event> ReadInPieces(oigtl::StreamFramer& framer, Bytes input) {
  std::vector<Event> events;
  framer.Reset();
  std::uint64_t state = 0x9E3779B97F4A7C15u ^ input.size();
  for (std::size_t i = 0; i < std::min<std::size_t>(input.size(), 8); ++i) {
    state = state * 31 + input[i];
  }
  std::size_t used = 0;
  while (used < input.size() && !framer.broken()) {
    const std::span<std::uint8_t> dst = framer.ReadBuffer();
    FUZZ_CHECK(!dst.empty());
    state = state * 6364136223846793005u + 1442695040888963407u;
    const std::size_t wanted = (state >> 62) == 0 ? dst.size() : 1 + (state >> 33) % dst.size();
    const std::size_t n = std::min(wanted, input.size() - used);
    std::memcpy(dst.data(), input.data() + used, n);
    used += n;
    const oigtl::FrameEvent e = framer.Commit(n);
    if (e.kind == oigtl::FrameKind::kIncomplete) {
      FUZZ_CHECK(!framer.at_message_start());  // n >= 1 bytes of a message arrived
      continue;
    }
    CheckEvent(e);
    if (e.kind == oigtl::FrameKind::kMessage) DecodeMessage(e.header, e.body);
    events.push_back(Record(e));
    FUZZ_CHECK(framer.broken() == (e.kind == oigtl::FrameKind::kBadHeader));
    FUZZ_CHECK(framer.broken() || framer.at_message_start());
  }
  return events;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const Bytes input(data, size);
  oigtl::MessageHeader first;
  const oigtl::CodecStatus first_status = DecodeOneMessage(input, &first);
  // One framer per process, as the source keeps one (reset per connection).
  static oigtl::StreamFramer framer(kMaxParsedBodyBytes, kMaxBodyBytes);
  const std::vector<Event> whole = FeedWhole(framer, input);
  const std::vector<Event> pieces = ReadInPieces(framer, input);
  // Where recv() splits the stream must not matter.
  FUZZ_CHECK(whole == pieces);
  // The stream starts with the message of path 1.
  if (first_status != oigtl::CodecStatus::kOk) {
    FUZZ_CHECK(whole.size() == 1 && whole[0].kind == oigtl::FrameKind::kBadHeader &&
               whole[0].status == first_status);
  } else if (size >= oigtl::kHeaderSize + first.body_size) {
    FUZZ_CHECK(!whole.empty() && whole[0].type == first.type &&
               whole[0].body_size == first.body_size && whole[0].crc == first.crc);
  } else {
    FUZZ_CHECK(whole.empty());  // the first message is incomplete
  }
  return 0;
}
