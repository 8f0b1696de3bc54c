#pragma once
/// @file
/// Overcut and undercut volume of a scanned (milled) surface mesh against the
/// nominal (planned) surface mesh.
///
/// Definitions, with the sign of the results.json contract and of
/// surface_deviation.h (d > 0 on the free side of the nominal surface, the
/// side its normals point to; d < 0 inside the material):
///  - overcut volume: material removed inside the planned remaining material,
///    the volume between the scanned surface and the nominal where d < 0;
///  - undercut volume: planned removal left standing, the volume between them
///    where d > 0.
/// Both >= 0, mm^3.
///
/// Method: V_over = integral over the scan of max(0, -d) |n_S . n_K| dA and
/// V_under = integral of max(0, d) |n_S . n_K| dA, where n_S is the scan
/// triangle's normal and n_K the nominal face's: |n_S . n_K| dA is the area
/// element projected onto the nominal face, so each scan triangle contributes
/// the volume of the prism between it and the nominal plane. Over a planar
/// nominal face d is affine on the triangle, and the integral is exact: the
/// triangle is split along its zero line and each part integrated in closed
/// form. A scan triangle whose corners (and centroid) project into faces of
/// one nominal plane is integrated that way; any other (its closest points on
/// different planes or on a crease) is subdivided at its edge midpoints down
/// to `max_subdivision` levels, and the leaves take d affine between their
/// corners' exact distances and n_K from the centroid's closest feature
/// (reported as approximated_area_mm2). The scan's orientation does not
/// matter (|n_S . n_K|); the sign comes from the nominal.
///
/// Why not a Boolean difference of closed solids (CGAL Polygon mesh
/// processing corefinement and volume): a scan of a milled block is an open
/// surface (only what the scanner saw, with holes where it was occluded, and
/// no bottom), so it bounds no volume, and closing it would invent a surface
/// the volume then depends on. The integral above needs no closed mesh and
/// equals that Boolean volume wherever the scan is a height field over a
/// planar nominal piece. Limits: where the scan folds over itself (an
/// overhang seen from both sides) the layers are each counted; over a curved
/// nominal (a tessellated bowl of radius rho) the prisms of neighbouring faces
/// miss or overlap a wedge at each crease, a relative error of order |d| / rho
/// (1.3 % at 0.2 mm in a R 15 mm bowl).
///
/// Frames: both meshes in the plan frame K, mm.

#include <cstddef>
#include <string>

#include <nlohmann/json.hpp>

#include "atc/eval/surface_deviation.h"
#include "atc/geometry/triangle_mesh.h"

namespace atc::eval {

/// Options of ComputeScanVolumes.
struct ScanVolumeOptions {
  /// Scan triangles with a corner farther than this from the nominal surface
  /// are outliers (the fixture, the block's sides): excluded and reported.
  double max_distance_mm{2.0};
  /// Midpoint subdivision levels for triangles not over one nominal plane
  /// (each level splits a triangle into 4).
  int max_subdivision{3};

  /// @throws atc::Error naming the field, its value and the rule it breaks.
  void Validate() const;
};

/// The volumes and what they were integrated over.
struct ScanVolumeResult {
  double overcut_volume_mm3{0.0};   ///< Integral of max(0, -d), projected.
  double undercut_volume_mm3{0.0};  ///< Integral of max(0, d), projected.
  double area_mm2{0.0};             ///< Scan area integrated over (inlier triangles).
  double projected_area_mm2{0.0};   ///< Its projection on the nominal surface.
  /// Part of area_mm2 integrated by the subdivision's affine approximation.
  double approximated_area_mm2{0.0};
  double excluded_area_mm2{0.0};  ///< Area of the outlier triangles.
  std::size_t triangles{0};       ///< Scan triangles of positive area.
  std::size_t excluded_triangles{0};
};

/// Checks that a scan mesh can be integrated: not empty, finite, manifold
/// (no edge shared by more than two triangles: two surfaces glued along an
/// edge are not one scanned surface).
/// @throws atc::Error naming `scan_name` and what is wrong.
void ValidateScanMesh(const geometry::TriangleMesh& scan_K, const std::string& scan_name);

/// Checks that the scan mesh is in the nominal's unit: a scan whose extent
/// (bounding-box diagonal) differs from the nominal's by a factor of 100 or
/// more is in the wrong unit (metres read as mm or the reverse), not a milled
/// block, and its volumes would be silently wrong by up to 1e9. Frame-free
/// (the diagonal does not change under a rigid motion), so it runs before
/// registration.
/// @param scan_name, nominal_name the mesh files, used in the message.
/// @throws atc::Error naming both files, their extents and the ratio.
void CheckScanMeshUnits(const geometry::TriangleMesh& scan, const std::string& scan_name,
                        const geometry::TriangleMesh& nominal, const std::string& nominal_name);

/// The volumes between `scan_K` and `nominal` (see the file comment).
/// @param scan_name the scan mesh file, used in messages.
/// @throws atc::Error naming `scan_name` when ValidateScanMesh throws or every
///         triangle is an outlier.
ScanVolumeResult ComputeScanVolumes(const SignedSurfaceDistance& nominal,
                                    const geometry::TriangleMesh& scan_K,
                                    const ScanVolumeOptions& options, const std::string& scan_name);

/// The result as the fields of `atc eval volume`'s volume.json (one writer
/// for it and for the scan study's "scan_volume"): "overcut_volume_mm3",
/// "undercut_volume_mm3", "area_mm2", "projected_area_mm2",
/// "approximated_area_mm2", "triangles" and "excluded" {"triangles",
/// "area_mm2", "max_distance_mm" (the options' outlier distance)}.
nlohmann::ordered_json ScanVolumeJson(const ScanVolumeResult& v, const ScanVolumeOptions& options);

}  // namespace atc::eval
