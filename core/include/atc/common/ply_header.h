#pragma once
/// @file
/// The header of a PLY file (Turk's polygon file format, version 1.0): the
/// one parser behind the mesh reader (geometry::LoadMesh) and the point-cloud
/// reader (eval::ReadPointCloud), and the binary scalar decoding they share.
///
///   ply
///   format ascii 1.0                  (or binary_little_endian / binary_big_endian)
///   comment made by ...               (comment and obj_info lines anywhere)
///   element vertex 8
///   property float x                  (scalar: type name)
///   element face 6
///   property list uchar int vertex_indices   (list: length type, item type, name)
///   end_header
///
/// Blank lines are skipped, tokens are separated by blanks (atc::SplitBlanks:
/// a trailing '\r' is a blank). Counts are claims about the data that follow:
/// the readers check them against the bytes, this parser only bounds them.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace atc {

/// How the data after end_header are encoded.
enum class PlyFormat : std::uint8_t { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

/// The scalar types of PLY 1.0.
enum class PlyType : std::uint8_t {
  kInt8,
  kUint8,
  kInt16,
  kUint16,
  kInt32,
  kUint32,
  kFloat32,
  kFloat64
};

/// Largest element count accepted in a header (PLY counts are 32-bit in
/// practice; a larger claim is rejected before any reader walks or reserves).
inline constexpr std::uint64_t kMaxPlyElementCount = 0xffffffffu;

/// One property of an element.
struct PlyProperty {
  std::string name{};
  PlyType type{PlyType::kFloat32};      ///< The value's type; for a list, each item's.
  bool is_list{false};                  ///< A list: a length, then that many items.
  PlyType count_type{PlyType::kUint8};  ///< A list's length type (always an integer type).
  int line{0};                          ///< 1-based header line.
};

/// One element: `count` records, each holding every property in order.
struct PlyElement {
  std::string name{};
  std::uint64_t count{0};  ///< Claimed number of records, <= kMaxPlyElementCount.
  std::vector<PlyProperty> properties{};
  int line{0};  ///< 1-based header line of the element.
};

/// A parsed PLY header.
struct PlyHeader {
  PlyFormat format{PlyFormat::kAscii};
  std::vector<PlyElement> elements{};  ///< In file order.
  /// Text of the comment and obj_info lines (after the keyword, blanks trimmed).
  std::vector<std::string> comments{};
  std::vector<std::string> obj_info{};
  /// Byte offset of the first data byte: just after end_header's newline
  /// (the file size when end_header is the last line without one).
  std::size_t data_offset{0};
  int end_header_line{0};  ///< 1-based line of end_header; ascii data start after it.

  /// The first element named `name`, or nullptr.
  const PlyElement* FindElement(std::string_view name) const;
};

/// Parses the header at the start of `bytes` (the whole file; only the header
/// is read).
/// @param source names the file in errors.
/// @throws atc::Error "<source>:<line>: <what>" for a malformed line (no 'ply'
///         magic, unknown or second format line, unsupported version, malformed
///         element or property line, element count out of [0,
///         kMaxPlyElementCount], unknown type, non-integer list length type,
///         property before any element, unknown keyword), and
///         "<source>: PLY header has no end_header" / "... has no format line".
///         User text in messages is cut to 40 characters.
PlyHeader ParsePlyHeader(std::string_view bytes, const std::string& source);

/// "char"/"int8", "uchar"/"uint8", "short"/"int16", "ushort"/"uint16",
/// "int"/"int32", "uint"/"uint32", "float"/"float32", "double"/"float64";
/// std::nullopt for anything else.
std::optional<PlyType> ParsePlyType(std::string_view name);

/// Bytes of one binary value: 1, 2, 4 or 8.
inline std::size_t PlyTypeSize(PlyType type) noexcept {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 1;
}

/// True for the integer types (every type but kFloat32 and kFloat64).
bool IsPlyIntegerType(PlyType type) noexcept;

/// "ascii", "binary_little_endian" or "binary_big_endian".
std::string_view ToString(PlyFormat format) noexcept;

/// True when the binary data of `format` are in the other byte order than
/// this machine's (false for kAscii).
bool PlyNeedsByteSwap(PlyFormat format) noexcept;

/// Decodes the binary value of `type` at `data` (PlyTypeSize(type) readable
/// bytes), reversing its bytes first when `swap_bytes` (PlyNeedsByteSwap).
/// Integers come back exactly: every PLY integer type fits in a double.
/// Inline (as PlyTypeSize) because the readers call it once per value of a
/// binary file: out of line, reading a 2M-point binary cloud took ~15 % longer.
inline double ReadPlyBinaryValue(const char* data, PlyType type, bool swap_bytes) noexcept {
  unsigned char b[8];
  const std::size_t n = PlyTypeSize(type);
  std::memcpy(b, data, n);
  if (swap_bytes) std::reverse(b, b + n);
  switch (type) {
    case PlyType::kInt8: {
      std::int8_t v;
      std::memcpy(&v, b, 1);
      return v;
    }
    case PlyType::kUint8:
      return b[0];
    case PlyType::kInt16: {
      std::int16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case PlyType::kUint16: {
      std::uint16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case PlyType::kInt32: {
      std::int32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case PlyType::kUint32: {
      std::uint32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case PlyType::kFloat32: {
      float v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case PlyType::kFloat64: {
      double v;
      std::memcpy(&v, b, 8);
      return v;
    }
  }
  return 0;
}

}  // namespace atc
