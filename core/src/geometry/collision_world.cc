#include "atc/geometry/collision_world.h"

#include <cmath>
#include <utility>

#include "atc/common/error.h"

#include "geometry/collision_narrow_phase.h"

// The sweep is split over core/src/geometry: collision_build.cc (the
// hierarchy), collision_gather.cc (SweepCache), collision_sweep.cc (one
// sweep), collision_narrow_phase.h and collision_kernels4.cc (the narrow
// phase one and four triangles at a time). This file holds the entry points.
namespace atc::geometry {

using internal::ClosestOnTriangle;
using internal::kEntryCullFields;
using internal::kStackSize;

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

void CollisionWorld::SweepSphereBruteForce(const Eigen::Vector3d& l, const Eigen::Vector3d& p,
                                           double radius_mm, SweepResult* result,
                                           const SweepOptions& options) const noexcept {
  SweepImpl(l, p, radius_mm, result, options, /*use_bvh=*/false, /*cache=*/nullptr);
  if (result->status == SweepStatus::kPenetrating) DeepestPenetration(l, radius_mm, false, result);
}

bool CollisionWorld::TouchesFace(std::int32_t triangle, const Eigen::Vector3d& q, double radius_mm,
                                 const SweepOptions& options) const noexcept {
  if (triangle < 0 || static_cast<std::size_t>(triangle) >= triangles_.size()) return false;
  const Triangle& t = triangles_[static_cast<std::size_t>(triangle)];
  if (!((t.b - t.a).cross(t.c - t.a).norm() > 0.0)) return false;
  const internal::Closest cl = ClosestOnTriangle(q, t.a, t.b, t.c);
  return cl.feature == ContactFeature::kFace &&
         (q - cl.point).norm() <= radius_mm + options.contact_tolerance_mm;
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
