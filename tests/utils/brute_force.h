#pragma once
/// @file
/// Independent reference geometry for property tests. Deliberately written
/// differently from core/geometry (plane projection + edge segments instead of
/// Voronoi regions; ternary search + bisection instead of a closed-form cast) so
/// that a bug in one does not hide in the other.

#include <limits>
#include <vector>

#include <Eigen/Core>

#include "atc/geometry/triangle_mesh.h"

namespace atc::testing {

/// The triangles of `mesh`, in its order (the input of BruteForce).
std::vector<geometry::Triangle> TrianglesOf(const geometry::TriangleMesh& mesh);

/// Distance from q to triangle t.
double PointTriangleDistance(const Eigen::Vector3d& q, const geometry::Triangle& t);

/// Minimum over s in [0, 1] of the distance from l + s (p - l) to t (the
/// distance is convex in s, so a ternary search is exact up to its tolerance).
double SegmentTriangleDistance(const Eigen::Vector3d& l, const Eigen::Vector3d& p,
                               const geometry::Triangle& t);

/// First s in [0, 1] where the distance to t reaches r, or 2 when it never does.
double FirstContact(const Eigen::Vector3d& l, const Eigen::Vector3d& p, double r,
                    const geometry::Triangle& t);

/// A brute-force checker over all triangles. Bounding-sphere culls and
/// searches that stop once a triangle provably cannot be the nearest only skip
/// work: each answer is the minimum of the per-triangle functions above
/// (brute_force_oracle_test checks it).
class BruteForce {
 public:
  explicit BruteForce(std::vector<geometry::Triangle> triangles);
  /// Over every triangle of `mesh`.
  explicit BruteForce(const geometry::TriangleMesh& mesh) : BruteForce(TrianglesOf(mesh)) {}
  /// Minimum distance from q to any triangle, capped at `cap`.
  double Distance(const Eigen::Vector3d& q,
                  double cap = std::numeric_limits<double>::infinity()) const;
  /// Minimum distance from the segment to any triangle, capped at `cap`.
  double SegmentDistance(const Eigen::Vector3d& l, const Eigen::Vector3d& p,
                         double cap = std::numeric_limits<double>::infinity()) const;
  /// Smallest FirstContact over all triangles (2 when none).
  double FirstContact(const Eigen::Vector3d& l, const Eigen::Vector3d& p, double r) const;
  /// Unit vectors from the closest point of every triangle within `band` of
  /// q to q (the brute-force move plane normals at q).
  std::vector<Eigen::Vector3d> TouchNormals(const Eigen::Vector3d& q, double band) const;

 private:
  std::vector<geometry::Triangle> tris_;
  std::vector<Eigen::Vector3d> centre_;
  std::vector<double> radius_;
};

}  // namespace atc::testing
