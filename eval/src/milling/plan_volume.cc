#include "atc/eval/milling/plan_volume.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "atc/common/error.h"

namespace atc::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Length of [a0, a1] n [b0, b1] (0 when disjoint).
double Overlap(double a0, double a1, double b0, double b1) {
  return std::max(0.0, std::min(a1, b1) - std::max(a0, b0));
}

}  // namespace

BoxCavity::BoxCavity(const Eigen::Vector3d& min_K, const Eigen::Vector3d& max_K)
    : min_K_(min_K), max_K_(max_K) {
  for (int k = 0; k < 3; ++k) {
    ATC_THROW_UNLESS(min_K(k) < max_K(k) && !std::isnan(min_K(k)) && !std::isnan(max_K(k)),
                     "box cavity: min_K(" << k << ") = " << min_K(k) << " must be below max_K(" << k
                                          << ") = " << max_K(k));
  }
}

std::optional<std::pair<double, double>> BoxCavity::LineInterval(const Eigen::Vector3d& p_K,
                                                                 const Eigen::Vector3d& u_K) const {
  // Slab method: intersect the parameter ranges of the three slabs.
  double t0 = -kInf, t1 = kInf;
  for (int k = 0; k < 3; ++k) {
    if (u_K(k) == 0.0) {
      if (p_K(k) < min_K_(k) || p_K(k) > max_K_(k)) return std::nullopt;
      continue;
    }
    double a = (min_K_(k) - p_K(k)) / u_K(k);
    double b = (max_K_(k) - p_K(k)) / u_K(k);
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  if (!(t0 < t1)) return std::nullopt;
  return std::make_pair(t0, t1);
}

SphereCapCavity::SphereCapCavity(const Eigen::Vector3d& centre_K, double radius, double top_z)
    : centre_K_(centre_K), radius_(radius), top_z_(top_z) {
  ATC_THROW_UNLESS(centre_K.allFinite() && std::isfinite(top_z),
                   "sphere cap cavity: centre and top_z must be finite");
  ATC_THROW_UNLESS(std::isfinite(radius) && radius > 0,
                   "sphere cap cavity: radius = " << radius << " must be finite and > 0");
}

std::optional<std::pair<double, double>> SphereCapCavity::LineInterval(
    const Eigen::Vector3d& p_K, const Eigen::Vector3d& u_K) const {
  // |p + t u - c|^2 = r^2 with |u| = 1: t = -b +- sqrt(b^2 - (|p - c|^2 - r^2)).
  const Eigen::Vector3d w = p_K - centre_K_;
  const double b = w.dot(u_K);
  const double disc = b * b - (w.squaredNorm() - radius_ * radius_);
  if (disc <= 0.0) return std::nullopt;
  const double s = std::sqrt(disc);
  double t0 = -b - s, t1 = -b + s;
  // Clip to z <= top_z: p.z + t u.z <= top_z.
  if (u_K.z() > 0.0) {
    t1 = std::min(t1, (top_z_ - p_K.z()) / u_K.z());
  } else if (u_K.z() < 0.0) {
    t0 = std::max(t0, (top_z_ - p_K.z()) / u_K.z());
  } else if (p_K.z() > top_z_) {
    return std::nullopt;
  }
  if (!(t0 < t1)) return std::nullopt;
  return std::make_pair(t0, t1);
}

PlanVolumes ComputePlanVolumes(const DexelBlock& block, const PlannedCavity& cavity) {
  const geometry::RigidTransform& X_KB = block.options().X_KB;
  const double size_z = block.options().size.z();
  const Eigen::Vector3d u_K = X_KB.rotation() * Eigen::Vector3d::UnitZ();
  std::vector<float> z(2 * static_cast<std::size_t>(block.options().max_intervals));
  // Sums of column lengths (mm), scaled by the column area at the end.
  double over = 0.0, under = 0.0, planned = 0.0, material = 0.0;
  for (int j = 0; j < block.ny(); ++j) {
    for (int i = 0; i < block.nx(); ++i) {
      const Eigen::Vector2d c_B = block.ColumnCentre_B(i, j);
      // The column line: z_B = t, from the block's bottom (t = 0) to its top.
      const Eigen::Vector3d p_K = X_KB * Eigen::Vector3d(c_B.x(), c_B.y(), 0.0);
      const auto hit = cavity.LineInterval(p_K, u_K);
      double c0 = 0.0, c1 = 0.0;  // Cavity in the block's z range (empty when c0 == c1).
      if (hit) {
        c0 = std::clamp(hit->first, 0.0, size_z);
        c1 = std::clamp(hit->second, 0.0, size_z);
      }
      const double cavity_length = c1 - c0;
      const int n = block.ColumnIntervals(i, j, z.data());
      double m = 0.0, m_in_c = 0.0;
      for (int k = 0; k < n; ++k) {
        const double z0 = z[2 * k], z1 = z[2 * k + 1];
        m += z1 - z0;
        m_in_c += Overlap(z0, z1, c0, c1);
      }
      // |R \ C| = |R| - |R n C| = (size_z - |M|) - (|C| - |M n C|).
      over += (size_z - m) - (cavity_length - m_in_c);
      under += m_in_c;
      planned += cavity_length;
      material += m;
    }
  }
  const double area = block.resolution() * block.resolution();
  PlanVolumes v;
  v.column_area_mm2 = area;
  // Rounding of the float intervals can leave a -1e-7 overcut of a column: clamp the sums only.
  v.overcut_volume_mm3 = std::max(0.0, over * area);
  v.undercut_volume_mm3 = under * area;
  v.planned_volume_mm3 = planned * area;
  v.removed_volume_mm3 = block.InitialVolume() - material * area;
  return v;
}

}  // namespace atc::eval
