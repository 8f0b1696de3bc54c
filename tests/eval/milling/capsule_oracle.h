#pragma once
/// @file
/// Test oracle for material removal, written independently of the library's
/// closed forms: the part of a line inside a capsule is found numerically from
/// the point-to-segment distance only (golden-section search for the closest
/// approach, then bisection for the two crossings of distance == radius), and
/// the first material point along a probe line is the first point of the block
/// not covered by the union of those intervals over ALL capsules (brute force).

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "utils/golden_section.h"

namespace atc::testing {

/// A capsule as the oracle sees it (kept separate from atc::eval::Capsule on
/// purpose, so that a bug there cannot leak into the oracle).
struct OracleCapsule {
  Eigen::Vector3d a;
  Eigen::Vector3d b;
  double r;
};

inline double DistanceToSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                const Eigen::Vector3d& b) {
  const Eigen::Vector3d w = b - a;
  const double l2 = w.squaredNorm();
  double t = l2 > 0.0 ? (p - a).dot(w) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (p - (a + t * w)).norm();
}

/// [s0, s1] of the line o + s d (d unit) inside the capsule, or nullopt.
/// Accurate to ~1e-10 mm except for lines within ~1e-9 mm of tangency.
inline std::optional<std::pair<double, double>> OracleLineCapsule(const Eigen::Vector3d& o,
                                                                  const Eigen::Vector3d& d,
                                                                  const OracleCapsule& c) {
  const auto dist = [&](double s) { return DistanceToSegment(o + s * d, c.a, c.b); };
  // Bracket: the closest approach lies within reach of the segment's ends.
  const double s_a = (c.a - o).dot(d);
  const double s_b = (c.b - o).dot(d);
  const double lo = std::min(s_a, s_b) - c.r - 1.0;
  const double hi = std::max(s_a, s_b) + c.r + 1.0;
  // Golden-section search on the convex distance.
  const Bracket br = GoldenSection(dist, lo, hi, 1e-12, 200);
  const double s_star = 0.5 * (br.lo + br.hi);
  if (dist(s_star) > c.r) return std::nullopt;
  const auto crossing = [&](double inside, double outside) {
    for (int it = 0; it < 200; ++it) {
      const double m = 0.5 * (inside + outside);
      if (m == inside || m == outside) break;
      if (dist(m) <= c.r) {
        inside = m;
      } else {
        outside = m;
      }
    }
    return inside;
  };
  const double reach = std::abs(s_b - s_a) + 2.0 * c.r + 2.0;
  return std::make_pair(crossing(s_star, s_star - reach), crossing(s_star, s_star + reach));
}

/// Parameter range [s0, s1] of the line inside the box [0, size] (block frame).
inline std::optional<std::pair<double, double>> OracleClipBox(const Eigen::Vector3d& o,
                                                              const Eigen::Vector3d& d,
                                                              const Eigen::Vector3d& size,
                                                              double s0, double s1) {
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < 0.0 || o[a] > size[a]) return std::nullopt;
      continue;
    }
    double t0 = -o[a] / d[a];
    double t1 = (size[a] - o[a]) / d[a];
    if (t0 > t1) std::swap(t0, t1);
    s0 = std::max(s0, t0);
    s1 = std::min(s1, t1);
  }
  if (s0 > s1) return std::nullopt;
  return std::make_pair(s0, s1);
}

/// First material point along o + s d, s in [0, max_s]: the first point of the
/// box not inside any capsule (all given in the block frame), brute force.
inline std::optional<double> OracleFirstHit(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                            double max_s, const Eigen::Vector3d& box_size,
                                            const std::vector<OracleCapsule>& capsules) {
  const auto clip = OracleClipBox(o, d, box_size, 0.0, max_s);
  if (!clip) return std::nullopt;
  std::vector<std::pair<double, double>> ivs;
  for (const OracleCapsule& c : capsules) {
    // Cheap exact reject: the line stays farther than r from both end spheres'
    // bounding sphere of the whole segment.
    const Eigen::Vector3d mid = 0.5 * (c.a + c.b);
    const double bound = 0.5 * (c.b - c.a).norm() + c.r;
    if ((mid - o).cross(d).norm() > bound) continue;
    if (auto iv = OracleLineCapsule(o, d, c)) ivs.push_back(*iv);
  }
  std::sort(ivs.begin(), ivs.end());
  double cursor = clip->first;
  for (const auto& iv : ivs) {
    if (iv.first > cursor) break;
    cursor = std::max(cursor, iv.second);
  }
  if (cursor > clip->second) return std::nullopt;
  return cursor;
}

}  // namespace atc::testing
