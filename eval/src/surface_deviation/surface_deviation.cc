#include "atc/eval/surface_deviation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <utility>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include "atc/common/error.h"

namespace atc::eval {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using CgalPoint = Kernel::Point_3;
using CgalTriangle = Kernel::Triangle_3;
using TriangleIterator = std::vector<CgalTriangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, TriangleIterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

double Deg2Rad(double deg) { return deg * std::numbers::pi / 180.0; }

// Interior angle of the triangle at corner `a`.
double CornerAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d u = b - a;
  const Eigen::Vector3d v = c - a;
  return std::atan2(u.cross(v).norm(), u.dot(v));
}

}  // namespace

void RegionRuleOptions::Validate() const {
  ATC_THROW_UNLESS(up_K.allFinite() && up_K.norm() > 1e-9,
                   "region rule: up_K must be a finite non-zero vector");
  ATC_THROW_UNLESS(horizontal_tolerance_deg >= 0 && horizontal_tolerance_deg < 45,
                   "region rule: horizontal_tolerance_deg = " << horizontal_tolerance_deg
                                                              << " must be in [0, 45)");
  ATC_THROW_UNLESS(
      vertical_tolerance_deg >= 0 && vertical_tolerance_deg < 45,
      "region rule: vertical_tolerance_deg = " << vertical_tolerance_deg << " must be in [0, 45)");
  ATC_THROW_UNLESS(
      level_tolerance_mm >= 0 && std::isfinite(level_tolerance_mm),
      "region rule: level_tolerance_mm = " << level_tolerance_mm << " must be finite and >= 0");
}

FaceRegions ClassifyFaceRegions(const geometry::TriangleMesh& mesh_K,
                                const RegionRuleOptions& options) {
  options.Validate();
  const Eigen::Vector3d up = options.up_K.normalized();
  const double cos_h = std::cos(Deg2Rad(options.horizontal_tolerance_deg));
  const double sin_v = std::sin(Deg2Rad(options.vertical_tolerance_deg));
  enum Kind { kHorizontal, kWall, kBowl };
  std::vector<Kind> kind(mesh_K.num_triangles(), kBowl);
  std::vector<double> height(mesh_K.num_triangles(), 0.0);
  double top = -std::numeric_limits<double>::infinity();
  double bottom = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < mesh_K.num_triangles(); ++f) {
    const geometry::Triangle t = mesh_K.triangle(f);
    const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a).normalized();
    const double c = n.dot(up);
    if (c >= cos_h) {
      kind[f] = kHorizontal;
      height[f] = up.dot(t.a + t.b + t.c) / 3.0;
      top = std::max(top, height[f]);
      bottom = std::min(bottom, height[f]);
    } else if (std::abs(c) <= sin_v) {
      kind[f] = kWall;
    }
  }
  const bool several_levels = top - bottom > options.level_tolerance_mm;
  FaceRegions out;
  std::map<std::string, int> index;
  auto label = [&](const std::string& name) {
    auto [it, inserted] = index.emplace(name, static_cast<int>(out.names.size()));
    if (inserted) out.names.push_back(name);
    return it->second;
  };
  out.face_region.resize(mesh_K.num_triangles());
  for (std::size_t f = 0; f < mesh_K.num_triangles(); ++f) {
    std::string name = "bowl";
    if (kind[f] == kWall) name = "walls";
    if (kind[f] == kHorizontal) {
      name = several_levels && height[f] >= top - options.level_tolerance_mm ? "top" : "floor";
    }
    out.face_region[f] = label(name);
  }
  return out;
}

struct SignedSurfaceDistance::Impl {
  geometry::TriangleMesh mesh;
  std::string source_name;
  std::vector<CgalTriangle> triangles;
  Tree tree;
  std::vector<Eigen::Vector3d> face_normal;
  // Pseudo-normals on welded vertices (exact position) and edges.
  std::vector<int> weld;  // Mesh vertex -> welded vertex.
  std::vector<Eigen::Vector3d> vertex_normal;
  std::map<std::pair<int, int>, Eigen::Vector3d> edge_normal;

  void BuildPseudoNormals();
  Eigen::Vector3d PseudoNormal(std::size_t face, const Eigen::Vector3d& closest) const;
};

void SignedSurfaceDistance::Impl::BuildPseudoNormals() {
  std::map<std::array<double, 3>, int> ids;
  weld.resize(mesh.vertices.size());
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    const Eigen::Vector3d& p = mesh.vertices[v];
    weld[v] = ids.emplace(std::array<double, 3>{p.x(), p.y(), p.z()}, static_cast<int>(ids.size()))
                  .first->second;
  }
  vertex_normal.assign(ids.size(), Eigen::Vector3d::Zero());
  face_normal.resize(mesh.num_triangles());
  for (std::size_t f = 0; f < mesh.num_triangles(); ++f) {
    const auto& idx = mesh.faces[f];
    const geometry::Triangle t = mesh.triangle(f);
    const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a).normalized();
    face_normal[f] = n;
    const std::array<Eigen::Vector3d, 3> p{t.a, t.b, t.c};
    for (int k = 0; k < 3; ++k) {
      vertex_normal[weld[idx[k]]] += CornerAngle(p[k], p[(k + 1) % 3], p[(k + 2) % 3]) * n;
      const int i = weld[idx[k]];
      const int j = weld[idx[(k + 1) % 3]];
      auto [it, inserted] = edge_normal.emplace(std::minmax(i, j), Eigen::Vector3d::Zero().eval());
      it->second += n;
    }
  }
}

// The pseudo-normal of the feature of `face` that holds `closest`: the face
// itself, one of its edges or one of its corners, from the barycentric
// coordinates of the closest point (a coordinate within a relative 1e-9 of
// zero puts the point on the opposite edge).
Eigen::Vector3d SignedSurfaceDistance::Impl::PseudoNormal(std::size_t face,
                                                          const Eigen::Vector3d& closest) const {
  const geometry::Triangle t = mesh.triangle(face);
  const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a);
  const double area2 = n.squaredNorm();
  const std::array<double, 3> bary{
      (t.c - t.b).cross(closest - t.b).dot(n) / area2,
      (t.a - t.c).cross(closest - t.c).dot(n) / area2,
      (t.b - t.a).cross(closest - t.a).dot(n) / area2,
  };
  constexpr double kEps = 1e-9;
  std::array<bool, 3> zero{};
  int zeros = 0;
  for (int k = 0; k < 3; ++k) zeros += (zero[k] = bary[k] <= kEps) ? 1 : 0;
  const auto& idx = mesh.faces[face];
  if (zeros == 0) return face_normal[face];
  if (zeros == 1) {
    const int k = zero[0] ? 0 : (zero[1] ? 1 : 2);
    const int i = weld[idx[(k + 1) % 3]];
    const int j = weld[idx[(k + 2) % 3]];
    return edge_normal.at(std::minmax(i, j)).normalized();
  }
  const int k = !zero[0] ? 0 : (!zero[1] ? 1 : 2);
  return vertex_normal[weld[idx[k]]].normalized();
}

SignedSurfaceDistance::SignedSurfaceDistance(geometry::TriangleMesh mesh_K, std::string source_name)
    : impl_(std::make_unique<Impl>()) {
  geometry::ValidateMesh(mesh_K, source_name);
  ATC_THROW_UNLESS(mesh_K.num_triangles() > 0, source_name << ": the mesh has no triangles");
  for (std::size_t f = 0; f < mesh_K.num_triangles(); ++f) {
    const geometry::Triangle t = mesh_K.triangle(f);
    ATC_THROW_UNLESS((t.b - t.a).cross(t.c - t.a).norm() > 1e-12,
                     source_name << ": face " << f << " is degenerate (zero area)");
  }
  impl_->mesh = std::move(mesh_K);
  impl_->source_name = std::move(source_name);
  impl_->triangles.reserve(impl_->mesh.num_triangles());
  for (std::size_t f = 0; f < impl_->mesh.num_triangles(); ++f) {
    const geometry::Triangle t = impl_->mesh.triangle(f);
    impl_->triangles.emplace_back(CgalPoint(t.a.x(), t.a.y(), t.a.z()),
                                  CgalPoint(t.b.x(), t.b.y(), t.b.z()),
                                  CgalPoint(t.c.x(), t.c.y(), t.c.z()));
  }
  impl_->tree.insert(impl_->triangles.cbegin(), impl_->triangles.cend());
  impl_->tree.build();
  impl_->tree.accelerate_distance_queries();
  impl_->BuildPseudoNormals();
}

SignedSurfaceDistance::~SignedSurfaceDistance() = default;
SignedSurfaceDistance::SignedSurfaceDistance(SignedSurfaceDistance&&) noexcept = default;
SignedSurfaceDistance& SignedSurfaceDistance::operator=(SignedSurfaceDistance&&) noexcept = default;

const geometry::TriangleMesh& SignedSurfaceDistance::mesh() const { return impl_->mesh; }
const std::string& SignedSurfaceDistance::source_name() const { return impl_->source_name; }

SurfaceQuery SignedSurfaceDistance::Query(const Eigen::Vector3d& p_KQ) const {
  const auto [point, primitive] =
      impl_->tree.closest_point_and_primitive(CgalPoint(p_KQ.x(), p_KQ.y(), p_KQ.z()));
  SurfaceQuery q;
  q.face = static_cast<std::size_t>(std::distance(impl_->triangles.cbegin(), primitive));
  q.closest_K = Eigen::Vector3d(point.x(), point.y(), point.z());
  q.normal_K = impl_->PseudoNormal(q.face, q.closest_K);
  const Eigen::Vector3d r = p_KQ - q.closest_K;
  const double d = r.norm();
  q.signed_distance_mm = r.dot(q.normal_K) < 0 ? -d : d;
  return q;
}

DeviationSummary SummarizeDeviations(std::span<const double> d) {
  ATC_THROW_UNLESS(!d.empty(), "no deviations to summarise");
  DeviationSummary s;
  s.n = d.size();
  std::vector<double> sorted(d.begin(), d.end());
  double sum = 0, sum2 = 0;
  std::size_t negative = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    ATC_THROW_UNLESS(std::isfinite(d[i]), "deviation " << i << " is not finite");
    sum += d[i];
    sum2 += d[i] * d[i];
    negative += d[i] < 0 ? 1 : 0;
  }
  std::sort(sorted.begin(), sorted.end());
  const double n = static_cast<double>(s.n);
  s.mean_mm = sum / n;
  s.rms_mm = std::sqrt(sum2 / n);
  s.min_mm = sorted.front();
  s.max_mm = sorted.back();
  auto percentile = [&](double q) {
    const double pos = q * (n - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, s.n - 1);
    return sorted[lo] + (pos - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
  };
  s.p05_mm = percentile(0.05);
  s.p95_mm = percentile(0.95);
  s.overcut_max_mm = std::max(0.0, -s.min_mm);
  s.undercut_max_mm = std::max(0.0, s.max_mm);
  s.overcut_fraction = static_cast<double>(negative) / n;
  return s;
}

void SurfaceDeviationOptions::Validate() const {
  ATC_THROW_UNLESS(std::isfinite(max_distance_mm) && max_distance_mm > 0,
                   "max_distance_mm = " << max_distance_mm << " must be finite and > 0");
  for (const BoxRegion& b : boxes) {
    ATC_THROW_UNLESS(!b.name.empty(), "box region: the name is empty");
    ATC_THROW_UNLESS(
        b.min_K.allFinite() && b.max_K.allFinite() && (b.min_K.array() < b.max_K.array()).all(),
        "box region " << b.name << ": min must be below max on every axis");
  }
}

SurfaceDeviationResult ComputeSurfaceDeviation(const SignedSurfaceDistance& surface,
                                               const FaceRegions& regions,
                                               const Eigen::Matrix3Xd& p_KQ,
                                               const SurfaceDeviationOptions& options,
                                               const std::string& cloud_name) {
  options.Validate();
  ATC_THROW_UNLESS(regions.face_region.size() == surface.mesh().num_triangles(),
                   surface.source_name()
                       << ": " << regions.face_region.size() << " region labels for "
                       << surface.mesh().num_triangles() << " faces");
  for (const BoxRegion& b : options.boxes) {
    ATC_THROW_UNLESS(
        std::find(regions.names.begin(), regions.names.end(), b.name) == regions.names.end(),
        "box region " << b.name << ": " << surface.source_name()
                      << " already has a region of that name");
  }
  const auto n = static_cast<std::size_t>(p_KQ.cols());
  ATC_THROW_UNLESS(n > 0, cloud_name << ": the cloud has no points");
  SurfaceDeviationResult r;
  r.deviations_mm.resize(n);
  r.region.resize(n);
  r.outlier.resize(n);
  std::vector<double> inliers;
  std::vector<std::vector<double>> by_region(regions.names.size());
  std::vector<std::vector<double>> by_box(options.boxes.size());
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = p_KQ.col(static_cast<Eigen::Index>(i));
    ATC_THROW_UNLESS(p.allFinite(), cloud_name << ": point " << i << " is not finite");
    const SurfaceQuery q = surface.Query(p);
    r.deviations_mm[i] = q.signed_distance_mm;
    r.region[i] = regions.face_region[q.face];
    r.outlier[i] = std::abs(q.signed_distance_mm) > options.max_distance_mm;
    if (r.outlier[i]) {
      ++r.outliers;
      continue;
    }
    inliers.push_back(q.signed_distance_mm);
    by_region[static_cast<std::size_t>(r.region[i])].push_back(q.signed_distance_mm);
    for (std::size_t b = 0; b < options.boxes.size(); ++b) {
      const BoxRegion& box = options.boxes[b];
      if ((p.array() >= box.min_K.array()).all() && (p.array() <= box.max_K.array()).all()) {
        by_box[b].push_back(q.signed_distance_mm);
      }
    }
  }
  ATC_THROW_UNLESS(!inliers.empty(), cloud_name << ": all " << n << " points are farther than "
                                                << options.max_distance_mm << " mm from "
                                                << surface.source_name()
                                                << " (registration wrong, or wrong nominal?)");
  r.overall = SummarizeDeviations(inliers);
  auto add = [&](const std::string& name, const std::vector<double>& d) {
    if (d.empty()) {
      r.empty_regions.push_back(name);
    } else {
      r.regions[name] = SummarizeDeviations(d);
    }
  };
  for (std::size_t k = 0; k < regions.names.size(); ++k) add(regions.names[k], by_region[k]);
  for (std::size_t b = 0; b < options.boxes.size(); ++b) add(options.boxes[b].name, by_box[b]);
  return r;
}

}  // namespace atc::eval
