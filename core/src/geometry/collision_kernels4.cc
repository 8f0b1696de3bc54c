// The narrow phase four triangles at a time (AVX2): the cast, the culls of a
// sweep and the culls of a gather. Each mirrors a scalar function of
// collision_narrow_phase.h, which the caller runs where the processor lacks
// AVX2 (see the comments below for what is bit for bit the same).
#include "geometry/collision_kernels4.h"

#ifdef ATC_CAST4_AVX2
#include <cstddef>

#include <immintrin.h>
#endif

namespace atc::geometry::internal {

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

ATC_AVX2_FN void CastShell4(const double* const a[4], const double* const b[4],
                            const double* const c[4], const double* const n[4],
                            const Eigen::Vector3d& l_in, const Eigen::Vector3d& m_in, double r_in,
                            double inward_tol, double graze_mm, double t_out[4]) {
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

// The culls of the sweep's narrow phase before the closest point, for the four
// triangles of one block of cull data: the triangle's bounding sphere (around
// its centroid) against the path, its plane against both ends of the path,
// DistanceLowerBound2 from the centre at s_from, and a lower bound of the
// distance from the whole piece [s_from, limit] of the path (the vector
// path's own; the scalar culls do not have it). All lanes of the result are
// set for the triangles that pass. These are the scalar culls of Sweeper::Classify()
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
ATC_AVX2_FN std::uint32_t CullPrims4(const double* cull, std::int32_t first, int count,
                                     const CullQuery& q, std::uint32_t* apart_out) {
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
ATC_AVX2_FN std::uint32_t CullEntries4(const double* data, int count, const CullQuery& q,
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
ATC_AVX2_FN int GatherBlock4(const double* data, const Eigen::Vector3d& q_in, double reach,
                             double lb2_out[4]) {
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

}  // namespace atc::geometry::internal
