#include "geometry/mesh_readers.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <utility>

#include "atc/common/error.h"
#include "atc/common/ply_header.h"
#include "atc/common/text_tokens.h"

namespace atc::geometry::internal {
namespace {

// The whole token as a decimal integer.
bool ParseInteger(std::string_view token, std::int64_t* value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), *value);
  return !token.empty() && ec == std::errc() && ptr == token.data() + token.size();
}

// Line cursor with 1-based line numbers.
class Lines {
 public:
  explicit Lines(std::string_view text) : text_(text) {}
  // Starts at byte `pos`, after line `line_no`.
  Lines(std::string_view text, std::size_t pos, int line_no)
      : text_(text), pos_(pos), line_no_(line_no) {}
  bool Next(std::string_view* line) {
    if (pos_ >= text_.size()) return false;
    std::size_t eol = text_.find('\n', pos_);
    if (eol == std::string_view::npos) eol = text_.size();
    *line = text_.substr(pos_, eol - pos_);
    pos_ = eol + 1;
    ++line_no_;
    return true;
  }
  // The next line that holds tokens after removing a '#' comment.
  bool NextContent(std::vector<std::string_view>* tokens) {
    std::string_view line;
    while (Next(&line)) {
      const std::size_t hash = line.find('#');
      *tokens = SplitBlanks(hash == std::string_view::npos ? line : line.substr(0, hash));
      if (!tokens->empty()) return true;
    }
    return false;
  }
  // The next line with any token (PLY data: no comments).
  bool NextNonBlank(std::vector<std::string_view>* tokens) {
    std::string_view line;
    while (Next(&line)) {
      *tokens = SplitBlanks(line);
      if (!tokens->empty()) return true;
    }
    return false;
  }
  int line_no() const { return line_no_; }
  std::size_t pos() const { return std::min(pos_, text_.size()); }
  std::size_t remaining() const { return text_.size() - pos(); }

 private:
  std::string_view text_;
  std::size_t pos_{0};
  int line_no_{0};
};

// What may be reserved for `count` records of at least `min_bytes` each.
std::size_t ReserveFor(std::uint64_t count, std::size_t remaining_bytes, std::size_t min_bytes) {
  return static_cast<std::size_t>(std::min<std::uint64_t>(count, remaining_bytes / min_bytes));
}

// ------------------------------------------------------------------ OFF

std::string At(const std::string& name, int line) {
  return name + ":" + std::to_string(line) + ": ";
}

}  // namespace

PolygonSoup ReadOffSoup(std::string_view text, const std::string& name) {
  Lines lines(text);
  std::vector<std::string_view> tok;
  ATC_THROW_UNLESS(lines.NextContent(&tok), name << ": empty OFF file");
  std::size_t first = 0;
  const std::string_view head = tok[0];
  if (head.size() >= 3 && head.substr(head.size() - 3) == "OFF") {
    const std::string_view prefix = head.substr(0, head.size() - 3);
    ATC_THROW_UNLESS(prefix.find_first_of("4n") == std::string_view::npos,
                     At(name, lines.line_no()) << "'" << head << "': only 3D OFF is supported");
    std::string_view rest = prefix;
    if (rest.substr(0, 2) == "ST") rest.remove_prefix(2);
    if (!rest.empty() && rest.front() == 'C') rest.remove_prefix(1);
    if (!rest.empty() && rest.front() == 'N') rest.remove_prefix(1);
    ATC_THROW_UNLESS(rest.empty(), At(name, lines.line_no()) << "unknown OFF keyword '" << head
                                                             << "' (expected [ST][C][N]OFF)");
    ATC_THROW_UNLESS(tok.size() < 2 || tok[1] != "BINARY",
                     At(name, lines.line_no())
                         << "binary OFF is not supported (write ASCII OFF, PLY or STL)");
    first = 1;
    if (tok.size() == 1) {
      ATC_THROW_UNLESS(lines.NextContent(&tok), name << ": OFF file ends before the counts");
      first = 0;
    }
  }
  const int counts_line = lines.line_no();
  std::int64_t nv = 0, nf = 0, ne = 0;
  const std::size_t nc = tok.size() - first;
  ATC_THROW_UNLESS((nc == 2 || nc == 3) && ParseInteger(tok[first], &nv) &&
                       ParseInteger(tok[first + 1], &nf) &&
                       (nc == 2 || ParseInteger(tok[first + 2], &ne)),
                   At(name, counts_line) << "expected the counts 'vertices faces [edges]'");
  constexpr std::int64_t kMaxCount = 0x7fffffff;  // Indices are 32-bit in TriangleMesh.
  ATC_THROW_UNLESS(nv >= 0 && nv <= kMaxCount && nf >= 0 && nf <= kMaxCount,
                   At(name, counts_line)
                       << "counts " << nv << " " << nf << " out of range [0, " << kMaxCount << "]");

  PolygonSoup soup;
  // A vertex line takes at least 6 bytes ("0 0 0\n"), a face line 8.
  soup.points.reserve(ReserveFor(static_cast<std::uint64_t>(nv), lines.remaining(), 6));
  for (std::int64_t i = 0; i < nv; ++i) {
    ATC_THROW_UNLESS(lines.NextContent(&tok),
                     name << ": data end after " << i << " of " << nv << " vertices");
    const std::string where = At(name, lines.line_no()) + "vertex " + std::to_string(i);
    ATC_THROW_UNLESS(tok.size() >= 3,
                     where << ": expected x y z, found " << tok.size() << " values");
    Eigen::Vector3d p;
    for (std::size_t k = 0; k < tok.size(); ++k) {
      double v = 0;
      ATC_THROW_UNLESS(ParseDoubleToken(tok[k], &v),
                       where << ": '" << tok[k].substr(0, 40) << "' is not a number");
      if (k < 3) p[static_cast<Eigen::Index>(k)] = v;
    }
    ATC_THROW_UNLESS(p.allFinite(), where << " has a NaN or Inf coordinate");
    soup.points.push_back(p);
  }
  soup.polygons.reserve(ReserveFor(static_cast<std::uint64_t>(nf), lines.remaining(), 8));
  for (std::int64_t f = 0; f < nf; ++f) {
    ATC_THROW_UNLESS(lines.NextContent(&tok),
                     name << ": data end after " << f << " of " << nf << " faces");
    const std::string where = At(name, lines.line_no()) + "face " + std::to_string(f);
    std::int64_t n = 0;
    ATC_THROW_UNLESS(ParseInteger(tok[0], &n) && n >= 0,
                     where << ": '" << tok[0].substr(0, 40) << "' is not a corner count");
    ATC_THROW_UNLESS(n >= 3, where << " has " << n << " corners (need >= 3)");
    const std::size_t corners = static_cast<std::size_t>(n);
    ATC_THROW_UNLESS(corners < tok.size() && tok.size() - 1 - corners <= 4,
                     where << ": " << corners << " corners need " << corners
                           << " indices (and at most 4 colour values), found " << tok.size() - 1
                           << " values");
    std::vector<std::size_t> poly;
    poly.reserve(corners);
    for (std::size_t k = 1; k <= corners; ++k) {
      std::int64_t idx = 0;
      ATC_THROW_UNLESS(
          ParseInteger(tok[k], &idx) && idx >= 0 && idx < nv,
          where << ": index '" << tok[k].substr(0, 40) << "' out of range [0, " << nv << ")");
      poly.push_back(static_cast<std::size_t>(idx));
    }
    for (std::size_t k = corners + 1; k < tok.size(); ++k) {
      double v = 0;
      ATC_THROW_UNLESS(ParseDoubleToken(tok[k], &v),
                       where << ": colour value '" << tok[k].substr(0, 40) << "' is not a number");
    }
    soup.polygons.push_back(std::move(poly));
  }
  return soup;
}

// ------------------------------------------------------------------ PLY

namespace {

// Where the mesh is in a PLY file: the vertex element and its x, y, z
// properties, the face element (if any) and its index list, and the last
// element that has to be read.
struct PlyLayout {
  std::size_t vertex_el{0};
  std::size_t face_el{0};  // elements.size() when the file has no faces.
  int xyz[3] = {-1, -1, -1};
  int index_list{-1};
  std::size_t last{0};
};

PlyLayout FindPlyLayout(const std::vector<PlyElement>& elements, const std::string& name) {
  PlyLayout layout;
  std::size_t& vertex_el = layout.vertex_el;
  std::size_t& face_el = layout.face_el;
  vertex_el = face_el = elements.size();
  for (std::size_t e = 0; e < elements.size(); ++e) {
    if (elements[e].name == "vertex" && vertex_el == elements.size()) vertex_el = e;
    if (elements[e].name == "face" && face_el == elements.size()) face_el = e;
  }
  ATC_THROW_UNLESS(vertex_el < elements.size(), name << ": PLY has no 'vertex' element");
  int* xyz = layout.xyz;
  for (std::size_t k = 0; k < elements[vertex_el].properties.size(); ++k) {
    const PlyProperty& p = elements[vertex_el].properties[k];
    for (int a = 0; a < 3; ++a) {
      if (p.name.size() == 1 && p.name[0] == 'x' + a) {
        ATC_THROW_UNLESS(!p.is_list, name << ": vertex property '" << p.name << "' is a list");
        xyz[a] = static_cast<int>(k);
      }
    }
  }
  ATC_THROW_UNLESS(xyz[0] >= 0 && xyz[1] >= 0 && xyz[2] >= 0,
                   name << ": PLY vertex element lacks x, y or z");
  int& index_list = layout.index_list;
  if (face_el < elements.size()) {
    for (std::size_t k = 0; k < elements[face_el].properties.size(); ++k) {
      const PlyProperty& p = elements[face_el].properties[k];
      if (p.name == "vertex_indices" || p.name == "vertex_index") {
        ATC_THROW_UNLESS(p.is_list && IsPlyIntegerType(p.type),
                         name << ": face property '" << p.name << "' must be a list of integers");
        index_list = static_cast<int>(k);
        break;
      }
    }
    ATC_THROW_UNLESS(index_list >= 0, name << ": PLY face element has no vertex_indices list");
  }
  layout.last = face_el < elements.size() ? std::max(vertex_el, face_el) : vertex_el;
  return layout;
}

// The point of a vertex record from its scalar values, by property.
Eigen::Vector3d PlyPoint(const PlyLayout& layout, const std::vector<double>& values) {
  return Eigen::Vector3d(values[layout.xyz[0]], values[layout.xyz[1]], values[layout.xyz[2]]);
}

// ASCII data: one record per line.
PolygonSoup ReadPlyAsciiData(std::string_view bytes, const PlyHeader& header,
                             const PlyLayout& layout, const std::string& name) {
  PolygonSoup soup;
  std::vector<double> values;  // Scalar values of the current record, by property.
  std::vector<std::size_t> poly;
  Lines lines(bytes, header.data_offset, header.end_header_line);
  std::vector<std::string_view> tok;
  for (std::size_t e = 0; e <= layout.last; ++e) {
    const PlyElement& el = header.elements[e];
    // Every record takes at least one line of two bytes.
    if (e == layout.vertex_el) soup.points.reserve(ReserveFor(el.count, lines.remaining(), 2));
    if (e == layout.face_el) soup.polygons.reserve(ReserveFor(el.count, lines.remaining(), 2));
    for (std::uint64_t r = 0; r < el.count; ++r) {
      ATC_THROW_UNLESS(lines.NextNonBlank(&tok), name << ": data end after " << r << " of "
                                                      << el.count << " '" << el.name
                                                      << "' records");
      const std::string where =
          At(name, lines.line_no()) + el.name + " " + std::to_string(r) + ": ";
      values.assign(el.properties.size(), 0.0);
      std::size_t t = 0;
      for (std::size_t k = 0; k < el.properties.size(); ++k) {
        const PlyProperty& prop = el.properties[k];
        ATC_THROW_UNLESS(t < tok.size(), where << "too few values");
        if (!prop.is_list) {
          ATC_THROW_UNLESS(ParseDoubleToken(tok[t], &values[k]),
                           where << "property '" << prop.name << "' is not a number: '"
                                 << tok[t].substr(0, 40) << "'");
          ++t;
          continue;
        }
        std::int64_t n = 0;
        ATC_THROW_UNLESS(
            ParseInteger(tok[t], &n) && n >= 0 && static_cast<std::uint64_t>(n) < tok.size() - t,
            where << "bad list length '" << tok[t].substr(0, 40) << "' for '" << prop.name << "'");
        ++t;
        const bool indices = e == layout.face_el && static_cast<int>(k) == layout.index_list;
        if (indices) poly.clear();
        for (std::int64_t i = 0; i < n; ++i, ++t) {
          if (indices) {
            std::int64_t idx = 0;
            ATC_THROW_UNLESS(ParseInteger(tok[t], &idx) && idx >= 0,
                             where << "vertex index '" << tok[t].substr(0, 40)
                                   << "' is not a non-negative integer");
            poly.push_back(static_cast<std::size_t>(idx));
          } else {
            double v = 0;
            ATC_THROW_UNLESS(ParseDoubleToken(tok[t], &v), where << "list '" << prop.name
                                                                 << "' holds a non-number: '"
                                                                 << tok[t].substr(0, 40) << "'");
          }
        }
        if (indices) soup.polygons.push_back(poly);
      }
      ATC_THROW_UNLESS(t == tok.size(),
                       where << "expected " << t << " values, found " << tok.size());
      if (e == layout.vertex_el) {
        const Eigen::Vector3d p = PlyPoint(layout, values);
        ATC_THROW_UNLESS(p.allFinite(), where << "a NaN or Inf coordinate");
        soup.points.push_back(p);
      }
    }
  }
  return soup;
}

// Binary data (either byte order): records are checked against the bytes left.
PolygonSoup ReadPlyBinaryData(std::string_view bytes, const PlyHeader& header,
                              const PlyLayout& layout, const std::string& name) {
  PolygonSoup soup;
  std::vector<double> values;  // Scalar values of the current record, by property.
  std::vector<std::size_t> poly;
  const bool swap = PlyNeedsByteSwap(header.format);
  std::size_t offset = header.data_offset;
  for (std::size_t e = 0; e <= layout.last; ++e) {
    const PlyElement& el = header.elements[e];
    if (el.properties.empty()) continue;  // Records of no bytes.
    std::size_t min_record = 0;
    bool fixed = true;
    for (const PlyProperty& p : el.properties) {
      min_record += p.is_list ? PlyTypeSize(p.count_type) : PlyTypeSize(p.type);
      fixed = fixed && !p.is_list;
    }
    const std::size_t left = bytes.size() - offset;
    ATC_THROW_UNLESS(el.count <= left / min_record,
                     name << ": binary data too short for " << el.count << " '" << el.name
                          << "' records (header line " << el.line << "): " << left
                          << " bytes left at offset " << offset);
    if (e == layout.vertex_el) soup.points.reserve(static_cast<std::size_t>(el.count));
    if (e == layout.face_el) soup.polygons.reserve(static_cast<std::size_t>(el.count));
    if (fixed && e != layout.vertex_el) {  // Skipped as a whole.
      offset += static_cast<std::size_t>(el.count) * min_record;
      continue;
    }
    const auto need = [&](std::size_t n, std::uint64_t r) {
      ATC_THROW_UNLESS(n <= bytes.size() - offset, name << ": binary data end inside '" << el.name
                                                        << "' record " << r << " of " << el.count
                                                        << " (byte offset " << offset
                                                        << ", file size " << bytes.size() << ")");
    };
    values.assign(el.properties.size(), 0.0);
    for (std::uint64_t r = 0; r < el.count; ++r) {
      const std::size_t record_offset = offset;
      for (std::size_t k = 0; k < el.properties.size(); ++k) {
        const PlyProperty& prop = el.properties[k];
        if (!prop.is_list) {
          need(PlyTypeSize(prop.type), r);
          values[k] = ReadPlyBinaryValue(bytes.data() + offset, prop.type, swap);
          offset += PlyTypeSize(prop.type);
          continue;
        }
        need(PlyTypeSize(prop.count_type), r);
        const double n = ReadPlyBinaryValue(bytes.data() + offset, prop.count_type, swap);
        offset += PlyTypeSize(prop.count_type);
        ATC_THROW_UNLESS(n >= 0, name << ": negative list length in '" << el.name << "' record "
                                      << r << " (byte offset " << record_offset << ")");
        const auto items = static_cast<std::size_t>(n);  // Exact: an integer type below 2^32.
        const std::size_t item_size = PlyTypeSize(prop.type);
        ATC_THROW_UNLESS(items <= (bytes.size() - offset) / item_size,
                         name << ": binary data end inside '" << el.name << "' record " << r
                              << " (list of " << items << " at byte offset " << offset << ")");
        if (e == layout.face_el && static_cast<int>(k) == layout.index_list) {
          poly.clear();
          for (std::size_t i = 0; i < items; ++i) {
            const double idx =
                ReadPlyBinaryValue(bytes.data() + offset + i * item_size, prop.type, swap);
            ATC_THROW_UNLESS(idx >= 0, name << ": face " << r << " (byte offset " << record_offset
                                            << "): negative vertex index " << idx);
            poly.push_back(static_cast<std::size_t>(idx));
          }
          soup.polygons.push_back(poly);
        }
        offset += items * item_size;
      }
      if (e == layout.vertex_el) {
        const Eigen::Vector3d p = PlyPoint(layout, values);
        ATC_THROW_UNLESS(p.allFinite(), name << ": vertex " << r << " (byte offset "
                                             << record_offset << ") has a NaN or Inf coordinate");
        soup.points.push_back(p);
      }
    }
  }
  return soup;
}

}  // namespace

PolygonSoup ReadPlySoup(std::string_view bytes, const std::string& name) {
  const PlyHeader header = ParsePlyHeader(bytes, name);
  const PlyLayout layout = FindPlyLayout(header.elements, name);
  return header.format == PlyFormat::kAscii ? ReadPlyAsciiData(bytes, header, layout, name)
                                            : ReadPlyBinaryData(bytes, header, layout, name);
}

}  // namespace atc::geometry::internal
