// PLY reader: ascii, binary_little_endian and binary_big_endian, x/y/z of
// any scalar type. Written because PCL 1.13 reads double coordinates as
// zeros (cloud_io.h).
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <vector>

#include "atc/common/error.h"
#include "atc/common/text_tokens.h"
#include "atc/eval/cloud_io.h"

#include "cloud_io/cloud_io_internal.h"

namespace atc::eval {
namespace {

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

std::optional<PlyType> ParsePlyType(std::string_view s) {
  if (s == "char" || s == "int8") return PlyType::kInt8;
  if (s == "uchar" || s == "uint8") return PlyType::kUint8;
  if (s == "short" || s == "int16") return PlyType::kInt16;
  if (s == "ushort" || s == "uint16") return PlyType::kUint16;
  if (s == "int" || s == "int32") return PlyType::kInt32;
  if (s == "uint" || s == "uint32") return PlyType::kUint32;
  if (s == "float" || s == "float32") return PlyType::kFloat32;
  if (s == "double" || s == "float64") return PlyType::kFloat64;
  return std::nullopt;
}

std::size_t SizeOf(PlyType t) {
  switch (t) {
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

struct PlyProperty {
  std::string name;
  PlyType type{PlyType::kFloat32};
  bool is_list{false};
  PlyType count_type{PlyType::kUint8};
};

struct PlyElement {
  std::string name;
  std::size_t count{0};
  std::vector<PlyProperty> properties;
};

enum class PlyFormat { kAscii, kBinaryLittle, kBinaryBig };

// Reads one binary scalar, swapping bytes when the file's order differs.
double ReadBinary(const char* p, PlyType t, bool swap) {
  unsigned char b[8];
  const std::size_t n = SizeOf(t);
  std::memcpy(b, p, n);
  if (swap) {
    for (std::size_t i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
  }
  switch (t) {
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

}  // namespace

PointCloud ParsePlyCloud(std::string_view bytes, const std::string& source_name,
                         const CloudReadOptions& options) {
  const std::string& src = source_name;
  // ---- Header (text lines up to end_header).
  std::size_t pos = 0;
  int line_no = 0;
  const auto next_line = [&](std::string_view* line) {
    if (pos >= bytes.size()) return false;
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) eol = bytes.size();
    *line = bytes.substr(pos, eol - pos);
    if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
    pos = eol + 1;
    ++line_no;
    return true;
  };
  std::string_view line;
  ATC_THROW_UNLESS(next_line(&line) && line == "ply", src << ":1: not a PLY file (no 'ply' magic)");
  std::optional<PlyFormat> format;
  std::vector<PlyElement> elements;
  bool ended = false;
  while (next_line(&line)) {
    const auto tok = SplitBlanks(line);
    if (tok.empty()) continue;
    const std::string_view key = tok[0];
    if (key == "comment" || key == "obj_info") continue;
    if (key == "end_header") {
      ended = true;
      break;
    }
    if (key == "format") {
      ATC_THROW_UNLESS(tok.size() == 3, src << ":" << line_no << ": malformed format line");
      if (tok[1] == "ascii") {
        format = PlyFormat::kAscii;
      } else if (tok[1] == "binary_little_endian") {
        format = PlyFormat::kBinaryLittle;
      } else if (tok[1] == "binary_big_endian") {
        format = PlyFormat::kBinaryBig;
      } else {
        ATC_THROW_UNLESS(false, src << ":" << line_no << ": unknown PLY format '" << tok[1] << "'");
      }
      ATC_THROW_UNLESS(tok[2] == "1.0",
                       src << ":" << line_no << ": unsupported PLY version '" << tok[2] << "'");
    } else if (key == "element") {
      ATC_THROW_UNLESS(tok.size() == 3, src << ":" << line_no << ": malformed element line");
      double count = 0;
      ATC_THROW_UNLESS(ParseDoubleToken(tok[2], &count) && count >= 0 &&
                           count == std::floor(count) && count < 4e9,
                       src << ":" << line_no << ": bad element count '" << tok[2] << "'");
      elements.push_back(PlyElement{std::string(tok[1]), static_cast<std::size_t>(count), {}});
    } else if (key == "property") {
      ATC_THROW_UNLESS(!elements.empty(), src << ":" << line_no << ": property before any element");
      PlyProperty prop;
      if (tok.size() == 5 && tok[1] == "list") {
        const auto ct = ParsePlyType(tok[2]);
        const auto it = ParsePlyType(tok[3]);
        ATC_THROW_UNLESS(ct && it, src << ":" << line_no << ": unknown list types '" << tok[2]
                                       << " " << tok[3] << "'");
        // A float length would reach a float-to-integer cast out of range.
        ATC_THROW_UNLESS(*ct != PlyType::kFloat32 && *ct != PlyType::kFloat64,
                         src << ":" << line_no << ": list length type '" << tok[2]
                             << "' is not an integer type");
        prop = PlyProperty{std::string(tok[4]), *it, true, *ct};
      } else {
        ATC_THROW_UNLESS(tok.size() == 3, src << ":" << line_no << ": malformed property line");
        const auto t = ParsePlyType(tok[1]);
        ATC_THROW_UNLESS(t, src << ":" << line_no << ": unknown property type '" << tok[1] << "'");
        prop = PlyProperty{std::string(tok[2]), *t, false, PlyType::kUint8};
      }
      elements.back().properties.push_back(std::move(prop));
    } else {
      ATC_THROW_UNLESS(false, src << ":" << line_no << ": unknown header keyword '" << key << "'");
    }
  }
  ATC_THROW_UNLESS(ended, src << ": PLY header has no end_header");
  ATC_THROW_UNLESS(format.has_value(), src << ": PLY header has no format line");

  // ---- The vertex element and its x, y, z.
  std::size_t vertex_index = elements.size();
  for (std::size_t e = 0; e < elements.size(); ++e) {
    if (elements[e].name == "vertex") {
      vertex_index = e;
      break;
    }
  }
  ATC_THROW_UNLESS(vertex_index < elements.size(), src << ": PLY has no 'vertex' element");
  const PlyElement& vertex = elements[vertex_index];
  int xyz[3] = {-1, -1, -1};
  for (std::size_t k = 0; k < vertex.properties.size(); ++k) {
    const auto& p = vertex.properties[k];
    for (int a = 0; a < 3; ++a) {
      if (p.name == std::string(1, static_cast<char>('x' + a))) {
        ATC_THROW_UNLESS(!p.is_list, src << ": vertex property '" << p.name << "' is a list");
        xyz[a] = static_cast<int>(k);
      }
    }
  }
  ATC_THROW_UNLESS(xyz[0] >= 0 && xyz[1] >= 0 && xyz[2] >= 0,
                   src << ": PLY vertex element lacks x, y or z");

  PointCloud cloud;
  cloud.format = *format == PlyFormat::kAscii          ? "ply ascii"
                 : *format == PlyFormat::kBinaryLittle ? "ply binary_little_endian"
                                                       : "ply binary_big_endian";
  const double scale = internal::UnitScale(options.unit);
  // The header's count is only a claim: no more vertices can follow than the
  // data bytes hold (a binary record takes at least one byte per property, an
  // ascii record at least "x y z"), so that bounds the allocation; a short
  // file then fails with the "data end" errors below.
  const std::size_t data_left = bytes.size() - std::min(pos, bytes.size());
  const std::size_t max_vertices =
      *format == PlyFormat::kAscii ? data_left / 2 + 1 : data_left / vertex.properties.size();
  cloud.points_mm.resize(
      3, static_cast<Eigen::Index>(std::min<std::size_t>(vertex.count, max_vertices)));
  Eigen::Index kept = 0;
  std::vector<double> values;
  // `line` > 0 for ascii data, else the record's byte offset is named.
  const auto store = [&](std::size_t record, int line, std::size_t byte_offset) {
    const Eigen::Vector3d p(values[xyz[0]], values[xyz[1]], values[xyz[2]]);
    if (!p.allFinite()) {
      std::string where =
          line > 0 ? src + ":" + std::to_string(line) + ": vertex " + std::to_string(record)
                   : src + ": vertex " + std::to_string(record) + " (byte offset " +
                         std::to_string(byte_offset) + ")";
      ATC_THROW_UNLESS(options.skip_non_finite,
                       where << " has a non-finite coordinate (skip_non_finite / --skip-nan "
                                "drops such points)");
      cloud.skipped.push_back(line > 0 ? "line " + std::to_string(line)
                                       : "point " + std::to_string(record));
      return;
    }
    ATC_DEMAND(kept < cloud.points_mm.cols());
    cloud.points_mm.col(kept++) = scale * p;
  };

  if (*format == PlyFormat::kAscii) {
    // One record per line (what every writer does; the spec's token stream
    // is not worth the loss of line numbers in errors).
    for (std::size_t e = 0; e <= vertex_index; ++e) {
      const PlyElement& el = elements[e];
      for (std::size_t r = 0; r < el.count; ++r) {
        do {
          ATC_THROW_UNLESS(next_line(&line), src << ": data end after " << r << " of " << el.count
                                                 << " '" << el.name << "' records");
        } while (SplitBlanks(line).empty());
        const auto tok = SplitBlanks(line);
        values.clear();
        std::size_t t = 0;
        for (const auto& prop : el.properties) {
          ATC_THROW_UNLESS(t < tok.size(), src << ":" << line_no << ": " << el.name << " " << r
                                               << ": too few values");
          double v = 0;
          ATC_THROW_UNLESS(ParseDoubleToken(tok[t], &v),
                           src << ":" << line_no << ": " << el.name << " " << r << ": property '"
                               << prop.name << "' is not a number: '"
                               << std::string(tok[t].substr(0, 40)) << "'");
          ++t;
          if (prop.is_list) {
            ATC_THROW_UNLESS(v >= 0 && v == std::floor(v) && t + v <= tok.size(),
                             src << ":" << line_no << ": " << el.name << " " << r
                                 << ": bad list length for '" << prop.name << "'");
            t += static_cast<std::size_t>(v);
            values.push_back(0);
          } else {
            values.push_back(v);
          }
        }
        ATC_THROW_UNLESS(t == tok.size(), src << ":" << line_no << ": " << el.name << " " << r
                                              << ": expected " << t << " values, found "
                                              << tok.size());
        if (e == vertex_index) store(r, line_no, 0);
      }
    }
  } else {
    const bool file_big = *format == PlyFormat::kBinaryBig;
    const bool swap = file_big != (std::endian::native == std::endian::big);
    std::size_t offset = pos;
    const auto need = [&](std::size_t n, const PlyElement& el, std::size_t r) {
      ATC_THROW_UNLESS(offset + n <= bytes.size(), src << ": binary data end inside '" << el.name
                                                       << "' record " << r << " of " << el.count
                                                       << " (byte offset " << offset
                                                       << ", file size " << bytes.size() << ")");
    };
    for (std::size_t e = 0; e <= vertex_index; ++e) {
      const PlyElement& el = elements[e];
      // Records of no bytes: nothing to read (a count of 4e9 would otherwise
      // take a minute to walk).
      if (el.properties.empty()) continue;
      for (std::size_t r = 0; r < el.count; ++r) {
        values.clear();
        const std::size_t record_offset = offset;
        for (const auto& prop : el.properties) {
          if (prop.is_list) {
            need(SizeOf(prop.count_type), el, r);
            const double n = ReadBinary(bytes.data() + offset, prop.count_type, swap);
            offset += SizeOf(prop.count_type);
            ATC_THROW_UNLESS(n >= 0,
                             src << ": negative list length in '" << el.name << "' record " << r);
            need(static_cast<std::size_t>(n) * SizeOf(prop.type), el, r);
            offset += static_cast<std::size_t>(n) * SizeOf(prop.type);
            values.push_back(0);
          } else {
            need(SizeOf(prop.type), el, r);
            values.push_back(ReadBinary(bytes.data() + offset, prop.type, swap));
            offset += SizeOf(prop.type);
          }
        }
        if (e == vertex_index) store(r, 0, record_offset);
      }
    }
  }
  cloud.points_mm.conservativeResize(3, kept);
  return cloud;
}

}  // namespace atc::eval
