// The PLY header parser shared by the mesh and point-cloud readers
// (atc/common/ply_header.h): what it reads, every error and its place, the
// count bounds, and the binary scalar decoding.
#include "atc/common/ply_header.h"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const std::string& bytes) {
  return ::atc::testing::ErrorOf([&] { ParsePlyHeader(bytes, "h.ply"); });
}

TEST(PlyHeader, ReadsElementsPropertiesCommentsAndTheDataOffset) {
  const std::string head =
      "ply\n"
      "format binary_big_endian 1.0\n"
      "comment  made by a scanner \n"
      "element camera 1\n"
      "property float32 fov\n"
      "obj_info vendor x\n"
      "\n"
      "element vertex 8\n"
      "property double x\n"
      "property double y\n"
      "property double z\n"
      "property uchar red\n"
      "element face +6\n"
      "property list uint8 int32 vertex_indices\n"
      "end_header\n";
  const std::string bytes = head + std::string("\x01\x02\x03", 3);
  const PlyHeader h = ParsePlyHeader(bytes, "h.ply");
  EXPECT_EQ(h.format, PlyFormat::kBinaryBigEndian);
  EXPECT_EQ(h.comments, std::vector<std::string>{"made by a scanner"});
  EXPECT_EQ(h.obj_info, std::vector<std::string>{"vendor x"});
  EXPECT_EQ(h.data_offset, head.size());
  EXPECT_EQ(h.end_header_line, 15);
  ASSERT_EQ(h.elements.size(), 3u);
  EXPECT_EQ(h.elements[0].name, "camera");
  EXPECT_EQ(h.elements[0].count, 1u);
  EXPECT_EQ(h.elements[0].line, 4);
  ASSERT_EQ(h.elements[1].properties.size(), 4u);
  const PlyProperty& red = h.elements[1].properties[3];
  EXPECT_EQ(red.name, "red");
  EXPECT_EQ(red.type, PlyType::kUint8);
  EXPECT_FALSE(red.is_list);
  EXPECT_EQ(red.line, 12);
  EXPECT_EQ(h.elements[2].count, 6u);
  const PlyProperty& list = h.elements[2].properties[0];
  EXPECT_TRUE(list.is_list);
  EXPECT_EQ(list.count_type, PlyType::kUint8);
  EXPECT_EQ(list.type, PlyType::kInt32);
  EXPECT_EQ(list.name, "vertex_indices");
  EXPECT_EQ(h.FindElement("face"), &h.elements[2]);
  EXPECT_EQ(h.FindElement("edge"), nullptr);
}

TEST(PlyHeader, FormatsLineEndingsAndTheEndOfTheFile) {
  EXPECT_EQ(ParsePlyHeader("ply\nformat ascii 1.0\nend_header\n", "h").format, PlyFormat::kAscii);
  EXPECT_EQ(ParsePlyHeader("ply\nformat binary_little_endian 1.0\nend_header\n", "h").format,
            PlyFormat::kBinaryLittleEndian);
  // CRLF and tabs are blanks; the data start after the '\n'.
  const std::string crlf = "ply\r\nformat\tascii\t1.0\r\nelement vertex 2\r\nend_header\r\n";
  const PlyHeader h = ParsePlyHeader(crlf + "1\r\n", "h");
  EXPECT_EQ(h.data_offset, crlf.size());
  EXPECT_EQ(h.elements[0].count, 2u);
  // end_header as the last line without a newline: the data are empty.
  const std::string last = "ply\nformat ascii 1.0\nend_header";
  EXPECT_EQ(ParsePlyHeader(last, "h").data_offset, last.size());
  EXPECT_EQ(ParsePlyHeader(last, "h").end_header_line, 3);
  // Only the header is read: anything may follow end_header.
  EXPECT_EQ(
      ParsePlyHeader("ply\nformat ascii 1.0\nend_header\nnot a header\n", "h").elements.size(), 0u);
}

TEST(PlyHeader, ElementCountsAreIntegersWithinTheBound) {
  const auto count = [](const std::string& c) {
    return ParsePlyHeader("ply\nformat ascii 1.0\nelement v " + c + "\nend_header\n", "h")
        .elements[0]
        .count;
  };
  EXPECT_EQ(count("0"), 0u);
  EXPECT_EQ(count("+7"), 7u);
  EXPECT_EQ(count("4294967295"), kMaxPlyElementCount);
  for (const char* bad : {"4294967296", "99999999999999999999999", "-1", "-0", "1e3", "3.0", "0x10",
                          "3a", "+", "++3"}) {
    EXPECT_THAT(ErrorOf(std::string("ply\nformat ascii 1.0\nelement v ") + bad + "\n"),
                HasSubstr(std::string("h.ply:3: bad element count '") + bad +
                          "' (expected an integer in [0, 4294967295])"))
        << bad;
  }
}

TEST(PlyHeader, EveryTypeNameAndSize) {
  struct Name {
    const char* a;
    const char* b;
    PlyType type;
    std::size_t size;
    bool integer;
  };
  const Name names[] = {{"char", "int8", PlyType::kInt8, 1, true},
                        {"uchar", "uint8", PlyType::kUint8, 1, true},
                        {"short", "int16", PlyType::kInt16, 2, true},
                        {"ushort", "uint16", PlyType::kUint16, 2, true},
                        {"int", "int32", PlyType::kInt32, 4, true},
                        {"uint", "uint32", PlyType::kUint32, 4, true},
                        {"float", "float32", PlyType::kFloat32, 4, false},
                        {"double", "float64", PlyType::kFloat64, 8, false}};
  for (const Name& n : names) {
    EXPECT_EQ(ParsePlyType(n.a), n.type) << n.a;
    EXPECT_EQ(ParsePlyType(n.b), n.type) << n.b;
    EXPECT_EQ(PlyTypeSize(n.type), n.size) << n.a;
    EXPECT_EQ(IsPlyIntegerType(n.type), n.integer) << n.a;
  }
  for (const char* bad : {"", "int64", "Float", "long", "uint8_t"}) {
    EXPECT_FALSE(ParsePlyType(bad).has_value()) << bad;
  }
  EXPECT_EQ(ToString(PlyFormat::kAscii), "ascii");
  EXPECT_EQ(ToString(PlyFormat::kBinaryLittleEndian), "binary_little_endian");
  EXPECT_EQ(ToString(PlyFormat::kBinaryBigEndian), "binary_big_endian");
}

TEST(PlyHeader, EachErrorNamesTheFileAndTheLine) {
  const std::string f = "ply\nformat ascii 1.0\n";  // Two lines.
  struct Bad {
    std::string bytes;
    const char* message;
  };
  const Bad cases[] = {
      {"", "h.ply:1: not a PLY file (no 'ply' magic)"},
      {"plx\n", "h.ply:1: not a PLY file (no 'ply' magic)"},
      {"ply \n", "h.ply:1: not a PLY file"},
      {"PLY\n", "h.ply:1: not a PLY file"},
      {"ply\n", "h.ply: PLY header has no end_header"},
      {f + "element vertex 1\nproperty float x\n", "h.ply: PLY header has no end_header"},
      {"ply\nelement vertex 0\nend_header\n", "h.ply: PLY header has no format line"},
      {f + "format ascii 1.0\n", "h.ply:3: a second format line"},
      {"ply\nformat ascii\n", "h.ply:2: malformed format line"},
      {"ply\nformat ascii 1.0 x\n", "h.ply:2: malformed format line"},
      {"ply\nformat binary 1.0\n", "h.ply:2: unknown PLY format 'binary'"},
      {"ply\nformat ascii 2.0\n", "h.ply:2: unsupported PLY version '2.0'"},
      {f + "element vertex\n",
       "h.ply:3: malformed element line (expected 'element <name> <count>')"},
      {f + "element vertex 1 2\n", "h.ply:3: malformed element line"},
      {f + "property float x\nend_header\n", "h.ply:3: property before any element"},
      {f + "element v 1\nproperty float\n", "h.ply:4: malformed property line"},
      {f + "element v 1\nproperty float x y\n", "h.ply:4: malformed property line"},
      {f + "element v 1\nproperty list uchar int\n", "h.ply:4: malformed property line"},
      {f + "element v 1\nproperty real x\n", "h.ply:4: unknown property type 'real'"},
      {f + "element v 1\nproperty list uchar real x\n", "h.ply:4: unknown list types 'uchar real'"},
      {f + "element v 1\nproperty list byte int x\n", "h.ply:4: unknown list types 'byte int'"},
      {f + "element v 1\nproperty list float int x\n",
       "h.ply:4: list length type 'float' is not an integer type"},
      {f + "element v 1\nproperty list double int x\n",
       "h.ply:4: list length type 'double' is not an integer type"},
      {f + "\n\nbogus 1\n", "h.ply:5: unknown header keyword 'bogus'"},
      {f + "End_header\n", "h.ply:3: unknown header keyword 'End_header'"},
  };
  for (const Bad& b : cases) {
    EXPECT_THAT(ErrorOf(b.bytes), HasSubstr(b.message)) << b.bytes;
  }
}

TEST(PlyHeader, UserTextInMessagesIsCut) {
  const std::string long_token(5000, 'q');
  for (const std::string& bytes :
       {"ply\nformat " + long_token + " 1.0\n", "ply\nformat ascii " + long_token + "\n",
        "ply\nformat ascii 1.0\n" + long_token + "\n",
        "ply\nformat ascii 1.0\nelement v " + long_token + "\n",
        "ply\nformat ascii 1.0\nelement v 1\nproperty " + long_token + " x\n",
        "ply\nformat ascii 1.0\nelement v 1\nproperty list " + long_token + " int x\n"}) {
    const std::string e = ErrorOf(bytes);
    EXPECT_THAT(e, HasSubstr(std::string(40, 'q')));
    EXPECT_LT(e.size(), 200u) << e;
  }
}

// Random headers written out and parsed back: every declaration survives.
TEST(PlyHeader, RandomHeadersParseBackToTheirDeclarations) {
  std::mt19937_64 rng = atc::testing::MakeRng(77);
  const char* type_names[] = {"char",  "uchar",  "short",   "ushort", "int",   "uint",
                              "float", "double", "int8",    "uint8",  "int16", "uint16",
                              "int32", "uint32", "float32", "float64"};
  const char* formats[] = {"ascii", "binary_little_endian", "binary_big_endian"};
  std::uniform_int_distribution<int> small(0, 5);
  std::uniform_int_distribution<int> type(0, 15);
  std::uniform_int_distribution<std::uint64_t> count(0, kMaxPlyElementCount);
  for (int iter = 0; iter < 200; ++iter) {
    const int format = small(rng) % 3;
    std::string text = std::string("ply\nformat ") + formats[format] + " 1.0\n";
    int line = 2;
    std::vector<PlyElement> want;
    const int n_elements = small(rng);
    for (int e = 0; e < n_elements; ++e) {
      if (small(rng) == 0) {
        text += "comment element " + std::to_string(e) + "\n";
        ++line;
      }
      PlyElement el;
      el.name = "el" + std::to_string(e);
      el.count = count(rng) >> (small(rng) * 6);
      el.line = ++line;
      text += "element " + el.name + " " + std::to_string(el.count) + "\n";
      const int n_props = small(rng);
      for (int k = 0; k < n_props; ++k) {
        PlyProperty p;
        p.name = "p" + std::to_string(k);
        const int t = type(rng);
        p.type = *ParsePlyType(type_names[t]);
        p.is_list = small(rng) < 2;
        p.line = ++line;
        if (p.is_list) {
          const int c = type(rng) % 6;  // An integer type.
          p.count_type = *ParsePlyType(type_names[c]);
          text += std::string("property list ") + type_names[c] + " " + type_names[t] + " " +
                  p.name + "\n";
        } else {
          text += std::string("property ") + type_names[t] + " " + p.name + "\n";
        }
        el.properties.push_back(p);
      }
      want.push_back(el);
    }
    text += "end_header\n";
    ++line;
    const PlyHeader h = ParsePlyHeader(text + "data", "r.ply");
    ASSERT_EQ(static_cast<int>(h.format), format) << text;
    EXPECT_EQ(h.data_offset, text.size());
    EXPECT_EQ(h.end_header_line, line);
    ASSERT_EQ(h.elements.size(), want.size()) << text;
    for (std::size_t e = 0; e < want.size(); ++e) {
      const PlyElement& a = h.elements[e];
      const PlyElement& b = want[e];
      EXPECT_EQ(a.name, b.name);
      EXPECT_EQ(a.count, b.count);
      EXPECT_EQ(a.line, b.line);
      ASSERT_EQ(a.properties.size(), b.properties.size());
      for (std::size_t k = 0; k < a.properties.size(); ++k) {
        const PlyProperty& p = a.properties[k];
        const PlyProperty& q = b.properties[k];
        EXPECT_EQ(p.name, q.name);
        EXPECT_EQ(p.type, q.type);
        EXPECT_EQ(p.is_list, q.is_list);
        if (q.is_list) {
          EXPECT_EQ(p.count_type, q.count_type);
        }
        EXPECT_EQ(p.line, q.line);
      }
    }
  }
}

// Encodes `v` as T in the given byte order.
template <typename T>
std::string Encode(T v, bool big_endian) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big)) std::reverse(b, b + sizeof(T));
  return std::string(b, sizeof(T));
}

template <typename T>
void ExpectDecodes(PlyType type, std::mt19937_64& rng) {
  for (const bool big : {false, true}) {
    const PlyFormat format = big ? PlyFormat::kBinaryBigEndian : PlyFormat::kBinaryLittleEndian;
    const bool swap = PlyNeedsByteSwap(format);
    const T extremes[] = {std::numeric_limits<T>::lowest(), std::numeric_limits<T>::max(), T(0),
                          T(1)};
    for (const T v : extremes) {
      EXPECT_EQ(ReadPlyBinaryValue(Encode(v, big).data(), type, swap), static_cast<double>(v));
    }
    for (int i = 0; i < 100; ++i) {
      T v;
      if constexpr (std::is_integral_v<T>) {
        v = static_cast<T>(rng());
      } else {
        v = static_cast<T>(std::uniform_real_distribution<double>(-1e6, 1e6)(rng));
      }
      EXPECT_EQ(ReadPlyBinaryValue(Encode(v, big).data(), type, swap), static_cast<double>(v));
    }
  }
}

TEST(PlyHeader, BinaryValuesDecodeExactlyInBothByteOrders) {
  std::mt19937_64 rng = atc::testing::MakeRng(78);
  ExpectDecodes<std::int8_t>(PlyType::kInt8, rng);
  ExpectDecodes<std::uint8_t>(PlyType::kUint8, rng);
  ExpectDecodes<std::int16_t>(PlyType::kInt16, rng);
  ExpectDecodes<std::uint16_t>(PlyType::kUint16, rng);
  ExpectDecodes<std::int32_t>(PlyType::kInt32, rng);
  ExpectDecodes<std::uint32_t>(PlyType::kUint32, rng);
  ExpectDecodes<float>(PlyType::kFloat32, rng);
  ExpectDecodes<double>(PlyType::kFloat64, rng);
  EXPECT_FALSE(PlyNeedsByteSwap(PlyFormat::kAscii));
  EXPECT_NE(PlyNeedsByteSwap(PlyFormat::kBinaryLittleEndian),
            PlyNeedsByteSwap(PlyFormat::kBinaryBigEndian));
  // 0x0102 big endian is 258.
  EXPECT_EQ(ReadPlyBinaryValue("\x01\x02", PlyType::kUint16,
                               PlyNeedsByteSwap(PlyFormat::kBinaryBigEndian)),
            258.0);
  EXPECT_EQ(ReadPlyBinaryValue("\xff\xff\xff\xff", PlyType::kInt32, false), -1.0);
}

}  // namespace
}  // namespace atc
