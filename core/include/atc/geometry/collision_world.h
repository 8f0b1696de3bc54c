#pragma once
/// @file
/// Exact sphere sweeps against a static set of constraint triangles (Sec. 2.4
/// of the paper). A sphere of radius r moving linearly from l to p sweeps a
/// capsule; the query returns the smallest factor s in [0, 1] at which the
/// sphere first touches a triangle, and every contact at that s with its *move
/// plane normal* eta (from the contact point on the triangle to the sphere
/// centre, unit length; equal to the face normal only for contacts inside a
/// face).
///
/// The narrow phase is closed form in double precision on the Minkowski shell
/// of each triangle (offset faces, edge cylinders, vertex spheres). A bounding
/// volume hierarchy over the triangles is built once; boxes are not inflated by
/// the radius (the query inflates its own segment), so one world serves every
/// burr radius and a larger radius can never miss a contact.
///
/// Start in contact is the normal case. With d the distance from l to a triangle:
///  - d < r - penetration_tolerance: the start penetrates (status kPenetrating);
///  - d <= r + contact_tolerance: the triangle is touched. It is reported with
///    s = 0 when the move points into it (m . eta < -inward_tolerance) and not at
///    all when the move leaves or grazes it;
///  - otherwise the exact first time of contact along the move is computed.

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "atc/geometry/triangle_mesh.h"

namespace atc::geometry {

/// Which feature of a triangle the contact point lies on.
enum class ContactFeature : std::uint8_t { kFace = 0, kEdge = 1, kVertex = 2 };

/// One contact of a sweep.
struct SweepContact {
  Eigen::Vector3d eta{Eigen::Vector3d::Zero()};    ///< Move plane normal (unit).
  Eigen::Vector3d point{Eigen::Vector3d::Zero()};  ///< Contact point on the triangle (mm).
  double s{0.0};                                   ///< Factor along l -> p of this contact.
  std::int32_t triangle{-1};                       ///< Index into the world's triangles.
  ContactFeature feature{ContactFeature::kFace};
};

/// Outcome of a sweep.
enum class SweepStatus : std::uint8_t {
  kFree = 0,          ///< No contact on [0, 1]: the sphere reaches p.
  kHit = 1,           ///< First contact at s (possibly 0).
  kPenetrating = 2,   ///< The sphere at l penetrates a triangle (see SweepResult).
  kInvalidInput = 3,  ///< NaN/Inf input or radius <= 0.
};

/// Tolerances of a sweep, in millimetres (documented in the file comment).
struct SweepOptions {
  double contact_tolerance_mm{1e-9};
  double penetration_tolerance_mm{1e-6};
  double inward_tolerance_mm{1e-12};
  /// Contacts whose (s - s_min) * |p - l| is at most this are reported together.
  double tie_tolerance_mm{1e-9};
  /// Runs the narrow phase four triangles at a time where the processor has
  /// AVX2: the culls before the closest point (with one more bound, from the
  /// whole piece of the path) and the casts. The results are the same either
  /// way; false runs them one at a time (for comparison). Gathers for a
  /// SweepCache use AVX2 regardless.
  bool vector_casts{true};
  /// @throws atc::Error naming the field when a tolerance is negative or not finite.
  void Validate() const;
};

/// Result of SweepSphere. Fixed capacity: no allocation per query.
struct SweepResult {
  static constexpr int kMaxContacts = 32;
  SweepStatus status{SweepStatus::kFree};
  double s{1.0};  ///< Smallest contact factor (1 when free).
  int num_contacts{0};
  bool contacts_truncated{false};  ///< More than kMaxContacts ties (s is still exact).
  std::array<SweepContact, kMaxContacts> contacts{};
  /// When kPenetrating: r minus the distance from l to the nearest triangle
  /// (the deepest penetration), and that triangle's index.
  double penetration_mm{0.0};
  std::int32_t penetrating_triangle{-1};
  int triangles_tested{0};  ///< Narrow-phase tests run (statistics).
  int nodes_visited{0};     ///< Hierarchy nodes whose children were tested (statistics).
  bool from_cache{false};   ///< Answered from a SweepCache without the hierarchy (statistics).
};

class CollisionWorld;
namespace internal {
class Gatherer;
class HierarchyBuilder;
class Sweeper;
}  // namespace internal

/// The triangles of one CollisionWorld within a ball, gathered once and reused
/// by the sweeps that stay inside the ball (CollisionWorld::Gather). The burr
/// moves micrometres per iteration, so one gather serves several iterations and
/// each of their sweeps reads tens of triangles instead of descending the
/// hierarchy. A cached sweep returns exactly what SweepSphere returns (the same
/// narrow phase on every triangle that can be reached first); a sweep that may
/// leave the ball before its first contact falls back to the hierarchy, which
/// then searches only the part of the move after it leaves the ball.
/// The storage is allocated once, here; nothing allocates afterwards.
class SweepCache {
 public:
  /// @param capacity the most triangles one gather may hold (> 0).
  /// @throws atc::Error when capacity is not positive.
  explicit SweepCache(int capacity = 4096);

  /// False until a gather succeeds, after Invalidate() and after an overflow.
  bool valid() const { return valid_; }
  const Eigen::Vector3d& centre() const { return centre_; }
  double radius_mm() const { return radius_mm_; }
  int size() const { return size_; }
  int capacity() const { return static_cast<int>(entries_.size()); }
  /// Index (into the world's triangles) of the k-th gathered triangle, k < size().
  std::int32_t triangle(int k) const { return entries_[static_cast<std::size_t>(k)].id; }
  void Invalidate() noexcept { valid_ = false; }

 private:
  friend class CollisionWorld;
  friend class internal::Gatherer;
  friend class internal::Sweeper;
  const CollisionWorld* world_{nullptr};
  Eigen::Vector3d centre_{Eigen::Vector3d::Zero()};
  double radius_mm_{0.0};
  bool valid_{false};
  int size_{0};
  struct Entry {
    double distance_mm;  ///< Lower bound of the triangle's distance from centre_.
    std::int32_t prim;   ///< Index into the world's sorted primitives.
    std::int32_t id;     ///< Index into the world's triangles.
  };
  std::vector<Entry> entries_;  ///< Nearest first (by bucket, see Gather).
  std::vector<Entry> scratch_;  ///< Gather's unsorted entries.
  /// The entries' cull data for the vector culls, four entries at a time
  /// (filled by Gather where the processor has them).
  std::vector<double> cull_;
  int cull_size_{0};  ///< Entries that have cull data (the nearest ones).
};

/// A static set of triangles in the constraint frame K with a BVH.
class CollisionWorld {
 public:
  /// Builds the hierarchy (binned SAH). Degenerate triangles are kept out of
  /// the narrow phase but keep their index.
  /// @throws atc::Error when a coordinate is not finite (names the triangle).
  explicit CollisionWorld(std::vector<Triangle> triangles);
  /// All faces of one mesh.
  explicit CollisionWorld(const TriangleMesh& mesh);

  /// Sweeps a sphere of radius `radius_mm` from l to p (constraint frame, mm).
  /// noexcept and allocation-free.
  void SweepSphere(const Eigen::Vector3d& l, const Eigen::Vector3d& p, double radius_mm,
                   SweepResult* result, const SweepOptions& options = {}) const noexcept;

  /// The same query, answered from `cache` when the cache was gathered by this
  /// world and holds every triangle the move can touch before its first
  /// contact; otherwise from the hierarchy. `cache` may be null.
  /// noexcept and allocation-free.
  void SweepSphere(const Eigen::Vector3d& l, const Eigen::Vector3d& p, double radius_mm,
                   const SweepCache* cache, SweepResult* result,
                   const SweepOptions& options = {}) const noexcept;

  /// Fills `cache` with every triangle that has a point within `radius_mm` of
  /// `centre` (conservatively: a few more may come along). Returns false and
  /// leaves the cache invalid when they exceed its capacity or the input is
  /// not finite. noexcept and allocation-free.
  bool Gather(const Eigen::Vector3d& centre, double radius_mm, SweepCache* cache) const noexcept;

  /// True when the sphere of radius `radius_mm` at q touches the interior of
  /// the face of `triangle` (index into the world's triangles) as a sweep
  /// starting at q would classify it: the closest point of the triangle lies
  /// on its face, not on an edge or vertex, within radius_mm +
  /// options.contact_tolerance_mm of q. False for an invalid index or a
  /// triangle without area. noexcept and allocation-free.
  bool TouchesFace(std::int32_t triangle, const Eigen::Vector3d& q, double radius_mm,
                   const SweepOptions& options = {}) const noexcept;

  /// The same query without the hierarchy: every triangle runs the narrow
  /// phase. A baseline for benchmarks and a cross-check for tests.
  void SweepSphereBruteForce(const Eigen::Vector3d& l, const Eigen::Vector3d& p, double radius_mm,
                             SweepResult* result, const SweepOptions& options = {}) const noexcept;

  /// Distance from q to the nearest triangle, or `max_distance_mm` when none is
  /// closer. `triangle` (optional) receives the nearest index or -1.
  double Distance(const Eigen::Vector3d& q, double max_distance_mm,
                  std::int32_t* triangle = nullptr) const noexcept;

  std::size_t num_triangles() const { return triangles_.size(); }
  const Triangle& triangle(std::size_t i) const { return triangles_[i]; }
  /// Bytes held by the hierarchy and the narrow-phase data.
  std::size_t memory_bytes() const;
  /// Number of BVH nodes (statistics).
  std::size_t num_nodes() const { return nodes_.size(); }

 private:
  // The hierarchy build, the gather and the sweep (core/src/geometry).
  friend class internal::HierarchyBuilder;
  friend class internal::Gatherer;
  friend class internal::Sweeper;
  struct Node {
    float lo[3];
    float hi[3];
    std::int32_t first;  ///< Leaf: first primitive; inner: left child (right = first + 1).
    std::int32_t count;  ///< Leaf: number of primitives (> 0); inner: 0.
  };
  struct Prim {
    Eigen::Vector3d a, b, c;
    Eigen::Vector3d n;  ///< Unit normal (b - a) x (c - a).
    /// Covers every vertex around the centroid (a + b + c) / 3, rounded up.
    double radius;
    std::int32_t id;
  };
  /// A bounding sphere per primitive (same order), kept apart from Prim so the
  /// cheapest cull reads 16 bytes per triangle instead of a whole Prim.
  struct PrimBound {
    float centre[3];
    float radius;  ///< Rounded up to cover the float centre's rounding.
  };
  void Build();
  void SweepImpl(const Eigen::Vector3d& l, const Eigen::Vector3d& p, double radius_mm,
                 SweepResult* result, const SweepOptions& options, bool use_bvh,
                 const SweepCache* cache) const noexcept;
  void DeepestPenetration(const Eigen::Vector3d& l, double radius_mm, bool use_bvh,
                          SweepResult* result) const noexcept;

  std::vector<Triangle> triangles_;
  std::vector<Prim> prims_;
  std::vector<PrimBound> bounds_;
  std::vector<Node> nodes_;
  /// The primitives' data for the vector culls, four at a time (empty where
  /// the processor has none).
  std::vector<double> cull_;
};

}  // namespace atc::geometry
