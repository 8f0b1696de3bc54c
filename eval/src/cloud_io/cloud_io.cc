#include "atc/eval/cloud_io.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <optional>

#include "atc/common/csv.h"
#include "atc/common/error.h"
#include "atc/common/file_io.h"

#include "cloud_io/cloud_io_internal.h"

namespace atc::eval {
namespace {

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Lower-cased column name without quotes and blanks at either end.
std::string CleanName(std::string_view column) {
  std::string name = Lower(column);
  name.erase(std::remove(name.begin(), name.end(), '"'), name.end());
  while (!name.empty() && name.back() == ' ') name.pop_back();
  return name;
}

// "x", "X", "x_mm", "X [mm]", "x(mm)", "\"x\"" name coordinate x.
bool NamesAxis(std::string_view column, char axis) {
  const std::string name = CleanName(column);
  if (name.empty() || name[0] != axis) return false;
  if (name.size() == 1) return true;
  const char next = name[1];
  return next == '_' || next == ' ' || next == '[' || next == '(';
}

// The unit a coordinate column's name states: "x_mm", "x [m]", "x(mm)" ->
// "mm" / "m"; "" when it states none ("x", "x_world" is no unit either).
std::string UnitInName(std::string_view column) {
  std::string rest = CleanName(column).substr(1);
  std::string unit;
  for (char c : rest) {
    if (c == '_' || c == ' ' || c == '[' || c == ']' || c == '(' || c == ')') continue;
    unit += c;
  }
  return unit;
}

// Units a header may state; anything else is not read as a unit unless it is
// a length unit this reader cannot convert (then the file is refused rather
// than read as millimetres).
bool IsOtherLengthUnit(const std::string& u) {
  return u == "cm" || u == "um" || u == "\xc2\xb5m" || u == "in" || u == "inch" || u == "dm" ||
         u == "ft";
}

// The unit of a text cloud: the header's (x, y and z must agree), checked
// against an explicit option.
LengthUnit ResolveTextUnit(const NumericTable& table, const std::size_t col[3],
                           const std::string& source_name, const CloudReadOptions& options,
                           std::string* unit_source) {
  std::optional<LengthUnit> header_unit;
  std::string header_column;
  for (int a = 0; a < 3 && table.had_header; ++a) {
    const std::string& column = table.columns[col[a]];
    const std::string u = UnitInName(column);
    ATC_THROW_UNLESS(!IsOtherLengthUnit(u),
                     source_name << ": header '" << column << "' gives the unit '" << u
                                 << "'; only mm and m are read (convert the file, or rename "
                                    "the columns x_mm, y_mm, z_mm)");
    std::optional<LengthUnit> unit;
    if (u == "mm") unit = LengthUnit::kMillimetre;
    if (u == "m") unit = LengthUnit::kMetre;
    if (!unit) continue;
    ATC_THROW_UNLESS(!header_unit || *header_unit == *unit,
                     source_name << ": header columns '" << header_column << "' and '" << column
                                 << "' give different units");
    if (!header_unit) {
      header_unit = unit;
      header_column = column;
    }
  }
  if (header_unit && options.unit) {
    ATC_THROW_UNLESS(*header_unit == *options.unit,
                     source_name << ": --unit "
                                 << (*options.unit == LengthUnit::kMetre ? "m" : "mm")
                                 << " conflicts with the header '" << header_column << "' ("
                                 << (*header_unit == LengthUnit::kMetre ? "metres" : "millimetres")
                                 << "); drop --unit, or fix the header");
  }
  if (header_unit) {
    *unit_source = "header '" + header_column + "'";
    return *header_unit;
  }
  *unit_source = options.unit ? "option" : "default";
  return options.unit.value_or(LengthUnit::kMillimetre);
}

}  // namespace

namespace {
void CheckSizes(const std::filesystem::path& path, const Eigen::Matrix3Xd& points,
                std::span<const double> scalar, const std::string& scalar_name) {
  ATC_THROW_UNLESS(scalar.empty() || scalar.size() == static_cast<std::size_t>(points.cols()),
                   path.string() << ": " << scalar.size() << " scalar values for " << points.cols()
                                 << " points");
  ATC_THROW_UNLESS(scalar.empty() || (!scalar_name.empty() &&
                                      scalar_name.find_first_of(" \t\n\r,") == std::string::npos),
                   path.string() << ": invalid scalar field name '" << scalar_name << "'");
}

}  // namespace

LengthUnit ParseLengthUnit(std::string_view name) {
  if (name == "mm") return LengthUnit::kMillimetre;
  if (name == "m") return LengthUnit::kMetre;
  ATC_THROW_UNLESS(false, "length unit '" << name << "' is not one of mm, m");
  return LengthUnit::kMillimetre;
}

PointCloud ParseTextCloud(std::string_view text, const std::string& source_name,
                          const CloudReadOptions& options) {
  NumericTableOptions table_options;
  table_options.min_columns = 3;
  table_options.skip_non_finite_rows = options.skip_non_finite;
  NumericTable table;
  try {
    table = ParseNumericTable(text, source_name, table_options);
  } catch (const Error& e) {
    // The table reader is generic; the way out is the cloud reader's option.
    const std::string what = e.what();
    if (what.find("non-finite value") == std::string::npos) throw;
    throw Error(what + " (skip_non_finite / --skip-nan drops such rows and reports them)");
  }
  std::size_t col[3] = {0, 1, 2};
  if (table.had_header) {
    for (int a = 0; a < 3; ++a) {
      const char axis = static_cast<char>('x' + a);
      bool found = false;
      for (std::size_t k = 0; k < table.columns.size() && !found; ++k) {
        if (NamesAxis(table.columns[k], axis)) {
          col[a] = k;
          found = true;
        }
      }
      ATC_THROW_UNLESS(
          found, source_name << ": the header names no '" << axis << "' column (expected x, y, z)");
    }
  }
  PointCloud cloud;
  cloud.format = "text";
  cloud.unit = ResolveTextUnit(table, col, source_name, options, &cloud.unit_source);
  const double scale = internal::UnitScale(cloud.unit);
  cloud.points_mm.resize(3, static_cast<Eigen::Index>(table.rows()));
  for (std::size_t r = 0; r < table.rows(); ++r) {
    for (int a = 0; a < 3; ++a) {
      cloud.points_mm(a, static_cast<Eigen::Index>(r)) = scale * table.at(r, col[a]);
    }
  }
  for (int line : table.skipped_lines) cloud.skipped.push_back("line " + std::to_string(line));
  return cloud;
}

PointCloud ReadPointCloud(const std::filesystem::path& path, const CloudReadOptions& options) {
  const std::string ext = Lower(path.extension().string());
  // PCD and PLY fields carry no unit: the option's, else mm.
  const auto binary_unit = [&](PointCloud cloud) {
    cloud.unit = options.unit.value_or(LengthUnit::kMillimetre);
    cloud.unit_source = options.unit ? "option" : "default";
    return cloud;
  };
  if (ext == ".pcd") return binary_unit(internal::ReadPcdCloud(path.string(), options));
  if (ext == ".ply") {
    return binary_unit(ParsePlyCloud(ReadFileToString(path), path.string(), options));
  }
  if (ext == ".csv" || ext == ".txt" || ext == ".xyz" || ext == ".asc") {
    return ParseTextCloud(ReadFileToString(path), path.string(), options);
  }
  ATC_THROW_UNLESS(false, path.string() << ": unknown point-cloud extension '" << ext
                                        << "' (expected .pcd, .ply, .csv, .txt, .xyz, .asc)");
  return {};
}

void WritePcdBinary(const std::filesystem::path& path, const Eigen::Matrix3Xd& points_mm,
                    std::span<const double> scalar, const std::string& scalar_name,
                    PcdPrecision precision) {
  CheckSizes(path, points_mm, scalar, scalar_name);
  static_assert(std::endian::native == std::endian::little,
                "binary PCD is written in host order, which readers take as little endian");
  const bool dbl = precision == PcdPrecision::kFloat64;
  const int size = dbl ? 8 : 4;
  const int fields = scalar.empty() ? 3 : 4;
  const std::string s = std::to_string(size);
  std::string out = "# .PCD v0.7 - Point Cloud Data file format (atc, millimetres)\nVERSION 0.7\n";
  out += "FIELDS x y z" + (scalar.empty() ? std::string() : " " + scalar_name) + "\n";
  out += "SIZE " + s + " " + s + " " + s + (scalar.empty() ? "" : " " + s) + "\n";
  out += std::string("TYPE F F F") + (scalar.empty() ? "" : " F") + "\n";
  out += std::string("COUNT 1 1 1") + (scalar.empty() ? "" : " 1") + "\n";
  const std::string n = std::to_string(points_mm.cols());
  out += "WIDTH " + n + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + n + "\nDATA binary\n";
  const std::size_t header = out.size();
  out.resize(header + static_cast<std::size_t>(points_mm.cols()) * fields * size);
  char* p = out.data() + header;
  const auto put = [&](double v) {
    if (dbl) {
      std::memcpy(p, &v, 8);
    } else {
      const float f = static_cast<float>(v);
      std::memcpy(p, &f, 4);
    }
    p += size;
  };
  for (Eigen::Index i = 0; i < points_mm.cols(); ++i) {
    put(points_mm(0, i));
    put(points_mm(1, i));
    put(points_mm(2, i));
    if (!scalar.empty()) put(scalar[static_cast<std::size_t>(i)]);
  }
  WriteFileAtomically(path, out);
}

void WriteCloudCsv(const std::filesystem::path& path, const Eigen::Matrix3Xd& points_mm,
                   std::span<const double> scalar, const std::string& scalar_name,
                   const std::string& unit_suffix) {
  CheckSizes(path, points_mm, scalar, scalar_name);
  const std::string& u = unit_suffix;
  std::string out = "x" + u + ",y" + u + ",z" + u;
  if (!scalar.empty()) out += "," + scalar_name + u;
  out += "\n";
  out.reserve(out.size() + static_cast<std::size_t>(points_mm.cols()) * 80);
  for (Eigen::Index i = 0; i < points_mm.cols(); ++i) {
    out += FormatDouble(points_mm(0, i));
    out += ',';
    out += FormatDouble(points_mm(1, i));
    out += ',';
    out += FormatDouble(points_mm(2, i));
    if (!scalar.empty()) {
      out += ',';
      out += FormatDouble(scalar[static_cast<std::size_t>(i)]);
    }
    out += '\n';
  }
  WriteFileAtomically(path, out);
}

}  // namespace atc::eval
