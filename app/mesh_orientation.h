#pragma once
// Orientation check of `atc mesh check`: a triangle whose winding is reversed
// relative to its neighbours flips the free side of a constraint there (the
// normal points into the material), which AnalyzeMesh does not see.

#include <cstddef>
#include <vector>

#include "atc/geometry/triangle_mesh.h"

namespace atc::app {

/// Orientation of a mesh, vertices welded by exact position.
struct OrientationReport {
  /// Edges shared by exactly two triangles that run along it the same way
  /// (consistent neighbours run along a shared edge in opposite directions).
  std::size_t inconsistent_edges{0};
  /// Triangles (0-based, file order) reversed relative to their neighbours:
  /// per edge-connected patch the smaller of the two orientation classes.
  std::vector<std::size_t> reversed_triangles{};
  /// Patches that cannot be oriented at all (a Moebius-like strip).
  std::size_t non_orientable_patches{0};
};

OrientationReport CheckOrientation(const geometry::TriangleMesh& mesh);

}  // namespace atc::app
