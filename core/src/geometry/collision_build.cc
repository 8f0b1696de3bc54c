// CollisionWorld's hierarchy: the narrow-phase primitives, a binned SAH
// bounding volume hierarchy over them, and the culls' copies of their data.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

#include "atc/geometry/collision_world.h"

#include "geometry/collision_kernels4.h"
#include "geometry/collision_narrow_phase.h"

namespace atc::geometry {
namespace internal {
namespace {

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

}  // namespace

// Builds a CollisionWorld's primitives and hierarchy, one named step at a time
// (Run). The nodes are split top-down from a stack of tasks.
class HierarchyBuilder {
 public:
  explicit HierarchyBuilder(CollisionWorld* world) : w_(*world) {}

  void Run() {
    MakePrims();
    w_.nodes_.clear();
    if (w_.prims_.empty()) return;
    BuildNodes();
    SortPrims();
    MakeBounds();
    MakeCullData();
  }

 private:
  using Prim = CollisionWorld::Prim;
  using PrimBound = CollisionWorld::PrimBound;
  struct Task {
    std::int32_t node, begin, end, depth;
  };
  // The best binned SAH split of a task: bins 0 .. bin on the left.
  struct Split {
    double cost{kInf};
    int axis{-1};
    int bin{-1};
  };

  void MakePrims();
  void BuildNodes();
  void SplitTask(const Task& task);
  Split FindSplit(const Task& task, const Aabb& cbox) const;
  void MakeLeaf(const Task& task);
  void SplitAt(const Task& task, std::int32_t mid);
  void SortPrims();
  void MakeBounds();
  void MakeCullData();

  CollisionWorld& w_;
  std::vector<Aabb> boxes_;                 // Per primitive, in w_.prims_'s order.
  std::vector<Eigen::Vector3d> centroids_;  // Likewise.
  std::vector<std::int32_t> order_;         // The leaves' primitives, in node order.
  std::vector<Task> tasks_;
};

void HierarchyBuilder::MakePrims() {
  w_.prims_.clear();
  w_.prims_.reserve(w_.triangles_.size());
  for (std::size_t i = 0; i < w_.triangles_.size(); ++i) {
    const Triangle& t = w_.triangles_[i];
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
    w_.prims_.push_back(
        {t.a, t.b, t.c, cr / len, radius * (1.0 + 1e-12) + 1e-12, static_cast<std::int32_t>(i)});
  }
}

void HierarchyBuilder::BuildNodes() {
  const std::size_t n = w_.prims_.size();
  boxes_.assign(n, Aabb{});
  centroids_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Prim& pr = w_.prims_[i];
    boxes_[i].Grow(pr.a);
    boxes_[i].Grow(pr.b);
    boxes_[i].Grow(pr.c);
    centroids_[i] = (pr.a + pr.b + pr.c) / 3.0;
  }
  order_.resize(n);
  std::iota(order_.begin(), order_.end(), 0);
  w_.nodes_.reserve(2 * n / kLeafSize + 2);
  w_.nodes_.push_back({});
  tasks_.assign(1, {0, 0, static_cast<std::int32_t>(n), 0});
  while (!tasks_.empty()) {
    const Task task = tasks_.back();
    tasks_.pop_back();
    SplitTask(task);
  }
}

// Bounds the task's node, then makes it a leaf or splits it in two tasks.
void HierarchyBuilder::SplitTask(const Task& task) {
  Aabb box, cbox;
  for (std::int32_t i = task.begin; i < task.end; ++i) {
    box.Grow(boxes_[order_[i]]);
    cbox.Grow(centroids_[order_[i]]);
  }
  CollisionWorld::Node& node = w_.nodes_[task.node];
  for (int k = 0; k < 3; ++k) {
    node.lo[k] = RoundDown(box.lo[k]);
    node.hi[k] = RoundUp(box.hi[k]);
  }
  const std::int32_t count = task.end - task.begin;
  if (count <= kLeafSize || task.depth >= kMaxDepth) return MakeLeaf(task);
  const Split best = FindSplit(task, cbox);
  if (best.axis < 0) {
    // Identical centroids: a median split keeps large groups logarithmic.
    if (count > 4 * kLeafSize) return SplitAt(task, task.begin + count / 2);
    return MakeLeaf(task);
  }
  if (best.cost >= box.HalfArea() * count && count <= 4 * kLeafSize) return MakeLeaf(task);
  const double extent = cbox.hi[best.axis] - cbox.lo[best.axis];
  const auto mid_it =
      std::partition(order_.begin() + task.begin, order_.begin() + task.end, [&](std::int32_t i) {
        const int b =
            static_cast<int>(kBins * (centroids_[i][best.axis] - cbox.lo[best.axis]) / extent);
        return std::clamp(b, 0, kBins - 1) <= best.bin;
      });
  std::int32_t mid = static_cast<std::int32_t>(mid_it - order_.begin());
  if (mid == task.begin || mid == task.end) mid = task.begin + count / 2;
  SplitAt(task, mid);
}

// Binned SAH over the axis-aligned centroid bounds.
HierarchyBuilder::Split HierarchyBuilder::FindSplit(const Task& task, const Aabb& cbox) const {
  Split best;
  for (int axis = 0; axis < 3; ++axis) {
    const double extent = cbox.hi[axis] - cbox.lo[axis];
    if (!(extent > 0.0)) continue;
    Aabb bin_box[kBins];
    int bin_count[kBins] = {};
    for (std::int32_t i = task.begin; i < task.end; ++i) {
      int b = static_cast<int>(kBins * (centroids_[order_[i]][axis] - cbox.lo[axis]) / extent);
      b = std::clamp(b, 0, kBins - 1);
      ++bin_count[b];
      bin_box[b].Grow(boxes_[order_[i]]);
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
      if (cost < best.cost) best = {cost, axis, b};
    }
  }
  return best;
}

void HierarchyBuilder::MakeLeaf(const Task& task) {
  w_.nodes_[task.node].first = task.begin;
  w_.nodes_[task.node].count = task.end - task.begin;
}

void HierarchyBuilder::SplitAt(const Task& task, std::int32_t mid) {
  const std::int32_t left = static_cast<std::int32_t>(w_.nodes_.size());
  w_.nodes_[task.node].first = left;
  w_.nodes_[task.node].count = 0;
  w_.nodes_.push_back({});
  w_.nodes_.push_back({});
  tasks_.push_back({left, task.begin, mid, task.depth + 1});
  tasks_.push_back({left + 1, mid, task.end, task.depth + 1});
}

// The primitives in the leaves' order, so a leaf reads a contiguous range.
void HierarchyBuilder::SortPrims() {
  std::vector<Prim> sorted;
  sorted.reserve(order_.size());
  for (std::int32_t i : order_) sorted.push_back(w_.prims_[i]);
  w_.prims_ = std::move(sorted);
}

void HierarchyBuilder::MakeBounds() {
  w_.bounds_.clear();
  w_.bounds_.reserve(w_.prims_.size());
  for (const Prim& pr : w_.prims_) {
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
    w_.bounds_.push_back(bound);
  }
}

// The vector culls' copy of their data (see CullField), where the processor
// runs them.
void HierarchyBuilder::MakeCullData() {
  w_.cull_.clear();
  if (!HaveCastShell4()) return;
  const std::size_t n = w_.prims_.size();
  w_.cull_.assign((n + 3) / 4 * 4 * kPrimCullFields, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const Prim& pr = w_.prims_[i];
    const Eigen::Vector3d g = (pr.a + pr.b + pr.c) * (1.0 / 3.0);
    const double values[kPrimCullFields] = {pr.n.x(), pr.n.y(), pr.n.z(), g.x(),
                                            g.y(),    g.z(),    pr.radius};
    double* to = w_.cull_.data() + i / 4 * 4 * kPrimCullFields + i % 4;
    for (int f = 0; f < kPrimCullFields; ++f) to[4 * f] = values[f];
  }
}

}  // namespace internal

void CollisionWorld::Build() { internal::HierarchyBuilder(this).Run(); }

}  // namespace atc::geometry
