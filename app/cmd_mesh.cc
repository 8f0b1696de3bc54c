// atc mesh check FILE... [--json] [--strict]: topology, orientation and size
// of mesh files (AnalyzeMesh, CheckOrientation).
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/geometry/triangle_mesh.h"

#include "command.h"
#include "mesh_orientation.h"

namespace atc::app {
namespace {

using json = nlohmann::ordered_json;

struct MeshCheckArgs {
  std::vector<std::string> files;
  bool json = false;
  bool strict = false;
};

// What --strict refuses: degenerate faces, non-manifold edges, triangles
// reversed against their neighbours. Open edges are not refused: constraints
// are surfaces. Empty when the mesh passes.
std::string StrictProblems(const geometry::MeshStats& s, const OrientationReport& o) {
  std::string out;
  const auto add = [&](std::size_t n, const char* what) {
    if (n > 0) out += (out.empty() ? "" : ", ") + std::to_string(n) + " " + what;
  };
  add(s.degenerate_faces, "degenerate faces");
  add(s.non_manifold_edges, "non-manifold edges");
  add(o.reversed_triangles.size(), "triangles reversed against their neighbours");
  add(o.non_orientable_patches, "non-orientable patches");
  return out;
}

std::string FirstFew(const std::vector<std::size_t>& v) {
  std::string out;
  for (std::size_t k = 0; k < v.size() && k < 10; ++k) {
    out += (k ? ", " : "") + std::to_string(v[k]);
  }
  return v.size() > 10 ? out + ", ..." : out;
}

// Checks one file; prints its text block (or returns its JSON). Returns the
// --strict problems ("" when none).
std::string CheckOne(const std::string& file, const MeshCheckArgs& args, json* out) {
  // Keep zero-area triangles: counting them is part of the check.
  geometry::MeshLoadOptions options;
  options.min_triangle_area_mm2 = -1.0;
  options.clean = false;
  const geometry::LoadedMesh loaded = geometry::LoadMesh(file, options);
  // What the toolkit's own load (as `atc run` reads constraints) welds and
  // collapses; it throws when nothing but degenerate triangles remains.
  const geometry::MeshLoadReport cleaned = geometry::LoadMesh(file).report;
  const geometry::MeshCleanReport& c = cleaned.clean;
  const geometry::MeshStats s = geometry::AnalyzeMesh(loaded.mesh);
  const OrientationReport o = CheckOrientation(loaded.mesh);
  const Eigen::Vector3d size = s.bbox_max - s.bbox_min;
  std::vector<std::string> warnings;
  // A surgical geometry spans millimetres to decimetres; under 1 unit it is
  // almost surely in metres, which ATC would read as a sub-millimetre part.
  if (size.maxCoeff() < 1.0) {
    char buf[256];
    std::snprintf(buf, sizeof(buf),
                  "the mesh spans only %.3g mm; it is likely in metres: scale it by 1000 "
                  "(meshes are read as millimetres)",
                  size.maxCoeff());
    warnings.emplace_back(buf);
  }
  for (const auto& w : warnings)
    std::fprintf(stderr, "atc: warning: %s: %s\n", file.c_str(), w.c_str());
  if (args.json) {
    *out = {{"file", file},
            {"triangles", s.triangles},
            {"vertices", s.vertices},
            {"components", s.components},
            {"open_edges", s.boundary_edges},
            {"non_manifold_edges", s.non_manifold_edges},
            {"degenerate_faces", s.degenerate_faces},
            {"inconsistent_edges", o.inconsistent_edges},
            {"reversed_triangles", o.reversed_triangles},
            {"non_orientable_patches", o.non_orientable_patches},
            {"bbox_min_mm", {s.bbox_min.x(), s.bbox_min.y(), s.bbox_min.z()}},
            {"bbox_max_mm", {s.bbox_max.x(), s.bbox_max.y(), s.bbox_max.z()}},
            {"area_mm2", s.area_mm2},
            {"polygons_read", loaded.report.polygons_read},
            {"polygons_triangulated", loaded.report.polygons_triangulated},
            {"float32_input", cleaned.float32_input},
            {"weld_tolerance_mm", cleaned.weld_tolerance_mm},
            {"vertices_welded", c.vertices_welded},
            {"max_weld_distance_mm", c.max_weld_distance_mm},
            {"needles_collapsed", c.needles_collapsed},
            {"degenerate_collapsed", c.degenerate_collapsed},
            {"segments_kept", c.segments_kept},
            {"points_dropped", c.points_dropped},
            {"warnings", warnings}};
    return StrictProblems(s, o);
  }
  std::printf(
      "file:               %s\n"
      "triangles:          %zu\n"
      "vertices:           %zu (welded by exact position)\n"
      "components:         %zu\n"
      "open edges:         %zu (boundary: used by one triangle)\n"
      "non-manifold edges: %zu (used by more than two triangles)\n"
      "degenerate faces:   %zu (area <= 1e-12 mm^2)\n",
      file.c_str(), s.triangles, s.vertices, s.components, s.boundary_edges, s.non_manifold_edges,
      s.degenerate_faces);
  if (o.reversed_triangles.empty() && o.non_orientable_patches == 0) {
    std::printf("orientation:        consistent\n");
  } else {
    std::printf(
        "orientation:        %zu triangles reversed against their neighbours (0-based: %s), "
        "%zu inconsistent edges, %zu non-orientable patches\n",
        o.reversed_triangles.size(), FirstFew(o.reversed_triangles).c_str(), o.inconsistent_edges,
        o.non_orientable_patches);
  }
  std::printf(
      "bbox min:           %.6g %.6g %.6g mm\n"
      "bbox max:           %.6g %.6g %.6g mm\n"
      "size:               %.6g x %.6g x %.6g mm\n"
      "area:               %.6g mm^2\n"
      "polygons:           %zu read, %zu with more than 3 corners (fan-split)\n",
      s.bbox_min.x(), s.bbox_min.y(), s.bbox_min.z(), s.bbox_max.x(), s.bbox_max.y(),
      s.bbox_max.z(), size.x(), size.y(), size.z(), s.area_mm2, loaded.report.polygons_read,
      loaded.report.polygons_triangulated);
  std::printf(
      "welded:             %zu vertices within %.3g mm (%s coordinates), farthest %.3g mm\n"
      "collapsed:          %zu needles, %zu degenerate faces to their edges; %zu edges kept as "
      "segments, %zu point-sized faces dropped\n",
      c.vertices_welded, cleaned.weld_tolerance_mm, cleaned.float32_input ? "float32" : "double",
      c.max_weld_distance_mm, c.needles_collapsed, c.degenerate_collapsed, c.segments_kept,
      c.points_dropped);
  return StrictProblems(s, o);
}

void RunMeshCheck(const MeshCheckArgs& args) {
  json all = json::array();
  std::vector<std::string> failed;
  for (std::size_t i = 0; i < args.files.size(); ++i) {
    const std::string& file = args.files[i];
    if (i > 0 && !args.json) std::printf("\n");
    std::string error;
    try {
      json one;
      const std::string problems = CheckOne(file, args, &one);
      if (args.json) all.push_back(one);
      if (args.strict && !problems.empty()) error = file + ": --strict: " + problems;
    } catch (const std::exception& e) {
      error = e.what();
      if (args.json) all.push_back(json{{"file", file}, {"error", error}});
    }
    if (error.empty()) continue;
    if (args.files.size() == 1) {
      if (args.json) std::printf("%s\n", all.dump(2).c_str());
      throw WorkFailed(error);
    }
    std::fprintf(stderr, "atc: error: %s\n", error.c_str());
    failed.push_back(file);
  }
  if (args.json) std::printf("%s\n", all.dump(2).c_str());
  if (!failed.empty()) {
    std::string list;
    for (const auto& f : failed) list += (list.empty() ? "" : ", ") + f;
    throw WorkFailed(std::to_string(failed.size()) + " of " + std::to_string(args.files.size()) +
                     " meshes failed (" + list + ")");
  }
}

void Setup(CLI::App& root) {
  CLI::App* mesh = root.add_subcommand("mesh", "Mesh tools");
  mesh->require_subcommand(1);
  auto args = std::make_shared<MeshCheckArgs>();
  CLI::App* check = mesh->add_subcommand(
      "check",
      "Print triangles, vertices, components, open and non-manifold edges, degenerate faces, "
      "orientation, bounding box and area of meshes (STL/OBJ/OFF/PLY, mm), and what loading "
      "welds and collapses");
  check->add_option("files", args->files, "Mesh files")->required();
  check->add_flag("--json", args->json, "Print a JSON array, one object per mesh");
  check->add_flag("--strict", args->strict,
                  "Exit 1 when a mesh has degenerate faces, non-manifold edges or triangles "
                  "reversed against their neighbours");
  check->callback([args] { RunMeshCheck(*args); });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
