#include "atc/eval/cloud_io.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>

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

// "x", "X", "x_mm", "X [mm]", "x(mm)", "\"x\"" name coordinate x.
bool NamesAxis(std::string_view column, char axis) {
  std::string name = Lower(column);
  name.erase(std::remove(name.begin(), name.end(), '"'), name.end());
  if (name.empty() || name[0] != axis) return false;
  if (name.size() == 1) return true;
  const char next = name[1];
  return next == '_' || next == ' ' || next == '[' || next == '(';
}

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
  const NumericTable table = ParseNumericTable(text, source_name, table_options);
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
  const double scale = internal::UnitScale(options.unit);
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
  if (ext == ".pcd") return internal::ReadPcdCloud(path.string(), options);
  if (ext == ".ply") return ParsePlyCloud(ReadFileToString(path), path.string(), options);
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
                   std::span<const double> scalar, const std::string& scalar_name) {
  CheckSizes(path, points_mm, scalar, scalar_name);
  std::string out = "x,y,z";
  if (!scalar.empty()) out += "," + scalar_name;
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
