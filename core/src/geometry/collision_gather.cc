// CollisionWorld::Gather: the triangles within a ball, nearest first, for a
// SweepCache.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "atc/geometry/collision_world.h"

#include "geometry/collision_kernels4.h"
#include "geometry/collision_narrow_phase.h"

namespace atc::geometry {
namespace internal {

// One gather: the hierarchy's traversal into the cache's scratch entries
// (Collect), their sort by distance into its entries (Sort) and the vector
// culls' copy of the nearest (CopyCullData).
class Gatherer {
 public:
  Gatherer(const CollisionWorld& world, const Eigen::Vector3d& centre, double radius_mm,
           SweepCache* cache)
      : w_(world),
        out_(*cache),
        centre_(centre),
        reach_(radius_mm + kCullMarginMm),
        reach2_(reach_ * reach_),
        capacity_(cache->capacity()),
        gathered_(cache->scratch_.data()) {}

  // False when the triangles exceed the cache's capacity.
  bool Collect();
  void Sort();
  void CopyCullData();
  int size() const { return size_; }

 private:
  using Node = CollisionWorld::Node;
  double BoxDist2(const Node& nd) const {
    const Eigen::Array3d lo(nd.lo[0], nd.lo[1], nd.lo[2]);
    const Eigen::Array3d hi(nd.hi[0], nd.hi[1], nd.hi[2]);
    return (lo - centre_.array()).max(centre_.array() - hi).max(0.0).square().sum();
  }
  bool CollectLeaf4(const Node& nd);
  bool CollectLeaf(const Node& nd);

  const CollisionWorld& w_;
  SweepCache& out_;
  const Eigen::Vector3d centre_;
  const double reach_, reach2_;
  const int capacity_;
  SweepCache::Entry* gathered_;
  int size_{0};
  double d_min_{kInf};
};

bool Gatherer::Collect() {
  std::int32_t stack[kStackSize];
  int top = 0;
  if (BoxDist2(w_.nodes_[0]) > reach2_) return true;
  stack[top++] = 0;
  // Written with conditional increments rather than branches where the
  // outcome is data dependent (see the sweep's traversal).
  while (top > 0) {
    const Node& nd = w_.nodes_[stack[--top]];
    if (nd.count == 0) {
      const int hit_right = BoxDist2(w_.nodes_[nd.first + 1]) <= reach2_;
      const int hit_left = BoxDist2(w_.nodes_[nd.first]) <= reach2_;
      stack[top] = nd.first + 1;
      top += hit_right;
      stack[top] = nd.first;
      top += hit_left;
      continue;
    }
#ifdef ATC_CAST4_AVX2
    if (!w_.cull_.empty()) {
      if (!CollectLeaf4(nd)) return false;
      continue;
    }
#endif
    if (!CollectLeaf(nd)) return false;
  }
  return true;
}

// Four primitives at a time (the blocks of cull data that cover the leaf).
bool Gatherer::CollectLeaf4([[maybe_unused]] const Node& nd) {
#ifdef ATC_CAST4_AVX2
  const std::int32_t end = nd.first + nd.count;
  for (std::int32_t block = nd.first & ~std::int32_t{3}; block < end; block += 4) {
    double lb2[4];
    int keep = GatherBlock4(w_.cull_.data() + static_cast<std::size_t>(block) * kPrimCullFields,
                            centre_, reach_, lb2);
    // Lanes outside the leaf belong to its neighbours.
    const int lo = std::max(0, nd.first - block), hi = std::min(4, end - block);
    keep &= ((1 << hi) - 1) & ~((1 << lo) - 1);
    while (keep != 0) {
      const int lane = std::countr_zero(static_cast<unsigned>(keep));
      keep &= keep - 1;
      if (size_ >= capacity_) return false;
      const std::int32_t i = block + lane;
      const double d = std::sqrt(lb2[lane]);
      gathered_[size_++] = {d, i, w_.prims_[static_cast<std::size_t>(i)].id};
      d_min_ = std::min(d_min_, d);
    }
  }
#endif
  return true;
}

// One primitive at a time: the bounding spheres of a chunk first (a bit mask),
// then the distance bound of the survivors.
bool Gatherer::CollectLeaf(const Node& nd) {
  for (std::int32_t chunk = nd.first; chunk < nd.first + nd.count; chunk += 32) {
    const int n = std::min<std::int32_t>(32, nd.first + nd.count - chunk);
    std::uint32_t mask = 0;
    for (int j = 0; j < n; ++j) {
      const CollisionWorld::PrimBound& bound = w_.bounds_[static_cast<std::size_t>(chunk + j)];
      const Eigen::Vector3d c(bound.centre[0], bound.centre[1], bound.centre[2]);
      const double reach_c = reach_ + bound.radius;
      mask |= static_cast<std::uint32_t>((c - centre_).squaredNorm() <= reach_c * reach_c) << j;
    }
    while (mask != 0) {
      const std::int32_t i = chunk + std::countr_zero(mask);
      mask &= mask - 1;
      const CollisionWorld::Prim& pr = w_.prims_[static_cast<std::size_t>(i)];
      const double pd = pr.n.dot(centre_ - pr.a);
      const double lb2 = DistanceLowerBound2(centre_, pr.a, pr.b, pr.c, pr.radius, pd);
      const bool keep = lb2 <= reach2_;
      if (keep && size_ >= capacity_) return false;
      const double d = std::sqrt(lb2);
      gathered_[std::min(size_, capacity_ - 1)] = {d, i, pr.id};
      size_ += keep;
      d_min_ = std::min(d_min_, keep ? d : kInf);
    }
  }
  return true;
}

// Nearest first, so that a sweep from near the centre meets its touching
// triangles first and stops reading at the first entry too far to matter.
// A bucket sort without comparisons (a comparison sort mispredicts about
// every other comparison); each entry then carries its bucket's smallest
// distance, a lower bound of its own that never decreases along the array
// (the bucket index is a non-decreasing function of the distance).
void Gatherer::Sort() {
  constexpr int kBuckets = 64;
  int count[kBuckets + 1] = {};
  double bucket_min[kBuckets];
  std::fill(bucket_min, bucket_min + kBuckets, kInf);
  const double scale = kBuckets / std::max(reach_ - d_min_, 1e-9);
  auto bucket_of = [&](double d) {
    // Clamped before the conversion: an out-of-range double-to-int is undefined.
    return static_cast<int>(std::clamp((d - d_min_) * scale, 0.0, kBuckets - 1.0));
  };
  for (int k = 0; k < size_; ++k) {
    const int b = bucket_of(gathered_[k].distance_mm);
    ++count[b + 1];
    bucket_min[b] = std::min(bucket_min[b], gathered_[k].distance_mm);
  }
  for (int b = 0; b < kBuckets; ++b) count[b + 1] += count[b];
  SweepCache::Entry* sorted = out_.entries_.data();
  for (int k = 0; k < size_; ++k) {
    const int b = bucket_of(gathered_[k].distance_mm);
    sorted[count[b]++] = {bucket_min[b], gathered_[k].prim, gathered_[k].id};
  }
}

// The vector culls' copy of what they read, in the entries' order.
void Gatherer::CopyCullData() {
  out_.cull_size_ = 0;
  if (!HaveCastShell4()) return;
  const SweepCache::Entry* sorted = out_.entries_.data();
  double* cull = out_.cull_.data();
  out_.cull_size_ = std::min(size_, kCullEntries);
  for (int k = 0; k < out_.cull_size_; ++k) {
    const double* from = w_.cull_.data() +
                         static_cast<std::size_t>(sorted[k].prim / 4) * 4 * kPrimCullFields +
                         sorted[k].prim % 4;
    double* to = cull + (k / 4) * 4 * kEntryCullFields + k % 4;
    for (int f = 0; f < kPrimCullFields; ++f) to[4 * f] = from[4 * f];
    to[4 * kCullDistance] = sorted[k].distance_mm;
  }
}

}  // namespace internal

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
  internal::Gatherer gather(*this, centre, radius_mm, cache);
  if (!gather.Collect()) return false;
  gather.Sort();
  gather.CopyCullData();
  out.size_ = gather.size();
  out.valid_ = true;
  return true;
}

}  // namespace atc::geometry
