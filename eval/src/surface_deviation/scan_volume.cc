#include "atc/eval/scan_volume.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "atc/common/error.h"

namespace atc::eval {
namespace {

using Eigen::Vector3d;

struct Corner {
  Vector3d p;
  SurfaceQuery q;
};

// Integral of max(0, d) over a triangle of `area` on which d is affine with
// corner values d[0..2]: the part where d > 0 is a triangle (one positive
// corner) or the whole minus one (two), found where d crosses zero on the edges.
double PositivePart(double area, std::array<double, 3> d) {
  const int positive = (d[0] > 0) + (d[1] > 0) + (d[2] > 0);
  if (positive == 0) return 0.0;
  const double whole = area * (d[0] + d[1] + d[2]) / 3.0;
  if (positive == 3) return whole;
  // The lone corner: the positive one (positive == 1) or the non-positive one.
  int i = 0;
  for (int k = 0; k < 3; ++k) {
    if ((d[k] > 0) == (positive == 1)) i = k;
  }
  const double di = d[i], dj = d[(i + 1) % 3], dk = d[(i + 2) % 3];
  // Sub-triangle at corner i up to the zero crossings t = di / (di - d).
  const double part = area * (di / (di - dj)) * (di / (di - dk)) * di / 3.0;
  return positive == 1 ? part : whole - part;
}

class Integrator {
 public:
  Integrator(const SignedSurfaceDistance& nominal, const ScanVolumeOptions& options)
      : nominal_(nominal), options_(options) {
    const geometry::TriangleMesh& m = nominal.mesh();
    normals_.reserve(m.num_triangles());
    Vector3d lo = m.vertices.front(), hi = lo;
    for (const Vector3d& v : m.vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    for (std::size_t f = 0; f < m.num_triangles(); ++f) {
      const geometry::Triangle t = m.triangle(f);
      normals_.push_back((t.b - t.a).cross(t.c - t.a).normalized());
    }
    // Coplanarity and "projects into the face" are decided to this length.
    tolerance_mm_ = 1e-9 * std::max(1.0, (hi - lo).norm());
  }

  Corner At(const Vector3d& p) const { return {p, nominal_.Query(p)}; }

  void Piece(const std::array<Corner, 3>& c, int level, ScanVolumeResult* out) const {
    const Vector3d cross = (c[1].p - c[0].p).cross(c[2].p - c[0].p);
    const double area = 0.5 * cross.norm();
    if (!(area > 0.0)) return;
    const Vector3d n_S = cross.normalized();
    const Corner centroid = At((c[0].p + c[1].p + c[2].p) / 3.0);
    std::array<double, 3> d{};
    if (OnePlane(c, centroid, &d)) {
      Add(area, d, std::abs(n_S.dot(normals_[c[0].q.face])), out);
      return;
    }
    if (level < options_.max_subdivision) {
      const Corner m01 = At(0.5 * (c[0].p + c[1].p));
      const Corner m12 = At(0.5 * (c[1].p + c[2].p));
      const Corner m20 = At(0.5 * (c[2].p + c[0].p));
      Piece({c[0], m01, m20}, level + 1, out);
      Piece({m01, c[1], m12}, level + 1, out);
      Piece({m20, m12, c[2]}, level + 1, out);
      Piece({m01, m12, m20}, level + 1, out);
      return;
    }
    for (int k = 0; k < 3; ++k) d[k] = c[k].q.signed_distance_mm;
    Add(area, d, std::abs(n_S.dot(centroid.q.normal_K)), out);
    out->approximated_area_mm2 += area;
  }

 private:
  // True when every corner and the centroid have their closest point inside a
  // face of the plane of corner 0's face (so d is that plane's affine
  // distance over the whole triangle); fills d with it.
  bool OnePlane(const std::array<Corner, 3>& c, const Corner& centroid,
                std::array<double, 3>* d) const {
    const std::size_t f = c[0].q.face;
    const Vector3d& n = normals_[f];
    const Vector3d& v =
        nominal_.mesh().vertices[static_cast<std::size_t>(nominal_.mesh().faces[f][0])];
    const auto on_plane = [&](const Corner& k, double* plane_d) {
      const std::size_t g = k.q.face;
      if (g != f) {
        const Vector3d& w =
            nominal_.mesh().vertices[static_cast<std::size_t>(nominal_.mesh().faces[g][0])];
        if (normals_[g].dot(n) < 1.0 - 1e-12 || std::abs(n.dot(w - v)) > tolerance_mm_) {
          return false;
        }
      }
      *plane_d = n.dot(k.p - v);
      return std::abs(*plane_d - k.q.signed_distance_mm) <= tolerance_mm_;
    };
    double dc = 0.0;
    return on_plane(c[0], &(*d)[0]) && on_plane(c[1], &(*d)[1]) && on_plane(c[2], &(*d)[2]) &&
           on_plane(centroid, &dc);
  }

  static void Add(double area, const std::array<double, 3>& d, double cos_angle,
                  ScanVolumeResult* out) {
    out->undercut_volume_mm3 += cos_angle * PositivePart(area, d);
    out->overcut_volume_mm3 += cos_angle * PositivePart(area, {-d[0], -d[1], -d[2]});
    out->projected_area_mm2 += cos_angle * area;
  }

  const SignedSurfaceDistance& nominal_;
  const ScanVolumeOptions& options_;
  std::vector<Vector3d> normals_;
  double tolerance_mm_{1e-9};
};

// Bounding-box diagonal, mm (0 for no vertices).
double Diagonal(const geometry::TriangleMesh& m) {
  Vector3d lo = Vector3d::Constant(std::numeric_limits<double>::infinity());
  Vector3d hi = -lo;
  for (const Vector3d& v : m.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  return m.vertices.empty() ? 0.0 : (hi - lo).norm();
}

}  // namespace

void ScanVolumeOptions::Validate() const {
  ATC_THROW_UNLESS(
      std::isfinite(max_distance_mm) && max_distance_mm > 0,
      "scan volume: max_distance_mm = " << max_distance_mm << " must be finite and > 0");
  ATC_THROW_UNLESS(max_subdivision >= 0 && max_subdivision <= 8,
                   "scan volume: max_subdivision = " << max_subdivision << " must be in [0, 8]");
}

void ValidateScanMesh(const geometry::TriangleMesh& scan_K, const std::string& scan_name) {
  ATC_THROW_UNLESS(scan_K.num_triangles() > 0, scan_name << ": the scan mesh has no triangles");
  geometry::ValidateMesh(scan_K, scan_name);
  const geometry::MeshStats stats = geometry::AnalyzeMesh(scan_K);
  ATC_THROW_UNLESS(stats.area_mm2 > 0, scan_name << ": the scan mesh has zero area");
  ATC_THROW_UNLESS(stats.non_manifold_edges == 0,
                   scan_name << ": the scan mesh is non-manifold (" << stats.non_manifold_edges
                             << " edges shared by more than two triangles); a scanned surface "
                                "has at most two triangles per edge");
}

void CheckScanMeshUnits(const geometry::TriangleMesh& scan, const std::string& scan_name,
                        const geometry::TriangleMesh& nominal, const std::string& nominal_name) {
  const double e = Diagonal(scan), n = Diagonal(nominal);
  const double ratio = e / n;
  // Also false for a NaN ratio (both meshes a single point).
  ATC_THROW_UNLESS(ratio > 0.01 && ratio < 100,
                   scan_name << ": the scan mesh spans " << e << " mm but " << nominal_name
                             << " spans " << n << " mm (ratio " << ratio
                             << "): units off by 1000? (--unit says the scan's unit)");
}

ScanVolumeResult ComputeScanVolumes(const SignedSurfaceDistance& nominal,
                                    const geometry::TriangleMesh& scan_K,
                                    const ScanVolumeOptions& options,
                                    const std::string& scan_name) {
  options.Validate();
  ValidateScanMesh(scan_K, scan_name);
  const Integrator integrator(nominal, options);
  ScanVolumeResult out;
  for (std::size_t t = 0; t < scan_K.num_triangles(); ++t) {
    const geometry::Triangle tri = scan_K.triangle(t);
    const double area = 0.5 * (tri.b - tri.a).cross(tri.c - tri.a).norm();
    if (!(area > 0.0)) continue;  // A segment left by the loader's cleaning.
    ++out.triangles;
    const std::array<Corner, 3> c{integrator.At(tri.a), integrator.At(tri.b), integrator.At(tri.c)};
    const bool outlier = std::any_of(c.begin(), c.end(), [&](const Corner& k) {
      return std::abs(k.q.signed_distance_mm) > options.max_distance_mm;
    });
    if (outlier) {
      ++out.excluded_triangles;
      out.excluded_area_mm2 += area;
      continue;
    }
    out.area_mm2 += area;
    integrator.Piece(c, 0, &out);
  }
  ATC_THROW_UNLESS(out.area_mm2 > 0, scan_name << ": every one of its " << out.triangles
                                               << " triangles has a corner farther than "
                                               << options.max_distance_mm << " mm from "
                                               << nominal.source_name()
                                               << " (not registered to the plan, or units?)");
  return out;
}

nlohmann::ordered_json ScanVolumeJson(const ScanVolumeResult& v, const ScanVolumeOptions& options) {
  return nlohmann::ordered_json{{"overcut_volume_mm3", v.overcut_volume_mm3},
                                {"undercut_volume_mm3", v.undercut_volume_mm3},
                                {"area_mm2", v.area_mm2},
                                {"projected_area_mm2", v.projected_area_mm2},
                                {"approximated_area_mm2", v.approximated_area_mm2},
                                {"triangles", v.triangles},
                                {"excluded",
                                 {{"triangles", v.excluded_triangles},
                                  {"area_mm2", v.excluded_area_mm2},
                                  {"max_distance_mm", options.max_distance_mm}}}};
}

}  // namespace atc::eval
