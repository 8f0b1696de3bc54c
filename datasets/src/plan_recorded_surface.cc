// The recorded surface of a plan (plan_internal.h): a patch the surgeon
// swept with the tracked pointer (OrthoCAD-style planning, paper Sec. 2.2),
// triangulated through the recorded points by CGAL's advancing-front surface
// reconstruction. The reconstruction interpolates, so every vertex is a
// recorded point; what it reports instead of a fit's residuals is the patch
// itself (triangles, area, longest edge, open edges) and the distance of the
// points it left out.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <utility>
#include <vector>

#include <CGAL/Advancing_front_surface_reconstruction.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include "atc/common/error.h"
#include "atc/geometry/collision_world.h"
#include "atc/geometry/principal_axes.h"

#include "plan_internal.h"

namespace atc::datasets::internal {
namespace {

using geometry::TriangleMesh;
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

// The advancing front's candidate priority with an edge bound (the
// Perimeter priority of CGAL's manual): a candidate facet with an edge longer
// than max_edge_mm is never taken, so the front stops at gaps wider than
// the bound instead of bridging them; 0 is CGAL's default priority.
struct EdgeBoundPriority {
  double max_edge_mm{0};
  template <typename AdvancingFront, typename CellHandle>
  double operator()(const AdvancingFront& adv, CellHandle& c, const int& index) const {
    if (max_edge_mm > 0) {
      const double bound2 = max_edge_mm * max_edge_mm;
      for (int i = 1; i <= 3; ++i) {
        const auto& a = c->vertex((index + i) % 4)->point();
        const auto& b = c->vertex((index + i % 3 + 1) % 4)->point();
        if (CGAL::squared_distance(a, b) > bound2) return adv.infinity();
      }
    }
    return adv.smallest_radius_delaunay_sphere(c, index);
  }
};

[[noreturn]] void Fail(const PrimitiveFields& p, const PlanFit& fit, const std::string& why) {
  throw Error(p.Where("fit") + ": " + fit.csv_path.string() + ": " + why);
}

// The free side of a recorded surface: along a direction ("normal") or
// away from a point in the protected material ("away_from").
struct FreeSide {
  Eigen::Vector3d v{Eigen::Vector3d::Zero()};
  bool is_point{false};
};

// Whether the consistently oriented component `members` faces away from the
// free side and must be flipped. A direction is compared with the
// component's area-weighted mean normal, a point with each triangle's
// direction from it, area-weighted: either within 5 deg of perpendicular is
// an ambiguous side.
bool FacesAway(const PrimitiveFields& p, const PlanFit& fit, const std::vector<Eigen::Vector3d>& v,
               const FreeSide& side, const std::vector<std::array<int, 3>>& faces,
               const std::vector<int>& members) {
  Eigen::Vector3d area_vector = Eigen::Vector3d::Zero();
  double along = 0, area = 0;
  for (int f : members) {
    const auto& t = faces[f];
    const Eigen::Vector3d a = (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]);
    area_vector += a;
    area += a.norm();
    const Eigen::Vector3d from = (v[t[0]] + v[t[1]] + v[t[2]]) / 3.0 - side.v;
    if (from.norm() > 0) along += a.dot(from.normalized());
  }
  const double cos_side = side.is_point ? along / area : area_vector.normalized().dot(side.v);
  const double angle_deg = std::acos(std::min(1.0, std::abs(cos_side))) * 180.0 / M_PI;
  if (!(angle_deg <= 90.0 - kMinHintAngleDeg)) {
    Fail(p, fit,
         std::string(side.is_point ? "the patch's normals (" : "the patch's mean normal (") +
             std::to_string(members.size()) + " triangles) are on average " + Number(angle_deg) +
             " deg from " + (side.is_point ? "the direction away from 'away_from'" : "'normal'") +
             ", within " + Number(kMinHintAngleDeg) +
             " deg of perpendicular: which side is free is ambiguous (give a 'normal' into the "
             "free side, or an 'away_from' point in the protected material)");
  }
  return cos_side < 0;
}

// Orients every connected component of `faces` consistently (neighbours
// traverse their shared edge in opposite directions), then flips each
// component that faces away from the free side.
void Orient(const PrimitiveFields& p, const PlanFit& fit, const std::vector<Eigen::Vector3d>& v,
            const FreeSide& side, std::vector<std::array<int, 3>>* faces) {
  std::map<std::pair<int, int>, std::vector<int>> edge_faces;
  for (int f = 0; f < static_cast<int>(faces->size()); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = (*faces)[f][k], b = (*faces)[f][(k + 1) % 3];
      edge_faces[{std::min(a, b), std::max(a, b)}].push_back(f);
    }
  }
  for (const auto& [edge, users] : edge_faces) {
    if (users.size() > 2) {
      Fail(p, fit,
           "the reconstruction is non-manifold: the edge between points " +
               std::to_string(edge.first + 1) + " and " + std::to_string(edge.second + 1) +
               " has " + std::to_string(users.size()) +
               " triangles (a smaller max_edge_mm, or fewer outliers)");
    }
  }
  // Whether face f runs a -> b.
  const auto runs = [&](int f, int a, int b) {
    for (int k = 0; k < 3; ++k) {
      if ((*faces)[f][k] == a && (*faces)[f][(k + 1) % 3] == b) return true;
    }
    return false;
  };
  std::vector<int> component(faces->size(), -1);
  int components = 0;
  for (int seed = 0; seed < static_cast<int>(faces->size()); ++seed) {
    if (component[seed] >= 0) continue;
    std::vector<int> stack{seed}, members;
    component[seed] = components;
    while (!stack.empty()) {
      const int f = stack.back();
      stack.pop_back();
      members.push_back(f);
      const auto& t = (*faces)[f];
      for (int k = 0; k < 3; ++k) {
        const int a = t[k], b = t[(k + 1) % 3];
        for (int g : edge_faces[{std::min(a, b), std::max(a, b)}]) {
          if (g == f) continue;
          if (component[g] < 0) {
            if (runs(g, a, b)) std::swap((*faces)[g][1], (*faces)[g][2]);
            component[g] = components;
            stack.push_back(g);
          } else if (runs(g, a, b)) {
            Fail(p, fit,
                 "the reconstruction is not orientable (its triangles cannot all face one side "
                 "of the patch, as on a Moebius strip): check the points for a fold");
          }
        }
      }
    }
    if (FacesAway(p, fit, v, side, *faces, members)) {
      for (int f : members) std::swap((*faces)[f][1], (*faces)[f][2]);
    }
    ++components;
  }
}

// The patch's statistics and the residuals: each point's distance to the
// patch (0 for its vertices, up to rounding).
void Summarize(const std::vector<Eigen::Vector3d>& pts, const TriangleMesh& mesh, std::size_t used,
               PlanFit* fit) {
  const geometry::MeshStats s = geometry::AnalyzeMesh(mesh);
  fit->triangles = s.triangles;
  fit->area_mm2 = s.area_mm2;
  fit->boundary_edges = s.boundary_edges;
  fit->unused_points = pts.size() - used;
  double longest = 0;
  for (const auto& t : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      longest = std::max(longest, (mesh.vertices[t[k]] - mesh.vertices[t[(k + 1) % 3]]).norm());
    }
  }
  fit->longest_edge_mm = longest;
  const geometry::CollisionWorld world(mesh);
  const double far = 2.0 * (s.bbox_max - s.bbox_min).norm() + 1.0;
  double sum = 0, max = 0;
  for (const auto& q : pts) {
    const double d = world.Distance(q, far + (q - s.bbox_min).norm());
    sum += d * d;
    max = std::max(max, d);
  }
  fit->rms_mm = std::sqrt(sum / static_cast<double>(pts.size()));
  fit->max_mm = max;
}

}  // namespace

TriangleMesh BuildRecordedSurface(const PrimitiveFields& p, const std::string& name, Scope* scope,
                                  TriangleBudget* budget) {
  const JsonFields& f = p.f;
  RejectUnknownOf(f, {"type", "name", "in", "transform", "fit", "normal", "away_from",
                      "max_edge_mm", "radius_ratio_bound"});
  if (!f.Has("fit")) {
    throw Error(f.file() + ": missing field '" + f.PathOf("fit") +
                "' (a surface is recorded: {\"points_csv\": FILE})");
  }
  if (f.Has("normal") == f.Has("away_from")) {
    FailAt(p, "",
           "give exactly one of 'normal' (a direction into the free side) and 'away_from' (a "
           "position in the protected material)");
  }
  FreeSide side;
  side.is_point = f.Has("away_from");
  side.v =
      side.is_point ? ReadPosition(f, "away_from", *scope) : ReadDirection(f, "normal", *scope);
  const double max_edge = f.Has("max_edge_mm") ? f.Number("max_edge_mm", FieldRange::Above(0)) : 0;
  const double ratio = f.Number("radius_ratio_bound", 5.0, FieldRange::Above(0));
  PlanFit fit;
  const FitPoints pts = ReadFitPoints(p, "surface", name, 3, *scope, &fit);
  const geometry::PrincipalAxes pa = geometry::PrincipalAxesOf(pts.p);
  if (!(pa.spread(2) > kCoincidentMm)) Fail(p, fit, "the points coincide: a surface needs area");
  if (!(pa.spread(1) > kFlatRatio * pa.spread(2))) {
    Fail(p, fit,
         "the points are collinear (spread across their line " + Number(pa.spread(1)) +
             " mm): a surface needs three non-collinear points");
  }
  // A triangulation of n points has fewer than 2 n triangles.
  budget->Charge(2.0 * static_cast<double>(pts.p.size()), p.Where());

  std::vector<Kernel::Point_3> points;
  points.reserve(pts.p.size());
  for (const auto& q : pts.p) points.emplace_back(q.x(), q.y(), q.z());
  std::vector<std::array<std::size_t, 3>> facets;
  CGAL::advancing_front_surface_reconstruction(
      points.begin(), points.end(), std::back_inserter(facets), EdgeBoundPriority{max_edge}, ratio);
  std::vector<std::array<int, 3>> faces;
  for (const auto& t : facets) {
    // CGAL adds a point off the plane of coplanar input; its facets are not
    // the patch's.
    if (std::max({t[0], t[1], t[2]}) >= pts.p.size()) continue;
    faces.push_back({static_cast<int>(t[0]), static_cast<int>(t[1]), static_cast<int>(t[2])});
  }
  if (faces.empty()) {
    Fail(p, fit,
         "the reconstruction of " + std::to_string(pts.p.size()) +
             " points produced no triangles (too sparse" +
             (max_edge > 0 ? " for max_edge_mm = " + Number(max_edge) : std::string()) + ")");
  }
  Orient(p, fit, pts.p, side, &faces);

  // Only the points the patch uses become vertices, in the file's order.
  std::vector<int> index(pts.p.size(), -1);
  for (const auto& t : faces) {
    for (int i : t) index[i] = 0;
  }
  TriangleMesh mesh;
  for (std::size_t i = 0; i < pts.p.size(); ++i) {
    if (index[i] < 0) continue;
    index[i] = static_cast<int>(mesh.vertices.size());
    mesh.vertices.push_back(pts.p[i]);
  }
  for (const auto& t : faces) mesh.faces.push_back({index[t[0]], index[t[1]], index[t[2]]});
  Summarize(pts.p, mesh, mesh.vertices.size(), &fit);
  // The facing the README shows: the direction, or the mean normal.
  fit.direction = side.v;
  if (side.is_point) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
      const geometry::Triangle t = mesh.triangle(i);
      mean += (t.b - t.a).cross(t.c - t.a);
    }
    fit.direction = mean.normalized();
  }
  scope->fits.push_back(std::move(fit));
  return mesh;
}

}  // namespace atc::datasets::internal
