#pragma once
/// @file
/// ICP refinement of the pose X_KS of a cloud against the nominal mesh.
///
/// Point-to-plane against the exact closest point of the mesh (the AABB tree
/// of SignedSurfaceDistance), not pcl::IterativeClosestPoint: PCL's ICP
/// matches points to points, so the mesh would first have to be sampled and
/// the sampling spacing would bias the result (a scan point between two
/// samples of a flat floor is "off" by up to half the spacing); point-to-plane
/// on the exact surface has no such bias, and its Gauss-Newton step is the
/// linearisation of the very distance that is reported afterwards, so the
/// ICP RMS and the deviation statistics agree. Each iteration minimises
/// sum (n_i . (X p_i - c_i))^2 over a small rotation about the centroid of
/// the used points and a translation; points beyond max_distance_mm of the
/// surface (outliers) are left out at every iteration.
///
/// A region that fixes fewer than the six degrees of freedom (a single plane
/// leaves two translations and one rotation free, a spherical bowl its three
/// rotations about the centre, a bowl with the block top still the rotation
/// about the axis) makes the normal equations singular; that is reported (IcpResult::converged
/// false, with the reason), never papered over.

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "atc/eval/surface_deviation.h"
#include "atc/geometry/rigid_transform.h"

namespace atc::eval::registration {

/// Options of RefineByIcp.
struct IcpOptions {
  int max_iterations{100};
  /// Correspondences farther than this from the surface are not used, mm.
  double max_distance_mm{2.0};
  /// Converged when an update moves every used point by less than this, mm.
  double tolerance_mm{1e-7};
  /// Smallest accepted ratio of the smallest to the largest eigenvalue of the
  /// (scaled) normal equations; below it the pose is not determined. Not near
  /// rounding level: a tessellated sphere leaves its three rotations about the
  /// centre fixed only by the facet tilt (ratio about 1e-4), which is noise, not
  /// information, and would let ICP drift without converging.
  double min_conditioning{1e-3};
  std::size_t min_points{6};

  /// @throws atc::Error naming the field, its value and the rule it breaks.
  void Validate() const;
};

/// Result of RefineByIcp.
struct IcpResult {
  geometry::RigidTransform X_KS{};  ///< Refined pose (the last iterate when not converged).
  bool converged{false};
  int iterations{0};
  double rms_mm{0.0};          ///< RMS point-to-surface distance of the used points at X_KS.
  std::size_t points_used{0};  ///< Points within max_distance_mm (and the region) at X_KS.
  std::string message{};       ///< Why it did not converge (names the cloud), or empty.
};

/// Refines X_KS_initial so that the points p_SQ lie on `surface`.
/// @param face_used per face of the mesh, whether points whose closest face it
///        is take part (the chosen region); empty = every face.
/// @param cloud_name the cloud file, used in messages.
/// @throws atc::Error when the options are invalid or face_used has the wrong size.
IcpResult RefineByIcp(const SignedSurfaceDistance& surface, const Eigen::Matrix3Xd& p_SQ,
                      const geometry::RigidTransform& X_KS_initial,
                      const std::vector<bool>& face_used, const IcpOptions& options,
                      const std::string& cloud_name);

}  // namespace atc::eval::registration
