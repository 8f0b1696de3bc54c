#include "atc/datasets/planning_primitives.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <list>
#include <map>
#include <utility>

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include "atc/common/error.h"

namespace atc::datasets {
namespace {

using geometry::TriangleMesh;

Eigen::Vector3d Unit(const Eigen::Vector3d& v, const char* what) {
  const double n = v.norm();
  ATC_THROW_UNLESS(std::isfinite(n) && n > 1e-12, what << " must be a non-zero finite vector");
  return v / n;
}

// The in-plane frame (U, V) with U x V = axis, U from `u_hint` projected.
std::pair<Eigen::Vector3d, Eigen::Vector3d> Frame(const Eigen::Vector3d& axis,
                                                  const Eigen::Vector3d& u_hint) {
  const Eigen::Vector3d a = Unit(axis, "axis/normal");
  Eigen::Vector3d u;
  if (u_hint.isZero(0)) {
    u = AnyPerpendicular(a);
  } else {
    const Eigen::Vector3d projected = u_hint - u_hint.dot(a) * a;
    ATC_THROW_UNLESS(projected.norm() > 1e-9 * std::max(1.0, u_hint.norm()),
                     "u_axis must not be parallel to the axis/normal");
    u = projected.normalized();
  }
  return {u, a.cross(u)};
}

void Flip(TriangleMesh* mesh) {
  for (auto& f : mesh->faces) std::swap(f[1], f[2]);
}

std::int32_t Index(std::size_t i) { return static_cast<std::int32_t>(i); }

// Appends triangles between two rings of `segments` vertices each (a ring may
// be a single pole vertex repeated). Orientation: outward for a ring sequence
// of increasing s about axis U x V.
void StitchRings(const std::vector<std::int32_t>& lower, const std::vector<std::int32_t>& upper,
                 TriangleMesh* mesh) {
  const std::size_t n = lower.size();
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t k = (j + 1) % n;
    const std::array<std::int32_t, 3> t1{lower[j], lower[k], upper[k]};
    const std::array<std::int32_t, 3> t2{lower[j], upper[k], upper[j]};
    for (const auto& t : {t1, t2}) {
      if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) mesh->faces.push_back(t);
    }
  }
}

// 2D polygon helpers for the planar region.
using Poly = std::vector<Eigen::Vector2d>;

Poly SampleShape(const PlanarShape& s, double max_edge) {
  Poly out;
  if (s.kind == PlanarShape::Kind::kCircle) {
    for (int j = 0; j < s.segments; ++j) {
      const double phi = 2.0 * M_PI * j / s.segments;
      out.emplace_back(s.centre_mm.x() + s.radius_mm * std::cos(phi),
                       s.centre_mm.y() + s.radius_mm * std::sin(phi));
    }
    return out;
  }
  // Rectangle, counter-clockwise from the (-u, -v) corner; corners exact.
  const Eigen::Vector2d lo = s.centre_mm - 0.5 * s.size_mm;
  const Eigen::Vector2d hi = s.centre_mm + 0.5 * s.size_mm;
  const int nu = std::max(1, static_cast<int>(std::ceil(s.size_mm.x() / max_edge - 1e-9)));
  const int nv = std::max(1, static_cast<int>(std::ceil(s.size_mm.y() / max_edge - 1e-9)));
  for (int i = 0; i < nu; ++i) out.emplace_back(lo.x() + s.size_mm.x() * i / nu, lo.y());
  for (int j = 0; j < nv; ++j) out.emplace_back(hi.x(), lo.y() + s.size_mm.y() * j / nv);
  for (int i = nu; i > 0; --i) out.emplace_back(lo.x() + s.size_mm.x() * i / nu, hi.y());
  for (int j = nv; j > 0; --j) out.emplace_back(lo.x(), lo.y() + s.size_mm.y() * j / nv);
  return out;
}

bool InsidePolygon(const Poly& poly, const Eigen::Vector2d& p) {
  bool inside = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto& a = poly[i];
    const auto& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

double DistanceToPolygon(const Poly& poly, const Eigen::Vector2d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d a = poly[i], b = poly[(i + 1) % poly.size()];
    const Eigen::Vector2d ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (a + t * ab - p).norm());
  }
  return best;
}

void ValidateShape(const PlanarShape& s, const char* what) {
  if (s.kind == PlanarShape::Kind::kCircle) {
    ATC_THROW_UNLESS(std::isfinite(s.radius_mm) && s.radius_mm > 0,
                     what << " radius must be > 0 (got " << s.radius_mm << ")");
    ATC_THROW_UNLESS(s.segments >= 3, what << " segments must be >= 3 (got " << s.segments << ")");
  } else {
    ATC_THROW_UNLESS(s.size_mm.allFinite() && s.size_mm.minCoeff() > 0,
                     what << " size must be > 0 on both axes (got " << s.size_mm.x() << " x "
                          << s.size_mm.y() << ")");
  }
  ATC_THROW_UNLESS(s.centre_mm.allFinite(), what << " centre must be finite");
}

struct FaceInfo {
  int nesting = -1;
};
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<std::int32_t, Kernel>;
using Fb0 = CGAL::Constrained_triangulation_face_base_2<Kernel>;
using Fb = CGAL::Triangulation_face_base_with_info_2<FaceInfo, Kernel, Fb0>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Cdt = CGAL::Constrained_Delaunay_triangulation_2<Kernel, Tds, CGAL::Exact_predicates_tag>;

// Nesting level of every face: 0 outside the outline, 1 inside it, 2 in the
// hole. Flood fill across unconstrained edges, stepping a level at constraints.
void MarkNesting(Cdt* cdt) {
  std::list<std::pair<Cdt::Face_handle, int>> border{{cdt->infinite_face(), 0}};
  while (!border.empty()) {
    auto [start, level] = border.front();
    border.pop_front();
    if (start->info().nesting != -1) continue;
    std::list<Cdt::Face_handle> queue{start};
    while (!queue.empty()) {
      Cdt::Face_handle f = queue.front();
      queue.pop_front();
      if (f->info().nesting != -1) continue;
      f->info().nesting = level;
      for (int i = 0; i < 3; ++i) {
        Cdt::Face_handle n = f->neighbor(i);
        if (n->info().nesting != -1) continue;
        if (cdt->is_constrained(Cdt::Edge(f, i))) {
          border.emplace_back(n, level + 1);
        } else {
          queue.push_back(n);
        }
      }
    }
  }
}

}  // namespace

Eigen::Vector3d AnyPerpendicular(const Eigen::Vector3d& direction) {
  const Eigen::Vector3d d = Unit(direction, "AnyPerpendicular: direction");
  int axis = 0;
  for (int k = 1; k < 3; ++k) {
    if (std::abs(d[k]) < std::abs(d[axis])) axis = k;
  }
  const Eigen::Vector3d e = Eigen::Vector3d::Unit(axis);
  return (e - e.dot(d) * d).normalized();
}

TriangleMesh MakeBoxSurface(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int cells,
                            unsigned open_faces, Facing facing) {
  ATC_THROW_UNLESS(lo.allFinite() && hi.allFinite() && (hi - lo).minCoeff() > 0,
                   "box: max_mm must exceed min_mm on every axis");
  ATC_THROW_UNLESS(cells >= 1 && cells <= 1000,
                   "box: cells must be in [1, 1000] (got " << cells << ")");
  ATC_THROW_UNLESS((open_faces & 63u) != 63u, "box: every face is open");
  // Vertices on a (cells+1)^3 lattice so that faces share edge vertices exactly.
  auto coord = [&](int axis, int i) {
    return i == cells ? hi[axis] : lo[axis] + (hi[axis] - lo[axis]) * i / cells;
  };
  std::map<std::array<int, 3>, std::int32_t> lattice;
  TriangleMesh mesh;
  auto vertex = [&](std::array<int, 3> ijk) {
    auto [it, inserted] = lattice.emplace(ijk, Index(mesh.vertices.size()));
    if (inserted) mesh.vertices.emplace_back(coord(0, ijk[0]), coord(1, ijk[1]), coord(2, ijk[2]));
    return it->second;
  };
  for (int axis = 0; axis < 3; ++axis) {
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;  // (a, b, axis) is right-handed.
    for (int side = 0; side < 2; ++side) {
      if (open_faces & (1u << (2 * axis + side))) continue;
      for (int i = 0; i < cells; ++i) {
        for (int j = 0; j < cells; ++j) {
          std::array<std::int32_t, 4> q;
          const int corner[4][2] = {{i, j}, {i + 1, j}, {i + 1, j + 1}, {i, j + 1}};
          for (int c = 0; c < 4; ++c) {
            std::array<int, 3> ijk{};
            ijk[axis] = side == 0 ? 0 : cells;
            ijk[a] = corner[c][0];
            ijk[b] = corner[c][1];
            q[c] = vertex(ijk);
          }
          // Counter-clockwise about +axis; the -axis side is flipped to face outward.
          if (side == 1) {
            mesh.faces.push_back({q[0], q[1], q[2]});
            mesh.faces.push_back({q[0], q[2], q[3]});
          } else {
            mesh.faces.push_back({q[0], q[2], q[1]});
            mesh.faces.push_back({q[0], q[3], q[2]});
          }
        }
      }
    }
  }
  if (facing == Facing::kInward) Flip(&mesh);
  return mesh;
}

namespace {

// A rectangle without a hole: a regular grid of right triangles, edges at
// most max_edge_mm (no sliver, the same cells a CAD export would give).
template <typename To3d>
TriangleMesh RectangleGrid(const PlanarShape& outline, double max_edge_mm, const To3d& to3d) {
  const int nu = std::max(1, static_cast<int>(std::ceil(outline.size_mm.x() / max_edge_mm - 1e-9)));
  const int nv = std::max(1, static_cast<int>(std::ceil(outline.size_mm.y() / max_edge_mm - 1e-9)));
  TriangleMesh mesh;
  const Eigen::Vector2d lo = outline.centre_mm - 0.5 * outline.size_mm;
  for (int j = 0; j <= nv; ++j) {
    for (int i = 0; i <= nu; ++i) {
      mesh.vertices.push_back(
          to3d({lo.x() + outline.size_mm.x() * i / nu, lo.y() + outline.size_mm.y() * j / nv}));
    }
  }
  auto idx = [&](int i, int j) { return Index(static_cast<std::size_t>(j * (nu + 1) + i)); };
  for (int j = 0; j < nv; ++j) {
    for (int i = 0; i < nu; ++i) {
      mesh.faces.push_back({idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)});
      mesh.faces.push_back({idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)});
    }
  }
  return mesh;
}

}  // namespace

TriangleMesh MakePlanarRegion(const PlanarRegion& region) {
  ATC_THROW_UNLESS(region.point_mm.allFinite(), "plane: point must be finite");
  ATC_THROW_UNLESS(std::isfinite(region.max_edge_mm) && region.max_edge_mm > 0,
                   "plane: max_edge_mm must be > 0 (got " << region.max_edge_mm << ")");
  ValidateShape(region.outline, "plane: outline");
  {
    // Bounded work: the interior lattice has about area / max_edge^2 points.
    const double extent = region.outline.kind == PlanarShape::Kind::kCircle
                              ? 2.0 * region.outline.radius_mm
                              : region.outline.size_mm.maxCoeff();
    ATC_THROW_UNLESS(extent / region.max_edge_mm <= 4000.0,
                     "plane: max_edge_mm " << region.max_edge_mm
                                           << " is too small for an outline of " << extent
                                           << " mm (at most 4000 edges across)");
  }
  // Named references, not a structured binding: clang 14 cannot capture those.
  const auto frame = Frame(region.normal, region.u_axis);
  const Eigen::Vector3d& U = frame.first;
  const Eigen::Vector3d& V = frame.second;
  auto to3d = [&](const Eigen::Vector2d& uv) {
    return Eigen::Vector3d(region.point_mm + U * uv.x() + V * uv.y());
  };
  const PlanarShape& outline = region.outline;

  if (!region.hole && outline.kind == PlanarShape::Kind::kRectangle) {
    return RectangleGrid(outline, region.max_edge_mm, to3d);
  }

  const Poly outer = SampleShape(outline, region.max_edge_mm);
  Poly inner;
  if (region.hole) {
    ValidateShape(*region.hole, "plane: hole");
    inner = SampleShape(*region.hole, region.max_edge_mm);
    for (const auto& p : inner) {
      ATC_THROW_UNLESS(InsidePolygon(outer, p) && DistanceToPolygon(outer, p) > 1e-6,
                       "plane: the hole must lie strictly inside the outline");
    }
    for (const auto& p : outer) {
      ATC_THROW_UNLESS(!InsidePolygon(inner, p), "plane: the hole must lie inside the outline");
    }
  }

  TriangleMesh mesh;
  Cdt cdt;
  auto add_point = [&](const Eigen::Vector2d& p) {
    Cdt::Vertex_handle vh = cdt.insert(Kernel::Point_2(p.x(), p.y()));
    vh->info() = Index(mesh.vertices.size());
    mesh.vertices.push_back(to3d(p));
    return vh;
  };
  for (const Poly* poly : std::array<const Poly*, 2>{&outer, &inner}) {
    std::vector<Cdt::Vertex_handle> handles;
    for (const auto& p : *poly) handles.push_back(add_point(p));
    for (std::size_t i = 0; i < handles.size(); ++i) {
      cdt.insert_constraint(handles[i], handles[(i + 1) % handles.size()]);
    }
  }
  // Interior lattice (rows offset by half a step: near-equilateral triangles),
  // kept away from the boundary by half a step so no sliver forms there.
  const double h = region.max_edge_mm;
  Eigen::Vector2d lo = outer.front(), hi = outer.front();
  for (const auto& p : outer) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double row = h * std::sqrt(3.0) / 2.0;
  const int rows = static_cast<int>(std::floor((hi.y() - lo.y()) / row));
  for (int r = 1; r <= rows; ++r) {
    const double y = lo.y() + r * row;
    const int cols = static_cast<int>(std::floor((hi.x() - lo.x()) / h)) + 1;
    for (int c = 0; c <= cols; ++c) {
      const Eigen::Vector2d p(lo.x() + c * h + ((r % 2) ? 0.5 * h : 0.0), y);
      if (!InsidePolygon(outer, p) || DistanceToPolygon(outer, p) < 0.5 * h) continue;
      if (!inner.empty() && (InsidePolygon(inner, p) || DistanceToPolygon(inner, p) < 0.5 * h)) {
        continue;
      }
      add_point(p);
    }
  }
  ATC_THROW_UNLESS(cdt.number_of_vertices() == mesh.vertices.size(),
                   "plane: boundary samples coincide (max_edge_mm or segments too small)");
  MarkNesting(&cdt);
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    if (f->info().nesting != 1) continue;
    mesh.faces.push_back({f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()});
  }
  return mesh;
}

TriangleMesh MakeSphereCapAbout(const Eigen::Vector3d& centre_mm, double radius_mm,
                                const Eigen::Vector3d& axis, double max_polar_rad, int rings,
                                int segments, Facing facing, const Eigen::Vector3d& u_axis) {
  ATC_THROW_UNLESS(centre_mm.allFinite(), "sphere: centre must be finite");
  ATC_THROW_UNLESS(std::isfinite(radius_mm) && radius_mm > 0,
                   "sphere: radius must be > 0 (got " << radius_mm << ")");
  ATC_THROW_UNLESS(rings >= 1 && rings <= 10000, "sphere: rings must be in [1, 10000]");
  ATC_THROW_UNLESS(segments >= 3 && segments <= 100000, "sphere: segments must be >= 3");
  ATC_THROW_UNLESS(max_polar_rad > 0 && max_polar_rad <= M_PI + 1e-12,
                   "sphere: the cap angle must be in (0, 180] degrees");
  ATC_THROW_UNLESS(static_cast<double>(rings) * segments <= 1e7,
                   "sphere: rings x segments must not exceed 1e7");
  const Eigen::Vector3d a = Unit(axis, "sphere: cap axis");
  const auto [U, V] = Frame(a, u_axis);
  const bool closed = max_polar_rad >= M_PI - 1e-12;
  TriangleMesh mesh;
  std::vector<std::vector<std::int32_t>> ring_index;
  mesh.vertices.push_back(centre_mm + radius_mm * a);
  ring_index.emplace_back(segments, 0);
  for (int i = 1; i <= rings; ++i) {
    const double th = max_polar_rad * i / rings;
    if (closed && i == rings) {
      mesh.vertices.push_back(centre_mm - radius_mm * a);
      ring_index.emplace_back(segments, Index(mesh.vertices.size() - 1));
      break;
    }
    // Exact rim values for the common right-angle cap, so that it welds to a plane.
    const double st = i == rings && std::abs(th - M_PI / 2) < 1e-12 ? 1.0 : std::sin(th);
    const double ct = i == rings && std::abs(th - M_PI / 2) < 1e-12 ? 0.0 : std::cos(th);
    std::vector<std::int32_t> ring;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2.0 * M_PI * j / segments;
      ring.push_back(Index(mesh.vertices.size()));
      mesh.vertices.push_back(centre_mm +
                              radius_mm * (st * (std::cos(ph) * U + std::sin(ph) * V) + ct * a));
    }
    ring_index.push_back(std::move(ring));
  }
  // Rings run from the pole downwards (decreasing s along a): stitch reversed.
  for (std::size_t i = 0; i + 1 < ring_index.size(); ++i) {
    StitchRings(ring_index[i + 1], ring_index[i], &mesh);
  }
  if (facing == Facing::kInward) Flip(&mesh);
  return mesh;
}

TriangleMesh MakeFrustum(const Eigen::Vector3d& base_mm, const Eigen::Vector3d& axis,
                         double radius_mm, double top_radius_mm, double height_mm, int segments,
                         int rings, Facing facing, const Eigen::Vector3d& u_axis) {
  ATC_THROW_UNLESS(base_mm.allFinite(), "cylinder: base must be finite");
  ATC_THROW_UNLESS(std::isfinite(height_mm) && height_mm > 0,
                   "cylinder: height must be > 0 (got " << height_mm << ")");
  ATC_THROW_UNLESS(std::isfinite(radius_mm) && std::isfinite(top_radius_mm) && radius_mm >= 0 &&
                       top_radius_mm >= 0 && radius_mm + top_radius_mm > 0,
                   "cylinder: radii must be >= 0 and not both 0");
  ATC_THROW_UNLESS(segments >= 3 && segments <= 100000, "cylinder: segments must be >= 3");
  ATC_THROW_UNLESS(rings >= 1 && rings <= 10000, "cylinder: rings must be in [1, 10000]");
  ATC_THROW_UNLESS(static_cast<double>(rings) * segments <= 1e7,
                   "cylinder: rings x segments must not exceed 1e7");
  const Eigen::Vector3d a = Unit(axis, "cylinder: axis");
  const auto [U, V] = Frame(a, u_axis);
  TriangleMesh mesh;
  std::vector<std::int32_t> previous;
  for (int i = 0; i <= rings; ++i) {
    const double t = static_cast<double>(i) / rings;
    const double r = i == rings ? top_radius_mm : radius_mm + (top_radius_mm - radius_mm) * t;
    const Eigen::Vector3d c = base_mm + a * (i == rings ? height_mm : height_mm * t);
    std::vector<std::int32_t> ring;
    if (r == 0) {
      ring.assign(segments, Index(mesh.vertices.size()));
      mesh.vertices.push_back(c);
    } else {
      for (int j = 0; j < segments; ++j) {
        const double ph = 2.0 * M_PI * j / segments;
        ring.push_back(Index(mesh.vertices.size()));
        mesh.vertices.push_back(c + r * (std::cos(ph) * U + std::sin(ph) * V));
      }
    }
    if (i > 0) StitchRings(previous, ring, &mesh);
    previous = std::move(ring);
  }
  if (facing == Facing::kInward) Flip(&mesh);
  return mesh;
}

RevolutionProfile::RevolutionProfile(std::vector<ProfilePiece> pieces, double blend_mm)
    : pieces_(std::move(pieces)), blend_mm_(blend_mm) {
  ATC_THROW_UNLESS(!pieces_.empty(), "revolution: profile has no pieces");
  ATC_THROW_UNLESS(std::isfinite(blend_mm) && blend_mm >= 0,
                   "revolution: blend_mm must be >= 0 (got " << blend_mm << ")");
  s_min_ = std::numeric_limits<double>::infinity();
  s_max_ = -s_min_;
  for (std::size_t i = 0; i < pieces_.size(); ++i) {
    const auto& p = pieces_[i];
    double lo = 0, hi = 0;
    if (p.kind == ProfilePiece::Kind::kSphere) {
      ATC_THROW_UNLESS(
          std::isfinite(p.centre_s_mm) && std::isfinite(p.radius_mm) && p.radius_mm > 0,
          "revolution: profile[" << i << "] (sphere): radius_mm must be > 0");
      lo = p.centre_s_mm - p.radius_mm;
      hi = p.centre_s_mm + p.radius_mm;
    } else {
      ATC_THROW_UNLESS(std::isfinite(p.s0_mm) && std::isfinite(p.s1_mm) && p.s1_mm > p.s0_mm,
                       "revolution: profile[" << i << "] (cone): s1_mm must exceed s0_mm");
      ATC_THROW_UNLESS(
          std::isfinite(p.r0_mm) && std::isfinite(p.r1_mm) && p.r0_mm >= 0 && p.r1_mm >= 0,
          "revolution: profile[" << i << "] (cone): radii must be >= 0");
      lo = p.s0_mm;
      hi = p.s1_mm;
    }
    s_min_ = std::min(s_min_, lo);
    s_max_ = std::max(s_max_, hi);
  }
}

double RevolutionProfile::RadiusAt(double s) const {
  double r = std::numeric_limits<double>::quiet_NaN();
  for (const auto& p : pieces_) {
    double value;
    if (p.kind == ProfilePiece::Kind::kSphere) {
      const double d = s - p.centre_s_mm;
      if (std::abs(d) > p.radius_mm) continue;
      value = std::sqrt(std::max(0.0, p.radius_mm * p.radius_mm - d * d));
    } else {
      if (s < p.s0_mm || s > p.s1_mm) continue;
      value = p.r0_mm + (p.r1_mm - p.r0_mm) * (s - p.s0_mm) / (p.s1_mm - p.s0_mm);
    }
    if (std::isnan(r)) {
      r = value;
    } else if (blend_mm_ > 0) {
      // Polynomial smooth maximum (C1): the plain max plus a bump where |a-b| < k.
      const double h = std::max(blend_mm_ - std::abs(r - value), 0.0) / blend_mm_;
      r = std::max(r, value) + h * h * blend_mm_ / 4.0;
    } else {
      r = std::max(r, value);
    }
  }
  return r;
}

TriangleMesh MakeRevolution(const Revolution& rev, const RevolutionProfile& profile) {
  ATC_THROW_UNLESS(rev.base_mm.allFinite(), "revolution: base must be finite");
  ATC_THROW_UNLESS(
      std::isfinite(rev.s_from_mm) && std::isfinite(rev.s_to_mm) && rev.s_to_mm > rev.s_from_mm,
      "revolution: the axial range must be non-empty (from " << rev.s_from_mm << " to "
                                                             << rev.s_to_mm << ")");
  ATC_THROW_UNLESS(rev.segments >= 3 && rev.segments <= 100000,
                   "revolution: segments must be >= 3");
  ATC_THROW_UNLESS(std::isfinite(rev.max_edge_mm) && rev.max_edge_mm > 0,
                   "revolution: max_edge_mm must be > 0");
  const auto [U, V] = Frame(rev.axis, rev.u_axis);
  const Eigen::Vector3d a = U.cross(V);

  // Kept intervals: the range minus the sorted exclusions.
  std::vector<Eigen::Vector2d> excluded = rev.exclude_s_mm;
  std::sort(excluded.begin(), excluded.end(),
            [](const Eigen::Vector2d& x, const Eigen::Vector2d& y) { return x.x() < y.x(); });
  std::vector<std::pair<double, double>> kept;
  double cursor = rev.s_from_mm;
  for (const auto& e : excluded) {
    ATC_THROW_UNLESS(e.allFinite() && e.y() > e.x(),
                     "revolution: an excluded interval must have end > start");
    ATC_THROW_UNLESS(e.x() > cursor && e.y() < rev.s_to_mm,
                     "revolution: excluded interval [" << e.x() << ", " << e.y()
                                                       << "] must lie inside the range and not "
                                                          "overlap another");
    kept.emplace_back(cursor, e.x());
    cursor = e.y();
  }
  kept.emplace_back(cursor, rev.s_to_mm);

  TriangleMesh mesh;
  constexpr int kDense = 20000;
  constexpr double kPole = 1e-9;
  for (const auto& [s0, s1] : kept) {
    // Arc length of the profile curve (s, r(s)) on a dense table.
    std::vector<double> ss(kDense + 1), arc(kDense + 1, 0.0);
    double r_prev = 0;
    for (int k = 0; k <= kDense; ++k) {
      ss[k] = k == kDense ? s1 : s0 + (s1 - s0) * k / kDense;
      const double r = profile.RadiusAt(ss[k]);
      ATC_THROW_UNLESS(std::isfinite(r), "revolution: the profile is undefined at s = "
                                             << ss[k] << " mm (no piece covers it)");
      if (k > 0) arc[k] = arc[k - 1] + std::hypot(ss[k] - ss[k - 1], r - r_prev);
      r_prev = r;
    }
    // Checked before the cast: max_edge_mm = 1e-300 made it overflow int.
    const double rings = std::ceil(arc.back() / rev.max_edge_mm - 1e-9);
    ATC_THROW_UNLESS(rings <= 100000 && rings * rev.segments <= 1e7,
                     "revolution: max_edge_mm " << rev.max_edge_mm
                                                << " is too small for a profile of " << arc.back()
                                                << " mm (rings x segments must not exceed 1e7)");
    const int m = std::max(1, static_cast<int>(rings));
    std::vector<std::int32_t> previous;
    for (int i = 0; i <= m; ++i) {
      double s;
      if (i == 0) {
        s = s0;
      } else if (i == m) {
        s = s1;
      } else {
        const double target = arc.back() * i / m;
        const auto it = std::lower_bound(arc.begin(), arc.end(), target);
        const std::size_t k = std::clamp<std::size_t>(it - arc.begin(), 1, kDense);
        const double t = (target - arc[k - 1]) / std::max(arc[k] - arc[k - 1], 1e-300);
        s = ss[k - 1] + t * (ss[k] - ss[k - 1]);
      }
      const double r = profile.RadiusAt(s);
      std::vector<std::int32_t> ring;
      if (r <= kPole) {
        ATC_THROW_UNLESS(i == 0 || i == m, "revolution: the profile radius is zero at s = "
                                               << s << " mm inside a kept interval");
        ring.assign(rev.segments, Index(mesh.vertices.size()));
        mesh.vertices.push_back(rev.base_mm + a * s);
      } else {
        for (int j = 0; j < rev.segments; ++j) {
          const double ph = 2.0 * M_PI * j / rev.segments;
          ring.push_back(Index(mesh.vertices.size()));
          mesh.vertices.push_back(rev.base_mm + a * s + r * (std::cos(ph) * U + std::sin(ph) * V));
        }
      }
      if (i > 0) StitchRings(previous, ring, &mesh);
      previous = std::move(ring);
    }
  }
  if (rev.facing == Facing::kInward) Flip(&mesh);
  return mesh;
}

std::size_t WeldVertices(TriangleMesh* mesh, double tolerance_mm) {
  ATC_THROW_UNLESS(std::isfinite(tolerance_mm) && tolerance_mm >= 0,
                   "weld tolerance must be >= 0 (got " << tolerance_mm << ")");
  const std::size_t before = mesh->vertices.size();
  std::vector<std::int32_t> remap(before);
  std::vector<Eigen::Vector3d> kept;
  if (tolerance_mm > 0) {
    double extent = 0;
    for (const auto& p : mesh->vertices) extent = std::max(extent, p.cwiseAbs().maxCoeff());
    ATC_THROW_UNLESS(extent / tolerance_mm < 1e15,
                     "weld tolerance " << tolerance_mm << " is too small for coordinates up to "
                                       << extent << " mm");
  }
  if (tolerance_mm == 0) {
    std::map<std::array<double, 3>, std::int32_t> exact;
    for (std::size_t i = 0; i < before; ++i) {
      const auto& p = mesh->vertices[i];
      auto [it, inserted] =
          exact.emplace(std::array<double, 3>{p.x(), p.y(), p.z()}, Index(kept.size()));
      if (inserted) kept.push_back(p);
      remap[i] = it->second;
    }
  } else {
    // Hash grid of cell size tolerance: a match lies in one of the 27 cells around.
    std::map<std::array<std::int64_t, 3>, std::vector<std::int32_t>> grid;
    auto cell = [&](const Eigen::Vector3d& p) {
      return std::array<std::int64_t, 3>{
          static_cast<std::int64_t>(std::floor(p.x() / tolerance_mm)),
          static_cast<std::int64_t>(std::floor(p.y() / tolerance_mm)),
          static_cast<std::int64_t>(std::floor(p.z() / tolerance_mm))};
    };
    for (std::size_t i = 0; i < before; ++i) {
      const auto& p = mesh->vertices[i];
      const auto c = cell(p);
      std::int32_t match = -1;
      for (int dx = -1; dx <= 1 && match < 0; ++dx) {
        for (int dy = -1; dy <= 1 && match < 0; ++dy) {
          for (int dz = -1; dz <= 1 && match < 0; ++dz) {
            const auto it = grid.find({c[0] + dx, c[1] + dy, c[2] + dz});
            if (it == grid.end()) continue;
            for (std::int32_t k : it->second) {
              if ((kept[k] - p).cwiseAbs().maxCoeff() <= tolerance_mm) {
                match = k;
                break;
              }
            }
          }
        }
      }
      if (match < 0) {
        match = Index(kept.size());
        kept.push_back(p);
        grid[c].push_back(match);
      }
      remap[i] = match;
    }
  }
  std::vector<std::array<std::int32_t, 3>> faces;
  faces.reserve(mesh->faces.size());
  for (const auto& f : mesh->faces) {
    const std::array<std::int32_t, 3> g{remap[f[0]], remap[f[1]], remap[f[2]]};
    if (g[0] != g[1] && g[1] != g[2] && g[0] != g[2]) faces.push_back(g);
  }
  // Drop vertices no face uses any more.
  std::vector<std::int32_t> used(kept.size(), -1);
  std::vector<Eigen::Vector3d> vertices;
  for (auto& f : faces) {
    for (auto& v : f) {
      if (used[v] < 0) {
        used[v] = Index(vertices.size());
        vertices.push_back(kept[v]);
      }
      v = used[v];
    }
  }
  mesh->vertices = std::move(vertices);
  mesh->faces = std::move(faces);
  return before - mesh->vertices.size();
}

}  // namespace atc::datasets
