// CleanMesh: the weld (a hash grid of cells one tolerance wide) and the
// collapse of needles and degenerate triangles to the edges they bound.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "atc/common/error.h"
#include "atc/geometry/triangle_mesh.h"

namespace atc::geometry {
namespace {

struct CellKey {
  std::int64_t x, y, z;
  bool operator==(const CellKey&) const = default;
};
struct CellHash {
  std::size_t operator()(const CellKey& k) const {
    std::uint64_t h = static_cast<std::uint64_t>(k.x) * 0x9E3779B97F4A7C15ull;
    h ^= static_cast<std::uint64_t>(k.y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(k.z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h);
  }
};

// The representative of every vertex: the first vertex in file order within
// `tol` of it that is itself a representative. Cells are `tol` wide, so a
// representative within tol lies in one of the 27 cells around the vertex.
std::vector<std::int32_t> WeldMap(const std::vector<Eigen::Vector3d>& v, double tol,
                                  MeshCleanReport* report) {
  std::vector<std::int32_t> rep(v.size());
  struct ExactHash {
    std::size_t operator()(const Eigen::Vector3d& p) const {
      // + 0.0 hashes -0.0 as 0.0, which compares equal to it.
      return std::hash<double>()(p.x() + 0.0) ^ (std::hash<double>()(p.y() + 0.0) * 31u) ^
             (std::hash<double>()(p.z() + 0.0) * 1009u);
    }
  };
  struct ExactEq {
    bool operator()(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const { return a == b; }
  };
  double max_abs = 0.0;
  for (const auto& p : v) max_abs = std::max(max_abs, p.cwiseAbs().maxCoeff());
  // Below a double's resolution of the coordinates a tolerance is an exact
  // weld (and the cell indices would overflow).
  if (!(tol > 0.0) || max_abs / tol > 0x1p52) {
    std::unordered_map<Eigen::Vector3d, std::int32_t, ExactHash, ExactEq> seen;
    seen.reserve(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      rep[i] = seen.emplace(v[i], static_cast<std::int32_t>(i)).first->second;
    }
    return rep;
  }
  std::unordered_map<CellKey, std::vector<std::int32_t>, CellHash> grid;
  grid.reserve(v.size());
  const auto cell = [&](const Eigen::Vector3d& p) {
    return CellKey{static_cast<std::int64_t>(std::floor(p.x() / tol)),
                   static_cast<std::int64_t>(std::floor(p.y() / tol)),
                   static_cast<std::int64_t>(std::floor(p.z() / tol))};
  };
  for (std::size_t i = 0; i < v.size(); ++i) {
    const CellKey c = cell(v[i]);
    std::int32_t best = -1;
    double best_d = tol;
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find({c.x + dx, c.y + dy, c.z + dz});
          if (it == grid.end()) continue;
          for (const std::int32_t j : it->second) {
            const double d = (v[i] - v[j]).norm();
            if (d <= best_d && (best < 0 || d < best_d || j < best)) {
              best = j;
              best_d = d;
            }
          }
        }
      }
    }
    if (best < 0) {
      rep[i] = static_cast<std::int32_t>(i);
      grid[c].push_back(rep[i]);
      continue;
    }
    rep[i] = best;
    if (best_d > 0.0) {
      ++report->vertices_welded;
      report->max_weld_distance_mm = std::max(report->max_weld_distance_mm, best_d);
    }
  }
  return rep;
}

std::uint64_t EdgeKey(std::int32_t a, std::int32_t b) {
  return (static_cast<std::uint64_t>(std::min(a, b)) << 32) |
         static_cast<std::uint32_t>(std::max(a, b));
}

enum class Kind { kKeep, kNeedle, kDegenerate, kPoint };

// Whether a (welded) triangle is kept, a needle, degenerate or a point.
Kind Classify(const TriangleMesh& mesh, const std::array<std::int32_t, 3>& f,
              const MeshCleanOptions& options) {
  if (f[0] == f[1] && f[1] == f[2]) return Kind::kPoint;
  if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) return Kind::kDegenerate;
  const Eigen::Vector3d& a = mesh.vertices[f[0]];
  const Eigen::Vector3d& b = mesh.vertices[f[1]];
  const Eigen::Vector3d& c = mesh.vertices[f[2]];
  const double area2 = (b - a).cross(c - a).norm();
  if (0.5 * area2 <= options.min_triangle_area_mm2) return Kind::kDegenerate;
  const double longest =
      std::sqrt(std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()}));
  const double altitude = area2 / longest;
  if (altitude < options.needle_aspect * longest || altitude < options.weld_tolerance_mm) {
    return Kind::kNeedle;
  }
  return Kind::kKeep;
}

}  // namespace

void MeshCleanOptions::Validate() const {
  ATC_THROW_UNLESS(
      std::isfinite(weld_tolerance_mm) && weld_tolerance_mm >= 0.0,
      "MeshCleanOptions.weld_tolerance_mm must be finite and >= 0, got " << weld_tolerance_mm);
  ATC_THROW_UNLESS(std::isfinite(needle_aspect) && needle_aspect >= 0.0 && needle_aspect < 1.0,
                   "MeshCleanOptions.needle_aspect must be in [0, 1), got " << needle_aspect);
  ATC_THROW_UNLESS(
      std::isfinite(min_triangle_area_mm2),
      "MeshCleanOptions.min_triangle_area_mm2 must be finite, got " << min_triangle_area_mm2);
}

MeshCleanReport CleanMesh(TriangleMesh* mesh, const MeshCleanOptions& options) {
  options.Validate();
  ValidateMesh(*mesh, "CleanMesh");
  MeshCleanReport report;
  const std::vector<std::int32_t> rep = WeldMap(mesh->vertices, options.weld_tolerance_mm, &report);
  std::vector<std::array<std::int32_t, 3>> kept;
  std::vector<std::array<std::int32_t, 3>> removed;
  kept.reserve(mesh->faces.size());
  for (auto f : mesh->faces) {
    for (auto& i : f) i = rep[i];
    switch (Classify(*mesh, f, options)) {
      case Kind::kKeep:
        kept.push_back(f);
        break;
      case Kind::kNeedle:
        ++report.needles_collapsed;
        removed.push_back(f);
        break;
      case Kind::kDegenerate:
        ++report.degenerate_collapsed;
        removed.push_back(f);
        break;
      case Kind::kPoint:
        ++report.points_dropped;
        break;
    }
  }
  // An edge of a removed triangle that a kept triangle (or an earlier
  // segment) has is already a constraint; any other one stays as a segment.
  std::unordered_set<std::uint64_t> covered;
  covered.reserve(3 * kept.size());
  for (const auto& f : kept) {
    for (int k = 0; k < 3; ++k) covered.insert(EdgeKey(f[k], f[(k + 1) % 3]));
  }
  for (const auto& f : removed) {
    for (int k = 0; k < 3; ++k) {
      const std::int32_t a = f[k], b = f[(k + 1) % 3];
      if (a == b || !covered.insert(EdgeKey(a, b)).second) continue;
      kept.push_back({a, b, b});
      ++report.segments_kept;
    }
  }
  // Drop the vertices welded onto another; the others keep their order.
  std::vector<std::int32_t> index(mesh->vertices.size(), -1);
  std::size_t n = 0;
  for (std::size_t i = 0; i < mesh->vertices.size(); ++i) {
    if (rep[i] != static_cast<std::int32_t>(i)) continue;
    index[i] = static_cast<std::int32_t>(n);
    mesh->vertices[n++] = mesh->vertices[i];
  }
  mesh->vertices.resize(n);
  for (auto& f : kept) {
    for (auto& i : f) i = index[i];
  }
  mesh->faces = std::move(kept);
  return report;
}

}  // namespace atc::geometry
