#pragma once
/// @file
/// Home-position trajectories as users supply them: the `--input` of
/// `atc replay` and the scripted hand ("hand") of `atc run`. Delimited text
/// (atc::ParseNumericTable) with a header naming t_s, x_mm, y_mm and z_mm in
/// any order; other columns are ignored. Positions are the home position H in
/// the constraint frame K, in mm; times in s.

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace atc::pipeline {

/// A parsed trajectory: one entry per data row, in file order.
struct HomeTrajectory {
  std::vector<double> t_s{};
  std::vector<Eigen::Vector3d> home_K_mm{};
  std::vector<int> line_numbers{};  ///< 1-based source line of each row.

  std::size_t size() const { return t_s.size(); }
};

/// Options of ParseHomeTrajectory.
struct HomeTrajectoryOptions {
  /// Fewer data rows are an error ("<source>: no rows" when there are none and
  /// min_rows is 1, else "<source>: need at least <min_rows> rows").
  std::size_t min_rows{1};
  /// Require t_s to increase strictly from row to row (the scripted hand
  /// interpolates in time; replay only copies t_s through).
  bool strictly_increasing_time{false};
};

/// Parses the text of a trajectory file.
/// @param source_name used in error messages (usually the file path).
/// @throws atc::Error "<source>:<line>: ..." as atc::ParseNumericTable (missing
///         column, malformed or non-finite value), "<source>: no rows" or
///         "<source>: need at least N rows", "<source>:<line>: t_s must increase".
HomeTrajectory ParseHomeTrajectory(std::string_view text, const std::string& source_name,
                                   const HomeTrajectoryOptions& options = {});

/// Reads and parses a file. @throws atc::Error as ParseHomeTrajectory, or naming
/// the path when it cannot be read.
HomeTrajectory ReadHomeTrajectory(const std::filesystem::path& path,
                                  const HomeTrajectoryOptions& options = {});

}  // namespace atc::pipeline
