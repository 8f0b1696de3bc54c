#pragma once
/// @file
/// Point clouds as labs export them: PCD (ascii; binary and binary_compressed
/// through PCL), PLY (own reader: ascii, binary_little_endian and
/// binary_big_endian, any scalar type for x, y, z, including double) and
/// delimited text (.csv, .txt, .xyz, .asc: comma, semicolon, tab or blanks,
/// with or without a header). Coordinates come back in millimetres.
///
/// Errors name the file and, for text, the line ("cloud.csv:12: ..."); for
/// binary data the point index and byte offset. Non-finite points are an
/// error unless CloudReadOptions::skip_non_finite is set; skipped points are
/// then reported in PointCloud::skipped.
///
/// Why not PCL for PLY: PCL 1.13's loadPLYFile<PointXYZ> reports success on a
/// PLY with `property double x` but returns every point as (0, 0, 0) (see
/// also PCL issues #2301, #5639). Why not PCL for ASCII PCD: PCL 1.13 turns
/// a malformed number into 0, a short line into zeros, and a comment or blank
/// line inside the data into a point of zeros (dropping the last real one),
/// each with only a console warning; here every data line is a point or an
/// error naming the line. Every PCD header is checked before PCL sees the
/// file (PCL trusts it: POINTS is allocated up front, and keyword lines after
/// DATA are still read as header).

#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace atc::eval {

/// Length unit of the coordinates in a file.
enum class LengthUnit { kMillimetre, kMetre };

/// "mm" or "m". @throws atc::Error naming the value.
LengthUnit ParseLengthUnit(std::string_view name);

/// Options of ReadPointCloud.
struct CloudReadOptions {
  /// Unit of the coordinates stored in the file; the result is always mm.
  /// Unset: the unit a text header states ("x_m", "x [mm]"), else mm. Set:
  /// a text header that states another unit is an error naming the file and
  /// the column (a cloud in metres read as mm is off by 1000 and still fits).
  std::optional<LengthUnit> unit{};
  /// Skip points with a NaN or Inf coordinate (and report them) instead of
  /// failing. For text files any non-finite field skips the row.
  bool skip_non_finite{false};
};

/// A cloud read from a file.
struct PointCloud {
  Eigen::Matrix3Xd points_mm{};  ///< One column per point, in file order.
  /// Where skipped non-finite points were: "line 12" (text) or "point 7".
  std::vector<std::string> skipped{};
  /// "pcd", "ply ascii", "ply binary_little_endian", "ply
  /// binary_big_endian" or "text".
  std::string format{};
  /// The unit the file was read in, and where it came from: "header 'x_m'",
  /// "option" or "default".
  LengthUnit unit{LengthUnit::kMillimetre};
  std::string unit_source{};
};

/// Reads a cloud; the format follows the extension (case-insensitive):
/// .pcd, .ply, or .csv/.txt/.xyz/.asc for delimited text.
/// @throws atc::Error naming the file (and line or point) when it cannot be
///         read, the extension is unknown, the data are malformed, x/y/z are
///         missing, or a point is non-finite without skip_non_finite.
PointCloud ReadPointCloud(const std::filesystem::path& path, const CloudReadOptions& options = {});

/// Parses PLY bytes: the header with atc::ParsePlyHeader (the mesh reader's
/// too), then the x, y, z of element "vertex". `source_name` is used in messages.
/// @throws atc::Error as ReadPointCloud.
PointCloud ParsePlyCloud(std::string_view bytes, const std::string& source_name,
                         const CloudReadOptions& options = {});

/// Parses delimited text with atc::ParseNumericTable. With a header, the
/// columns named x, y, z are used (case-insensitive; "x_mm", "X [mm]" and
/// the like also match); without one, the first three columns. A unit in
/// the names ("_mm", "_m", "[mm]", "(m)") sets the unit; x, y and z must
/// agree, and other units (cm, um, in) are an error.
/// @throws atc::Error as ReadPointCloud.
PointCloud ParseTextCloud(std::string_view text, const std::string& source_name,
                          const CloudReadOptions& options = {});

/// Precision of the coordinates written to PCD.
enum class PcdPrecision { kFloat32, kFloat64 };

/// Writes a binary PCD (fields x y z in mm, plus `scalar_name` when
/// `scalar` is not empty) atomically. kFloat64 by default: float loses
/// 0.06 um at 1000 mm, which the exactness checks would see.
/// @throws atc::Error when the sizes differ, a name is invalid, or the file
///         cannot be written.
void WritePcdBinary(const std::filesystem::path& path, const Eigen::Matrix3Xd& points_mm,
                    std::span<const double> scalar = {}, const std::string& scalar_name = "d",
                    PcdPrecision precision = PcdPrecision::kFloat64);

/// Writes CSV "x,y,z[,scalar_name]" in mm with round-trip precision,
/// atomically; with `unit_suffix` "_mm" the header is "x_mm,y_mm,z_mm,d_mm"
/// (the deviations contract of reports/README.md), the suffix appended to
/// every column. @throws atc::Error as WritePcdBinary.
void WriteCloudCsv(const std::filesystem::path& path, const Eigen::Matrix3Xd& points_mm,
                   std::span<const double> scalar = {}, const std::string& scalar_name = "d",
                   const std::string& unit_suffix = "");

}  // namespace atc::eval
