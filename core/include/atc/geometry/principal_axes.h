#pragma once
/// @file
/// Principal axes of a point set: the (weighted) centroid and the
/// eigen-decomposition of the scatter about it. The one home of the
/// least-squares line and plane through points: the line is the axis of
/// largest spread, the plane's normal the axis of least spread.

#include <optional>
#include <vector>

#include <Eigen/Core>

namespace atc::geometry {

/// The result of PrincipalAxesOf.
struct PrincipalAxes {
  /// The weighted centroid, or the given centre the scatter is taken about.
  Eigen::Vector3d centre{Eigen::Vector3d::Zero()};
  /// sum_i w_i (p_i - centre)(p_i - centre)^T.
  Eigen::Matrix3d scatter{Eigen::Matrix3d::Zero()};
  /// Unit eigenvectors of `scatter`, the columns in ascending order of `spread`.
  Eigen::Matrix3d axes{Eigen::Matrix3d::Identity()};
  /// The weighted rms extent of the points along each axis,
  /// sqrt(eigenvalue / weight_sum).
  Eigen::Vector3d spread{Eigen::Vector3d::Zero()};
  double weight_sum{0};
};

/// Principal axes of `points`.
/// @param weights empty (every point weighs 1) or one finite weight > 0 per point.
/// @param about when given, the scatter is taken about this point instead of
///        the centroid (a line or plane constrained to pass through it).
/// @throws atc::Error on no points, a weight count other than the point
///         count, or a weight that is not finite and > 0.
PrincipalAxes PrincipalAxesOf(const std::vector<Eigen::Vector3d>& points,
                              const std::vector<double>& weights = {},
                              const std::optional<Eigen::Vector3d>& about = std::nullopt);

}  // namespace atc::geometry
