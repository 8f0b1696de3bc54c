#pragma once
/// @file
/// Triangle meshes used as constraints. Constraints are *surfaces*: open,
/// non-manifold and multi-component meshes are all valid. Units: millimetres.

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "atc/geometry/rigid_transform.h"
#include "atc/geometry/tolerances.h"

namespace atc::geometry {

/// One triangle by its three corners (mm).
struct Triangle {
  Eigen::Vector3d a{Eigen::Vector3d::Zero()};
  Eigen::Vector3d b{Eigen::Vector3d::Zero()};
  Eigen::Vector3d c{Eigen::Vector3d::Zero()};
};

/// An indexed triangle mesh. Vertex positions in mm, faces index `vertices`.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices{};
  std::vector<std::array<std::int32_t, 3>> faces{};

  std::size_t num_triangles() const { return faces.size(); }
  Triangle triangle(std::size_t i) const {
    return {vertices[faces[i][0]], vertices[faces[i][1]], vertices[faces[i][2]]};
  }
  /// Appends `other` (indices shifted).
  void Append(const TriangleMesh& other);
  /// Applies p_AQ = X_AB * p_BQ to every vertex.
  void Transform(const RigidTransform& X_AB);
};

/// Options of CleanMesh.
struct MeshCleanOptions {
  /// Vertices closer than this (mm) are welded onto the first of them in file
  /// order (tolerances::WeldToleranceMm). 0 welds exact duplicates only.
  double weld_tolerance_mm{0.0};
  /// Triangles whose smallest altitude is below needle_aspect times their
  /// longest edge, or below weld_tolerance_mm, are needles.
  double needle_aspect{tolerances::kNeedleAspect};
  /// Triangles whose area is at or below this (mm^2) are degenerate.
  double min_triangle_area_mm2{1e-12};
  /// @throws atc::Error naming the field when a value is negative or not finite.
  void Validate() const;
};

/// What CleanMesh changed.
struct MeshCleanReport {
  std::size_t vertices_welded{0};       ///< Distinct positions moved onto another vertex.
  double max_weld_distance_mm{0.0};     ///< The farthest such move.
  std::size_t needles_collapsed{0};     ///< Thin triangles of positive area removed.
  std::size_t degenerate_collapsed{0};  ///< Zero-area triangles (or repeated corners) removed.
  /// Edges of removed triangles that no kept triangle has: kept as segments
  /// (a, b, b), which CollisionWorld sweeps as an edge cylinder with its caps.
  std::size_t segments_kept{0};
  std::size_t points_dropped{0};  ///< Removed triangles whose corners all welded into one.
};

/// Welds vertices within a tolerance (hash grid, O(n)), then replaces every
/// needle and degenerate triangle by its edges: an edge another kept triangle
/// has is dropped, any other edge becomes a segment (a, b, b), so no boundary
/// is lost. The surface moves by at most the weld tolerance plus the removed
/// triangles' altitudes. Vertices welded onto another are removed, the others
/// keep their order; kept triangles keep their order, segments follow them.
MeshCleanReport CleanMesh(TriangleMesh* mesh, const MeshCleanOptions& options);

/// Options of LoadMesh.
struct MeshLoadOptions {
  /// Triangles whose area is at or below this (mm^2) are degenerate: collapsed
  /// to their edges (clean) or dropped (not clean). Negative keeps them all.
  double min_triangle_area_mm2{1e-12};
  /// Scale applied to coordinates after reading (1 = file is in mm).
  double scale_to_mm{1.0};
  /// Runs CleanMesh with the weld tolerance of the file's storage precision
  /// (float32 when every coordinate is a float, else double). False keeps the
  /// file's vertices and drops degenerate triangles (what `atc mesh check`
  /// analyses).
  bool clean{true};
};

/// What LoadMesh read and what it dropped.
struct MeshLoadReport {
  std::size_t polygons_read{0};          ///< Faces in the file.
  std::size_t polygons_triangulated{0};  ///< Faces with more than 3 corners (fan-split).
  /// Zero-area triangles removed (a warning, not an error); with `clean`,
  /// collapsed to their edges (clean.degenerate_collapsed).
  std::size_t degenerate_dropped{0};
  bool float32_input{false};      ///< Every coordinate of the file is a float32 value.
  double weld_tolerance_mm{0.0};  ///< What CleanMesh used (0 when not clean).
  MeshCleanReport clean{};        ///< What CleanMesh changed (zero when not clean).
};

/// A loaded mesh and its report.
struct LoadedMesh {
  TriangleMesh mesh{};
  MeshLoadReport report{};
};

/// Reads STL (ASCII and binary), OBJ, OFF or PLY through CGAL's IO, chosen by
/// extension (case-insensitive).
/// @throws atc::Error naming the file, and where it applies the element:
///         unreadable or unknown format, empty mesh, NaN/Inf coordinate
///         ("vertex 12"), index out of range ("face 7"), a face with < 3 corners.
LoadedMesh LoadMesh(const std::filesystem::path& path, const MeshLoadOptions& options = {});

/// Writes a mesh as binary STL (.stl), binary little-endian PLY (.ply, double
/// coordinates) or OBJ (.obj), chosen by extension; atomically.
/// @throws atc::Error naming the file on failure or unknown extension.
void SaveMesh(const TriangleMesh& mesh, const std::filesystem::path& path);

/// Topology summary of a mesh (vertices welded by exact position first).
struct MeshStats {
  std::size_t triangles{0};
  std::size_t vertices{0};            ///< After welding.
  std::size_t components{0};          ///< Connected through shared vertices.
  std::size_t boundary_edges{0};      ///< Edges used by exactly one triangle (open edges).
  std::size_t non_manifold_edges{0};  ///< Edges used by more than two triangles.
  std::size_t degenerate_faces{0};    ///< Area <= 1e-12 mm^2 (segments not counted).
  std::size_t segments{0};            ///< Faces (a, b, b), a != b: segments (CleanMesh).
  Eigen::Vector3d bbox_min{Eigen::Vector3d::Zero()};
  Eigen::Vector3d bbox_max{Eigen::Vector3d::Zero()};
  double area_mm2{0.0};
};

/// Computes MeshStats. Never throws on a structurally valid mesh.
MeshStats AnalyzeMesh(const TriangleMesh& mesh);

/// Checks indices and finiteness. @throws atc::Error naming `source_name` and
/// the offending element.
void ValidateMesh(const TriangleMesh& mesh, const std::string& source_name);

}  // namespace atc::geometry
