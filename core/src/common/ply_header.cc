#include "atc/common/ply_header.h"

#include <algorithm>
#include <bit>
#include <charconv>

#include "atc/common/error.h"
#include "atc/common/text_tokens.h"

namespace atc {
namespace {

// At most 40 characters of a token in a message (a binary file read as a
// header would otherwise be printed whole).
std::string_view Cut(std::string_view token) { return token.substr(0, 40); }

// The whole token as a decimal count in [0, kMaxPlyElementCount], with an
// optional leading '+'.
bool ParseCount(std::string_view token, std::uint64_t* count) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty() || token.front() == '-') return false;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), *count);
  return ec == std::errc() && ptr == token.data() + token.size() && *count <= kMaxPlyElementCount;
}

// The text after the keyword of a comment or obj_info line.
std::string TextAfter(std::string_view line, std::string_view keyword) {
  std::string_view rest = line.substr(line.find(keyword) + keyword.size());
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (!rest.empty() && blank(rest.front())) rest.remove_prefix(1);
  while (!rest.empty() && blank(rest.back())) rest.remove_suffix(1);
  return std::string(rest);
}

}  // namespace

const PlyElement* PlyHeader::FindElement(std::string_view name) const {
  for (const PlyElement& e : elements) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

PlyHeader ParsePlyHeader(std::string_view bytes, const std::string& source) {
  std::size_t pos = 0;
  int line_no = 0;
  // The next line without its '\n'; false at the end of the bytes.
  const auto next_line = [&](std::string_view* line) {
    if (pos >= bytes.size()) return false;
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) eol = bytes.size();
    *line = bytes.substr(pos, eol - pos);
    pos = std::min(eol + 1, bytes.size());
    ++line_no;
    return true;
  };
  std::string_view line;
  const bool has_line = next_line(&line);
  if (has_line && !line.empty() && line.back() == '\r') line.remove_suffix(1);
  ATC_THROW_UNLESS(has_line && line == "ply", source << ":1: not a PLY file (no 'ply' magic)");

  PlyHeader header;
  bool has_format = false;
  bool ended = false;
  while (!ended && next_line(&line)) {
    const std::vector<std::string_view> tok = SplitBlanks(line);
    if (tok.empty()) continue;
    const std::string at = source + ":" + std::to_string(line_no) + ": ";
    const std::string_view key = tok[0];
    if (key == "comment") {
      header.comments.push_back(TextAfter(line, key));
    } else if (key == "obj_info") {
      header.obj_info.push_back(TextAfter(line, key));
    } else if (key == "end_header") {
      ended = true;
      header.end_header_line = line_no;
      header.data_offset = pos;
    } else if (key == "format") {
      ATC_THROW_UNLESS(!has_format, at << "a second format line");
      ATC_THROW_UNLESS(tok.size() == 3, at << "malformed format line");
      if (tok[1] == "ascii") {
        header.format = PlyFormat::kAscii;
      } else if (tok[1] == "binary_little_endian") {
        header.format = PlyFormat::kBinaryLittleEndian;
      } else if (tok[1] == "binary_big_endian") {
        header.format = PlyFormat::kBinaryBigEndian;
      } else {
        ATC_THROW_UNLESS(false, at << "unknown PLY format '" << Cut(tok[1]) << "'");
      }
      ATC_THROW_UNLESS(tok[2] == "1.0", at << "unsupported PLY version '" << Cut(tok[2]) << "'");
      has_format = true;
    } else if (key == "element") {
      ATC_THROW_UNLESS(tok.size() == 3,
                       at << "malformed element line (expected 'element <name> <count>')");
      PlyElement element;
      ATC_THROW_UNLESS(ParseCount(tok[2], &element.count),
                       at << "bad element count '" << Cut(tok[2])
                          << "' (expected an integer in [0, " << kMaxPlyElementCount << "])");
      element.name = std::string(tok[1]);
      element.line = line_no;
      header.elements.push_back(std::move(element));
    } else if (key == "property") {
      ATC_THROW_UNLESS(!header.elements.empty(), at << "property before any element");
      PlyProperty prop;
      prop.line = line_no;
      if (tok.size() == 5 && tok[1] == "list") {
        const auto count_type = ParsePlyType(tok[2]);
        const auto item_type = ParsePlyType(tok[3]);
        ATC_THROW_UNLESS(count_type && item_type,
                         at << "unknown list types '" << Cut(tok[2]) << " " << Cut(tok[3]) << "'");
        // A float length would reach a float-to-integer conversion out of range.
        ATC_THROW_UNLESS(IsPlyIntegerType(*count_type),
                         at << "list length type '" << tok[2] << "' is not an integer type");
        prop.name = std::string(tok[4]);
        prop.type = *item_type;
        prop.is_list = true;
        prop.count_type = *count_type;
      } else {
        ATC_THROW_UNLESS(tok.size() == 3, at << "malformed property line");
        const auto type = ParsePlyType(tok[1]);
        ATC_THROW_UNLESS(type, at << "unknown property type '" << Cut(tok[1]) << "'");
        prop.name = std::string(tok[2]);
        prop.type = *type;
      }
      header.elements.back().properties.push_back(std::move(prop));
    } else {
      ATC_THROW_UNLESS(false, at << "unknown header keyword '" << Cut(key) << "'");
    }
  }
  ATC_THROW_UNLESS(ended, source << ": PLY header has no end_header");
  ATC_THROW_UNLESS(has_format, source << ": PLY header has no format line");
  return header;
}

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

bool IsPlyIntegerType(PlyType type) noexcept {
  return type != PlyType::kFloat32 && type != PlyType::kFloat64;
}

std::string_view ToString(PlyFormat format) noexcept {
  switch (format) {
    case PlyFormat::kAscii:
      return "ascii";
    case PlyFormat::kBinaryLittleEndian:
      return "binary_little_endian";
    case PlyFormat::kBinaryBigEndian:
      return "binary_big_endian";
  }
  return "unknown";
}

bool PlyNeedsByteSwap(PlyFormat format) noexcept {
  if (format == PlyFormat::kAscii) return false;
  return (format == PlyFormat::kBinaryBigEndian) != (std::endian::native == std::endian::big);
}

}  // namespace atc
