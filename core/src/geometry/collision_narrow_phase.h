#pragma once
// The narrow phase of CollisionWorld's sphere sweeps, one triangle at a time,
// and the constants that the hierarchy build, the gather and the sweep share
// (private to atc_core). Inline: the sweep calls these in its innermost loops,
// from another file than the one that builds the hierarchy.

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "atc/geometry/collision_world.h"

namespace atc::geometry::internal {

inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr int kMaxDepth = 60;
inline constexpr int kStackSize = 2 * kMaxDepth + 8;
inline constexpr int kLeafSize = 24;
inline constexpr int kBins = 12;
inline constexpr double kCullMarginMm = 1e-7;
// Entries of a sweep cache that get the vector culls' copy of their data:
// the nearest, which nearly every sweep reads. Copying all of them would cost
// a gather more than the later sweeps save.
inline constexpr int kCullEntries = 128;
// The data of the vector culls (CullPrims4, CullEntries4), four triangles at
// a time: for each block of four, field f of triangle j at
// [(block * fields + f) * 4 + j], with fields = kPrimCullFields in
// CollisionWorld::cull_ and kEntryCullFields in SweepCache::cull_.
enum CullField {
  kCullNormalX,
  kCullNormalY,
  kCullNormalZ,
  kCullCentroidX,
  kCullCentroidY,
  kCullCentroidZ,  // As DistanceLowerBound2 forms it.
  kCullRadius,     // Prim::radius, around the centroid.
  kPrimCullFields,
  kCullDistance = kPrimCullFields,  // SweepCache::Entry::distance_mm.
  kEntryCullFields
};
// Travel searched by a sweep's first pass (see Sweeper::SearchHierarchy): most controller
// sweeps find their first contact within a few micrometres of l.
inline constexpr double kPrefixTravelMm = 0.02;

struct Closest {
  Eigen::Vector3d point;
  ContactFeature feature;
};

// Closest point on triangle abc to q (Ericson, Real-Time Collision Detection 5.1.5),
// with the feature it lies on.
inline Closest ClosestOnTriangle(const Eigen::Vector3d& q, const Eigen::Vector3d& a,
                                 const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = q - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {a, ContactFeature::kVertex};
  const Eigen::Vector3d bp = q - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return {b, ContactFeature::kVertex};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    return {a + (d1 / (d1 - d3)) * ab, ContactFeature::kEdge};
  }
  const Eigen::Vector3d cp = q - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return {c, ContactFeature::kVertex};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    return {a + (d2 / (d2 - d6)) * ac, ContactFeature::kEdge};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    return {b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b), ContactFeature::kEdge};
  }
  const double denom = 1.0 / (va + vb + vc);
  return {a + ab * (vb * denom) + ac * (vc * denom), ContactFeature::kFace};
}

// Whether the segment diff + s m, s in [0, 1] (the sphere centre relative to
// a contact point on an edge or a vertex of pr), comes closer than `reach` to
// that edge's line or to the vertex.
template <typename PrimT>
inline bool EntersFeature(const Eigen::Vector3d& diff, const Eigen::Vector3d& m,
                          const Eigen::Vector3d& point, const PrimT& pr, double reach) {
  Eigen::Vector3d w = diff, v = m;
  // The edge the point lies on (nearest line; for a vertex, the point itself).
  const Eigen::Vector3d* corners[3] = {&pr.a, &pr.b, &pr.c};
  double best = kInf;
  Eigen::Vector3d dir = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d e = *corners[(k + 1) % 3] - *corners[k];
    const double ee = e.squaredNorm();
    if (!(ee > 0.0)) continue;
    const double off = (point - *corners[k]).cross(e).squaredNorm() / ee;
    if (off < best) {
      best = off;
      dir = e / std::sqrt(ee);
    }
  }
  const bool vertex = point == pr.a || point == pr.b || point == pr.c;
  if (!vertex) {
    w -= w.dot(dir) * dir;
    v -= v.dot(dir) * dir;
  }
  const double vv = v.squaredNorm();
  const double s = vv > 0.0 ? std::clamp(-w.dot(v) / vv, 0.0, 1.0) : 0.0;
  return (w + s * v).squaredNorm() < reach * reach;
}

// Entry time of the ray l + t m into a sphere of radius r around centre, for
// a start strictly outside it; kInf when it never enters.
// Grazing rays (disc <= graze_disc * |m|^2, see CastShell) do not count.
inline double EnterSphere(const Eigen::Vector3d& w /* l - centre */, const Eigen::Vector3d& m,
                          double mm, double r, double graze_disc) {
  const double c = w.squaredNorm() - r * r;
  const double b = 2.0 * w.dot(m);
  if (c <= 0.0 || b >= 0.0 || mm <= 0.0) return kInf;
  const double disc = b * b - 4.0 * mm * c;
  if (disc <= graze_disc * mm) return kInf;
  // Smaller root in the cancellation-free form 2c / (-b + sqrt(disc)).
  return c / (0.5 * (-b + std::sqrt(disc)));
}

struct Cast {
  double t{kInf};
  Eigen::Vector3d point{Eigen::Vector3d::Zero()};
  ContactFeature feature{ContactFeature::kFace};
};

// First contact of a sphere (radius r) moving along l + t m, t in [0, 1], with a
// triangle whose distance from l exceeds r: the ray against the Minkowski shell.
//
//
// A move that only grazes an edge cylinder or vertex sphere (the chord's depth
// r - d_min is at most graze_mm, e.g. sliding on a plane across the internal
// edge of a coplanar neighbour) is not a contact: a tangent ray does not enter
// the convex shell, and reporting it would stall the burr at every internal
// edge. The test uses the discriminant (depth ~ disc / (8 a r)) because the
// double root of a tangent ray is ill-conditioned (error ~ sqrt(eps)).
inline Cast CastShell(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                      const Eigen::Vector3d& n, const Eigen::Vector3d& l, const Eigen::Vector3d& m,
                      double r, double inward_tol, double graze_mm) {
  const double graze_disc = 8.0 * r * graze_mm;  // disc / a below this: depth <= graze_mm.
  Cast best;
  const double mm = m.squaredNorm();
  // Offset faces: only the side facing the start, only from outside the slab.
  const double pd = n.dot(l - a);
  const double dn = n.dot(m);
  if (std::abs(pd) > r) {
    const double side = pd > 0.0 ? 1.0 : -1.0;
    if (side * dn < -inward_tol) {
      const double t = (side * r - pd) / dn;
      if (t <= 1.0) {
        const Eigen::Vector3d foot = l + t * m - side * r * n;
        if ((b - a).cross(foot - a).dot(n) >= 0.0 && (c - b).cross(foot - b).dot(n) >= 0.0 &&
            (a - c).cross(foot - c).dot(n) >= 0.0) {
          best.t = t;
          best.point = foot;
          best.feature = ContactFeature::kFace;
        }
      }
    }
  }
  // Edge cylinders (finite: the projection must fall on the edge).
  const Eigen::Vector3d* corners[3] = {&a, &b, &c};
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d& p0 = *corners[k];
    const Eigen::Vector3d e = *corners[(k + 1) % 3] - p0;
    const double ee = e.squaredNorm();
    if (!(ee > 0.0)) continue;  // The repeated corner of a segment (a, b, b).
    const Eigen::Vector3d w = l - p0;
    const double we = w.dot(e) / ee, me = m.dot(e) / ee;
    const Eigen::Vector3d w_perp = w - we * e;
    const Eigen::Vector3d m_perp = m - me * e;
    const double qa = m_perp.squaredNorm();
    const double qc = w_perp.squaredNorm() - r * r;
    const double qb = 2.0 * w_perp.dot(m_perp);
    // Inside the infinite cylinder at the start: the finite one is entered
    // through its end caps, which the vertex spheres cover. A move parallel to
    // the edge (qa ~ 0) likewise only meets the caps.
    if (qc <= 0.0 || qb >= 0.0 || qa <= 1e-24 * mm) continue;
    const double disc = qb * qb - 4.0 * qa * qc;
    if (disc <= graze_disc * qa) continue;
    const double t = qc / (0.5 * (-qb + std::sqrt(disc)));
    if (t > 1.0 || t >= best.t) continue;
    const double u = we + t * me;
    if (u < 0.0 || u > 1.0) continue;
    best.t = t;
    best.point = p0 + u * e;
    best.feature = ContactFeature::kEdge;
  }
  // Vertex spheres.
  for (int k = 0; k < 3; ++k) {
    const double t = EnterSphere(l - *corners[k], m, mm, r, graze_disc);
    if (t > 1.0 || t >= best.t) continue;
    best.t = t;
    best.point = *corners[k];
    best.feature = ContactFeature::kVertex;
  }
  return best;
}

// A lower bound of the distance from q to the triangle abc (bounding radius
// `radius` around its centroid, `pd` the signed distance of q from its plane)
// without the closest point: q's foot on the plane is at least
// |foot - centroid| - radius from every point of the triangle. Returned
// squared. Both terms are shrunk by kCullMarginMm: the in-plane distance comes
// from a difference of squares, whose rounding only matters when it is small
// against |q - centroid|, i.e. when q is far from the plane and |pd| dominates.
inline double DistanceLowerBound2(const Eigen::Vector3d& q, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c, double radius,
                                  double pd) {
  const Eigen::Vector3d w = q - (a + b + c) * (1.0 / 3.0);
  const double in_plane = std::sqrt(std::max(0.0, w.squaredNorm() - pd * pd));
  const double gap = std::max(0.0, in_plane - radius - kCullMarginMm);
  const double along = std::max(0.0, std::abs(pd) - kCullMarginMm);
  return along * along + gap * gap;
}

// What CullBlock4 needs of a sweep: its start l, the centre l_from at s_from,
// the move m, the piece [s_from, limit] searched and the squared reaches.
struct CullQuery {
  Eigen::Vector3d l, l_from, m;
  double s_from, limit, inv_mm2, cull_reach, reach_far, reach2;
  // A triangle whose bound from l_from exceeds this (touch^2 when l_from is l,
  // else +inf) is not touched at l: Sweeper::Classify() needs no closest point for it.
  double apart2;
};

}  // namespace atc::geometry::internal
