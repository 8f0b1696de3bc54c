// PCD: binary and binary_compressed through PCL, ascii decoded here (see
// ReadPcdAscii); the header is checked here first. x, y, z of any
// PCL datatype decoded to double.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/common/text_tokens.h"

#include "cloud_io/cloud_io_internal.h"

namespace atc::eval::internal {
namespace {

double ReadField(const std::uint8_t* p, std::uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8: {
      std::int8_t v;
      std::memcpy(&v, p, 1);
      return v;
    }
    case pcl::PCLPointField::UINT8:
      return *p;
    case pcl::PCLPointField::INT16: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case pcl::PCLPointField::UINT16: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case pcl::PCLPointField::INT32: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::UINT32: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::FLOAT32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::FLOAT64: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
    default:
      return 0;
  }
}

std::size_t FieldSize(std::uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8:
    case pcl::PCLPointField::UINT8:
      return 1;
    case pcl::PCLPointField::INT16:
    case pcl::PCLPointField::UINT16:
      return 2;
    case pcl::PCLPointField::INT32:
    case pcl::PCLPointField::UINT32:
    case pcl::PCLPointField::FLOAT32:
      return 4;
    case pcl::PCLPointField::FLOAT64:
      return 8;
    default:
      return 0;
  }
}

// PCL's console messages would break the CLI's one-line errors; our own
// messages replace them.
class QuietPcl {
 public:
  QuietPcl() : level_(pcl::console::getVerbosityLevel()) {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  }
  ~QuietPcl() { pcl::console::setVerbosityLevel(level_); }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;

 private:
  pcl::console::VERBOSITY_LEVEL level_;
};

// What the header of a PCD file promises, checked by CheckPcdHeader before
// PCL sees the file. PCL 1.13's PCDReader trusts its input: an empty file
// dereferences a null pointer (tests/fuzz/regressions/cloud_pcd), and the
// header's POINTS x SIZE x COUNT is allocated before any data is read.
struct PcdHeader {
  enum class Data { kAscii, kBinary, kBinaryCompressed };
  std::size_t num_fields{0};
  std::size_t values_per_point{0};  ///< Sum of COUNT (values per ascii line).
  std::size_t point_step{0};        ///< Sum of SIZE x COUNT, bytes.
  std::uint64_t points{0};
  Data data{Data::kAscii};
  int body_first_line{0};               ///< 1-based line of the first data line.
  std::string_view body;                ///< Everything after the DATA line.
  std::vector<std::string_view> names;  ///< FIELDS, as views into the file's bytes.
  std::vector<std::uint64_t> counts;    ///< COUNT per field (1 when absent).
};

// Bounds that no real cloud reaches but that keep every product below in range.
constexpr std::size_t kMaxPcdFields = 4096;
constexpr std::uint64_t kMaxPcdCount = 1u << 20;
constexpr std::size_t kMaxPcdPointStep = 1u << 24;
constexpr std::uint64_t kMaxPcdPoints = 0x7fffffff;  // PCL counts points in an int.
// LZF emits at most 264 bytes per 3 input bytes (a long back reference).
constexpr std::uint64_t kMaxLzfExpansion = 88;

bool ParseUnsigned(std::string_view token, std::uint64_t* value) {
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), *value);
  return ec == std::errc() && ptr == token.data() + token.size();
}

// A token for an error message: bytes outside printable ASCII become '?', so
// binary junk cannot break the one-line error.
std::string Printable(std::string_view token) {
  std::string out(token);
  for (char& ch : out) {
    if (ch < 0x20 || ch > 0x7E) ch = '?';
  }
  return out;
}

// PCL 1.13's PCDReader::readHeader does not stop at DATA: it goes on reading
// lines, skipping empty ones, and takes every line whose first word starts with
// '#' or a header keyword as part of the header, until another line. So a data
// section starting "POINTS 999999999999" made PCL allocate that many points,
// "FIELDS a b c" renamed the fields, and a bare "DATA" threw
// std::out_of_range. This finds the first such line after DATA (its 1-based
// number), or 0; PCL's first word is read by operator>>, so it skips any
// leading isspace.
int FirstBodyLineTakenAsHeader(std::string_view body, int first_line) {
  static constexpr std::string_view kPrefixes[] = {"#",      "VERSION",   "FIELDS", "COLUMNS",
                                                   "SIZE",   "TYPE",      "COUNT",  "WIDTH",
                                                   "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  const auto space = [](char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\v' || c == '\f' || c == '\r';
  };
  std::size_t pos = 0;
  int line_no = first_line;
  while (pos < body.size()) {
    std::size_t eol = body.find('\n', pos);
    if (eol == std::string_view::npos) eol = body.size();
    const std::string_view line = body.substr(pos, eol - pos);
    pos = eol + 1;
    if (!line.empty()) {
      std::size_t i = 0;
      while (i < line.size() && space(line[i])) ++i;
      const std::string_view word = line.substr(i);
      bool header = false;
      for (std::string_view k : kPrefixes) header = header || word.starts_with(k);
      if (!header) return 0;
      if (!word.starts_with("#")) return line_no;
    }
    ++line_no;
  }
  return 0;
}

// One header line: its keyword, its values tok[1..n], and the "path:line: "
// prefix of its messages.
struct PcdLine {
  const std::vector<std::string_view>& tok;
  std::string_view key;
  std::size_t n;
  std::string at;
};

// The header as read so far, line by line.
struct PcdHeaderState {
  PcdHeader h;
  std::vector<std::uint64_t> sizes, counts;
  std::vector<char> types;
  std::optional<std::uint64_t> width, height, points;
  bool have_fields = false, have_data = false;
};

// SIZE and COUNT: one non-negative integer per field, once.
void ReadPcdList(const PcdLine& l, const PcdHeaderState& s, std::vector<std::uint64_t>* out) {
  ATC_THROW_UNLESS(s.have_fields, l.at << l.key << " before FIELDS");
  ATC_THROW_UNLESS(out->empty(), l.at << "a second " << l.key << " line");
  ATC_THROW_UNLESS(l.n == s.h.num_fields, l.at << l.key << " has " << l.n << " values for "
                                               << s.h.num_fields << " FIELDS");
  for (std::size_t i = 1; i <= l.n; ++i) {
    std::uint64_t v = 0;
    ATC_THROW_UNLESS(ParseUnsigned(l.tok[i], &v), l.at << l.key << " value '"
                                                       << Printable(l.tok[i].substr(0, 40))
                                                       << "' is not a non-negative integer");
    out->push_back(v);
  }
}

// WIDTH, HEIGHT and POINTS: one non-negative integer, once.
void ReadPcdNumber(const PcdLine& l, std::optional<std::uint64_t>* out) {
  ATC_THROW_UNLESS(!out->has_value(), l.at << "a second " << l.key << " line");
  std::uint64_t v = 0;
  ATC_THROW_UNLESS(l.n == 1 && ParseUnsigned(l.tok[1], &v),
                   l.at << l.key << " needs one non-negative integer");
  *out = v;
}

// TYPE: one letter per field that agrees with the field's SIZE.
void ReadPcdTypes(const PcdLine& l, PcdHeaderState* s) {
  ATC_THROW_UNLESS(s->have_fields && !s->sizes.empty(), l.at << "TYPE before FIELDS and SIZE");
  ATC_THROW_UNLESS(s->types.empty(), l.at << "a second TYPE line");
  ATC_THROW_UNLESS(l.n == s->h.num_fields,
                   l.at << "TYPE has " << l.n << " values for " << s->h.num_fields << " FIELDS");
  for (std::size_t i = 0; i < l.n; ++i) {
    const std::string_view t = l.tok[i + 1];
    const char c = t.size() == 1 ? t[0] : '?';
    const std::uint64_t z = s->sizes[i];
    const bool ok = (c == 'F' && (z == 4 || z == 8)) ||
                    ((c == 'I' || c == 'U') && (z == 1 || z == 2 || z == 4 || z == 8)) ||
                    (c == 'B' && z == 1);
    ATC_THROW_UNLESS(ok, l.at << "field " << (i + 1) << ": TYPE '" << Printable(t.substr(0, 40))
                              << "' with SIZE " << z << " (expected F 4|8, I or U 1|2|4|8, B 1)");
    s->types.push_back(c);
  }
}

// DATA: the encoding, and the body that follows the line (`rest`, which
// starts at line `next_line`).
void ReadPcdData(const PcdLine& l, std::string_view rest, int next_line, const std::string& path,
                 PcdHeaderState* s) {
  ATC_THROW_UNLESS(l.n == 1, l.at << "DATA needs one of ascii, binary, binary_compressed");
  PcdHeader& h = s->h;
  if (l.tok[1] == "ascii") {
    h.data = PcdHeader::Data::kAscii;
  } else if (l.tok[1] == "binary") {
    h.data = PcdHeader::Data::kBinary;
  } else if (l.tok[1] == "binary_compressed") {
    h.data = PcdHeader::Data::kBinaryCompressed;
  } else {
    ATC_THROW_UNLESS(false, l.at << "unknown DATA '" << Printable(l.tok[1].substr(0, 40))
                                 << "' (expected ascii, binary, binary_compressed)");
  }
  s->have_data = true;
  h.body_first_line = next_line;
  h.body = rest;
  const int taken = FirstBodyLineTakenAsHeader(h.body, h.body_first_line);
  ATC_THROW_UNLESS(taken == 0, path << ":" << taken
                                    << ": data line starts with a PCD header keyword (PCL "
                                       "would read it as part of the header)");
}

// One non-comment header line, by its keyword.
void ReadPcdHeaderLine(const PcdLine& l, std::string_view rest, int next_line,
                       const std::string& path, PcdHeaderState* s) {
  if (l.key == "VERSION") {
    return;
  } else if (l.key == "FIELDS") {
    ATC_THROW_UNLESS(!s->have_fields, l.at << "a second FIELDS line");
    ATC_THROW_UNLESS(l.n >= 1 && l.n <= kMaxPcdFields,
                     l.at << "FIELDS needs 1 to " << kMaxPcdFields << " names");
    s->have_fields = true;
    s->h.num_fields = l.n;
    s->h.names.assign(l.tok.begin() + 1, l.tok.end());
  } else if (l.key == "SIZE") {
    ReadPcdList(l, *s, &s->sizes);
  } else if (l.key == "TYPE") {
    ReadPcdTypes(l, s);
  } else if (l.key == "COUNT") {
    ReadPcdList(l, *s, &s->counts);
    for (std::uint64_t c : s->counts) {
      ATC_THROW_UNLESS(c >= 1 && c <= kMaxPcdCount,
                       l.at << "COUNT " << c << " out of range [1, " << kMaxPcdCount << "]");
    }
  } else if (l.key == "WIDTH") {
    ReadPcdNumber(l, &s->width);
  } else if (l.key == "HEIGHT") {
    ReadPcdNumber(l, &s->height);
  } else if (l.key == "POINTS") {
    ReadPcdNumber(l, &s->points);
  } else if (l.key == "VIEWPOINT") {
    ATC_THROW_UNLESS(l.n == 7, l.at << "VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz)");
    for (std::size_t i = 1; i <= l.n; ++i) {
      double v = 0;
      ATC_THROW_UNLESS(ParseDoubleToken(l.tok[i], &v) && std::isfinite(v),
                       l.at << "VIEWPOINT value '" << Printable(l.tok[i].substr(0, 40))
                            << "' is not a finite number");
    }
  } else if (l.key == "DATA") {
    ReadPcdData(l, rest, next_line, path, s);
  } else {
    ATC_THROW_UNLESS(
        false, l.at << "unknown PCD header keyword '" << Printable(l.key.substr(0, 40)) << "'");
  }
}

// The header as a whole: every required line, the point size, and WIDTH x
// HEIGHT = POINTS within PCL's range.
void CheckPcdHeaderComplete(const std::string& path, PcdHeaderState* s) {
  PcdHeader& h = s->h;
  ATC_THROW_UNLESS(s->have_data, path << ": not a PCD file (no DATA line)");
  ATC_THROW_UNLESS(s->have_fields && !s->sizes.empty() && !s->types.empty(),
                   path << ": PCD header lacks FIELDS, SIZE or TYPE");
  ATC_THROW_UNLESS(s->width.has_value() && s->points.has_value(),
                   path << ": PCD header lacks WIDTH or POINTS");
  if (s->counts.empty()) s->counts.assign(h.num_fields, 1);
  h.counts = s->counts;
  for (std::size_t i = 0; i < h.num_fields; ++i) {
    h.values_per_point += s->counts[i];
    h.point_step += s->sizes[i] * s->counts[i];
    ATC_THROW_UNLESS(h.point_step <= kMaxPcdPointStep,
                     path << ": PCD point larger than " << kMaxPcdPointStep << " bytes");
  }
  const std::uint64_t w = *s->width;
  const std::uint64_t ht = s->height.value_or(1);
  h.points = *s->points;
  ATC_THROW_UNLESS(h.points >= 1 && h.points <= kMaxPcdPoints,
                   path << ": POINTS " << h.points << " out of range [1, " << kMaxPcdPoints << "]");
  ATC_THROW_UNLESS(w >= 1 && ht >= 1 && w <= h.points && ht <= h.points && w * ht == h.points,
                   path << ": WIDTH " << w << " x HEIGHT " << ht << " != POINTS " << h.points);
}

// A binary body must hold POINTS points; a compressed one must be able to.
void CheckPcdBinarySize(const PcdHeader& h, const std::string& path) {
  const std::uint64_t data_bytes = h.points * h.point_step;  // < 2^31 * 2^24: no overflow.
  if (h.data == PcdHeader::Data::kBinary) {
    ATC_THROW_UNLESS(h.body.size() >= data_bytes, path << ": binary data of " << h.body.size()
                                                       << " bytes, the header needs " << data_bytes
                                                       << " (POINTS x point size)");
  } else if (h.data == PcdHeader::Data::kBinaryCompressed) {
    ATC_THROW_UNLESS(h.body.size() >= 8, path << ": binary_compressed data lacks its sizes");
    std::uint32_t sz[2];
    std::memcpy(sz, h.body.data(), sizeof(sz));
    const std::uint64_t compressed = sz[0], uncompressed = sz[1];
    ATC_THROW_UNLESS(compressed <= h.body.size() - 8,
                     path << ": binary_compressed size " << compressed << " exceeds the "
                          << (h.body.size() - 8) << " bytes in the file");
    ATC_THROW_UNLESS(uncompressed == data_bytes,
                     path << ": binary_compressed uncompressed size " << uncompressed
                          << " != POINTS x point size = " << data_bytes);
    ATC_THROW_UNLESS(uncompressed <= kMaxLzfExpansion * compressed,
                     path << ": binary_compressed size " << compressed << " cannot decompress to "
                          << uncompressed << " bytes");
  }
}

// Validates the header lines (VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH,
// HEIGHT, VIEWPOINT, POINTS, DATA; '#' comments) and that the data section
// can hold POINTS points.
PcdHeader CheckPcdHeader(std::string_view bytes, const std::string& path) {
  PcdHeaderState s;
  std::size_t pos = 0;
  int line_no = 0;
  while (pos < bytes.size() && !s.have_data) {
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) eol = bytes.size();
    const std::string_view line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    const std::vector<std::string_view> tok = SplitBlanks(line);
    // PCL skips empty lines but ends its header at a line of blanks alone,
    // before the fields it would need (and then dereferences a null pointer).
    ATC_THROW_UNLESS(line.empty() || !tok.empty(),
                     path << ":" << line_no
                          << ": a header line of blanks only (PCL would end the header there)");
    if (tok.empty() || tok[0].front() == '#') continue;
    const PcdLine l{tok, tok[0], tok.size() - 1, path + ":" + std::to_string(line_no) + ": "};
    const std::string_view rest = pos < bytes.size() ? bytes.substr(pos) : std::string_view{};
    ReadPcdHeaderLine(l, rest, line_no + 1, path, &s);
  }
  CheckPcdHeaderComplete(path, &s);
  CheckPcdBinarySize(s.h, path);
  return s.h;
}

// The ascii data section, decoded here rather than by PCL: PCL 1.13 maps a
// malformed number to 0, pads a short line with zeros, counts a comment or a
// line of blanks as a point of zeros (and then drops the last real point),
// and splits "1,2,3" into one value, all with a warning only. Here every
// non-empty line up to the POINTS-th is a point of FIELDS x COUNT numbers
// separated by blanks, or an error naming its line; values are read as
// written, in double, whatever the field's TYPE.
PointCloud ReadPcdAscii(const PcdHeader& header, const std::string& path,
                        const CloudReadOptions& options) {
  static constexpr std::string_view kAxes[3] = {"x", "y", "z"};
  std::size_t column[3] = {0, 0, 0};
  bool found[3] = {false, false, false};
  std::size_t offset = 0;
  for (std::size_t k = 0; k < header.num_fields; ++k) {
    for (int a = 0; a < 3; ++a) {
      if (header.names[k] != kAxes[a]) continue;
      ATC_THROW_UNLESS(header.counts[k] == 1, path << ": PCD field '" << header.names[k]
                                                   << "' has COUNT " << header.counts[k]
                                                   << " (expected 1)");
      column[a] = offset;
      found[a] = true;
    }
    offset += header.counts[k];
  }
  ATC_THROW_UNLESS(found[0] && found[1] && found[2], path << ": PCD has no x, y and z fields");

  const double scale = UnitScale(options.unit.value_or(LengthUnit::kMillimetre));
  const std::size_t n = static_cast<std::size_t>(header.points);
  std::vector<Eigen::Vector3d> points;
  PointCloud cloud;
  cloud.format = "pcd";
  std::size_t read = 0;
  std::size_t pos = 0;
  int line_no = header.body_first_line - 1;
  const std::string_view body = header.body;
  while (pos < body.size()) {
    std::size_t eol = body.find('\n', pos);
    if (eol == std::string_view::npos) eol = body.size();
    const std::string_view line = body.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (line.empty()) continue;  // PCL skips exactly these.
    // Only built for a message (ATC_THROW_UNLESS evaluates it on failure).
    const auto at = [&] { return path + ":" + std::to_string(line_no) + ": "; };
    ATC_THROW_UNLESS(read < n, at() << "more data lines than the header's " << n << " points");
    const std::vector<std::string_view> tok = SplitBlanks(line);
    ATC_THROW_UNLESS(tok.size() == header.values_per_point,
                     at() << "expected " << header.values_per_point
                          << " values per point (FIELDS x COUNT) separated by blanks, found "
                          << tok.size());
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (std::size_t c = 0; c < tok.size(); ++c) {
      double v = 0;
      ATC_THROW_UNLESS(ParseDoubleToken(tok[c], &v), at() << "value " << (c + 1) << " '"
                                                          << Printable(tok[c].substr(0, 40))
                                                          << "' is not a number");
      for (int a = 0; a < 3; ++a) {
        if (c == column[a]) p(a) = v;
      }
    }
    if (!p.allFinite()) {
      ATC_THROW_UNLESS(options.skip_non_finite,
                       at() << "point " << read
                            << " has a non-finite coordinate (skip_non_finite / --skip-nan drops "
                               "such points)");
      cloud.skipped.push_back("line " + std::to_string(line_no));
    } else {
      points.push_back(scale * p);
    }
    ++read;
  }
  ATC_THROW_UNLESS(read == n,
                   path << ": " << read << " data lines, the header says " << n << " points");
  cloud.points_mm.resize(3, static_cast<Eigen::Index>(points.size()));
  for (std::size_t i = 0; i < points.size(); ++i) {
    cloud.points_mm.col(static_cast<Eigen::Index>(i)) = points[i];
  }
  return cloud;
}

}  // namespace

PointCloud ReadPcdCloud(const std::string& path, const CloudReadOptions& options) {
  const std::string bytes = ReadFileToString(path);
  const PcdHeader header = CheckPcdHeader(bytes, path);
  const std::size_t n = static_cast<std::size_t>(header.points);

  if (header.data == PcdHeader::Data::kAscii) return ReadPcdAscii(header, path, options);

  pcl::PCLPointCloud2 blob;
  int rc = 0;
  {
    QuietPcl quiet;
    pcl::PCDReader reader;
    rc = reader.read(path, blob);
  }
  ATC_THROW_UNLESS(rc == 0, path << ": PCL could not read the PCD file (code " << rc
                                 << "): malformed header, or fewer data than POINTS says");
  ATC_THROW_UNLESS(static_cast<std::size_t>(blob.width) * blob.height == n,
                   path << ": PCL read " << blob.width << " x " << blob.height
                        << " points, the header says " << n);

  int xyz[3] = {-1, -1, -1};
  for (std::size_t k = 0; k < blob.fields.size(); ++k) {
    const auto& f = blob.fields[k];
    for (int a = 0; a < 3; ++a) {
      if (f.name == std::string(1, static_cast<char>('x' + a))) xyz[a] = static_cast<int>(k);
    }
  }
  ATC_THROW_UNLESS(xyz[0] >= 0 && xyz[1] >= 0 && xyz[2] >= 0,
                   path << ": PCD has no x, y and z fields");
  for (int a : xyz) {
    const auto& f = blob.fields[a];
    ATC_THROW_UNLESS(FieldSize(f.datatype) > 0 && f.count == 1,
                     path << ": PCD field '" << f.name << "' has an unsupported type or count");
    ATC_THROW_UNLESS(static_cast<std::size_t>(f.offset) + FieldSize(f.datatype) <= blob.point_step,
                     path << ": PCD field '" << f.name << "' lies outside the point");
  }
  ATC_THROW_UNLESS(blob.point_step > 0 && blob.data.size() / blob.point_step >= n,
                   path << ": PCD data shorter than WIDTH x HEIGHT points");

  PointCloud cloud;
  cloud.format = "pcd";
  cloud.points_mm.resize(3, static_cast<Eigen::Index>(n));
  const double scale = UnitScale(options.unit.value_or(LengthUnit::kMillimetre));
  Eigen::Index kept = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* base = blob.data.data() + i * blob.point_step;
    Eigen::Vector3d p;
    for (int a = 0; a < 3; ++a) {
      const auto& f = blob.fields[xyz[a]];
      p(a) = ReadField(base + f.offset, f.datatype);
    }
    if (!p.allFinite()) {
      ATC_THROW_UNLESS(options.skip_non_finite,
                       path << ": point " << i
                            << " has a non-finite coordinate (skip_non_finite / --skip-nan "
                               "drops such points)");
      cloud.skipped.push_back("point " + std::to_string(i));
      continue;
    }
    cloud.points_mm.col(kept++) = scale * p;
  }
  cloud.points_mm.conservativeResize(3, kept);
  return cloud;
}

}  // namespace atc::eval::internal
