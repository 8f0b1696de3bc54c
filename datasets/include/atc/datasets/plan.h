#pragma once
/// @file
/// Declarative planning (OrthoCAD-style, paper Sec. 2.2): a JSON file lists
/// construction elements (points, lines) and surface primitives (planes with
/// holes, boxes, spheres and caps, cylinders and cones, surfaces of revolution,
/// surfaces recorded with the pointer);
/// each surface goes into one or more named output meshes (conventionally the
/// `constraint` mesh the burr must not cross and the `cad` mesh of the nominal
/// target surface). The schema is documented in datasets/README.md.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "atc/geometry/triangle_mesh.h"

namespace atc::datasets {

/// One assembled output mesh (in the plan's frame K, mm).
struct PlanMesh {
  std::string name{};         ///< File stem, e.g. "constraint".
  std::string description{};  ///< From the plan's "meshes" object.
  geometry::TriangleMesh mesh{};
};

/// A primitive fitted by least squares to digitized pointer points (the
/// "fit" field, OrthoCAD-style planning with a pointer, paper Sec. 2.2).
struct PlanFit {
  std::string type{};                ///< "point", "line", "plane", "sphere" or "surface".
  std::string name{};                ///< The primitive's name (may be empty for a plane or sphere).
  std::string points_csv{};          ///< As written in the plan.
  std::filesystem::path csv_path{};  ///< Resolved against the plan file's directory.
  std::size_t points{0};
  /// Point-to-primitive distances: to the mean point, the line, the plane,
  /// the sphere's surface or the recorded surface's patch.
  double rms_mm{0};
  double max_mm{0};
  /// The fitted values in the primitive's own frame (before its transform):
  /// the (weighted) mean (point), centroid (line, plane; the given point of
  /// one fitted "through" a point) or centre (sphere) ...
  Eigen::Vector3d point_mm{Eigen::Vector3d::Zero()};
  /// ... the unit direction (line) or normal (plane, agreeing with the hint);
  /// the facing of a surface ("normal", or its mean normal with "away_from");
  /// zero for a point or sphere ...
  Eigen::Vector3d direction{Eigen::Vector3d::Zero()};
  /// ... and the radius (sphere; as given when radius_mm fixes it), else 0.
  double radius_mm{0};
  bool radius_fixed{false};
  /// The relations the fit was constrained by ("parallel to plane 'a',
  /// through point 'q'"); empty for a free fit.
  std::string relations{};
  bool through{false};  ///< Whether point_mm is the given "through" point, not fitted.
  /// Whether the points file had an accuracy_mm column: each point then
  /// weighs 1 / accuracy^2 in the fit (the residuals stay plain distances).
  bool weighted{false};
  /// A recorded surface ("surface", interpolating: its vertices are recorded
  /// points, so rms_mm and max_mm are the distances of the points left out
  /// of it, every other point counting 0): its triangles, area, longest
  /// edge, open edges and the points that are no vertex of it.
  std::size_t triangles{0};
  double area_mm2{0};
  double longest_edge_mm{0};
  std::size_t boundary_edges{0};
  std::size_t unused_points{0};
  /// The recorded points in the frame of the plan's meshes (after the
  /// primitive's and the plan's transforms), for the plan's 3D view.
  std::vector<Eigen::Vector3d> points_mm{};
};

/// A parsed and assembled plan.
struct Plan {
  std::string source{};  ///< File name (or the name given to ParsePlan).
  std::string name{};    ///< Lower-case identifier, e.g. "cuboid_pocket".
  std::string title{};
  std::string description{};
  std::string frame{};                 ///< Definition of the frame K.
  std::string protected_text{};        ///< What the constraint protects.
  std::vector<std::string> formats{};  ///< Output formats: "stl", "ply", "obj".
  double weld_mm{1e-6};                ///< Weld tolerance applied to every output mesh.
  std::vector<PlanMesh> meshes{};
  std::vector<PlanFit> fits{};  ///< In the order of the primitives.
};

/// Options of ParsePlan.
struct PlanOptions {
  /// Triangles the plan may assemble in all (a primitive placed in two meshes
  /// counts twice). Each primitive is charged an upper bound of its triangles
  /// from its parameters before it is built, so a small file cannot ask for
  /// gigabytes; the shipped plans need about 20000.
  std::size_t max_triangles{20'000'000};
  /// The directory that "fit.points_csv" paths are relative to. Without it a
  /// fit is an error, so that parsing text (from a fuzzer, say) never opens
  /// files; LoadPlan sets it to the plan file's directory.
  std::optional<std::filesystem::path> base_dir{};
  /// Largest points file a fit reads, and most points in it: a plan must not
  /// be able to make the planner read without end.
  std::uintmax_t max_points_file_bytes{64u << 20};
  std::size_t max_points{1'000'000};

  /// @throws atc::Error naming the option when a limit is zero.
  void Validate() const;
};

/// Parses a plan and assembles its meshes.
/// @param source_name names the file in every error message.
/// @throws atc::Error "<source>: <where>: <field>: <what>", where is
///         "primitives[<index>] (<type> '<name>')" for primitive errors, on
///         malformed JSON (with line and column), a missing or mistyped field, an
///         unknown field or type, an unknown or forward reference to a point or
///         line, an unknown, later, wrongly typed, contradictory or degenerate
///         relation (parallel_to, perpendicular_to, through, offset_mm), invalid geometry, a mesh
///         that receives no triangles, more triangles than options.max_triangles, or a "fit" that
///         cannot be made (no options.base_dir, an unreadable, oversized or malformed points file
///         or accuracy_mm, degenerate points, a recorded surface that cannot be triangulated
///         into one oriented patch; naming the primitive and the file).
Plan ParsePlan(std::string_view json_text, const std::string& source_name,
               const PlanOptions& options = {});

/// Reads and parses a plan file, with base_dir its directory. @throws
/// atc::Error as ParsePlan, or naming the path.
Plan LoadPlan(const std::filesystem::path& path, PlanOptions options = {});

/// The plans shipped in datasets/plans/ (not its examples), by file stem:
/// "cuboid_pocket", "femoral_neck_osteotomy", "half_sphere". They are compiled
/// into the library at configure time, so that a program finds them from any
/// directory; the JSON files stay their single source.
std::vector<std::string> ShippedPlanNames();

/// Parses the shipped plan `name` (a file stem of ShippedPlanNames). The same
/// meshes as LoadPlan("datasets/plans/<name>.json"). @throws atc::Error naming
/// `name` and the shipped ones when there is no such plan.
Plan ShippedPlan(std::string_view name);

/// The mesh `mesh` of `plan` (e.g. "constraint"). @throws atc::Error naming
/// the plan, the mesh and the plan's meshes when it has none of that name.
const geometry::TriangleMesh& PlanMeshNamed(const Plan& plan, std::string_view mesh);

/// The README.md text `WritePlan` writes: title, description, frame, units,
/// what is protected, facing convention, and per file its triangle, vertex,
/// component and open-edge counts, bounding box and area; the fitted
/// primitives with their residuals, when there are any.
std::string PlanReadme(const Plan& plan, const std::string& plan_file_name);

/// One fit as the README's table row shows it, the cells joined by
/// `separator`: primitive, points file, n, rms_mm, max_mm, fitted values (mm).
std::string DescribeFit(const PlanFit& fit, std::string_view separator = " | ");

/// Writes every mesh in every format (`<out_dir>/<mesh>.<format>`) and README.md,
/// atomically, creating out_dir. @return the written paths.
/// @throws atc::Error naming the path on failure.
std::vector<std::filesystem::path> WritePlan(const Plan& plan, const std::filesystem::path& out_dir,
                                             const std::string& plan_file_name);

}  // namespace atc::datasets
