#pragma once
/// @file
/// Material removal: a foam block from which the swept volume of a spherical
/// burr is subtracted, one capsule per simulation step.
///
/// Representation (chosen against the milling peers; the measurements are in
/// docs/performance.md):
///  - A z-dexel grid in the block frame B: nx * ny vertical columns of spacing h
///    (column (i, j) is sampled on the line x = (i + 1/2) h, y = (j + 1/2) h);
///    each column keeps up to K sorted, disjoint material intervals [z0, z1]
///    (float). Subtracting a capsule evaluates, for every column in its xy
///    shadow only, the exact interval of the column line inside the capsule
///    (closed form, see capsule.h) and cuts it out. Exact along z, sampled at h
///    across. The row loop is vectorised (AVX2 where available) and handles the
///    common cut, lowering a column's top, in place; other cuts (splits, lower
///    intervals) take a scalar path. When a step continues the previous one
///    (it starts where that ended, same or smaller radius), only the leading
///    part of its shadow is evaluated: elsewhere its column intervals provably
///    lie inside the start sphere, already removed (convexity of the swept
///    sphere's lower and upper surfaces along the step), so the skipped work
///    changes nothing. When a cut would need K + 1 intervals, the smallest
///    change is made (the thinnest interval is dropped or the narrowest gap
///    filled); such overflows are counted and their volume reported, never
///    hidden.
///  - The list of cutting capsules, binned into a coarse uniform grid of cells
///    (runs of consecutive capsule indices per cell). Probe queries answer
///    exactly from the capsules along the probe line (block minus the union
///    of the capsules' intervals on the line): a z-dexel alone is off by up to
///    ~h/2 across the grid, which on the steep walls of a half sphere is more
///    than the 0.01 mm the digitizer needs, and it misses lids thinner than
///    its lateral sampling.
///
/// Frames: K is the constraint (block) frame in which callers give burr
/// centres and probe rays; B is the block's own frame with the block occupying
/// [0, size.x] x [0, size.y] x [0, size.z]; X_KB is the pose of B in K.
/// Units: mm.

#include <cstdint>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "atc/eval/milling/capsule.h"
#include "atc/geometry/rigid_transform.h"

namespace atc::eval {

namespace internal {
/// An allocator whose value-less construct() leaves the element uninitialised,
/// so that vector::resize(n) of floats allocates without writing. The dexels'
/// lower intervals use it: most columns never get a second interval, and a
/// block's 90 MB of them (K = 12 at 0.05 mm) then stay untouched pages instead
/// of being zeroed at every trial's set-up. Only slots below a column's count
/// are ever read.
template <typename T>
struct DefaultInitAllocator : std::allocator<T> {
  template <typename U>
  struct rebind {
    using other = DefaultInitAllocator<U>;
  };
  DefaultInitAllocator() = default;
  template <typename U>
  DefaultInitAllocator(const DefaultInitAllocator<U>&) noexcept {}
  template <typename U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};
}  // namespace internal

/// Options of DexelBlock. The defaults give a 50 x 50 x 30 mm block whose top
/// face is the plane z = 0 of K, centred on the K origin, so it covers the
/// 30 x 30 x 15 mm pocket and the R 15 mm half sphere (both opening at z = 0
/// around the origin) with 10 mm margin on every side and 15 mm below.
struct DexelBlockOptions {
  /// Extents of the block along Bx, By, Bz, mm. size.x and size.y must be
  /// whole multiples of `resolution` (to 1e-6 relative) so that the columns
  /// tile the block; z is exact.
  Eigen::Vector3d size{50.0, 50.0, 30.0};
  /// Pose of the block frame B (at the block's minimum corner) in K.
  geometry::RigidTransform X_KB{geometry::RigidTransform::Translation({-25.0, -25.0, -30.0})};
  /// Column spacing h, mm.
  double resolution{0.05};
  /// K: material intervals kept per column (1..32). Measured on the default
  /// 7-layer pocket raster (seeds 1-3 and the benchmark's): up to 8 intervals
  /// in use (one overhanging lip per layer at the walls), so K = 8 just fits
  /// and K = 4 overflows ~6e4 times (~80 mm^3); the half sphere needs <= 5.
  /// 12 leaves headroom for noisier or deeper-layered trajectories.
  int max_intervals{12};
  /// Keep the cutting capsules for exact probe queries (costs 88 bytes per
  /// capsule plus the bins). Without them probes answer from the dexels only.
  bool keep_capsules{true};
  /// Edge of the cubic bins of the capsule index, mm.
  double index_cell_size{1.0};
  /// An exact probe first advances through air with every n-th capsule of a
  /// bin (1 = all); a speed setting only, the answer is exact for any value.
  int probe_subsample_stride{16};
  /// Capacity reserved for the capsule list (a hint; the list grows as needed).
  std::int64_t reserve_capsules{0};

  /// @throws atc::Error naming the field, its value and the broken rule.
  void Validate() const;
};

/// What one DexelBlock::Cut call did.
enum class CutStatus : std::uint8_t {
  kCut = 0,          ///< The capsule overlapped the block and was subtracted.
  kNotCutting = 1,   ///< The burr was not cutting; nothing changed.
  kOutside = 2,      ///< The capsule's bounding box misses the block.
  kInvalidInput = 3  ///< Non-finite point or radius <= 0; nothing changed.
};

/// Running counters of a DexelBlock (all since construction).
struct DexelBlockStats {
  std::int64_t steps{0};               ///< Cut calls.
  std::int64_t cutting_steps{0};       ///< Calls that subtracted a capsule (kCut).
  std::int64_t column_evaluations{0};  ///< Column/capsule interval evaluations.
  /// Columns of rows left out because the material there lies wholly below
  /// the capsule (not in column_evaluations).
  std::int64_t skipped_columns{0};
  /// Column updates that needed the general interval subtraction (splits,
  /// lower intervals, whole intervals removed); all others only lowered the
  /// top of the highest interval.
  std::int64_t general_updates{0};
  std::int64_t overflows{0};  ///< Cuts that needed more than K intervals.
  /// Volume changed by overflow handling, mm^3 (dropped material plus filled
  /// gaps, both counted positive).
  double overflow_volume{0.0};
  std::int64_t max_intervals_used{1};  ///< Largest interval count seen in a column.
};

/// Mode of a probe query.
enum class ProbeMode : std::uint8_t {
  kExact = 0,  ///< Dexel guess refined exactly from the stored capsules.
  kDexel = 1   ///< Dexel columns only (staircase surface, error up to ~h/2 across).
};

/// Result of a probe along a ray.
struct ProbeHit {
  bool hit{false};                               ///< Material found before max_distance.
  double distance{0.0};                          ///< Ray parameter of the first material point, mm.
  Eigen::Vector3d p_K{Eigen::Vector3d::Zero()};  ///< That point, in K.
  bool exact{false};  ///< Answered from the capsules (else from the dexels).
  /// In exact mode, the dexel-only answer for comparison (nullopt: no hit).
  std::optional<double> dexel_distance{};
};

/// A foam block in a z-dexel representation; see the file comment.
/// Not thread-safe for Cut; const queries may run concurrently.
class DexelBlock {
 public:
  /// @throws atc::Error if options.Validate() throws.
  explicit DexelBlock(const DexelBlockOptions& options = {});

  /// Subtracts the capsule swept by a sphere of `radius` whose centre moves
  /// from p_from_K to p_to_K, if `cutting` (the burr spins above the cutting
  /// threshold). Touches only the columns in the capsule's xy shadow. Allocates
  /// only when the capsule list or a bin grows (amortised); reports bad input
  /// as a status instead of throwing (running out of memory terminates).
  CutStatus Cut(const Eigen::Vector3d& p_from_K, const Eigen::Vector3d& p_to_K, double radius,
                bool cutting) noexcept;

  /// First material point along the ray p_origin_K + s * direction_K for
  /// s in [0, max_distance]. A ray starting inside material hits at s = 0.
  /// @param direction_K need not be unit (it is normalised; zero gives no hit).
  ProbeHit FirstHit(const Eigen::Vector3d& p_origin_K, const Eigen::Vector3d& direction_K,
                    double max_distance, ProbeMode mode = ProbeMode::kExact) const;

  /// z (in K) of the first material met by the vertical line through (x, y)
  /// coming down from above the block, or nullopt if there is none.
  std::optional<double> TopHeight(double x_K, double y_K, ProbeMode mode = ProbeMode::kExact) const;

  /// True when p_K is material (inside the block and outside every cutting
  /// capsule; exact when capsules are kept, else the dexel column at p).
  bool IsMaterial(const Eigen::Vector3d& p_K) const;

  /// Volume removed so far, mm^3, integrated over the dexel columns
  /// (midpoint rule in x and y, exact in z).
  double RemovedVolume() const;
  /// Volume of the untouched block, mm^3.
  double InitialVolume() const;

  const DexelBlockOptions& options() const { return options_; }
  const DexelBlockStats& stats() const { return stats_; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  double resolution() const { return h_; }
  /// Bytes held by the dexels, the capsule list and its bins.
  std::size_t MemoryBytes() const;
  /// Number of cutting capsules kept.
  std::size_t num_capsules() const { return capsules_.size(); }
  /// The kept cutting capsules, in the block frame B.
  const std::vector<Capsule>& capsules_B() const { return capsules_; }

  /// Copies the material intervals of column (i, j) in B (z0 < z1, sorted
  /// upwards, disjoint) to z_pairs as z0, z1, z0, z1, ...; returns their count.
  /// @pre 0 <= i < nx(), 0 <= j < ny(); z_pairs holds 2 * max_intervals floats.
  int ColumnIntervals(int i, int j, float* z_pairs) const;
  /// Centre (x, y) in B of column (i, j).
  Eigen::Vector2d ColumnCentre_B(int i, int j) const { return {(i + 0.5) * h_, (j + 0.5) * h_}; }

 private:
  struct Run {
    std::uint32_t first;
    std::uint32_t last;
  };
  // Ray in B, already clipped to the block: [s_in, s_out].
  std::optional<double> DexelRayHit(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double s_in,
                                    double s_out) const;
  std::optional<double> ExactRayHit(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                    double s_start, double s_out) const;
  bool InsideAnyCapsule(const Eigen::Vector3d& p_B) const;
  bool DexelIsMaterial(const Eigen::Vector3d& p_B) const;
  void IndexCapsule(std::uint32_t index, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);
  int CellIndex(int cx, int cy, int cz) const { return (cz * ncy_ + cy) * ncx_ + cx; }
  // Subtracts [lo, hi] from column c in general (any interval layout);
  // returns true if material was removed.
  bool SubtractFromColumn(std::size_t c, float lo, float hi) noexcept;
  int Gather(std::size_t c, float* z_pairs) const;

  DexelBlockOptions options_;
  geometry::RigidTransform X_BK_;
  double h_{0.0};
  int nx_{0};
  int ny_{0};
  int k_{0};
  float size_z_{0.0f};
  // Column c = j * nx + i. The highest interval of each column sits in two
  // flat arrays, so that the common cut (lowering that top) runs in the
  // vectorised row loop and touches 8 bytes per column; the K - 1 lower
  // intervals (rarely touched) sit in rest_.
  std::vector<std::uint8_t> counts_;  // intervals per column
  std::vector<float> top_lo_;         // z0 of the highest interval (-inf if none)
  std::vector<float> top_hi_;         // z1 of the highest interval (-inf if none)
  // nx*ny*(K-1)*2: lower z0, z1 pairs, upwards; uninitialised above a
  // column's count (never read there).
  std::vector<float, internal::DefaultInitAllocator<float>> rest_;
  DexelBlockStats stats_;
  // Per-row scratch of the cut kernel.
  std::vector<float> row_lo_;
  std::vector<float> row_hi_;
  std::vector<std::int32_t> row_general_;
  // End sphere of the last subtracted capsule (for chained-step culling).
  bool last_cut_valid_{false};
  Eigen::Vector3d last_cut_end_B_{Eigen::Vector3d::Zero()};
  double last_cut_radius_{0.0};

  std::vector<Capsule> capsules_;  // in B
  // Per capsule: a sphere around it (centre, squared radius with a margin),
  // the cheap rejection of the point queries.
  struct BoundSphere {
    double x, y, z, r2;
  };
  std::vector<BoundSphere> bounds_;
  double cell_{1.0};
  int ncx_{0};
  int ncy_{0};
  int ncz_{0};
  std::vector<std::vector<Run>> bins_;
};

}  // namespace atc::eval
