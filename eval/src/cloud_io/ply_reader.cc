// PLY reader: ascii, binary_little_endian and binary_big_endian, x/y/z of
// any scalar type. Written because PCL 1.13 reads double coordinates as
// zeros (cloud_io.h). The header is parsed by atc::ParsePlyHeader, shared
// with the mesh reader (core/src/geometry/mesh_readers.cc).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "atc/common/error.h"
#include "atc/common/ply_header.h"
#include "atc/common/text_tokens.h"
#include "atc/eval/cloud_io.h"

#include "cloud_io/cloud_io_internal.h"

namespace atc::eval {
namespace {

// The index of the 'vertex' element.
std::size_t FindVertexElement(const std::vector<PlyElement>& elements, const std::string& src) {
  for (std::size_t e = 0; e < elements.size(); ++e) {
    if (elements[e].name == "vertex") return e;
  }
  ATC_THROW_UNLESS(false, src << ": PLY has no 'vertex' element");
  return elements.size();
}

// The indices of the x, y and z properties of the vertex element.
std::array<int, 3> FindXyz(const PlyElement& vertex, const std::string& src) {
  std::array<int, 3> xyz = {-1, -1, -1};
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
  return xyz;
}

// Collects the vertices' x, y, z (scaled to mm) into the cloud, skipping or
// refusing non-finite ones.
struct PlyVertexSink {
  const std::string& src;
  const CloudReadOptions& options;
  std::array<int, 3> xyz;
  double scale;
  PointCloud* cloud;
  Eigen::Index kept{0};

  // `line` > 0 for ascii data, else the record's byte offset is named.
  void Store(const std::vector<double>& values, std::size_t record, int line,
             std::size_t byte_offset) {
    const Eigen::Vector3d p(values[xyz[0]], values[xyz[1]], values[xyz[2]]);
    if (!p.allFinite()) {
      std::string where =
          line > 0 ? src + ":" + std::to_string(line) + ": vertex " + std::to_string(record)
                   : src + ": vertex " + std::to_string(record) + " (byte offset " +
                         std::to_string(byte_offset) + ")";
      ATC_THROW_UNLESS(options.skip_non_finite,
                       where << " has a non-finite coordinate (skip_non_finite / --skip-nan "
                                "drops such points)");
      cloud->skipped.push_back(line > 0 ? "line " + std::to_string(line)
                                        : "point " + std::to_string(record));
      return;
    }
    ATC_DEMAND(kept < cloud->points_mm.cols());
    cloud->points_mm.col(kept++) = scale * p;
  }
};

// The data lines after the header (ascii), numbered on from end_header.
class PlyLines {
 public:
  PlyLines(std::string_view bytes, std::size_t pos, int line_no)
      : bytes_(bytes), pos_(pos), line_no_(line_no) {}
  bool Next(std::string_view* line) {
    if (pos_ >= bytes_.size()) return false;
    std::size_t eol = bytes_.find('\n', pos_);
    if (eol == std::string_view::npos) eol = bytes_.size();
    *line = bytes_.substr(pos_, eol - pos_);
    if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
    pos_ = eol + 1;
    ++line_no_;
    return true;
  }
  int line_no() const { return line_no_; }

 private:
  std::string_view bytes_;
  std::size_t pos_;
  int line_no_;
};

// One ascii record of `el` (record r) into `values`, a list property as 0.
void ParsePlyAsciiRecord(const std::vector<std::string_view>& tok, const PlyElement& el,
                         std::size_t r, int line_no, const std::string& src,
                         std::vector<double>* values) {
  values->clear();
  std::size_t t = 0;
  for (const auto& prop : el.properties) {
    ATC_THROW_UNLESS(t < tok.size(),
                     src << ":" << line_no << ": " << el.name << " " << r << ": too few values");
    double v = 0;
    ATC_THROW_UNLESS(ParseDoubleToken(tok[t], &v), src << ":" << line_no << ": " << el.name << " "
                                                       << r << ": property '" << prop.name
                                                       << "' is not a number: '"
                                                       << std::string(tok[t].substr(0, 40)) << "'");
    ++t;
    if (prop.is_list) {
      ATC_THROW_UNLESS(v >= 0 && v == std::floor(v) && t + v <= tok.size(),
                       src << ":" << line_no << ": " << el.name << " " << r
                           << ": bad list length for '" << prop.name << "'");
      t += static_cast<std::size_t>(v);
      values->push_back(0);
    } else {
      values->push_back(v);
    }
  }
  ATC_THROW_UNLESS(t == tok.size(), src << ":" << line_no << ": " << el.name << " " << r
                                        << ": expected " << t << " values, found " << tok.size());
}

// The ascii elements up to the vertex element: one record per line (what
// every writer does; the spec's token stream is not worth the loss of line
// numbers in errors).
void ReadPlyAscii(std::string_view bytes, const PlyHeader& header, std::size_t vertex_index,
                  PlyVertexSink* sink) {
  PlyLines lines(bytes, header.data_offset, header.end_header_line);
  std::string_view line;
  std::vector<double> values;
  for (std::size_t e = 0; e <= vertex_index; ++e) {
    const PlyElement& el = header.elements[e];
    for (std::size_t r = 0; r < el.count; ++r) {
      do {
        ATC_THROW_UNLESS(lines.Next(&line), sink->src << ": data end after " << r << " of "
                                                      << el.count << " '" << el.name
                                                      << "' records");
      } while (SplitBlanks(line).empty());
      ParsePlyAsciiRecord(SplitBlanks(line), el, r, lines.line_no(), sink->src, &values);
      if (e == vertex_index) sink->Store(values, r, lines.line_no(), 0);
    }
  }
}

// The binary elements up to the vertex element, from byte `offset` on.
void ReadPlyBinary(std::string_view bytes, const PlyHeader& header, std::size_t vertex_index,
                   PlyVertexSink* sink) {
  const std::string& src = sink->src;
  const bool swap = PlyNeedsByteSwap(header.format);
  std::size_t offset = header.data_offset;
  const auto need = [&](std::size_t n, const PlyElement& el, std::size_t r) {
    ATC_THROW_UNLESS(offset + n <= bytes.size(), src << ": binary data end inside '" << el.name
                                                     << "' record " << r << " of " << el.count
                                                     << " (byte offset " << offset << ", file size "
                                                     << bytes.size() << ")");
  };
  std::vector<double> values;
  for (std::size_t e = 0; e <= vertex_index; ++e) {
    const PlyElement& el = header.elements[e];
    // Records of no bytes: nothing to read (a count of 4e9 would otherwise
    // take a minute to walk).
    if (el.properties.empty()) continue;
    for (std::size_t r = 0; r < el.count; ++r) {
      values.clear();
      const std::size_t record_offset = offset;
      for (const auto& prop : el.properties) {
        if (prop.is_list) {
          need(PlyTypeSize(prop.count_type), el, r);
          const double n = ReadPlyBinaryValue(bytes.data() + offset, prop.count_type, swap);
          offset += PlyTypeSize(prop.count_type);
          ATC_THROW_UNLESS(n >= 0,
                           src << ": negative list length in '" << el.name << "' record " << r);
          need(static_cast<std::size_t>(n) * PlyTypeSize(prop.type), el, r);
          offset += static_cast<std::size_t>(n) * PlyTypeSize(prop.type);
          values.push_back(0);
        } else {
          need(PlyTypeSize(prop.type), el, r);
          values.push_back(ReadPlyBinaryValue(bytes.data() + offset, prop.type, swap));
          offset += PlyTypeSize(prop.type);
        }
      }
      if (e == vertex_index) sink->Store(values, r, 0, record_offset);
    }
  }
}

}  // namespace

PointCloud ParsePlyCloud(std::string_view bytes, const std::string& source_name,
                         const CloudReadOptions& options) {
  const std::string& src = source_name;
  const PlyHeader header = ParsePlyHeader(bytes, src);
  const std::size_t vertex_index = FindVertexElement(header.elements, src);
  const PlyElement& vertex = header.elements[vertex_index];
  const std::array<int, 3> xyz = FindXyz(vertex, src);

  PointCloud cloud;
  cloud.format = "ply " + std::string(ToString(header.format));
  const double scale = internal::UnitScale(options.unit.value_or(LengthUnit::kMillimetre));
  // The header's count is only a claim: no more vertices can follow than the
  // data bytes hold (a binary record takes at least one byte per property, an
  // ascii record at least "x y z"), so that bounds the allocation; a short
  // file then fails with the "data end" errors of the readers.
  const std::size_t pos = header.data_offset;
  const std::size_t data_left = bytes.size() - std::min(pos, bytes.size());
  const std::size_t max_vertices =
      header.format == PlyFormat::kAscii ? data_left / 2 + 1 : data_left / vertex.properties.size();
  cloud.points_mm.resize(
      3, static_cast<Eigen::Index>(std::min<std::size_t>(vertex.count, max_vertices)));
  PlyVertexSink sink{src, options, xyz, scale, &cloud};
  if (header.format == PlyFormat::kAscii) {
    ReadPlyAscii(bytes, header, vertex_index, &sink);
  } else {
    ReadPlyBinary(bytes, header, vertex_index, &sink);
  }
  cloud.points_mm.conservativeResize(3, sink.kept);
  return cloud;
}

}  // namespace atc::eval
