#include "atc/hw/tracking/igtl_codec.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/test_meshes.h"
#include <openigtlink/igtlMessageHeader.h>
#include <openigtlink/igtlTimeStamp.h>
#include <openigtlink/igtlTrackingDataMessage.h>
#include <openigtlink/igtlTransformMessage.h>
#include <openigtlink/igtl_util.h>

// Golden tests against libOpenIGTLink 1.11 (the reference implementation packs
// the messages), malformed-input tests and a mutation fuzz of the decoders.

namespace atc::hw::openigtlink {
namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes PackOf(igtl::MessageBase* m) {
  m->Pack();
  const auto* p = static_cast<const std::uint8_t*>(m->GetPackPointer());
  return Bytes(p, p + m->GetPackSize());
}

std::span<const std::uint8_t, kHeaderSize> HeaderOf(const Bytes& b) {
  return std::span<const std::uint8_t, kHeaderSize>(b.data(), kHeaderSize);
}

std::span<const std::uint8_t> BodyOf(const Bytes& b) {
  return std::span<const std::uint8_t>(b).subspan(kHeaderSize);
}

// A random rigid transform as igtl's row-major float matrix and as Eigen.
struct RandomPose {
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  igtl::Matrix4x4 m;
};

RandomPose MakeRandomPose(std::mt19937_64& rng) {
  RandomPose out;
  std::uniform_real_distribution<double> angle(-3.0, 3.0), pos(-500.0, 500.0);
  out.R = Eigen::AngleAxisd{angle(rng), testing::RandomUnitVector(rng)}.toRotationMatrix();
  out.p = Eigen::Vector3d{pos(rng), pos(rng), pos(rng)};
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      out.m[i][j] = i < 3 ? (j < 3 ? static_cast<float>(out.R(i, j)) : static_cast<float>(out.p(i)))
                          : (j == 3 ? 1.0f : 0.0f);
    }
  }
  return out;
}

void ExpectMatrixMatches(const Matrix34& M, const RandomPose& pose) {
  EXPECT_TRUE(testing::CompareMatrices(M.leftCols<3>(), pose.R, 1e-6));
  EXPECT_TRUE(testing::CompareMatrices(M.col(3), pose.p, 1e-4));  // float32 at 500 mm
}

Bytes Tdata(int n, std::mt19937_64& rng, std::vector<RandomPose>* poses) {
  auto msg = igtl::TrackingDataMessage::New();
  msg->SetDeviceName("Tracker");
  for (int i = 0; i < n; ++i) {
    poses->push_back(MakeRandomPose(rng));
    auto e = igtl::TrackingDataElement::New();
    e->SetName(("Tool" + std::to_string(i)).c_str());
    e->SetType(static_cast<igtlUint8>(1 + i % 4));
    e->SetMatrix(poses->back().m);
    msg->AddTrackingDataElement(e);
  }
  return PackOf(msg);
}

TEST(IgtlCodec, Crc64MatchesEcma182CheckValueAndLibrary) {
  const std::string check = "123456789";
  // CRC-64/ECMA-182 check value (init 0, no reflection, no final xor).
  EXPECT_EQ(Crc64(std::span(reinterpret_cast<const std::uint8_t*>(check.data()), check.size())),
            0x6C40DF5F0B497347ull);
  EXPECT_EQ(Crc64({}), 0u);
  std::mt19937_64 rng = testing::MakeRng(1);
  for (int trial = 0; trial < 50; ++trial) {
    Bytes data(rng() % 500);
    for (auto& b : data) b = static_cast<std::uint8_t>(rng());
    EXPECT_EQ(Crc64(data), crc64(data.data(), data.size(), 0));
  }
}

TEST(IgtlCodec, DecodesLibraryTransformHeaderBigEndian) {
  auto msg = igtl::TransformMessage::New();
  msg->SetDeviceName("ReferenceToTracker");
  msg->SetTimeStamp(1700000000u, 0x40000000u);  // .25 s
  igtl::Matrix4x4 m;
  igtl::IdentityMatrix(m);
  msg->SetMatrix(m);
  const Bytes bytes = PackOf(msg);
  ASSERT_EQ(bytes.size(), kHeaderSize + kTransformSize);
  // Spot-check the wire format itself: version 1 big-endian, body size 48.
  EXPECT_EQ(bytes[0], 0);
  EXPECT_EQ(bytes[1], 1);
  EXPECT_EQ(bytes[42 + 7], 48);

  MessageHeader h;
  ASSERT_EQ(DecodeHeader(HeaderOf(bytes), 1 << 20, &h), CodecStatus::kOk);
  EXPECT_EQ(h.version, 1);
  EXPECT_EQ(h.type, "TRANSFORM");
  EXPECT_EQ(h.device_name, "ReferenceToTracker");
  EXPECT_EQ(h.timestamp, (std::uint64_t{1700000000u} << 32) | 0x40000000u);
  EXPECT_DOUBLE_EQ(TimestampToSeconds(h.timestamp), 1700000000.25);
  EXPECT_EQ(h.body_size, 48u);
  EXPECT_EQ(h.crc, Crc64(BodyOf(bytes)));
}

TEST(IgtlCodec, TransformMatrixLayoutMatchesLibrary) {
  std::mt19937_64 rng = testing::MakeRng(2);
  for (int trial = 0; trial < 20; ++trial) {
    const RandomPose pose = MakeRandomPose(rng);
    auto msg = igtl::TransformMessage::New();
    msg->SetDeviceName("Stylus");
    msg->SetMatrix(const_cast<igtl::Matrix4x4&>(pose.m));
    const Bytes bytes = PackOf(msg);
    MessageHeader h;
    ASSERT_EQ(DecodeHeader(HeaderOf(bytes), 1 << 20, &h), CodecStatus::kOk);
    BodyView view;
    ASSERT_EQ(DecodeBody(h, BodyOf(bytes), true, &view), CodecStatus::kOk);
    Matrix34 M;
    ASSERT_EQ(DecodeTransform(view.content, &M), CodecStatus::kOk);
    ExpectMatrixMatches(M, pose);
  }
}

TEST(IgtlCodec, TdataElementsAre70BytesAndMatchLibrary) {
  std::mt19937_64 rng = testing::MakeRng(3);
  std::vector<RandomPose> poses;
  const Bytes bytes = Tdata(3, rng, &poses);
  MessageHeader h;
  ASSERT_EQ(DecodeHeader(HeaderOf(bytes), 1 << 20, &h), CodecStatus::kOk);
  EXPECT_EQ(h.type, "TDATA");
  EXPECT_EQ(h.body_size, 3 * kTdataElementSize);
  BodyView view;
  ASSERT_EQ(DecodeBody(h, BodyOf(bytes), true, &view), CodecStatus::kOk);
  std::size_t count = 0;
  ASSERT_EQ(CountTdataElements(view.content, &count), CodecStatus::kOk);
  ASSERT_EQ(count, 3u);
  for (std::size_t i = 0; i < count; ++i) {
    TdataElement e;
    ASSERT_EQ(DecodeTdataElement(view.content, i, &e), CodecStatus::kOk);
    EXPECT_EQ(e.name, "Tool" + std::to_string(i));
    EXPECT_EQ(e.type, 1 + i % 4);
    ExpectMatrixMatches(e.matrix, poses[i]);
  }
  TdataElement e;
  EXPECT_EQ(DecodeTdataElement(view.content, 3, &e), CodecStatus::kBadContentSize);
}

TEST(IgtlCodec, TimestampConversions) {
  EXPECT_EQ(TimestampToSeconds(0), 0.0);
  EXPECT_DOUBLE_EQ(TimestampToSeconds((std::uint64_t{5} << 32) | 0x80000000u), 5.5);
  EXPECT_EQ(SecondsToTimestamp(5.5), (std::uint64_t{5} << 32) | 0x80000000u);
  EXPECT_EQ(SecondsToTimestamp(-1.0), 0u);
  EXPECT_EQ(SecondsToTimestamp(std::nan("")), 0u);
  EXPECT_EQ(SecondsToTimestamp(1e20), std::numeric_limits<std::uint64_t>::max());
  // Rounding up to the next second carries.
  EXPECT_EQ(SecondsToTimestamp(7.0 - 1e-12), std::uint64_t{7} << 32);
  std::mt19937_64 rng = testing::MakeRng(4);
  std::uniform_real_distribution<double> t(1.6e9, 1.8e9);
  for (int i = 0; i < 1000; ++i) {
    const double s = t(rng);
    // A double near 1.7e9 resolves ~2.4e-7 s; the 32.32 stamp ~2.3e-10 s.
    EXPECT_NEAR(TimestampToSeconds(SecondsToTimestamp(s)), s, 3e-7);
  }
  // Same fraction semantics as the library's TimeStamp (nanoseconds to 2^-32).
  auto ts = igtl::TimeStamp::New();
  ts->SetTime(1700000000u, 250000000u);
  auto msg = igtl::TransformMessage::New();
  msg->SetTimeStamp(ts);
  const Bytes bytes = PackOf(msg);
  MessageHeader h;
  ASSERT_EQ(DecodeHeader(HeaderOf(bytes), 1 << 20, &h), CodecStatus::kOk);
  EXPECT_NEAR(TimestampToSeconds(h.timestamp), 1700000000.25, 1e-6);
}

TEST(IgtlCodec, EncodedVersion1MessageIsReadByLibrary) {
  std::mt19937_64 rng = testing::MakeRng(5);
  const RandomPose pose = MakeRandomPose(rng);
  auto ref = igtl::TransformMessage::New();
  ref->SetMatrix(const_cast<igtl::Matrix4x4&>(pose.m));
  const Bytes ref_bytes = PackOf(ref);
  OutgoingMessage out;
  out.type = "TRANSFORM";
  out.device_name = "Pointer";
  out.timestamp = SecondsToTimestamp(1700000000.5);
  out.content = BodyOf(ref_bytes);
  const Bytes bytes = EncodeMessage(out);

  auto header = igtl::MessageHeader::New();
  header->InitPack();
  std::memcpy(header->GetPackPointer(), bytes.data(), kHeaderSize);
  header->Unpack();
  EXPECT_STREQ(header->GetDeviceType(), "TRANSFORM");
  EXPECT_STREQ(header->GetDeviceName(), "Pointer");
  auto msg = igtl::TransformMessage::New();
  msg->SetMessageHeader(header);
  msg->AllocatePack();
  std::memcpy(msg->GetPackBodyPointer(), bytes.data() + kHeaderSize, msg->GetPackBodySize());
  const int r = msg->Unpack(1);  // with CRC check
  EXPECT_TRUE(r & igtl::MessageHeader::UNPACK_BODY);
  igtl::Matrix4x4 m;
  msg->GetMatrix(m);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 4; ++j) EXPECT_EQ(m[i][j], pose.m[i][j]);
  }
  unsigned int sec = 0, frac = 0;
  msg->GetTimeStamp(&sec, &frac);
  EXPECT_EQ(sec, 1700000000u);
  EXPECT_EQ(frac, 0x80000000u);
}

TEST(IgtlCodec, StartTdataIsReadByLibrary) {
  const Bytes content = EncodeStartTdataContent(50, "CAMERA");
  ASSERT_EQ(content.size(), 36u);
  OutgoingMessage out;
  out.type = "STT_TDATA";
  out.content = content;
  const Bytes bytes = EncodeMessage(out);
  auto header = igtl::MessageHeader::New();
  header->InitPack();
  std::memcpy(header->GetPackPointer(), bytes.data(), kHeaderSize);
  header->Unpack();
  auto msg = igtl::StartTrackingDataMessage::New();
  msg->SetMessageHeader(header);
  msg->AllocatePack();
  std::memcpy(msg->GetPackBodyPointer(), bytes.data() + kHeaderSize, msg->GetPackBodySize());
  EXPECT_TRUE(msg->Unpack(1) & igtl::MessageHeader::UNPACK_BODY);
  EXPECT_EQ(msg->GetResolution(), 50);
  EXPECT_STREQ(msg->GetCoordinateName(), "CAMERA");
  EXPECT_THROW(EncodeStartTdataContent(50, std::string(33, 'x')), atc::Error);
}

TEST(IgtlCodec, Version2RoundTripWithMetadata) {
  std::mt19937_64 rng = testing::MakeRng(6);
  std::vector<RandomPose> poses;
  const Bytes v1 = Tdata(2, rng, &poses);
  const std::pair<std::string_view, std::string_view> meta[] = {
      {"Tool0Status", "OK"}, {"Tool1Status", "OUT_OF_VIEW"}, {"Empty", ""}};
  OutgoingMessage out;
  out.version = 2;
  out.type = "TDATA";
  out.device_name = "TDATA_2Elem";
  out.content = BodyOf(v1);
  out.message_id = 42;
  out.metadata = meta;
  const Bytes bytes = EncodeMessage(out);
  MessageHeader h;
  ASSERT_EQ(DecodeHeader(HeaderOf(bytes), 1 << 20, &h), CodecStatus::kOk);
  EXPECT_EQ(h.version, 2);
  BodyView view;
  ASSERT_EQ(DecodeBody(h, BodyOf(bytes), true, &view), CodecStatus::kOk);
  EXPECT_EQ(view.message_id, 42u);
  EXPECT_EQ(view.content.size(), 2 * kTdataElementSize);
  std::string_view value;
  ASSERT_TRUE(FindMetadata(view, "Tool1Status", &value));
  EXPECT_EQ(value, "OUT_OF_VIEW");
  ASSERT_TRUE(FindMetadata(view, "Tool0Status", &value));
  EXPECT_EQ(value, "OK");
  ASSERT_TRUE(FindMetadata(view, "Empty", &value));
  EXPECT_EQ(value, "");
  EXPECT_FALSE(FindMetadata(view, "Tool2Status", &value));
  EXPECT_FALSE(FindMetadata(view, "Tool1", &value));
  TdataElement e;
  ASSERT_EQ(DecodeTdataElement(view.content, 1, &e), CodecStatus::kOk);
  ExpectMatrixMatches(e.matrix, poses[1]);

  // Version 1 has no metadata.
  ASSERT_EQ(DecodeHeader(HeaderOf(v1), 1 << 20, &h), CodecStatus::kOk);
  ASSERT_EQ(DecodeBody(h, BodyOf(v1), true, &view), CodecStatus::kOk);
  EXPECT_FALSE(FindMetadata(view, "Tool0Status", &value));
}

TEST(IgtlCodec, EncodeRejectsBadFields) {
  OutgoingMessage m;
  m.type = "TRANSFORM";
  m.version = 3;
  EXPECT_THROW(EncodeMessage(m), atc::Error);
  m.version = 1;
  m.type = "";
  EXPECT_THROW(EncodeMessage(m), atc::Error);
  m.type = "THIRTEENCHARS";
  EXPECT_THROW(EncodeMessage(m), atc::Error);
  m.type = "TRANSFORM";
  m.device_name = "ThisNameIsLongerThan20";
  EXPECT_THROW(EncodeMessage(m), atc::Error);
  m.device_name = "Exactly20Characters_";
  EXPECT_NO_THROW(EncodeMessage(m));
  const std::pair<std::string_view, std::string_view> meta[] = {{"k", "v"}};
  m.metadata = meta;
  EXPECT_THROW(EncodeMessage(m), atc::Error);  // metadata needs version 2
}

// --- Malformed input -------------------------------------------------------

Bytes ValidTransform(std::uint16_t version = 1) {
  std::mt19937_64 rng = testing::MakeRng(7);
  auto ref = igtl::TransformMessage::New();
  RandomPose pose = MakeRandomPose(rng);
  ref->SetMatrix(pose.m);
  const Bytes ref_bytes = PackOf(ref);
  OutgoingMessage out;
  out.version = version;
  out.type = "TRANSFORM";
  out.device_name = "Tool";
  out.content = BodyOf(ref_bytes);
  const std::pair<std::string_view, std::string_view> meta[] = {{"TransformStatus", "OK"}};
  if (version == 2) out.metadata = meta;
  return EncodeMessage(out);
}

CodecStatus HeaderStatus(const Bytes& b, std::uint64_t max_body = 1 << 20) {
  MessageHeader h;
  return DecodeHeader(HeaderOf(b), max_body, &h);
}

TEST(IgtlCodec, RejectsMalformedHeaders) {
  const Bytes good = ValidTransform();
  ASSERT_EQ(HeaderStatus(good), CodecStatus::kOk);
  Bytes b = good;
  b[1] = 3;  // version 3
  EXPECT_EQ(HeaderStatus(b), CodecStatus::kBadVersion);
  b = good;
  b[0] = 0x12;  // version 0x1201
  EXPECT_EQ(HeaderStatus(b), CodecStatus::kBadVersion);
  b = good;
  b[2] = 0x07;  // control character in TYPE
  EXPECT_EQ(HeaderStatus(b), CodecStatus::kBadTypeName);
  b = good;
  std::memset(&b[2], 0, kTypeSize);  // empty TYPE
  EXPECT_EQ(HeaderStatus(b), CodecStatus::kBadTypeName);
  b = good;
  b[2 + 10] = 'X';  // non-NUL after the NUL padding began ("TRANSFORM\0X\0")
  EXPECT_EQ(HeaderStatus(b), CodecStatus::kBadTypeName);
  b = good;
  b[14] = '\n';  // control character in DEVICE_NAME
  EXPECT_EQ(HeaderStatus(b), CodecStatus::kBadDeviceName);
  b = good;
  b[14] = 0xC3;  // UTF-8 lead byte: accepted (3D Slicer node names)
  EXPECT_EQ(HeaderStatus(b), CodecStatus::kOk);
  EXPECT_EQ(HeaderStatus(good, 47), CodecStatus::kBodyTooLarge);
  b = good;
  b[42] = 0xFF;  // BODY_SIZE ~ 2^64
  EXPECT_EQ(HeaderStatus(b), CodecStatus::kBodyTooLarge);
}

CodecStatus BodyStatus(const Bytes& b, bool check_crc = true, BodyView* out = nullptr) {
  MessageHeader h;
  if (DecodeHeader(HeaderOf(b), 1 << 20, &h) != CodecStatus::kOk) return CodecStatus::kBadVersion;
  BodyView view;
  const auto body = BodyOf(b).first(std::min<std::size_t>(h.body_size, b.size() - kHeaderSize));
  const CodecStatus s = DecodeBody(h, body, check_crc, &view);
  if (out != nullptr) *out = view;
  return s;
}

// Rewrites BODY_SIZE and CRC after editing a message's body.
void Reseal(Bytes* b) {
  const std::uint64_t size = b->size() - kHeaderSize;
  for (int i = 0; i < 8; ++i) (*b)[42 + i] = static_cast<std::uint8_t>(size >> (56 - 8 * i));
  const std::uint64_t crc = Crc64(BodyOf(*b));
  for (int i = 0; i < 8; ++i) (*b)[50 + i] = static_cast<std::uint8_t>(crc >> (56 - 8 * i));
}

void PutU16At(Bytes* b, std::size_t at, std::uint16_t v) {
  (*b)[at] = static_cast<std::uint8_t>(v >> 8);
  (*b)[at + 1] = static_cast<std::uint8_t>(v);
}

TEST(IgtlCodec, RejectsMalformedBodies) {
  Bytes b = ValidTransform();
  EXPECT_EQ(BodyStatus(b), CodecStatus::kOk);
  b[kHeaderSize + 5] ^= 0x10;
  EXPECT_EQ(BodyStatus(b), CodecStatus::kBadCrc);
  EXPECT_EQ(BodyStatus(b, false), CodecStatus::kOk);  // CRC check disabled

  // Body shorter than BODY_SIZE.
  b = ValidTransform();
  MessageHeader h;
  ASSERT_EQ(DecodeHeader(HeaderOf(b), 1 << 20, &h), CodecStatus::kOk);
  BodyView view;
  EXPECT_EQ(DecodeBody(h, BodyOf(b).first(47), false, &view), CodecStatus::kBadContentSize);

  // TRANSFORM content of 47 and 49 bytes.
  Matrix34 M;
  for (std::size_t n : {std::size_t{0}, std::size_t{47}, std::size_t{49}}) {
    Bytes content(n, 0);
    EXPECT_EQ(DecodeTransform(content, &M), CodecStatus::kBadContentSize) << n;
  }
  // NaN and infinity in the matrix.
  Bytes content(kTransformSize, 0);
  const std::uint32_t nan_bits = 0x7FC00000u, inf_bits = 0x7F800000u;
  for (std::uint32_t bits : {nan_bits, inf_bits}) {
    for (int i = 0; i < 4; ++i)
      content[4 * 10 + i] = static_cast<std::uint8_t>(bits >> (24 - 8 * i));
    EXPECT_EQ(DecodeTransform(content, &M), CodecStatus::kNonFinite);
  }
  // TDATA of 69 and 71 bytes; element with an empty or control-character name.
  std::size_t count = 0;
  for (std::size_t n : {std::size_t{69}, std::size_t{71}, std::size_t{139}}) {
    Bytes tdata(n, 0);
    EXPECT_EQ(CountTdataElements(tdata, &count), CodecStatus::kBadContentSize) << n;
    TdataElement e;
    EXPECT_EQ(DecodeTdataElement(tdata, 0, &e), CodecStatus::kBadContentSize) << n;
  }
  Bytes tdata(kTdataElementSize, 0);
  EXPECT_EQ(CountTdataElements(tdata, &count), CodecStatus::kOk);
  EXPECT_EQ(count, 1u);
  TdataElement e;
  EXPECT_EQ(DecodeTdataElement(tdata, 0, &e), CodecStatus::kBadDeviceName);  // empty name
  tdata[0] = 'A';
  tdata[1] = 0x1B;
  EXPECT_EQ(DecodeTdataElement(tdata, 0, &e), CodecStatus::kBadDeviceName);
  tdata[1] = 0;
  EXPECT_EQ(DecodeTdataElement(tdata, 0, &e), CodecStatus::kOk);
  EXPECT_EQ(e.name, "A");
  EXPECT_EQ(CountTdataElements({}, &count), CodecStatus::kOk);  // empty TDATA is legal
  EXPECT_EQ(count, 0u);
}

TEST(IgtlCodec, RejectsMalformedVersion2Sections) {
  const Bytes good = ValidTransform(2);
  BodyView view;
  ASSERT_EQ(BodyStatus(good, true, &view), CodecStatus::kOk);
  ASSERT_EQ(view.content.size(), kTransformSize);
  const std::size_t ext = kHeaderSize;  // extended header offset in the message

  Bytes b = good;
  PutU16At(&b, ext, 11);  // EXT_HEADER_SIZE < 12
  Reseal(&b);
  EXPECT_EQ(BodyStatus(b), CodecStatus::kBadExtendedHeader);
  b = good;
  PutU16At(&b, ext + 2, 0xFFFF);  // META_HEADER_SIZE beyond the body
  Reseal(&b);
  EXPECT_EQ(BodyStatus(b), CodecStatus::kBadExtendedHeader);
  b = good;
  b[ext + 4] = 0x7F;  // META_SIZE ~ 2^31
  Reseal(&b);
  EXPECT_EQ(BodyStatus(b), CodecStatus::kBadExtendedHeader);
  // INDEX_COUNT larger than the metadata header holds.
  b = good;
  const std::size_t meta_header = kHeaderSize + kExtendedHeaderSize + kTransformSize;
  PutU16At(&b, meta_header, 9);
  Reseal(&b);
  EXPECT_EQ(BodyStatus(b), CodecStatus::kBadMetadata);
  // A key size beyond the metadata section.
  b = good;
  PutU16At(&b, meta_header + 2, 200);
  Reseal(&b);
  EXPECT_EQ(BodyStatus(b), CodecStatus::kBadMetadata);
  // Metadata bytes without a metadata header.
  b = good;
  PutU16At(&b, ext + 2, 0);
  Reseal(&b);
  EXPECT_EQ(BodyStatus(b), CodecStatus::kBadMetadata);
  // A version-2 body shorter than the extended header.
  b = Bytes(good.begin(), good.begin() + kHeaderSize + 11);
  Reseal(&b);
  EXPECT_EQ(BodyStatus(b), CodecStatus::kBadExtendedHeader);
}

// Mutation fuzz: random bit flips, byte overwrites, truncations and
// extensions of valid messages. The decoders must stay inside their buffers
// (ASan checks that) and every view they return must lie inside the body.
TEST(IgtlCodec, FuzzedMessagesNeverReadOutOfBounds) {
  std::mt19937_64 rng = testing::MakeRng(8);
  std::vector<RandomPose> poses;
  const std::vector<Bytes> seeds = {ValidTransform(1), ValidTransform(2), Tdata(4, rng, &poses)};
  int ok_bodies = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    Bytes b = seeds[trial % seeds.size()];
    const int mutations = 1 + static_cast<int>(rng() % 4);
    for (int i = 0; i < mutations; ++i) {
      switch (rng() % 4) {
        case 0:
          b[rng() % b.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
          break;
        case 1:
          b[rng() % b.size()] = static_cast<std::uint8_t>(rng());
          break;
        case 2:
          b.resize(kHeaderSize + rng() % (b.size() - kHeaderSize + 1));
          break;
        case 3:
          b.resize(b.size() + rng() % 80, static_cast<std::uint8_t>(rng()));
          break;
      }
    }
    if (rng() % 2 == 0) Reseal(&b);  // half the time keep sizes and CRC consistent
    MessageHeader h;
    if (DecodeHeader(HeaderOf(b), 1 << 20, &h) != CodecStatus::kOk) continue;
    // Give the decoder exactly the bytes it would have read from the socket.
    const std::size_t available = b.size() - kHeaderSize;
    if (h.body_size > available) continue;  // the socket would still be waiting
    const std::span<const std::uint8_t> body = BodyOf(b).first(h.body_size);
    BodyView view;
    if (DecodeBody(h, body, rng() % 2 == 0, &view) != CodecStatus::kOk) continue;
    ++ok_bodies;
    auto inside = [&](std::span<const std::uint8_t> s) {
      return s.empty() ||
             (s.data() >= body.data() && s.data() + s.size() <= body.data() + body.size());
    };
    EXPECT_TRUE(inside(view.content) && inside(view.metadata_header) && inside(view.metadata));
    std::string_view value;
    (void)FindMetadata(view, "TransformStatus", &value);
    (void)FindMetadata(view, "Tool0Status", &value);
    Matrix34 M;
    (void)DecodeTransform(view.content, &M);
    std::size_t count = 0;
    if (CountTdataElements(view.content, &count) == CodecStatus::kOk) {
      for (std::size_t i = 0; i < count; ++i) {
        TdataElement e;
        if (DecodeTdataElement(view.content, i, &e) == CodecStatus::kOk) {
          EXPECT_TRUE(e.matrix.allFinite());
          EXPECT_LE(e.name.size(), kTdataNameSize);
        }
      }
    }
  }
  EXPECT_GT(ok_bodies, 1000);  // the fuzz reaches the body decoders
}

TEST(IgtlCodec, StatusNames) {
  EXPECT_EQ(ToString(CodecStatus::kOk), "ok");
  EXPECT_EQ(ToString(CodecStatus::kBadCrc), "bad CRC");
  EXPECT_EQ(ToString(CodecStatus::kNonFinite), "non-finite value");
}

}  // namespace
}  // namespace atc::hw::openigtlink
