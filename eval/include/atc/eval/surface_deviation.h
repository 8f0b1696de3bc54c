#pragma once
/// @file
/// Signed point-to-surface deviation of a registered cloud against a nominal
/// (planned) triangle mesh, with per-region statistics: where a milled block
/// was cut too deep and where material was left.
///
/// Sign convention (the contract of `atc eval mesh`): a deviation is positive
/// on the free side of the nominal surface, the side its triangle normals
/// point to (material left, undercut), and negative inside the material
/// (overcut). The shipped plan meshes (datasets/geometries/*/) are oriented
/// that way: their normals point from the protected material into the milled
/// or air space. The distance is exact (closest point on the triangles, CGAL
/// AABB tree); its sign comes from the angle-weighted pseudo-normal of the
/// closest feature (face, edge or vertex; Baerentzen and Aanaes 2005), so a
/// point whose closest point lies on an edge or corner of the pocket gets the
/// correct side even where the two adjacent faces disagree.
///
/// Frames: K is the plan (block) frame of the mesh; points are p_KQ in mm.

#include <cstddef>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "atc/geometry/triangle_mesh.h"

namespace atc::eval {

/// The rule that labels each face of a plan mesh with a region, from its
/// normal relative to the plan's up axis: within horizontal_tolerance_deg of
/// +up is horizontal ("floor"; when horizontal faces lie at several heights,
/// those at the highest level are "top", the block top around the opening,
/// and the rest "floor"); within vertical_tolerance_deg of perpendicular to up
/// is "walls"; every other face (curved or inclined, e.g. a spherical bowl)
/// is "bowl". The default tolerances are small because a planned floor or
/// wall is exact to rounding while the facets of a tessellated bowl near its
/// pole are tilted by about one facet angle.
struct RegionRuleOptions {
  Eigen::Vector3d up_K{Eigen::Vector3d::UnitZ()};  ///< Plan's up axis, out of the block.
  double horizontal_tolerance_deg{0.5};
  double vertical_tolerance_deg{0.5};
  double level_tolerance_mm{1e-6};  ///< Horizontal faces within this height are one level.

  /// @throws atc::Error naming the field, its value and the rule it breaks.
  void Validate() const;
};

/// A region label per face.
struct FaceRegions {
  std::vector<std::string> names{};  ///< Region names, index = label.
  std::vector<int> face_region{};    ///< Label of each face of the mesh.
};

/// Labels the faces of `mesh_K` by RegionRuleOptions.
FaceRegions ClassifyFaceRegions(const geometry::TriangleMesh& mesh_K,
                                const RegionRuleOptions& options = {});

/// The closest point of the surface to a query point.
struct SurfaceQuery {
  double signed_distance_mm{0.0};  ///< |p - closest|, signed as the file comment says.
  Eigen::Vector3d closest_K{Eigen::Vector3d::Zero()};
  Eigen::Vector3d normal_K{Eigen::Vector3d::UnitZ()};  ///< Unit pseudo-normal used for the sign.
  std::size_t face{0};                                 ///< Index of the closest triangle.
};

/// Exact signed distance to a triangle mesh (an AABB tree over its faces).
class SignedSurfaceDistance {
 public:
  /// @param source_name the mesh file, used in messages.
  /// @throws atc::Error naming `source_name` when the mesh is invalid or empty.
  SignedSurfaceDistance(geometry::TriangleMesh mesh_K, std::string source_name);
  ~SignedSurfaceDistance();
  SignedSurfaceDistance(SignedSurfaceDistance&&) noexcept;
  SignedSurfaceDistance& operator=(SignedSurfaceDistance&&) noexcept;

  /// Closest point and signed distance of p_KQ.
  SurfaceQuery Query(const Eigen::Vector3d& p_KQ) const;
  const geometry::TriangleMesh& mesh() const;
  const std::string& source_name() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Statistics of signed deviations (mm). Percentiles interpolate linearly
/// between order statistics (position q (n - 1) in the sorted values).
/// overcut_max_mm = max(0, -min) and undercut_max_mm = max(0, max), both as
/// non-negative depths; overcut_fraction is the share of points with d < 0.
struct DeviationSummary {
  std::size_t n{0};
  double rms_mm{0}, mean_mm{0}, min_mm{0}, max_mm{0}, p05_mm{0}, p95_mm{0};
  double overcut_max_mm{0}, undercut_max_mm{0}, overcut_fraction{0};
};

/// @throws atc::Error when `deviations_mm` is empty or holds a non-finite value.
DeviationSummary SummarizeDeviations(std::span<const double> deviations_mm);

/// A point selection by an axis-aligned box in the plan frame K.
struct BoxRegion {
  std::string name{};
  Eigen::Vector3d min_K{Eigen::Vector3d::Zero()};
  Eigen::Vector3d max_K{Eigen::Vector3d::Zero()};
};

/// Options of ComputeSurfaceDeviation.
struct SurfaceDeviationOptions {
  /// Points with |d| above this are outliers: counted, excluded from every
  /// statistic (a stray scan of the fixture, a finger, a dust particle).
  double max_distance_mm{2.0};
  /// Extra regions selected by box (added to the plan's regions).
  std::vector<BoxRegion> boxes{};

  /// @throws atc::Error naming the field, its value and the rule it breaks.
  void Validate() const;
};

/// Deviations of a cloud and their statistics.
struct SurfaceDeviationResult {
  std::vector<double> deviations_mm{};  ///< Per point (outliers included), signed.
  std::vector<int> region{};            ///< Plan region label of each point's closest face.
  std::vector<bool> outlier{};          ///< |d| > max_distance_mm.
  std::size_t outliers{0};
  DeviationSummary overall{};  ///< Inliers only.
  /// Per region (plan regions by closest face, then boxes), inliers only;
  /// regions without any inlier are absent (see empty_regions).
  std::map<std::string, DeviationSummary> regions{};
  std::vector<std::string> empty_regions{};  ///< Plan or box regions with no inlier.
};

/// Signed deviation of every column of p_KQ (already in the plan frame).
/// @param cloud_name the cloud file, used in messages.
/// @throws atc::Error naming `cloud_name` when the cloud is empty, a point is
///         non-finite, or every point is an outlier.
SurfaceDeviationResult ComputeSurfaceDeviation(const SignedSurfaceDistance& surface,
                                               const FaceRegions& regions,
                                               const Eigen::Matrix3Xd& p_KQ,
                                               const SurfaceDeviationOptions& options,
                                               const std::string& cloud_name);

}  // namespace atc::eval
