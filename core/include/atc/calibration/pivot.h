#pragma once
/// @file
/// Step 3 of the calibration (Sec. 2.7): pivoting the end effector about its
/// centre to find the home position H (the paper's r_A) of the burr centre in the device-marker
/// frame D. While the burr centre rests in a fixed pivot point P, every tracked
/// pose X_WD_i satisfies R_WD_i * p_DH + p_WD_i = p_WP.
///
/// Solution: eliminating p_WP leaves the centred system
///   (R_i - R_mean) * p_DH = -(p_WD_i - p_mean)
/// solved by Householder QR (3N x 3), then p_WP = R_mean * p_DH + p_mean. Its
/// normal matrix is N * S with S = (1/N) sum (R_i - R_mean)^T (R_i - R_mean) =
/// I - R_mean^T R_mean, so the tip is determined only as well as the smallest
/// eigenvalue of S allows: along a direction x that every pose maps to the same
/// camera direction (all rotations about one axis) the tip cannot be found.

#include <vector>

#include <Eigen/Core>

#include "atc/geometry/rigid_transform.h"

namespace atc::calibration {

/// Parameters of PivotCalibration.
struct PivotOptions {
  /// Required rotation spread, deg (see PivotResult::rotation_spread_deg).
  double min_rotation_spread_deg{20.0};
  /// Minimum number of poses (at least 3: two poses share one relative
  /// rotation axis, which is degenerate).
  int min_poses{3};

  /// @throws atc::Error naming the field, its value and the rule it breaks.
  void Validate() const;
};

/// Result of PivotCalibration.
struct PivotResult {
  /// Burr centre at the home position H (the paper's r_A) in the device-marker frame D, mm.
  Eigen::Vector3d p_DH_D{Eigen::Vector3d::Zero()};
  /// Pivot point in the camera frame W, mm.
  Eigen::Vector3d p_WP_W{Eigen::Vector3d::Zero()};
  /// RMS over poses of |X_WD_i * p_DH_D - p_WP_W|, mm.
  double rms_mm{0.0};
  double max_residual_mm{0.0};
  /// Per-pose residual distance, mm.
  std::vector<double> residuals_mm{};
  /// 2 * asin(sqrt(lambda_min(S))), deg: twice the RMS angle by which the
  /// least-moved marker direction swings about its mean. For two poses it is
  /// the angle between them (about an axis perpendicular to that direction);
  /// for tilts of half-angle a spread evenly around the shaft it is
  /// 2 asin(sqrt(1 - cos^4(a/2))), about 1.41 a (42 deg for a = 30 deg, 21 deg
  /// for a = 15 deg); for rotations about a single axis it is 0.
  double rotation_spread_deg{0.0};
};

/// Pivot calibration by linear least squares.
/// @param X_WD poses of the device marker D in the camera frame W, pivoting
///        about the burr centre.
/// @throws atc::Error when fewer than options.min_poses poses are given, a pose
///         is not a finite proper rigid transform (index given), or the
///         rotation spread is below options.min_rotation_spread_deg (the
///         message gives the measured spread and asks for tilts about two axes).
PivotResult PivotCalibration(const std::vector<geometry::RigidTransform>& X_WD,
                             const PivotOptions& options = {});

}  // namespace atc::calibration
