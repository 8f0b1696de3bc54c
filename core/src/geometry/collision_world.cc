#include "atc/geometry/collision_world.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numeric>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define ATC_CAST4_AVX2 1
#endif

#include "atc/common/error.h"
#include "atc/geometry/tolerances.h"

namespace atc::geometry {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxDepth = 60;
constexpr int kStackSize = 2 * kMaxDepth + 8;
constexpr int kLeafSize = 24;
constexpr int kBins = 12;
constexpr double kCullMarginMm = 1e-7;
// Entries of a sweep cache that get the vector culls' copy of their data:
// the nearest, which nearly every sweep reads. Copying all of them would cost
// a gather more than the later sweeps save.
constexpr int kCullEntries = 128;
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
// Travel searched by a sweep's first pass (see SweepImpl): most controller
// sweeps find their first contact within a few micrometres of l.
constexpr double kPrefixTravelMm = 0.02;

struct Aabb {
  Eigen::Vector3d lo{Eigen::Vector3d::Constant(kInf)};
  Eigen::Vector3d hi{Eigen::Vector3d::Constant(-kInf)};
  void Grow(const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void Grow(const Aabb& b) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
  double HalfArea() const {
    if (lo.x() > hi.x()) return 0.0;
    const Eigen::Vector3d d = hi - lo;
    return d.x() * d.y() + d.y() * d.z() + d.z() * d.x();
  }
};

// Float bounds rounded outward so that the float box always contains the
// double geometry (a box that is too small could hide a contact).
float RoundDown(double x) {
  float f = static_cast<float>(x);
  if (static_cast<double>(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}
float RoundUp(double x) {
  float f = static_cast<float>(x);
  if (static_cast<double>(f) < x) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  return f;
}

struct Closest {
  Eigen::Vector3d point;
  ContactFeature feature;
};

// Closest point on triangle abc to q (Ericson, Real-Time Collision Detection 5.1.5),
// with the feature it lies on.
Closest ClosestOnTriangle(const Eigen::Vector3d& q, const Eigen::Vector3d& a,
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
bool EntersFeature(const Eigen::Vector3d& diff, const Eigen::Vector3d& m,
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
double EnterSphere(const Eigen::Vector3d& w /* l - centre */, const Eigen::Vector3d& m, double mm,
                   double r, double graze_disc) {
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
Cast CastShell(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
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

// What CullBlock4 needs of a sweep: its start l, the centre l_from at s_from,
// the move m, the piece [s_from, limit] searched and the squared reaches.
struct CullQuery {
  Eigen::Vector3d l, l_from, m;
  double s_from, limit, inv_mm2, cull_reach, reach_far, reach2;
  // A triangle whose bound from l_from exceeds this (touch^2 when l_from is l,
  // else +inf) is not touched at l: classify() needs no closest point for it.
  double apart2;
};

#ifdef ATC_CAST4_AVX2
// CastShell's factor t for four triangles at once (AVX2: one triangle in each
// of the four double lanes).
// Bit for bit the same as CastShell: the same IEEE operations in the same
// order (no FMA, so nothing is contracted), every feature evaluated and the
// earliest valid one kept with masks instead of branches. Lanes whose inputs
// are invalid may compute inf or NaN; every comparison with NaN is false, so
// they are never selected. The point and feature of a hit are left to
// CastShell, which the caller runs on the (few) lanes that hit in time.
namespace cast4 {
#define ATC_AVX2_INLINE __attribute__((target("avx2"), always_inline)) inline
using D = __m256d;
ATC_AVX2_INLINE D Set(double x) { return _mm256_set1_pd(x); }
ATC_AVX2_INLINE D Add(D a, D b) { return _mm256_add_pd(a, b); }
ATC_AVX2_INLINE D Sub(D a, D b) { return _mm256_sub_pd(a, b); }
ATC_AVX2_INLINE D Mul(D a, D b) { return _mm256_mul_pd(a, b); }
ATC_AVX2_INLINE D Div(D a, D b) { return _mm256_div_pd(a, b); }
ATC_AVX2_INLINE D And(D a, D b) { return _mm256_and_pd(a, b); }
ATC_AVX2_INLINE D Gt(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_GT_OQ); }
ATC_AVX2_INLINE D Ge(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_GE_OQ); }
ATC_AVX2_INLINE D Lt(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_LT_OQ); }
ATC_AVX2_INLINE D Le(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_LE_OQ); }
// mask ? a : b
ATC_AVX2_INLINE D Select(D mask, D a, D b) { return _mm256_blendv_pd(b, a, mask); }
struct V3 {
  D x, y, z;
};
ATC_AVX2_INLINE V3 Sub(V3 a, V3 b) { return {Sub(a.x, b.x), Sub(a.y, b.y), Sub(a.z, b.z)}; }
// Eigen's order: (x0 y0 + x1 y1) + x2 y2.
ATC_AVX2_INLINE D Dot(V3 a, V3 b) { return Add(Add(Mul(a.x, b.x), Mul(a.y, b.y)), Mul(a.z, b.z)); }
ATC_AVX2_INLINE V3 Cross(V3 a, V3 b) {
  return {Sub(Mul(a.y, b.z), Mul(a.z, b.y)), Sub(Mul(a.z, b.x), Mul(a.x, b.z)),
          Sub(Mul(a.x, b.y), Mul(a.y, b.x))};
}
ATC_AVX2_INLINE V3 Load(const double* const p[4]) {
  return {_mm256_set_pd(p[3][0], p[2][0], p[1][0], p[0][0]),
          _mm256_set_pd(p[3][1], p[2][1], p[1][1], p[0][1]),
          _mm256_set_pd(p[3][2], p[2][2], p[1][2], p[0][2])};
}
ATC_AVX2_INLINE V3 Broadcast(const Eigen::Vector3d& v) {
  return {Set(v.x()), Set(v.y()), Set(v.z())};
}
#undef ATC_AVX2_INLINE
}  // namespace cast4

__attribute__((target("avx2"))) void CastShell4(const double* const a[4], const double* const b[4],
                                                const double* const c[4], const double* const n[4],
                                                const Eigen::Vector3d& l_in,
                                                const Eigen::Vector3d& m_in, double r_in,
                                                double inward_tol, double graze_mm,
                                                double t_out[4]) {
  using namespace cast4;
  const V3 A = Load(a), B = Load(b), C = Load(c), N = Load(n);
  const V3 l = Broadcast(l_in), m = Broadcast(m_in);
  const D r = Set(r_in), zero = Set(0.0), one = Set(1.0), two = Set(2.0), four = Set(4.0),
          half = Set(0.5);
  const double mm_s = m_in.squaredNorm();
  const D mm = Set(mm_s);
  const D graze_disc = Set(8.0 * r_in * graze_mm);
  D best = Set(kInf);
  // Offset faces.
  {
    const D pd = Dot(N, Sub(l, A));
    const D dn = Dot(N, m);
    const D side = Select(Gt(pd, zero), one, Set(-1.0));
    const D t = Div(Sub(Mul(side, r), pd), dn);
    const D sr = Mul(side, r);
    const V3 foot = {Sub(Add(l.x, Mul(t, m.x)), Mul(sr, N.x)),
                     Sub(Add(l.y, Mul(t, m.y)), Mul(sr, N.y)),
                     Sub(Add(l.z, Mul(t, m.z)), Mul(sr, N.z))};
    const D abs_pd = _mm256_andnot_pd(Set(-0.0), pd);
    D ok = And(Gt(abs_pd, r), Lt(Mul(side, dn), Set(-inward_tol)));
    ok = And(ok, Le(t, one));
    ok = And(ok, Ge(Dot(Cross(Sub(B, A), Sub(foot, A)), N), zero));
    ok = And(ok, Ge(Dot(Cross(Sub(C, B), Sub(foot, B)), N), zero));
    ok = And(ok, Ge(Dot(Cross(Sub(A, C), Sub(foot, C)), N), zero));
    best = Select(ok, t, best);
  }
  const V3 corners[3] = {A, B, C};
  // Edge cylinders.
  for (int k = 0; k < 3; ++k) {
    const V3 p0 = corners[k];
    const V3 e = Sub(corners[(k + 1) % 3], p0);
    const D ee = Dot(e, e);
    const V3 w = Sub(l, p0);
    const D we = Div(Dot(w, e), ee), me = Div(Dot(m, e), ee);
    const V3 w_perp = {Sub(w.x, Mul(we, e.x)), Sub(w.y, Mul(we, e.y)), Sub(w.z, Mul(we, e.z))};
    const V3 m_perp = {Sub(m.x, Mul(me, e.x)), Sub(m.y, Mul(me, e.y)), Sub(m.z, Mul(me, e.z))};
    const D qa = Dot(m_perp, m_perp);
    const D qc = Sub(Dot(w_perp, w_perp), Mul(r, r));
    const D qb = Mul(two, Dot(w_perp, m_perp));
    const D disc = Sub(Mul(qb, qb), Mul(Mul(four, qa), qc));
    const D root = _mm256_sqrt_pd(Select(Gt(disc, zero), disc, zero));
    const D t = Div(qc, Mul(half, Add(_mm256_xor_pd(qb, Set(-0.0)), root)));
    const D u = Add(we, Mul(t, me));
    D ok = And(Gt(qc, zero), Lt(qb, zero));
    ok = And(ok, Gt(qa, Mul(Set(1e-24), mm)));
    ok = And(ok, Gt(disc, Mul(graze_disc, qa)));
    ok = And(ok, And(Le(t, one), Lt(t, best)));
    ok = And(ok, And(Ge(u, zero), Le(u, one)));
    best = Select(ok, t, best);
  }
  // Vertex spheres.
  for (int k = 0; k < 3; ++k) {
    const V3 w = Sub(l, corners[k]);
    const D qc = Sub(Dot(w, w), Mul(r, r));
    const D qb = Mul(two, Dot(w, m));
    const D disc = Sub(Mul(qb, qb), Mul(Mul(four, mm), qc));
    const D root = _mm256_sqrt_pd(Select(Gt(disc, zero), disc, zero));
    const D t = Div(qc, Mul(half, Add(_mm256_xor_pd(qb, Set(-0.0)), root)));
    D ok = And(Gt(qc, zero), Lt(qb, zero));
    ok = And(ok, mm_s > 0.0 ? Gt(one, zero) : zero);
    ok = And(ok, Gt(disc, Mul(graze_disc, mm)));
    ok = And(ok, And(Le(t, one), Lt(t, best)));
    best = Select(ok, t, best);
  }
  _mm256_storeu_pd(t_out, best);
}

// The four triangles of one block of cull data (see CullField).
struct CullLanes {
  cast4::V3 g, n;   // Centroids and normals.
  cast4::D radius;  // Bounding radii around the centroids.
};
__attribute__((target("avx2"), always_inline)) inline CullLanes LoadCullLanes(const double* data) {
#define ATC_FIELD(f) _mm256_loadu_pd(data + 4 * (f))
  return {{ATC_FIELD(kCullCentroidX), ATC_FIELD(kCullCentroidY), ATC_FIELD(kCullCentroidZ)},
          {ATC_FIELD(kCullNormalX), ATC_FIELD(kCullNormalY), ATC_FIELD(kCullNormalZ)},
          ATC_FIELD(kCullRadius)};
#undef ATC_FIELD
}
// DistanceLowerBound2 for four triangles: w = q - centroid, pd the signed
// distance of q from the plane.
__attribute__((target("avx2"), always_inline)) inline __m256d LowerBound2(const cast4::V3& w,
                                                                          __m256d pd,
                                                                          __m256d radius) {
  using namespace cast4;
  const D zero = Set(0.0), margin = Set(kCullMarginMm);
  const D in_plane = _mm256_sqrt_pd(_mm256_max_pd(Sub(Dot(w, w), Mul(pd, pd)), zero));
  const D gap = _mm256_max_pd(Sub(Sub(in_plane, radius), margin), zero);
  const D along = _mm256_max_pd(Sub(_mm256_andnot_pd(Set(-0.0), pd), margin), zero);
  return Add(Mul(along, along), Mul(gap, gap));
}

// The culls of SweepImpl's narrow phase before the closest point, for the four
// triangles of one block of cull data: the triangle's bounding sphere (around
// its centroid) against the path, its plane against both ends of the path,
// DistanceLowerBound2 from the centre at s_from, and a lower bound of the
// distance from the whole piece [s_from, limit] of the path (the vector
// path's own; the scalar culls do not have it). All lanes of the result are
// set for the triangles that pass. These are the scalar culls of classify()
// with the same operations, except that the plane distance is taken from the
// centroid rather than the first vertex and the bounding sphere is Prim's
// rather than PrimBound's: both are lower bounds with the same margin.
__attribute__((target("avx2"), always_inline)) inline __m256d CullBlock4(const double* data,
                                                                         const CullQuery& q,
                                                                         __m256d* apart) {
  using namespace cast4;
  const V3 l = Broadcast(q.l), l_from = Broadcast(q.l_from), m = Broadcast(q.m);
  const D zero = Set(0.0), margin = Set(kCullMarginMm), cull_reach = Set(q.cull_reach);
  const D s_from = Set(q.s_from), limit = Set(q.limit);
  const CullLanes lanes = LoadCullLanes(data);
  const V3& g = lanes.g;
  const V3& n = lanes.n;
  const D radius = lanes.radius;
  // The bounding sphere against the piece of the path (path_dist2).
  const V3 w = Sub(g, l);
  const D t = _mm256_min_pd(_mm256_max_pd(Mul(Dot(w, m), Set(q.inv_mm2)), s_from), limit);
  const V3 off = {Sub(w.x, Mul(t, m.x)), Sub(w.y, Mul(t, m.y)), Sub(w.z, Mul(t, m.z))};
  const D reach_c = Add(cull_reach, radius);
  D keep = Le(Dot(off, off), Mul(reach_c, reach_c));
  // The plane at both ends of the piece.
  const D pd = Dot(n, Sub(l, g));
  const D n_m = Dot(n, m);
  const D pd_from = Add(pd, Mul(s_from, n_m));
  const D pd_end = Add(pd, Mul(limit, n_m));
  keep = And(keep, Le(_mm256_min_pd(pd_from, pd_end), cull_reach));
  keep = And(keep, Ge(_mm256_max_pd(pd_from, pd_end), Sub(zero, cull_reach)));
  // DistanceLowerBound2 from l_from.
  const V3 wg = Sub(l_from, g);
  const D lb2_from = LowerBound2(wg, pd_from, radius);
  keep = And(keep, Le(lb2_from, Set(q.reach2)));
  *apart = Gt(lb2_from, Set(q.apart2));
  // The same kind of bound for every centre on the piece of the path at once:
  // along the normal, the nearer end of the piece, or 0 when it crosses the
  // plane; in the plane, the distance from the centroid to the segment that
  // the centre's feet trace, less the radius. The two minima may come at
  // different factors, so their sum is still a lower bound. Where the bound
  // from l_from keeps every triangle within the travel, this keeps only the
  // strip under the path of a slide along a surface.
  const D span = Sub(limit, s_from);
  const V3 u = {Sub(wg.x, Mul(pd_from, n.x)), Sub(wg.y, Mul(pd_from, n.y)),
                Sub(wg.z, Mul(pd_from, n.z))};
  const D dpd = Mul(span, n_m);
  const V3 v = {Sub(Mul(span, m.x), Mul(dpd, n.x)), Sub(Mul(span, m.y), Mul(dpd, n.y)),
                Sub(Mul(span, m.z), Mul(dpd, n.z))};
  const D vv = Dot(v, v);
  const D t_foot = Select(Gt(vv, zero), Div(Sub(zero, Dot(u, v)), vv), zero);
  const D tc = _mm256_min_pd(_mm256_max_pd(t_foot, zero), Set(1.0));
  const V3 foot = {Add(u.x, Mul(tc, v.x)), Add(u.y, Mul(tc, v.y)), Add(u.z, Mul(tc, v.z))};
  const D path_gap = _mm256_max_pd(Sub(Sub(_mm256_sqrt_pd(Dot(foot, foot)), radius), margin), zero);
  const D abs_from = _mm256_andnot_pd(Set(-0.0), pd_from);
  const D abs_end = _mm256_andnot_pd(Set(-0.0), pd_end);
  const D nearer = Select(Le(Mul(pd_from, pd_end), zero), zero, _mm256_min_pd(abs_from, abs_end));
  const D path_along = _mm256_max_pd(Sub(nearer, margin), zero);
  const D path_lb2 = Add(Mul(path_along, path_along), Mul(path_gap, path_gap));
  return And(keep, Le(path_lb2, Mul(cull_reach, cull_reach)));
}

// CullBlock4 for the primitives first .. first + count - 1 (count <= 32) of
// CollisionWorld::cull_: bit j for primitive first + j, in *apart_out for
// those not touched at l.
__attribute__((target("avx2"))) std::uint32_t CullPrims4(const double* cull, std::int32_t first,
                                                         int count, const CullQuery& q,
                                                         std::uint32_t* apart_out) {
  const std::int32_t base = first & ~std::int32_t{3};
  std::uint64_t mask = 0, apart = 0;
  for (std::int32_t block = base; block < first + count; block += 4) {
    __m256d far;
    const __m256d keep =
        CullBlock4(cull + static_cast<std::size_t>(block) * kPrimCullFields, q, &far);
    mask |= static_cast<std::uint64_t>(_mm256_movemask_pd(keep)) << (block - base);
    apart |= static_cast<std::uint64_t>(_mm256_movemask_pd(far)) << (block - base);
  }
  const std::uint64_t lanes = (std::uint64_t{1} << count) - 1;
  *apart_out = static_cast<std::uint32_t>((apart >> (first - base)) & lanes);
  return static_cast<std::uint32_t>((mask >> (first - base)) & lanes);
}

// CullBlock4 and the entry's distance bound for the entries 0 .. count - 1
// (count <= 32) of a sweep cache's cull data from `data` on.
__attribute__((target("avx2"))) std::uint32_t CullEntries4(const double* data, int count,
                                                           const CullQuery& q,
                                                           std::uint32_t* apart_out) {
  std::uint32_t mask = 0, apart = 0;
  for (int k = 0; k < count; k += 4, data += 4 * kEntryCullFields) {
    const __m256d near = _mm256_cmp_pd(_mm256_loadu_pd(data + 4 * kCullDistance),
                                       _mm256_set1_pd(q.reach_far), _CMP_LE_OQ);
    __m256d far;
    const __m256d keep = _mm256_and_pd(near, CullBlock4(data, q, &far));
    mask |= static_cast<std::uint32_t>(_mm256_movemask_pd(keep)) << k;
    apart |= static_cast<std::uint32_t>(_mm256_movemask_pd(far)) << k;
  }
  const std::uint32_t lanes = count >= 32 ? ~std::uint32_t{0} : (std::uint32_t{1} << count) - 1;
  *apart_out = apart & lanes;
  return mask & lanes;
}

// Gather's culls for the four primitives of one block of CollisionWorld::cull_:
// the bounding sphere, then DistanceLowerBound2 from q, within `reach` of q.
// Writes each lane's bound to lb2_out and returns the lanes that pass (bit j
// for lane j).
__attribute__((target("avx2"))) int GatherBlock4(const double* data, const Eigen::Vector3d& q_in,
                                                 double reach, double lb2_out[4]) {
  using namespace cast4;
  const CullLanes lanes = LoadCullLanes(data);
  const V3 w = Sub(Broadcast(q_in), lanes.g);
  const D reach_c = Add(Set(reach), lanes.radius);
  D keep = Le(Dot(w, w), Mul(reach_c, reach_c));
  const D lb2 = LowerBound2(w, Dot(lanes.n, w), lanes.radius);
  keep = And(keep, Le(lb2, Set(reach * reach)));
  _mm256_storeu_pd(lb2_out, lb2);
  return _mm256_movemask_pd(keep);
}

// Whether this processor runs CastShell4 (checked once).
bool HaveCastShell4() {
  static const bool have = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
  }();
  return have;
}
#else
bool HaveCastShell4() { return false; }
#endif

// A lower bound of the distance from q to the triangle abc (bounding radius
// `radius` around its centroid, `pd` the signed distance of q from its plane)
// without the closest point: q's foot on the plane is at least
// |foot - centroid| - radius from every point of the triangle. Returned
// squared. Both terms are shrunk by kCullMarginMm: the in-plane distance comes
// from a difference of squares, whose rounding only matters when it is small
// against |q - centroid|, i.e. when q is far from the plane and |pd| dominates.
double DistanceLowerBound2(const Eigen::Vector3d& q, const Eigen::Vector3d& a,
                           const Eigen::Vector3d& b, const Eigen::Vector3d& c, double radius,
                           double pd) {
  const Eigen::Vector3d w = q - (a + b + c) * (1.0 / 3.0);
  const double in_plane = std::sqrt(std::max(0.0, w.squaredNorm() - pd * pd));
  const double gap = std::max(0.0, in_plane - radius - kCullMarginMm);
  const double along = std::max(0.0, std::abs(pd) - kCullMarginMm);
  return along * along + gap * gap;
}

}  // namespace

SweepCache::SweepCache(int capacity) {
  ATC_THROW_UNLESS(capacity > 0, "SweepCache: capacity " << capacity << " must be > 0");
  entries_.resize(static_cast<std::size_t>(capacity));
  scratch_.resize(static_cast<std::size_t>(capacity));
  cull_.resize(static_cast<std::size_t>((capacity + 3) / 4) * 4 * kEntryCullFields);
}

void SweepOptions::Validate() const {
  const std::pair<const char*, double> fields[] = {
      {"contact_tolerance_mm", contact_tolerance_mm},
      {"penetration_tolerance_mm", penetration_tolerance_mm},
      {"inward_tolerance_mm", inward_tolerance_mm},
      {"tie_tolerance_mm", tie_tolerance_mm}};
  for (const auto& [name, value] : fields) {
    ATC_THROW_UNLESS(std::isfinite(value) && value >= 0.0, "SweepOptions: field '"
                                                               << name << "' = " << value
                                                               << " must be finite and >= 0");
  }
}

CollisionWorld::CollisionWorld(const TriangleMesh& mesh)
    : CollisionWorld([&] {
        std::vector<Triangle> t;
        t.reserve(mesh.num_triangles());
        for (std::size_t i = 0; i < mesh.num_triangles(); ++i) t.push_back(mesh.triangle(i));
        return t;
      }()) {}

CollisionWorld::CollisionWorld(std::vector<Triangle> triangles) : triangles_(std::move(triangles)) {
  for (std::size_t i = 0; i < triangles_.size(); ++i) {
    const Triangle& t = triangles_[i];
    ATC_THROW_UNLESS(t.a.allFinite() && t.b.allFinite() && t.c.allFinite(),
                     "CollisionWorld: triangle " << i << " has a NaN or Inf coordinate");
  }
  Build();
}

void CollisionWorld::Build() {
  prims_.clear();
  prims_.reserve(triangles_.size());
  for (std::size_t i = 0; i < triangles_.size(); ++i) {
    const Triangle& t = triangles_[i];
    Eigen::Vector3d cr = (t.b - t.a).cross(t.c - t.a);
    double len = cr.norm();
    // Zero-area triangles have no interior to protect, except (a, b, b) with
    // a != b: the segment ab, which LoadMesh keeps for an edge of a collapsed
    // needle that no other triangle covers. Any unit normal perpendicular to
    // it keeps the plane culls and the closest point exact.
    if (!(len > 0.0) && t.b == t.c && t.a != t.b) {
      const Eigen::Vector3d e = t.b - t.a;
      Eigen::Index axis = 0;
      e.cwiseAbs().minCoeff(&axis);
      cr = e.cross(Eigen::Vector3d::Unit(axis));
      len = cr.norm();
    }
    if (!(len > 0.0)) continue;
    const Eigen::Vector3d centroid = (t.a + t.b + t.c) * (1.0 / 3.0);
    const double radius =
        std::max({(t.a - centroid).norm(), (t.b - centroid).norm(), (t.c - centroid).norm()});
    prims_.push_back(
        {t.a, t.b, t.c, cr / len, radius * (1.0 + 1e-12) + 1e-12, static_cast<std::int32_t>(i)});
  }
  nodes_.clear();
  if (prims_.empty()) return;

  const std::size_t n = prims_.size();
  std::vector<Aabb> boxes(n);
  std::vector<Eigen::Vector3d> centroids(n);
  for (std::size_t i = 0; i < n; ++i) {
    boxes[i].Grow(prims_[i].a);
    boxes[i].Grow(prims_[i].b);
    boxes[i].Grow(prims_[i].c);
    centroids[i] = (prims_[i].a + prims_[i].b + prims_[i].c) / 3.0;
  }
  std::vector<std::int32_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  nodes_.reserve(2 * n / kLeafSize + 2);
  nodes_.push_back({});

  struct Task {
    std::int32_t node, begin, end, depth;
  };
  std::vector<Task> tasks{{0, 0, static_cast<std::int32_t>(n), 0}};
  while (!tasks.empty()) {
    const Task task = tasks.back();
    tasks.pop_back();
    Aabb box, cbox;
    for (std::int32_t i = task.begin; i < task.end; ++i) {
      box.Grow(boxes[order[i]]);
      cbox.Grow(centroids[order[i]]);
    }
    Node& node = nodes_[task.node];
    for (int k = 0; k < 3; ++k) {
      node.lo[k] = RoundDown(box.lo[k]);
      node.hi[k] = RoundUp(box.hi[k]);
    }
    const std::int32_t count = task.end - task.begin;
    auto make_leaf = [&] {
      nodes_[task.node].first = task.begin;
      nodes_[task.node].count = count;
    };
    if (count <= kLeafSize || task.depth >= kMaxDepth) {
      make_leaf();
      continue;
    }
    // Binned SAH over the axis-aligned centroid bounds.
    double best_cost = kInf;
    int best_axis = -1, best_split = -1;
    for (int axis = 0; axis < 3; ++axis) {
      const double extent = cbox.hi[axis] - cbox.lo[axis];
      if (!(extent > 0.0)) continue;
      Aabb bin_box[kBins];
      int bin_count[kBins] = {};
      for (std::int32_t i = task.begin; i < task.end; ++i) {
        int b = static_cast<int>(kBins * (centroids[order[i]][axis] - cbox.lo[axis]) / extent);
        b = std::clamp(b, 0, kBins - 1);
        ++bin_count[b];
        bin_box[b].Grow(boxes[order[i]]);
      }
      double right_area[kBins];
      int right_count[kBins];
      Aabb acc;
      int cnt = 0;
      for (int b = kBins - 1; b > 0; --b) {
        acc.Grow(bin_box[b]);
        cnt += bin_count[b];
        right_area[b] = acc.HalfArea();
        right_count[b] = cnt;
      }
      Aabb left;
      int lcnt = 0;
      for (int b = 0; b < kBins - 1; ++b) {
        left.Grow(bin_box[b]);
        lcnt += bin_count[b];
        if (lcnt == 0 || right_count[b + 1] == 0) continue;
        const double cost = left.HalfArea() * lcnt + right_area[b + 1] * right_count[b + 1];
        if (cost < best_cost) {
          best_cost = cost;
          best_axis = axis;
          best_split = b;
        }
      }
    }
    auto split_at = [&](std::int32_t mid) {
      const std::int32_t left = static_cast<std::int32_t>(nodes_.size());
      nodes_[task.node].first = left;
      nodes_[task.node].count = 0;
      nodes_.push_back({});
      nodes_.push_back({});
      tasks.push_back({left, task.begin, mid, task.depth + 1});
      tasks.push_back({left + 1, mid, task.end, task.depth + 1});
    };
    if (best_axis < 0) {
      // Identical centroids: a median split keeps large groups logarithmic.
      if (count > 4 * kLeafSize) {
        split_at(task.begin + count / 2);
      } else {
        make_leaf();
      }
      continue;
    }
    if (best_cost >= box.HalfArea() * count && count <= 4 * kLeafSize) {
      make_leaf();
      continue;
    }
    const double extent = cbox.hi[best_axis] - cbox.lo[best_axis];
    const auto mid_it =
        std::partition(order.begin() + task.begin, order.begin() + task.end, [&](std::int32_t i) {
          const int b =
              static_cast<int>(kBins * (centroids[i][best_axis] - cbox.lo[best_axis]) / extent);
          return std::clamp(b, 0, kBins - 1) <= best_split;
        });
    std::int32_t mid = static_cast<std::int32_t>(mid_it - order.begin());
    if (mid == task.begin || mid == task.end) mid = task.begin + count / 2;
    split_at(mid);
  }
  std::vector<Prim> sorted;
  sorted.reserve(n);
  for (std::int32_t i : order) sorted.push_back(prims_[i]);
  prims_ = std::move(sorted);
  bounds_.clear();
  bounds_.reserve(n);
  for (const Prim& pr : prims_) {
    const Eigen::Vector3d centre = (pr.a + pr.b + pr.c) / 3.0;
    PrimBound bound;
    Eigen::Vector3d centre_f;
    for (int k = 0; k < 3; ++k) {
      bound.centre[k] = static_cast<float>(centre[k]);
      centre_f[k] = bound.centre[k];
    }
    // Every vertex lies within this radius of the float centre (the relative
    // 1e-12 covers the rounding of the norms themselves).
    double radius = 0.0;
    for (const Eigen::Vector3d* v : {&pr.a, &pr.b, &pr.c}) {
      radius = std::max(radius, (*v - centre_f).norm());
    }
    bound.radius = RoundUp(radius * (1.0 + 1e-12));
    bounds_.push_back(bound);
  }
  cull_.clear();
  if (HaveCastShell4()) {
    cull_.assign((n + 3) / 4 * 4 * kPrimCullFields, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      const Prim& pr = prims_[i];
      const Eigen::Vector3d g = (pr.a + pr.b + pr.c) * (1.0 / 3.0);
      const double values[kPrimCullFields] = {pr.n.x(), pr.n.y(), pr.n.z(), g.x(),
                                              g.y(),    g.z(),    pr.radius};
      double* to = cull_.data() + i / 4 * 4 * kPrimCullFields + i % 4;
      for (int f = 0; f < kPrimCullFields; ++f) to[4 * f] = values[f];
    }
  }
}

std::size_t CollisionWorld::memory_bytes() const {
  return triangles_.capacity() * sizeof(Triangle) + prims_.capacity() * sizeof(Prim) +
         bounds_.capacity() * sizeof(PrimBound) + nodes_.capacity() * sizeof(Node) +
         cull_.capacity() * sizeof(double);
}

void CollisionWorld::SweepSphere(const Eigen::Vector3d& l, const Eigen::Vector3d& p,
                                 double radius_mm, SweepResult* result,
                                 const SweepOptions& options) const noexcept {
  SweepImpl(l, p, radius_mm, result, options, /*use_bvh=*/true, /*cache=*/nullptr);
  if (result->status == SweepStatus::kPenetrating) DeepestPenetration(l, radius_mm, true, result);
}

void CollisionWorld::SweepSphere(const Eigen::Vector3d& l, const Eigen::Vector3d& p,
                                 double radius_mm, const SweepCache* cache, SweepResult* result,
                                 const SweepOptions& options) const noexcept {
  SweepImpl(l, p, radius_mm, result, options, /*use_bvh=*/true, cache);
  if (result->status == SweepStatus::kPenetrating) DeepestPenetration(l, radius_mm, true, result);
}

// The sweep stops at the first penetrating triangle it meets, which depends on
// the traversal; the report names the deepest one, so that the depth a user
// sees (and the controller logs before powering off) does not depend on the
// search order. A rare path: one nearest-point query.
void CollisionWorld::DeepestPenetration(const Eigen::Vector3d& l, double radius_mm, bool use_bvh,
                                        SweepResult* result) const noexcept {
  double d = radius_mm;
  std::int32_t nearest = -1;
  if (use_bvh) {
    d = Distance(l, radius_mm, &nearest);
  } else {
    for (const Prim& pr : prims_) {
      const double di = (l - ClosestOnTriangle(l, pr.a, pr.b, pr.c).point).norm();
      if (di < d) {
        d = di;
        nearest = pr.id;
      }
    }
  }
  // The sweep found a triangle nearer than r, so the query finds one too.
  if (nearest >= 0 && radius_mm - d >= result->penetration_mm) {
    result->penetration_mm = radius_mm - d;
    result->penetrating_triangle = nearest;
  }
}

bool CollisionWorld::Gather(const Eigen::Vector3d& centre, double radius_mm,
                            SweepCache* cache) const noexcept {
  SweepCache& out = *cache;
  out.valid_ = false;
  out.size_ = 0;
  out.world_ = this;
  if (!centre.allFinite() || !std::isfinite(radius_mm) || !(radius_mm > 0.0)) return false;
  out.centre_ = centre;
  out.radius_mm_ = radius_mm;
  if (nodes_.empty()) {
    out.valid_ = true;
    return true;
  }
  const double reach = radius_mm + kCullMarginMm;
  const double reach2 = reach * reach;
  auto box_dist2 = [&](const Node& nd) {
    const Eigen::Array3d lo(nd.lo[0], nd.lo[1], nd.lo[2]);
    const Eigen::Array3d hi(nd.hi[0], nd.hi[1], nd.hi[2]);
    return (lo - centre.array()).max(centre.array() - hi).max(0.0).square().sum();
  };
  const int capacity = out.capacity();
  SweepCache::Entry* gathered = out.scratch_.data();
  int size = 0;
  double d_min = kInf;
  std::int32_t stack[kStackSize];
  int top = 0;
  if (box_dist2(nodes_[0]) > reach2) {
    out.valid_ = true;
    return true;
  }
  stack[top++] = 0;
  // Written with conditional increments rather than branches where the
  // outcome is data dependent (see SweepImpl).
  while (top > 0) {
    const Node& nd = nodes_[stack[--top]];
    if (nd.count == 0) {
      const int hit_right = box_dist2(nodes_[nd.first + 1]) <= reach2;
      const int hit_left = box_dist2(nodes_[nd.first]) <= reach2;
      stack[top] = nd.first + 1;
      top += hit_right;
      stack[top] = nd.first;
      top += hit_left;
      continue;
    }
#ifdef ATC_CAST4_AVX2
    if (!cull_.empty()) {
      // Four primitives at a time (the blocks that cover the leaf).
      const std::int32_t end = nd.first + nd.count;
      for (std::int32_t block = nd.first & ~std::int32_t{3}; block < end; block += 4) {
        double lb2[4];
        int keep = GatherBlock4(cull_.data() + static_cast<std::size_t>(block) * kPrimCullFields,
                                centre, reach, lb2);
        // Lanes outside the leaf belong to its neighbours.
        const int lo = std::max(0, nd.first - block), hi = std::min(4, end - block);
        keep &= ((1 << hi) - 1) & ~((1 << lo) - 1);
        while (keep != 0) {
          const int lane = std::countr_zero(static_cast<unsigned>(keep));
          keep &= keep - 1;
          if (size >= capacity) return false;
          const std::int32_t i = block + lane;
          const double d = std::sqrt(lb2[lane]);
          gathered[size++] = {d, i, prims_[static_cast<std::size_t>(i)].id};
          d_min = std::min(d_min, d);
        }
      }
      continue;
    }
#endif
    for (std::int32_t chunk = nd.first; chunk < nd.first + nd.count; chunk += 32) {
      const int n = std::min<std::int32_t>(32, nd.first + nd.count - chunk);
      std::uint32_t mask = 0;
      for (int j = 0; j < n; ++j) {
        const PrimBound& bound = bounds_[static_cast<std::size_t>(chunk + j)];
        const Eigen::Vector3d c(bound.centre[0], bound.centre[1], bound.centre[2]);
        const double reach_c = reach + bound.radius;
        mask |= static_cast<std::uint32_t>((c - centre).squaredNorm() <= reach_c * reach_c) << j;
      }
      while (mask != 0) {
        const std::int32_t i = chunk + std::countr_zero(mask);
        mask &= mask - 1;
        const Prim& pr = prims_[static_cast<std::size_t>(i)];
        const double pd = pr.n.dot(centre - pr.a);
        const double lb2 = DistanceLowerBound2(centre, pr.a, pr.b, pr.c, pr.radius, pd);
        const bool keep = lb2 <= reach2;
        if (keep && size >= capacity) return false;
        const double d = std::sqrt(lb2);
        gathered[std::min(size, capacity - 1)] = {d, i, pr.id};
        size += keep;
        d_min = std::min(d_min, keep ? d : kInf);
      }
    }
  }
  // Nearest first, so that a sweep from near the centre meets its touching
  // triangles first and stops reading at the first entry too far to matter.
  // A bucket sort without comparisons (a comparison sort mispredicts about
  // every other comparison); each entry then carries its bucket's smallest
  // distance, a lower bound of its own that never decreases along the array
  // (the bucket index is a non-decreasing function of the distance).
  constexpr int kBuckets = 64;
  int count[kBuckets + 1] = {};
  double bucket_min[kBuckets];
  std::fill(bucket_min, bucket_min + kBuckets, kInf);
  const double scale = kBuckets / std::max(reach - d_min, 1e-9);
  auto bucket_of = [&](double d) {
    // Clamped before the conversion: an out-of-range double-to-int is undefined.
    return static_cast<int>(std::clamp((d - d_min) * scale, 0.0, kBuckets - 1.0));
  };
  for (int k = 0; k < size; ++k) {
    const int b = bucket_of(gathered[k].distance_mm);
    ++count[b + 1];
    bucket_min[b] = std::min(bucket_min[b], gathered[k].distance_mm);
  }
  for (int b = 0; b < kBuckets; ++b) count[b + 1] += count[b];
  SweepCache::Entry* sorted = out.entries_.data();
  for (int k = 0; k < size; ++k) {
    const int b = bucket_of(gathered[k].distance_mm);
    sorted[count[b]++] = {bucket_min[b], gathered[k].prim, gathered[k].id};
  }
  // The vector culls' copy of what they read, in the entries' order.
  out.cull_size_ = 0;
  if (HaveCastShell4()) {
    double* cull = out.cull_.data();
    out.cull_size_ = std::min(size, kCullEntries);
    for (int k = 0; k < out.cull_size_; ++k) {
      const double* from = cull_.data() +
                           static_cast<std::size_t>(sorted[k].prim / 4) * 4 * kPrimCullFields +
                           sorted[k].prim % 4;
      double* to = cull + (k / 4) * 4 * kEntryCullFields + k % 4;
      for (int f = 0; f < kPrimCullFields; ++f) to[4 * f] = from[4 * f];
      to[4 * kCullDistance] = sorted[k].distance_mm;
    }
  }
  out.size_ = size;
  out.valid_ = true;
  return true;
}

void CollisionWorld::SweepSphereBruteForce(const Eigen::Vector3d& l, const Eigen::Vector3d& p,
                                           double radius_mm, SweepResult* result,
                                           const SweepOptions& options) const noexcept {
  SweepImpl(l, p, radius_mm, result, options, /*use_bvh=*/false, /*cache=*/nullptr);
  if (result->status == SweepStatus::kPenetrating) DeepestPenetration(l, radius_mm, false, result);
}

void CollisionWorld::SweepImpl(const Eigen::Vector3d& l, const Eigen::Vector3d& p, double radius_mm,
                               SweepResult* result, const SweepOptions& options, bool use_bvh,
                               const SweepCache* cache) const noexcept {
  SweepResult& out = *result;
  out.status = SweepStatus::kFree;
  out.s = 1.0;
  out.num_contacts = 0;
  out.contacts_truncated = false;
  out.penetration_mm = 0.0;
  out.penetrating_triangle = -1;
  out.triangles_tested = 0;
  out.nodes_visited = 0;
  out.from_cache = false;
  const double r = radius_mm;
  if (!l.allFinite() || !p.allFinite() || !std::isfinite(r) || !(r > 0.0)) {
    out.status = SweepStatus::kInvalidInput;
    return;
  }
  if (nodes_.empty()) return;
  const Eigen::Vector3d m = p - l;
  const double m_len = m.norm();
  const double tie_s = m_len > 0.0 ? options.tie_tolerance_mm / m_len : 0.0;
  const double touch = r + options.contact_tolerance_mm;
  const double deep = r - options.penetration_tolerance_mm;
  const double inflate = touch;
  // Scaled by the coordinates and the move (see tolerances.h): the
  // controller's tangent moves p = l + d must not turn inward through the
  // rounding of p - l.
  const double inward = tolerances::InwardToleranceMm(options.inward_tolerance_mm, l, p, m_len);

  double s_best = kInf;
  // The factors [s_from, s_cap] the current pass searches for a first contact
  // (see the prefix pass and the cache below).
  double s_from = 0.0;
  double s_cap = 1.0;
  auto add_contact = [&](double s, const Eigen::Vector3d& eta, const Eigen::Vector3d& point,
                         std::int32_t id, ContactFeature feature) {
    if (s < s_best - tie_s) {
      out.num_contacts = 0;
      out.contacts_truncated = false;
    }
    if (out.num_contacts < SweepResult::kMaxContacts) {
      out.contacts[out.num_contacts++] = {eta, point, s, id, feature};
    } else {
      out.contacts_truncated = true;
    }
    s_best = std::min(s_best, s);
  };

  Eigen::Vector3d inv;
  Eigen::Array3d m_zero_weight;  // 1 on axes without motion, else 0.
  Eigen::Array3d m_zero_big;     // +inf on axes without motion: no upper slab limit there.
  for (int k = 0; k < 3; ++k) {
    const bool zero = m[k] == 0.0;
    inv[k] = zero ? 0.0 : 1.0 / m[k];
    m_zero_weight[k] = zero ? 1.0 : 0.0;
    m_zero_big[k] = zero ? kInf : 0.0;
  }
  const double mm2 = m_len * m_len;
  const double inv_mm2 = mm2 > 0.0 ? 1.0 / mm2 : 0.0;
  // Squared distance from q to the piece l + t m, t in [t_lo, t_hi], of the path.
  auto path_dist2 = [&](const Eigen::Vector3d& q, double t_lo, double t_hi) {
    const Eigen::Vector3d w = q - l;
    // Selects rather than std::clamp's branches (they mispredict here).
    const double t = std::min(std::max(w.dot(m) * inv_mm2, t_lo), t_hi);
    return (w - t * m).squaredNorm();
  };
  // The capsule culls below compare distances computed in double; this margin
  // keeps their rounding (~1e-14 mm at 100 mm) from ever hiding a contact.
  const double cull_reach = touch + kCullMarginMm;
  const double inv_2r = 0.5 / r;
  // Segment against a node box inflated by r: entry factor, or false. Every
  // point the sphere reaches by t_max lies within r + t_max |m| of l, so boxes
  // farther than that from l are skipped too: once a contact at s ~ 0 is known,
  // this shrinks the search from the inflated boxes to the sphere at l.
  // Written with min/max rather than early returns: which boxes pass is data
  // dependent and mispredicted branches cost more than the arithmetic.
  auto enter_box = [&](const Node& nd, double t_max, double* t_enter, double* key, double* d2_out) {
    const Eigen::Array3d lo(nd.lo[0], nd.lo[1], nd.lo[2]);
    const Eigen::Array3d hi(nd.hi[0], nd.hi[1], nd.hi[2]);
    const Eigen::Array3d below = lo - l.array(), above = l.array() - hi;
    const Eigen::Array3d v = below.max(above).max(0.0);
    const double d2 = v.square().sum();
    // Axes without motion: the inflated slab holds l or nothing (inv = 0 there
    // makes the slab factors 0 so they do not restrict [t0, t1]).
    const bool outside_flat = ((v - inflate) * m_zero_weight).maxCoeff() > 0.0;
    const Eigen::Array3d ta = (below - inflate) * inv.array();
    const Eigen::Array3d tb = (inflate - above) * inv.array();
    const double t0 = std::max(s_from, ta.min(tb).maxCoeff());
    const double t1 = std::min(t_max, (ta.max(tb) + m_zero_big).minCoeff());
    const double reach = inflate + t_max * m_len;
    // int, not bool, operands: no short circuit (one branch), no clang warning.
    if (static_cast<int>(d2 > reach * reach) | static_cast<int>(t0 > t1) |
        static_cast<int>(outside_flat)) {
      return false;
    }
    // The inflated box is loose around a capsule (a long move over a surface
    // enters every box within r of its path on each axis), so the piece of the
    // path inside a leaf's box must also come within r of its bounding sphere.
    // Inner boxes are large against r: there the test rarely pays for itself.
    if (nd.count > 0) {
      const Eigen::Vector3d centre = (0.5 * (lo + hi)).matrix();
      const double reach_c = cull_reach + 0.5 * (hi - lo).matrix().norm();
      if (path_dist2(centre, t0, t1) > reach_c * reach_c) return false;
    }
    *t_enter = t0;
    *d2_out = d2;
    // Visit order: nearest along the path first, then nearest to l, so the
    // touching triangles of a start in contact are found early and the limit
    // shrinks before the neighbours are tested. d2 / 2r grows with the distance
    // like the distance itself near d = r, without a square root.
    *key = t0 * m_len + d2 * inv_2r;
    return true;
  };

  // The centre at s_from.
  Eigen::Vector3d l_from = l;
  // Narrow phase of one primitive up to the cast: 1 when the cast must decide
  // it (finish_cast), 0 when it is decided (culled, touching or leaving), -1
  // when the start penetrates it. The caller has culled by bounding sphere (a
  // capsule that misses it can neither touch nor hit the triangle); a path
  // that stays farther than r from the plane on one side cannot either.
  // `culled`: the caller has made the plane and distance-bound culls too
  // (CullBlock4); `apart`: it has also shown that the sphere at l is farther
  // than touch from the triangle, so no closest point is needed.
  auto classify = [&](std::size_t index, bool culled, bool apart) -> int {
    const double limit = std::min(s_cap, s_best + tie_s);
    const Prim& pr = prims_[index];
    const double pd = pr.n.dot(l - pr.a);
    const double n_m = pr.n.dot(m);
    const double pd_from = pd + s_from * n_m;
    const double pd_end = pd + limit * n_m;
    if (!culled && (static_cast<int>(std::min(pd_from, pd_end) > cull_reach) |
                    static_cast<int>(std::max(pd_from, pd_end) < -cull_reach))) {
      return 0;
    }
    // The distance to the triangle changes at most |m| per unit of s, so a
    // triangle farther than r + (travel over [s_from, limit]) from the centre
    // at s_from can be neither touched nor hit in time.
    const double reach = touch + (limit - s_from) * m_len;
    // A lower bound of that distance without the closest point: the centre's
    // foot on the plane is at least (|foot - centroid| - radius) from every
    // point of the triangle. Near a flat or gently curved surface this drops
    // the many neighbours that the bounding sphere keeps (it admits lateral
    // offsets up to about sqrt(2 r radius)).
    if (!culled &&
        DistanceLowerBound2(l_from, pr.a, pr.b, pr.c, pr.radius, pd_from) > reach * reach) {
      return 0;
    }
    ++out.triangles_tested;
    // d >= |pd|: a triangle whose plane is beyond touch is neither touched nor
    // penetrated, and the exact cast below decides it without the closest point.
    if (!apart && std::abs(pd) <= touch) {
      const Closest cl = ClosestOnTriangle(l, pr.a, pr.b, pr.c);
      const Eigen::Vector3d diff = l - cl.point;
      const double d = diff.norm();
      if (d > touch + limit * m_len) return 0;
      if (d < deep) {
        out.status = SweepStatus::kPenetrating;
        out.penetration_mm = r - d;
        out.penetrating_triangle = pr.id;
        out.s = 0.0;
        out.num_contacts = 0;
        return -1;
      }
      if (d <= touch) {
        // Touching: a face contact keeps the exact face normal so that
        // coplanar neighbours agree (no bumps at internal edges).
        const Eigen::Vector3d eta = cl.feature == ContactFeature::kFace
                                        ? Eigen::Vector3d((pd > 0.0 ? 1.0 : -1.0) * pr.n)
                                        : Eigen::Vector3d(diff / d);
        // An edge or vertex is entered only when the move comes closer to it
        // than the start by more than the graze depth that CastShell ignores
        // from outside: a burr resting on a face within contact_tolerance of a
        // coplanar neighbour's edge slides past that edge.
        if (m.dot(eta) < -inward &&
            (cl.feature == ContactFeature::kFace ||
             EntersFeature(diff, m, cl.point, pr, std::min(d, r) - options.contact_tolerance_mm))) {
          add_contact(0.0, eta, cl.point, pr.id, cl.feature);
        }
        // Leaving or grazing: the shell is convex, so the move never enters it.
        return 0;
      }
    }
    return m_len == 0.0 ? 0 : 1;
  };
  // The cast of a primitive that classify() left to it, and its contact if it
  // comes in time.
  auto finish_cast = [&](std::size_t index) {
    const Prim& pr = prims_[index];
    const Cast cast =
        CastShell(pr.a, pr.b, pr.c, pr.n, l, m, r, inward, options.contact_tolerance_mm);
    if (cast.t > std::min(s_cap, s_best + tie_s)) return;
    const double pd = pr.n.dot(l - pr.a);
    const Eigen::Vector3d centre = l + cast.t * m;
    Eigen::Vector3d eta;
    if (cast.feature == ContactFeature::kFace) {
      eta = (pd > 0.0 ? 1.0 : -1.0) * pr.n;
    } else {
      eta = centre - cast.point;
      const double len = eta.norm();
      eta =
          len > 0.0 ? Eigen::Vector3d(eta / len) : Eigen::Vector3d((pd > 0.0 ? 1.0 : -1.0) * pr.n);
    }
    add_contact(cast.t, eta, cast.point, pr.id, cast.feature);
  };
  // Narrow phase of one primitive; returns false when the start penetrates.
  auto test_prim = [&](std::size_t index) -> bool {
    const int kind = classify(index, false, false);
    if (kind > 0) finish_cast(index);
    return kind >= 0;
  };
  const bool cast4 = options.vector_casts && HaveCastShell4();
  // The narrow phase of the candidates of one chunk (bit j of `mask` for
  // primitive prim_of(j)); false when the start penetrates. The casts, the
  // most expensive part, run four at a time where the processor can (AVX2):
  // the vector cast gives CastShell's factors, and only the lanes that hit in
  // time run CastShell again for their contact point and feature. The contacts
  // are the same as one at a time: a cast's limit check is made when its
  // contact is added, with the limit as it is then.
  auto test_chunk = [&](std::uint32_t mask, auto&& prim_of, bool culled,
                        std::uint32_t apart) -> bool {
    if (!cast4) {
      while (mask != 0) {
        const int j = std::countr_zero(mask);
        mask &= mask - 1;
        if (!test_prim(prim_of(j))) return false;
      }
      return true;
    }
#ifdef ATC_CAST4_AVX2
    std::size_t pending[32];
    int num_pending = 0;
    while (mask != 0) {
      const int j = std::countr_zero(mask);
      mask &= mask - 1;
      const std::size_t index = prim_of(j);
      const int kind = classify(index, culled, ((apart >> j) & 1) != 0);
      if (kind < 0) return false;
      pending[num_pending] = index;
      num_pending += kind;
    }
    for (int k = 0; k < num_pending; k += 4) {
      const int lanes = std::min(4, num_pending - k);
      const double* a[4];
      const double* b[4];
      const double* c[4];
      const double* n[4];
      for (int lane = 0; lane < 4; ++lane) {
        // Unused lanes repeat the first primitive; their result is ignored.
        const Prim& pr = prims_[pending[k + (lane < lanes ? lane : 0)]];
        a[lane] = pr.a.data();
        b[lane] = pr.b.data();
        c[lane] = pr.c.data();
        n[lane] = pr.n.data();
      }
      double t[4];
      CastShell4(a, b, c, n, l, m, r, inward, options.contact_tolerance_mm, t);
      // The slack only lets a few more lanes through to CastShell, which decides
      // exactly; the answer does not rest on the two casts agreeing to the bit.
      const double lim = std::min(s_cap, s_best + tie_s) + 1e-9;
      for (int lane = 0; lane < lanes; ++lane) {
        if (t[lane] <= lim) finish_cast(pending[k + lane]);
      }
    }
#endif
    return true;
  };

  // The cached triangles are all those within R of the cache centre c, so no
  // other triangle is within touch of the centre l + s m while
  // |l + s m - c| <= R - touch: up to that factor (s_in) the cache alone gives
  // the exact answer, and a first contact with its whole tie window before
  // s_in is the answer of the whole move.
  if (cache != nullptr && cache->valid_ && cache->world_ == this && use_bvh) {
    const double rho = cache->radius_mm_ - touch - kCullMarginMm;
    const Eigen::Vector3d w = l - cache->centre_;
    const double ww = w.squaredNorm();
    if (rho > 0.0 && ww <= rho * rho) {
      double s_in = 1.0;
      if ((w + m).squaredNorm() > rho * rho) {
        // Exit root of |w + s m|^2 = rho^2 (l is inside, p outside, so |m| > 0);
        // the margin in rho covers its rounding.
        const double b = w.dot(m);
        s_in = (-b + std::sqrt(std::max(0.0, b * b - mm2 * (ww - rho * rho)))) * inv_mm2;
        s_in = std::clamp(s_in, 0.0, 1.0);
      }
      s_cap = s_in;
      // A triangle is at least (its distance from c) - |l - c| from l.
      const double offset = std::sqrt(ww) + kCullMarginMm;
      const SweepCache::Entry* entries = cache->entries_.data();
      for (int chunk = 0; chunk < cache->size_; chunk += 32) {
        const double lim = std::min(s_cap, s_best + tie_s);
        const double reach_c_far = touch + lim * m_len + offset;
        // Sorted: every later entry is at least as far.
        if (entries[chunk].distance_mm > reach_c_far) break;
        const int n = std::min(32, cache->size_ - chunk);
        std::uint32_t mask = 0, apart = 0;
        bool culled = false;
#ifdef ATC_CAST4_AVX2
        if (cast4 && chunk + n <= cache->cull_size_) {
          // All of classify()'s culls before the closest point, four entries
          // at a time, from the cache's own copy of their data.
          const double reach = touch + (lim - s_from) * m_len;
          // Only the start l itself can be touched (s_from is 0 here).
          const double apart2 = s_from == 0.0 ? touch * touch : kInf;
          const CullQuery query{l,       l_from,     m,           s_from,        lim,
                                inv_mm2, cull_reach, reach_c_far, reach * reach, apart2};
          mask =
              CullEntries4(cache->cull_.data() + static_cast<std::size_t>(chunk) * kEntryCullFields,
                           n, query, &apart);
          culled = true;
        }
#endif
        for (int j = 0; j < n && !culled; ++j) {
          const SweepCache::Entry& entry = entries[chunk + j];
          const PrimBound& bound = bounds_[static_cast<std::size_t>(entry.prim)];
          const double reach_c = cull_reach + bound.radius;
          const Eigen::Vector3d centre(bound.centre[0], bound.centre[1], bound.centre[2]);
          const int near = entry.distance_mm <= reach_c_far;
          const int on_path = path_dist2(centre, s_from, lim) <= reach_c * reach_c;
          mask |= static_cast<std::uint32_t>(near & on_path) << j;
        }
        if (!test_chunk(
                mask, [&](int j) { return static_cast<std::size_t>(entries[chunk + j].prim); },
                culled, apart)) {
          out.from_cache = true;
          return;
        }
      }
      if (s_cap == 1.0 || s_best + tie_s <= s_cap) {
        out.from_cache = true;
      } else if (s_best == kInf) {
        // No contact up to s_in, and the cache held every triangle that could
        // touch the sphere there: the hierarchy searches only the rest of the
        // path (a contact after s_in is near the path after s_in).
        s_from = s_in;
        l_from = l + s_in * m;
      } else {
        // A contact whose tie window crosses s_in: the whole path again.
        s_best = kInf;
        out.num_contacts = 0;
        out.contacts_truncated = false;
      }
      s_cap = 1.0;
    }
  }
  if (out.from_cache) {
    // Answered: the hierarchy is not needed.
  } else if (!use_bvh) {
    for (std::size_t i = 0; i < prims_.size(); ++i) {
      if (!test_prim(i)) return;
    }
  } else {
    struct Entry {
      std::int32_t node;
      double t;   // Entry factor into the inflated box.
      double d2;  // Squared distance from l to the box.
    };
    // Searches factors up to s_cap; false when the start penetrates.
    auto traverse = [&]() -> bool {
      Entry stack[kStackSize];
      int top = 0;
      double t_root = 0.0, key_root = 0.0, d2_root = 0.0;
      if (!enter_box(nodes_[0], s_cap, &t_root, &key_root, &d2_root)) return true;
      stack[top++] = {0, t_root, d2_root};
      while (top > 0) {
        const Entry e = stack[--top];
        const double limit = std::min(s_cap, s_best + tie_s);
        // Both tests again with the limit as it is now: a contact found since the
        // push (above all one at s = 0) shrinks the reach around l.
        if (e.t > limit) continue;
        const double reach = inflate + limit * m_len;
        if (e.d2 > reach * reach) continue;
        const Node& nd = nodes_[e.node];
        ++out.nodes_visited;
        if (nd.count == 0) {
          Entry left{nd.first, 0.0, 0.0}, right{nd.first + 1, 0.0, 0.0};
          double key_left = 0.0, key_right = 0.0;
          const bool hit_left = enter_box(nodes_[nd.first], limit, &left.t, &key_left, &left.d2);
          const bool hit_right =
              enter_box(nodes_[nd.first + 1], limit, &right.t, &key_right, &right.d2);
          // Push the farther child first so the nearer is processed first.
          if (hit_left && hit_right && key_left > key_right) std::swap(left, right);
          if (hit_right) stack[top++] = right;
          if (hit_left) stack[top++] = left;
          continue;
        }
        // The bounding-sphere cull of a whole leaf first, without branches, then
        // the narrow phase of the survivors (a bit mask, in order).
        for (std::int32_t chunk = nd.first; chunk < nd.first + nd.count; chunk += 32) {
          const int n = std::min<std::int32_t>(32, nd.first + nd.count - chunk);
          const double lim = std::min(s_cap, s_best + tie_s);
          std::uint32_t mask = 0, apart = 0;
          bool culled = false;
#ifdef ATC_CAST4_AVX2
          if (cast4) {
            const double reach = touch + (lim - s_from) * m_len;
            // A fallback (s_from > 0) bounds from l_from, not l: no claim on l.
            const double apart2 = s_from == 0.0 ? touch * touch : kInf;
            const CullQuery query{l,       l_from,     m,    s_from,        lim,
                                  inv_mm2, cull_reach, kInf, reach * reach, apart2};
            mask = CullPrims4(cull_.data(), chunk, n, query, &apart);
            culled = true;
          }
#endif
          for (int j = 0; j < n && !culled; ++j) {
            const PrimBound& bound = bounds_[static_cast<std::size_t>(chunk + j)];
            const double reach_c = cull_reach + bound.radius;
            const Eigen::Vector3d centre(bound.centre[0], bound.centre[1], bound.centre[2]);
            mask |= static_cast<std::uint32_t>(path_dist2(centre, s_from, lim) <= reach_c * reach_c)
                    << j;
          }
          if (!test_chunk(
                  mask, [&](int j) { return static_cast<std::size_t>(chunk + j); }, culled,
                  apart)) {
            return false;
          }
        }
      }
      return true;
    };
    // Prefix pass. The burr mostly starts in contact, or a few micrometres from
    // its next contact, and until a first contact is known every triangle near
    // the whole capsule is a candidate. So the first pass searches only the
    // first kPrefixTravelMm of the move: a contact found there, with its whole
    // tie window inside the prefix, is the exact answer (every triangle that
    // could touch the sphere earlier was searched); otherwise the full move is
    // searched from scratch. A fallback from the cache (s_from > 0) has no
    // use for it: the cache has searched further than the prefix already.
    if (s_from == 0.0 && m_len > 2.0 * kPrefixTravelMm) {
      s_cap = kPrefixTravelMm / m_len;
      if (!traverse()) return;
      if (!(s_best + tie_s <= s_cap)) {
        s_best = kInf;
        out.num_contacts = 0;
        out.contacts_truncated = false;
        s_cap = 1.0;
      }
    }
    if (s_cap == 1.0 && !traverse()) return;
  }
  if (s_best == kInf) return;
  // Drop contacts that a later, slightly smaller s pushed out of the tie window.
  int kept = 0;
  for (int i = 0; i < out.num_contacts; ++i) {
    if (out.contacts[i].s <= s_best + tie_s) out.contacts[kept++] = out.contacts[i];
  }
  out.num_contacts = kept;
  out.status = SweepStatus::kHit;
  out.s = s_best;
}

double CollisionWorld::Distance(const Eigen::Vector3d& q, double max_distance_mm,
                                std::int32_t* triangle) const noexcept {
  if (triangle != nullptr) *triangle = -1;
  double best = max_distance_mm;
  if (nodes_.empty() || !q.allFinite()) return best;
  auto box_dist2 = [&](const Node& nd) {
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double lo = nd.lo[k], hi = nd.hi[k];
      const double v = q[k] < lo ? lo - q[k] : (q[k] > hi ? q[k] - hi : 0.0);
      d2 += v * v;
    }
    return d2;
  };
  struct Entry {
    std::int32_t node;
    double d2;
  };
  Entry stack[kStackSize];
  int top = 0;
  stack[top++] = {0, box_dist2(nodes_[0])};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.d2 > best * best) continue;
    const Node& nd = nodes_[e.node];
    if (nd.count == 0) {
      const double dl = box_dist2(nodes_[nd.first]);
      const double dr = box_dist2(nodes_[nd.first + 1]);
      if (dl <= dr) {
        stack[top++] = {nd.first + 1, dr};
        stack[top++] = {nd.first, dl};
      } else {
        stack[top++] = {nd.first, dl};
        stack[top++] = {nd.first + 1, dr};
      }
      continue;
    }
    for (std::int32_t i = nd.first; i < nd.first + nd.count; ++i) {
      const Prim& pr = prims_[i];
      if (std::abs(pr.n.dot(q - pr.a)) >= best) continue;
      const double d = (q - ClosestOnTriangle(q, pr.a, pr.b, pr.c).point).norm();
      if (d < best) {
        best = d;
        if (triangle != nullptr) *triangle = pr.id;
      }
    }
  }
  return best;
}

}  // namespace atc::geometry
