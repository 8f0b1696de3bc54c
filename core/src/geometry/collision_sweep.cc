// One sphere sweep of CollisionWorld (Sec. 2.4 of the paper): the search of a
// sweep cache, the hierarchy's traversal and the narrow phase of each
// candidate, with the state they share in one private class.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "atc/geometry/collision_world.h"
#include "atc/geometry/tolerances.h"

#include "geometry/collision_kernels4.h"
#include "geometry/collision_narrow_phase.h"

namespace atc::geometry {
namespace internal {

// The state of one sweep from l to p and its steps. Run() searches the cache
// (when it may answer), then the hierarchy or every primitive, and finally
// keeps the contacts tied with the first.
class Sweeper {
 public:
  Sweeper(const CollisionWorld& world, const Eigen::Vector3d& l, const Eigen::Vector3d& p,
          double radius_mm, const SweepOptions& options, const SweepCache* cache,
          SweepResult* result);

  void Run(bool use_bvh);

 private:
  using Node = CollisionWorld::Node;
  using Prim = CollisionWorld::Prim;
  using PrimBound = CollisionWorld::PrimBound;

  // The largest factor a contact may still have to count: the pass's cap or
  // the tie window of the best contact so far.
  double Limit() const { return std::min(s_cap_, s_best_ + tie_s_); }
  void AddContact(double s, const Eigen::Vector3d& eta, const Eigen::Vector3d& point,
                  std::int32_t id, ContactFeature feature);
  void ClearContacts() {
    s_best_ = kInf;
    out_.num_contacts = 0;
    out_.contacts_truncated = false;
  }
  double PathDist2(const Eigen::Vector3d& q, double t_lo, double t_hi) const;
  bool EnterBox(const Node& nd, double t_max, double* t_enter, double* key, double* d2_out) const;
  int Classify(std::size_t index, bool culled, bool apart);
  int TouchAtStart(const Prim& pr, double pd, double limit);
  void FinishCast(std::size_t index);
  bool TestPrim(std::size_t index);
  template <typename PrimOf>
  bool TestChunk(std::uint32_t mask, const PrimOf& prim_of, bool culled, std::uint32_t apart);
  void CastPending4(const std::size_t* pending, int num_pending);
  bool SearchCache();
  bool SearchCacheEntries(double offset);
  void ResolveCacheSearch(double s_in);
  bool SearchHierarchy();
  bool Traverse();
  bool TestLeaf(const Node& nd);
  void Finish();

  const CollisionWorld& w_;
  const SweepOptions& options_;
  const SweepCache* const cache_;
  SweepResult& out_;
  const Eigen::Vector3d l_;
  const Eigen::Vector3d m_;
  const double r_;
  const double m_len_;
  const double tie_s_;
  const double touch_;
  const double deep_;
  const double inflate_;
  const double inward_;
  const double mm2_;
  const double inv_mm2_;
  // The capsule culls compare distances computed in double; this margin keeps
  // their rounding (~1e-14 mm at 100 mm) from ever hiding a contact.
  const double cull_reach_;
  const double inv_2r_;
  const bool cast4_;
  Eigen::Vector3d inv_;
  Eigen::Array3d m_zero_weight_;  // 1 on axes without motion, else 0.
  Eigen::Array3d m_zero_big_;     // +inf on axes without motion: no upper slab limit there.

  double s_best_{kInf};
  // The factors [s_from, s_cap] the current pass searches for a first contact
  // (see the prefix pass and the cache search).
  double s_from_{0.0};
  double s_cap_{1.0};
  // The centre at s_from.
  Eigen::Vector3d l_from_;
};

Sweeper::Sweeper(const CollisionWorld& world, const Eigen::Vector3d& l, const Eigen::Vector3d& p,
                 double radius_mm, const SweepOptions& options, const SweepCache* cache,
                 SweepResult* result)
    : w_(world),
      options_(options),
      cache_(cache),
      out_(*result),
      l_(l),
      m_(p - l),
      r_(radius_mm),
      m_len_(m_.norm()),
      tie_s_(m_len_ > 0.0 ? options.tie_tolerance_mm / m_len_ : 0.0),
      touch_(r_ + options.contact_tolerance_mm),
      deep_(r_ - options.penetration_tolerance_mm),
      inflate_(touch_),
      // Scaled by the coordinates and the move (see tolerances.h): the
      // controller's tangent moves p = l + d must not turn inward through the
      // rounding of p - l.
      inward_(tolerances::InwardToleranceMm(options.inward_tolerance_mm, l, p, m_len_)),
      mm2_(m_len_ * m_len_),
      inv_mm2_(mm2_ > 0.0 ? 1.0 / mm2_ : 0.0),
      cull_reach_(touch_ + kCullMarginMm),
      inv_2r_(0.5 / r_),
      cast4_(options.vector_casts && HaveCastShell4()),
      l_from_(l) {
  for (int k = 0; k < 3; ++k) {
    const bool zero = m_[k] == 0.0;
    inv_[k] = zero ? 0.0 : 1.0 / m_[k];
    m_zero_weight_[k] = zero ? 1.0 : 0.0;
    m_zero_big_[k] = zero ? kInf : 0.0;
  }
}

void Sweeper::Run(bool use_bvh) {
  if (cache_ != nullptr && cache_->valid_ && cache_->world_ == &w_ && use_bvh && !SearchCache()) {
    return;
  }
  if (out_.from_cache) {
    // Answered: the hierarchy is not needed.
  } else if (!use_bvh) {
    for (std::size_t i = 0; i < w_.prims_.size(); ++i) {
      if (!TestPrim(i)) return;
    }
  } else if (!SearchHierarchy()) {
    return;
  }
  Finish();
}

void Sweeper::AddContact(double s, const Eigen::Vector3d& eta, const Eigen::Vector3d& point,
                         std::int32_t id, ContactFeature feature) {
  if (s < s_best_ - tie_s_) {
    out_.num_contacts = 0;
    out_.contacts_truncated = false;
  }
  if (out_.num_contacts < SweepResult::kMaxContacts) {
    out_.contacts[out_.num_contacts++] = {eta, point, s, id, feature};
  } else {
    out_.contacts_truncated = true;
  }
  s_best_ = std::min(s_best_, s);
}

// Squared distance from q to the piece l + t m, t in [t_lo, t_hi], of the path.
double Sweeper::PathDist2(const Eigen::Vector3d& q, double t_lo, double t_hi) const {
  const Eigen::Vector3d w = q - l_;
  // Selects rather than std::clamp's branches (they mispredict here).
  const double t = std::min(std::max(w.dot(m_) * inv_mm2_, t_lo), t_hi);
  return (w - t * m_).squaredNorm();
}

// Segment against a node box inflated by r: entry factor, or false. Every
// point the sphere reaches by t_max lies within r + t_max |m| of l, so boxes
// farther than that from l are skipped too: once a contact at s ~ 0 is known,
// this shrinks the search from the inflated boxes to the sphere at l.
// Written with min/max rather than early returns: which boxes pass is data
// dependent and mispredicted branches cost more than the arithmetic.
bool Sweeper::EnterBox(const Node& nd, double t_max, double* t_enter, double* key,
                       double* d2_out) const {
  const Eigen::Array3d lo(nd.lo[0], nd.lo[1], nd.lo[2]);
  const Eigen::Array3d hi(nd.hi[0], nd.hi[1], nd.hi[2]);
  const Eigen::Array3d below = lo - l_.array(), above = l_.array() - hi;
  const Eigen::Array3d v = below.max(above).max(0.0);
  const double d2 = v.square().sum();
  // Axes without motion: the inflated slab holds l or nothing (inv = 0 there
  // makes the slab factors 0 so they do not restrict [t0, t1]).
  const bool outside_flat = ((v - inflate_) * m_zero_weight_).maxCoeff() > 0.0;
  const Eigen::Array3d ta = (below - inflate_) * inv_.array();
  const Eigen::Array3d tb = (inflate_ - above) * inv_.array();
  const double t0 = std::max(s_from_, ta.min(tb).maxCoeff());
  const double t1 = std::min(t_max, (ta.max(tb) + m_zero_big_).minCoeff());
  const double reach = inflate_ + t_max * m_len_;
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
    const double reach_c = cull_reach_ + 0.5 * (hi - lo).matrix().norm();
    if (PathDist2(centre, t0, t1) > reach_c * reach_c) return false;
  }
  *t_enter = t0;
  *d2_out = d2;
  // Visit order: nearest along the path first, then nearest to l, so the
  // touching triangles of a start in contact are found early and the limit
  // shrinks before the neighbours are tested. d2 / 2r grows with the distance
  // like the distance itself near d = r, without a square root.
  *key = t0 * m_len_ + d2 * inv_2r_;
  return true;
}

// Narrow phase of one primitive up to the cast: 1 when the cast must decide
// it (FinishCast), 0 when it is decided (culled, touching or leaving), -1
// when the start penetrates it. The caller has culled by bounding sphere (a
// capsule that misses it can neither touch nor hit the triangle); a path
// that stays farther than r from the plane on one side cannot either.
// `culled`: the caller has made the plane and distance-bound culls too
// (CullBlock4); `apart`: it has also shown that the sphere at l is farther
// than touch from the triangle, so no closest point is needed.
int Sweeper::Classify(std::size_t index, bool culled, bool apart) {
  const double limit = Limit();
  const Prim& pr = w_.prims_[index];
  const double pd = pr.n.dot(l_ - pr.a);
  const double n_m = pr.n.dot(m_);
  const double pd_from = pd + s_from_ * n_m;
  const double pd_end = pd + limit * n_m;
  if (!culled && (static_cast<int>(std::min(pd_from, pd_end) > cull_reach_) |
                  static_cast<int>(std::max(pd_from, pd_end) < -cull_reach_))) {
    return 0;
  }
  // The distance to the triangle changes at most |m| per unit of s, so a
  // triangle farther than r + (travel over [s_from, limit]) from the centre
  // at s_from can be neither touched nor hit in time.
  const double reach = touch_ + (limit - s_from_) * m_len_;
  // A lower bound of that distance without the closest point: the centre's
  // foot on the plane is at least (|foot - centroid| - radius) from every
  // point of the triangle. Near a flat or gently curved surface this drops
  // the many neighbours that the bounding sphere keeps (it admits lateral
  // offsets up to about sqrt(2 r radius)).
  if (!culled &&
      DistanceLowerBound2(l_from_, pr.a, pr.b, pr.c, pr.radius, pd_from) > reach * reach) {
    return 0;
  }
  ++out_.triangles_tested;
  // d >= |pd|: a triangle whose plane is beyond touch is neither touched nor
  // penetrated, and the exact cast below decides it without the closest point.
  if (!apart && std::abs(pd) <= touch_) {
    const int kind = TouchAtStart(pr, pd, limit);
    if (kind <= 0) return kind;
  }
  return m_len_ == 0.0 ? 0 : 1;
}

// Classify's closest point from l: -1 when the start penetrates the triangle,
// 0 when it touches it (a contact at s = 0 if the move points into it) or is
// too far to reach it in time, 1 when the cast must decide.
int Sweeper::TouchAtStart(const Prim& pr, double pd, double limit) {
  const Closest cl = ClosestOnTriangle(l_, pr.a, pr.b, pr.c);
  const Eigen::Vector3d diff = l_ - cl.point;
  const double d = diff.norm();
  if (d > touch_ + limit * m_len_) return 0;
  if (d < deep_) {
    out_.status = SweepStatus::kPenetrating;
    out_.penetration_mm = r_ - d;
    out_.penetrating_triangle = pr.id;
    out_.s = 0.0;
    out_.num_contacts = 0;
    return -1;
  }
  if (d > touch_) return 1;
  // Touching: a face contact keeps the exact face normal so that coplanar
  // neighbours agree (no bumps at internal edges).
  const Eigen::Vector3d eta = cl.feature == ContactFeature::kFace
                                  ? Eigen::Vector3d((pd > 0.0 ? 1.0 : -1.0) * pr.n)
                                  : Eigen::Vector3d(diff / d);
  // An edge or vertex is entered only when the move comes closer to it than
  // the start by more than the graze depth that CastShell ignores from
  // outside: a burr resting on a face within contact_tolerance of a coplanar
  // neighbour's edge slides past that edge.
  if (m_.dot(eta) < -inward_ &&
      (cl.feature == ContactFeature::kFace ||
       EntersFeature(diff, m_, cl.point, pr, std::min(d, r_) - options_.contact_tolerance_mm))) {
    AddContact(0.0, eta, cl.point, pr.id, cl.feature);
  }
  // Leaving or grazing: the shell is convex, so the move never enters it.
  return 0;
}

// The cast of a primitive that Classify() left to it, and its contact if it
// comes in time.
void Sweeper::FinishCast(std::size_t index) {
  const Prim& pr = w_.prims_[index];
  const Cast cast =
      CastShell(pr.a, pr.b, pr.c, pr.n, l_, m_, r_, inward_, options_.contact_tolerance_mm);
  if (cast.t > Limit()) return;
  const double pd = pr.n.dot(l_ - pr.a);
  const Eigen::Vector3d centre = l_ + cast.t * m_;
  Eigen::Vector3d eta;
  if (cast.feature == ContactFeature::kFace) {
    eta = (pd > 0.0 ? 1.0 : -1.0) * pr.n;
  } else {
    eta = centre - cast.point;
    const double len = eta.norm();
    eta = len > 0.0 ? Eigen::Vector3d(eta / len) : Eigen::Vector3d((pd > 0.0 ? 1.0 : -1.0) * pr.n);
  }
  AddContact(cast.t, eta, cast.point, pr.id, cast.feature);
}

// Narrow phase of one primitive; returns false when the start penetrates.
bool Sweeper::TestPrim(std::size_t index) {
  const int kind = Classify(index, false, false);
  if (kind > 0) FinishCast(index);
  return kind >= 0;
}

// The narrow phase of the candidates of one chunk (bit j of `mask` for
// primitive prim_of(j)); false when the start penetrates. The casts, the
// most expensive part, run four at a time where the processor can (AVX2):
// the vector cast gives CastShell's factors, and only the lanes that hit in
// time run CastShell again for their contact point and feature. The contacts
// are the same as one at a time: a cast's limit check is made when its
// contact is added, with the limit as it is then.
template <typename PrimOf>
bool Sweeper::TestChunk(std::uint32_t mask, const PrimOf& prim_of, [[maybe_unused]] bool culled,
                        [[maybe_unused]] std::uint32_t apart) {
  if (!cast4_) {
    while (mask != 0) {
      const int j = std::countr_zero(mask);
      mask &= mask - 1;
      if (!TestPrim(prim_of(j))) return false;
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
    const int kind = Classify(index, culled, ((apart >> j) & 1) != 0);
    if (kind < 0) return false;
    pending[num_pending] = index;
    num_pending += kind;
  }
  CastPending4(pending, num_pending);
#endif
  return true;
}

// The vector casts of TestChunk's pending primitives, four at a time.
void Sweeper::CastPending4([[maybe_unused]] const std::size_t* pending,
                           [[maybe_unused]] int num_pending) {
#ifdef ATC_CAST4_AVX2
  for (int k = 0; k < num_pending; k += 4) {
    const int lanes = std::min(4, num_pending - k);
    const double* a[4];
    const double* b[4];
    const double* c[4];
    const double* n[4];
    for (int lane = 0; lane < 4; ++lane) {
      // Unused lanes repeat the first primitive; their result is ignored.
      const Prim& pr = w_.prims_[pending[k + (lane < lanes ? lane : 0)]];
      a[lane] = pr.a.data();
      b[lane] = pr.b.data();
      c[lane] = pr.c.data();
      n[lane] = pr.n.data();
    }
    double t[4];
    CastShell4(a, b, c, n, l_, m_, r_, inward_, options_.contact_tolerance_mm, t);
    // The slack only lets a few more lanes through to CastShell, which decides
    // exactly; the answer does not rest on the two casts agreeing to the bit.
    const double lim = Limit() + 1e-9;
    for (int lane = 0; lane < lanes; ++lane) {
      if (t[lane] <= lim) FinishCast(pending[k + lane]);
    }
  }
#endif
}

// The cached triangles are all those within R of the cache centre c, so no
// other triangle is within touch of the centre l + s m while
// |l + s m - c| <= R - touch: up to that factor (s_in) the cache alone gives
// the exact answer, and a first contact with its whole tie window before
// s_in is the answer of the whole move. Sets out_.from_cache when the cache
// answered; otherwise leaves the pass for the hierarchy in s_from_ .. s_cap_.
// False when the start penetrates.
bool Sweeper::SearchCache() {
  const double rho = cache_->radius_mm_ - touch_ - kCullMarginMm;
  const Eigen::Vector3d w = l_ - cache_->centre_;
  const double ww = w.squaredNorm();
  if (!(rho > 0.0 && ww <= rho * rho)) return true;
  double s_in = 1.0;
  if ((w + m_).squaredNorm() > rho * rho) {
    // Exit root of |w + s m|^2 = rho^2 (l is inside, p outside, so |m| > 0);
    // the margin in rho covers its rounding.
    const double b = w.dot(m_);
    s_in = (-b + std::sqrt(std::max(0.0, b * b - mm2_ * (ww - rho * rho)))) * inv_mm2_;
    s_in = std::clamp(s_in, 0.0, 1.0);
  }
  s_cap_ = s_in;
  // A triangle is at least (its distance from c) - |l - c| from l.
  if (!SearchCacheEntries(std::sqrt(ww) + kCullMarginMm)) {
    out_.from_cache = true;
    return false;
  }
  ResolveCacheSearch(s_in);
  return true;
}

// The narrow phase of the cache's entries up to s_cap_, 32 at a time, nearest
// first; false when the start penetrates.
bool Sweeper::SearchCacheEntries(double offset) {
  const SweepCache::Entry* entries = cache_->entries_.data();
  for (int chunk = 0; chunk < cache_->size_; chunk += 32) {
    const double lim = Limit();
    const double reach_c_far = touch_ + lim * m_len_ + offset;
    // Sorted: every later entry is at least as far.
    if (entries[chunk].distance_mm > reach_c_far) break;
    const int n = std::min(32, cache_->size_ - chunk);
    std::uint32_t mask = 0, apart = 0;
    bool culled = false;
#ifdef ATC_CAST4_AVX2
    if (cast4_ && chunk + n <= cache_->cull_size_) {
      // All of Classify()'s culls before the closest point, four entries at a
      // time, from the cache's own copy of their data.
      const double reach = touch_ + (lim - s_from_) * m_len_;
      // Only the start l itself can be touched (s_from is 0 here).
      const double apart2 = s_from_ == 0.0 ? touch_ * touch_ : kInf;
      const CullQuery query{l_,       l_from_,     m_,          s_from_,       lim,
                            inv_mm2_, cull_reach_, reach_c_far, reach * reach, apart2};
      mask = CullEntries4(cache_->cull_.data() + static_cast<std::size_t>(chunk) * kEntryCullFields,
                          n, query, &apart);
      culled = true;
    }
#endif
    for (int j = 0; j < n && !culled; ++j) {
      const SweepCache::Entry& entry = entries[chunk + j];
      const PrimBound& bound = w_.bounds_[static_cast<std::size_t>(entry.prim)];
      const double reach_c = cull_reach_ + bound.radius;
      const Eigen::Vector3d centre(bound.centre[0], bound.centre[1], bound.centre[2]);
      const int near = entry.distance_mm <= reach_c_far;
      const int on_path = PathDist2(centre, s_from_, lim) <= reach_c * reach_c;
      mask |= static_cast<std::uint32_t>(near & on_path) << j;
    }
    const auto prim_of = [&](int j) { return static_cast<std::size_t>(entries[chunk + j].prim); };
    if (!TestChunk(mask, prim_of, culled, apart)) return false;
  }
  return true;
}

// What the cache's answer up to s_in leaves to the hierarchy.
void Sweeper::ResolveCacheSearch(double s_in) {
  if (s_cap_ == 1.0 || s_best_ + tie_s_ <= s_cap_) {
    out_.from_cache = true;
  } else if (s_best_ == kInf) {
    // No contact up to s_in, and the cache held every triangle that could
    // touch the sphere there: the hierarchy searches only the rest of the
    // path (a contact after s_in is near the path after s_in).
    s_from_ = s_in;
    l_from_ = l_ + s_in * m_;
  } else {
    // A contact whose tie window crosses s_in: the whole path again.
    ClearContacts();
  }
  s_cap_ = 1.0;
}

// Prefix pass. The burr mostly starts in contact, or a few micrometres from
// its next contact, and until a first contact is known every triangle near
// the whole capsule is a candidate. So the first pass searches only the
// first kPrefixTravelMm of the move: a contact found there, with its whole
// tie window inside the prefix, is the exact answer (every triangle that
// could touch the sphere earlier was searched); otherwise the full move is
// searched from scratch. A fallback from the cache (s_from > 0) has no
// use for it: the cache has searched further than the prefix already.
// False when the start penetrates.
bool Sweeper::SearchHierarchy() {
  if (s_from_ == 0.0 && m_len_ > 2.0 * kPrefixTravelMm) {
    s_cap_ = kPrefixTravelMm / m_len_;
    if (!Traverse()) return false;
    if (!(s_best_ + tie_s_ <= s_cap_)) {
      ClearContacts();
      s_cap_ = 1.0;
    }
  }
  return s_cap_ == 1.0 ? Traverse() : true;
}

// Searches factors up to s_cap_ in the hierarchy; false when the start
// penetrates.
bool Sweeper::Traverse() {
  struct Entry {
    std::int32_t node;
    double t;   // Entry factor into the inflated box.
    double d2;  // Squared distance from l to the box.
  };
  Entry stack[kStackSize];
  int top = 0;
  double t_root = 0.0, key_root = 0.0, d2_root = 0.0;
  if (!EnterBox(w_.nodes_[0], s_cap_, &t_root, &key_root, &d2_root)) return true;
  stack[top++] = {0, t_root, d2_root};
  while (top > 0) {
    const Entry e = stack[--top];
    const double limit = Limit();
    // Both tests again with the limit as it is now: a contact found since the
    // push (above all one at s = 0) shrinks the reach around l.
    if (e.t > limit) continue;
    const double reach = inflate_ + limit * m_len_;
    if (e.d2 > reach * reach) continue;
    const Node& nd = w_.nodes_[e.node];
    ++out_.nodes_visited;
    if (nd.count > 0) {
      if (!TestLeaf(nd)) return false;
      continue;
    }
    Entry left{nd.first, 0.0, 0.0}, right{nd.first + 1, 0.0, 0.0};
    double key_left = 0.0, key_right = 0.0;
    const bool hit_left = EnterBox(w_.nodes_[nd.first], limit, &left.t, &key_left, &left.d2);
    const bool hit_right =
        EnterBox(w_.nodes_[nd.first + 1], limit, &right.t, &key_right, &right.d2);
    // Push the farther child first so the nearer is processed first.
    if (hit_left && hit_right && key_left > key_right) std::swap(left, right);
    if (hit_right) stack[top++] = right;
    if (hit_left) stack[top++] = left;
  }
  return true;
}

// The bounding-sphere cull of a whole leaf first, without branches, then the
// narrow phase of the survivors (a bit mask, in order); false when the start
// penetrates.
bool Sweeper::TestLeaf(const Node& nd) {
  for (std::int32_t chunk = nd.first; chunk < nd.first + nd.count; chunk += 32) {
    const int n = std::min<std::int32_t>(32, nd.first + nd.count - chunk);
    const double lim = Limit();
    std::uint32_t mask = 0, apart = 0;
    bool culled = false;
#ifdef ATC_CAST4_AVX2
    if (cast4_) {
      const double reach = touch_ + (lim - s_from_) * m_len_;
      // A fallback (s_from > 0) bounds from l_from, not l: no claim on l.
      const double apart2 = s_from_ == 0.0 ? touch_ * touch_ : kInf;
      const CullQuery query{l_,       l_from_,     m_,   s_from_,       lim,
                            inv_mm2_, cull_reach_, kInf, reach * reach, apart2};
      mask = CullPrims4(w_.cull_.data(), chunk, n, query, &apart);
      culled = true;
    }
#endif
    for (int j = 0; j < n && !culled; ++j) {
      const PrimBound& bound = w_.bounds_[static_cast<std::size_t>(chunk + j)];
      const double reach_c = cull_reach_ + bound.radius;
      const Eigen::Vector3d centre(bound.centre[0], bound.centre[1], bound.centre[2]);
      mask |= static_cast<std::uint32_t>(PathDist2(centre, s_from_, lim) <= reach_c * reach_c) << j;
    }
    const auto prim_of = [chunk](int j) { return static_cast<std::size_t>(chunk + j); };
    if (!TestChunk(mask, prim_of, culled, apart)) return false;
  }
  return true;
}

// Drops contacts that a later, slightly smaller s pushed out of the tie
// window, and reports the first contact.
void Sweeper::Finish() {
  if (s_best_ == kInf) return;
  int kept = 0;
  for (int i = 0; i < out_.num_contacts; ++i) {
    if (out_.contacts[i].s <= s_best_ + tie_s_) out_.contacts[kept++] = out_.contacts[i];
  }
  out_.num_contacts = kept;
  out_.status = SweepStatus::kHit;
  out_.s = s_best_;
}

}  // namespace internal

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
  if (!l.allFinite() || !p.allFinite() || !std::isfinite(radius_mm) || !(radius_mm > 0.0)) {
    out.status = SweepStatus::kInvalidInput;
    return;
  }
  if (nodes_.empty()) return;
  internal::Sweeper(*this, l, p, radius_mm, options, cache, result).Run(use_bvh);
}

}  // namespace atc::geometry
