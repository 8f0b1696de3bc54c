#pragma once
/// @file
/// Step 2 of the calibration of the table-top prototype (Sec. 2.7): the rigid
/// transform F_CA from tracker coordinates A to linear-stage coordinates C,
/// from point pairs (the same physical points measured by the tracker and known
/// from the stage encoders). Named X_CD in code (docs/frames.md): p_C = X_CD * p_D.
///
/// Frames: D is the device-marker frame in which the tracker measures the
/// points (the paper's tracker coordinates A); C is the stage frame, the joint
/// frame of the XyzStage kinematics. The solver itself is frame-agnostic:
/// eval's fiducial registration passes a scanner's points as p_D.

#include <vector>

#include <Eigen/Core>

#include "atc/geometry/rigid_transform.h"

namespace atc::calibration {

/// Parameters of RegisterPointPairs (the degeneracy thresholds).
struct RegistrationOptions {
  /// Two points of the same set closer than this count as duplicates, mm.
  double min_point_separation_mm{0.01};
  /// RMS distance of the points from their best-fit line must reach this in
  /// both sets, mm; below it the rotation about that line is undetermined.
  double min_line_deviation_mm{0.5};

  /// @throws atc::Error naming the field, its value and the rule it breaks.
  void Validate() const;
};

/// Result of RegisterPointPairs.
struct RegistrationResult {
  /// Pose of D in C (the paper's F_CA): p_C = X_CD * p_D. Proper rotation (det = +1).
  geometry::RigidTransform X_CD{};
  /// Root mean square of residuals_mm, mm.
  double rms_mm{0.0};
  /// Largest of residuals_mm, mm.
  double max_residual_mm{0.0};
  /// |X_CD * p_D[i] - p_C[i]| for every pair, mm.
  std::vector<double> residuals_mm{};
};

/// RMS distance of the points from their best-fit line (the two smallest
/// eigenvalues of their scatter), mm: the collinearity measure that
/// RegistrationOptions::min_line_deviation_mm bounds.
/// @throws atc::Error when `p` is empty.
double LineRmsMm(const std::vector<Eigen::Vector3d>& p);

/// Least-squares rigid registration in closed form (Horn/Umeyama): the
/// centroids are aligned and the rotation is taken from the SVD of the 3x3
/// cross-covariance, with the sign of the last singular direction flipped when
/// needed so that det(R) = +1 (a reflection is never returned).
/// @param p_D points measured by the tracker, in the device-marker frame, mm.
/// @param p_C the same points in stage coordinates, mm.
/// @throws atc::Error naming the problem when the input is degenerate: sizes
///         differ, fewer than 3 pairs, a NaN or infinite coordinate (index
///         given), duplicate points (indices given), or collinear points.
RegistrationResult RegisterPointPairs(const std::vector<Eigen::Vector3d>& p_D,
                                      const std::vector<Eigen::Vector3d>& p_C,
                                      const RegistrationOptions& options = {});

}  // namespace atc::calibration
