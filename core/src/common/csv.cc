#include "atc/common/csv.h"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "atc/common/error.h"
#include "atc/common/file_io.h"

namespace atc {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// Splits on ';', tab or ',' (in that order of preference) when present,
// otherwise on runs of blanks. A semicolon wins because spreadsheets in
// locales with a decimal comma write "1,5;2,25;3": split on ',' that line
// would only say "wrong field count"; split on ';' it names the number.
std::vector<std::string_view> SplitFields(std::string_view line) {
  std::vector<std::string_view> out;
  char delim = 0;
  for (char c : {';', '\t', ','}) {
    if (line.find(c) != std::string_view::npos) {
      delim = c;
      break;
    }
  }
  if (delim != 0) {
    std::size_t start = 0;
    for (std::size_t i = 0; i <= line.size(); ++i) {
      if (i == line.size() || line[i] == delim) {
        out.push_back(Trim(line.substr(start, i - start)));
        start = i + 1;
      }
    }
    return out;
  }
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\r')) ++i;
    if (i >= line.size()) break;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\r') ++j;
    out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

// Accepts what strtod accepts for finite numbers plus nan/inf spellings; the
// whole field must be consumed.
bool ParseNumber(std::string_view field, double* value) {
  if (field.empty()) return false;
  const char* begin = field.data();
  const char* end = field.data() + field.size();
  if (*begin == '+') ++begin;
  auto [ptr, ec] = std::from_chars(begin, end, *value);
  return ec == std::errc() && ptr == end;
}

constexpr const char* kDecimalCommaFix =
    "numbers need a decimal point (export with '.' as the decimal separator, or replace ',' by "
    "'.' when ';' or tabs separate the fields)";

// "1,5" or "-0,25": a number written with a decimal comma.
bool IsDecimalCommaNumber(std::string_view field) {
  const std::size_t comma = field.find(',');
  if (comma == std::string_view::npos || field.find(',', comma + 1) != std::string_view::npos) {
    return false;
  }
  std::string dotted(field);
  dotted[comma] = '.';
  double v = 0;
  return ParseNumber(dotted, &v);
}

}  // namespace

std::optional<std::size_t> NumericTable::FindColumn(std::string_view name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return i;
  }
  return std::nullopt;
}

namespace {

// The first line with content: a header (returns true) or, when every field
// is a number, the first data row, whose width then names the columns c0, c1...
bool ReadFirstLine(const std::vector<std::string_view>& fields, int line_no,
                   const std::string& source_name, const NumericTableOptions& options,
                   NumericTable* table) {
  bool all_numeric = true;
  double dummy = 0;
  bool numeric_or_comma = true;
  std::size_t first_comma = fields.size();
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const bool number = ParseNumber(fields[i], &dummy);
    const bool comma = !number && IsDecimalCommaNumber(fields[i]);
    all_numeric = all_numeric && number;
    numeric_or_comma = numeric_or_comma && (number || comma);
    if (comma && first_comma == fields.size()) first_comma = i;
  }
  // "1,5;2;3" as the first line is data with decimal commas, not a header.
  ATC_THROW_UNLESS(!numeric_or_comma || first_comma == fields.size(),
                   source_name << ":" << line_no << ": field " << (first_comma + 1) << " '"
                               << std::string(fields[first_comma]) << "' has a decimal comma; "
                               << kDecimalCommaFix);
  if (!all_numeric) {
    table->had_header = true;
    for (auto f : fields) {
      ATC_THROW_UNLESS(!f.empty(), source_name << ":" << line_no << ": empty column name");
      table->columns.emplace_back(f);
    }
    table->num_columns = fields.size();
    for (const auto& req : options.required_columns) {
      ATC_THROW_UNLESS(table->FindColumn(req).has_value(), source_name << ":" << line_no
                                                                       << ": missing column '"
                                                                       << req << "' in header");
    }
    return true;
  }
  ATC_THROW_UNLESS(options.required_columns.empty(),
                   source_name << ":" << line_no << ": expected a header line naming "
                               << options.required_columns.front() << ", ...");
  table->num_columns = fields.size();
  for (std::size_t i = 0; i < fields.size(); ++i) {
    std::string name = "c";
    name += std::to_string(i);
    table->columns.push_back(std::move(name));
  }
  ATC_THROW_UNLESS(table->num_columns >= options.min_columns,
                   source_name << ":" << line_no << ": expected at least " << options.min_columns
                               << " columns, found " << table->num_columns);
  return false;
}

// One data row: as many fields as columns, each a number (a decimal comma is
// explained); a row with NaN or Inf is skipped when the options allow it.
void AppendRow(const std::vector<std::string_view>& fields, int line_no,
               const std::string& source_name, const NumericTableOptions& options,
               std::vector<double>* row, NumericTable* table) {
  ATC_THROW_UNLESS(fields.size() == table->num_columns,
                   source_name << ":" << line_no << ": expected " << table->num_columns
                               << " fields, found " << fields.size());
  row->clear();
  bool finite = true;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    double v = 0;
    ATC_THROW_UNLESS(ParseNumber(fields[i], &v) || !IsDecimalCommaNumber(fields[i]),
                     source_name << ":" << line_no << ": field " << (i + 1) << " ("
                                 << table->columns[i] << ") '" << std::string(fields[i])
                                 << "' has a decimal comma; " << kDecimalCommaFix);
    ATC_THROW_UNLESS(ParseNumber(fields[i], &v),
                     source_name << ":" << line_no << ": field " << (i + 1) << " ("
                                 << table->columns[i] << ") is not a number: '"
                                 << std::string(fields[i].substr(0, 40)) << "'");
    finite = finite && std::isfinite(v);
    row->push_back(v);
  }
  if (!finite) {
    ATC_THROW_UNLESS(options.skip_non_finite_rows,
                     source_name << ":" << line_no << ": non-finite value (NaN or Inf)");
    table->skipped_lines.push_back(line_no);
  } else {
    table->values.insert(table->values.end(), row->begin(), row->end());
    table->line_numbers.push_back(line_no);
  }
}

}  // namespace

NumericTable ParseNumericTable(std::string_view text, const std::string& source_name,
                               const NumericTableOptions& options) {
  NumericTable table;
  bool first_content = true;
  int line_no = 0;
  std::size_t pos = 0;
  std::vector<double> row;
  // A UTF-8 byte order mark, as spreadsheets write it ("CSV UTF-8"), is not
  // part of the first column's name.
  if (text.substr(0, 3) == "\xEF\xBB\xBF") pos = 3;
  while (pos <= text.size()) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string_view line = Trim(text.substr(pos, eol - pos));
    ++line_no;
    pos = eol + 1;
    if (line.empty() || line.front() == '#' || line.substr(0, 2) == "//") {
      if (eol == text.size()) break;
      continue;
    }
    ATC_THROW_UNLESS(line.find('\0') == std::string_view::npos,
                     source_name << ":" << line_no << ": binary data in a text table");
    const std::vector<std::string_view> fields = SplitFields(line);
    if (first_content) {
      first_content = false;
      if (ReadFirstLine(fields, line_no, source_name, options, &table)) {
        if (eol == text.size()) break;
        continue;  // A header.
      }
    }
    AppendRow(fields, line_no, source_name, options, &row, &table);
    if (eol == text.size()) break;
  }
  ATC_THROW_UNLESS(!first_content, source_name << ": no data (empty table)");
  return table;
}

NumericTable ReadNumericTable(const std::filesystem::path& path,
                              const NumericTableOptions& options) {
  return ParseNumericTable(ReadFileToString(path), path.string(), options);
}

std::string FormatDouble(double value, int significant_digits) {
  char buf[64];
  // Shortest representation that round-trips when asked for 17 digits.
  if (significant_digits >= 17) {
    auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), value);
    if (ec == std::errc()) return std::string(buf, ptr);
  }
  std::snprintf(buf, sizeof(buf), "%.*g", significant_digits, value);
  return buf;
}

}  // namespace atc
