#pragma once
/// @file
/// Declarative planning (OrthoCAD-style, paper Sec. 2.2): a JSON file lists
/// construction elements (points, lines) and surface primitives (planes with
/// holes, boxes, spheres and caps, cylinders and cones, surfaces of revolution);
/// each surface goes into one or more named output meshes (conventionally the
/// `constraint` mesh the burr must not cross and the `cad` mesh of the nominal
/// target surface). The schema is documented in datasets/README.md.

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "atc/geometry/triangle_mesh.h"

namespace atc::datasets {

/// One assembled output mesh (in the plan's frame K, mm).
struct PlanMesh {
  std::string name{};         ///< File stem, e.g. "constraint".
  std::string description{};  ///< From the plan's "meshes" object.
  geometry::TriangleMesh mesh{};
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
};

/// Options of ParsePlan.
struct PlanOptions {
  /// Triangles the plan may assemble in all (a primitive placed in two meshes
  /// counts twice). Each primitive is charged an upper bound of its triangles
  /// from its parameters before it is built, so a small file cannot ask for
  /// gigabytes; the shipped plans need about 20000.
  std::size_t max_triangles{20'000'000};
};

/// Parses a plan and assembles its meshes.
/// @param source_name names the file in every error message.
/// @throws atc::Error "<source>: <where>: <field>: <what>", where is
///         "primitives[<index>] (<type> '<name>')" for primitive errors, on
///         malformed JSON (with line and column), a missing or mistyped field, an
///         unknown field or type, an unknown or forward reference to a point or
///         line, invalid geometry, a mesh that receives no triangles, or more
///         triangles than options.max_triangles.
Plan ParsePlan(std::string_view json_text, const std::string& source_name,
               const PlanOptions& options = {});

/// Reads and parses a plan file. @throws atc::Error as ParsePlan, or naming the path.
Plan LoadPlan(const std::filesystem::path& path);

/// The README.md text `WritePlan` writes: title, description, frame, units,
/// what is protected, facing convention, and per file its triangle, vertex,
/// component and open-edge counts, bounding box and area.
std::string PlanReadme(const Plan& plan, const std::string& plan_file_name);

/// Writes every mesh in every format (`<out_dir>/<mesh>.<format>`) and README.md,
/// atomically, creating out_dir. @return the written paths.
/// @throws atc::Error naming the path on failure.
std::vector<std::filesystem::path> WritePlan(const Plan& plan, const std::filesystem::path& out_dir,
                                             const std::string& plan_file_name);

}  // namespace atc::datasets
