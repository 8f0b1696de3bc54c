#pragma once
/// @file
/// The position control algorithm of the behaviour controller (Sec. 2.5 of the
/// paper). Each iteration moves the burr sphere from the last valid position l
/// toward the home position r without penetrating any constraint, sliding along
/// the constraints it touches (docs/controller.md has the full argument):
///
///  Every move is swept. A sweep l -> l + d that is free ends the iteration.
///  One that first touches at s > 0 moves l to the contact (l + s d) and ends
///  the iteration (see below for sliding on); one that enters touched constraints at s = 0
///  adds their move plane normals to the set. The next move d is then the
///  exact solution of the small problem over the set of touched normals n_i:
///
///      minimise |d - (r - l)|  subject to  n_i . d >= 0  for every i,
///
///  i.e. the projection of the remaining move onto the cone of allowed
///  directions. It is solved by enumerating the cone's faces (the move itself,
///  each plane, the line of each non-parallel pair, the zero move): the
///  paper's plane (W = 1), line (W = 2) and corner (W = 3) cases and the
///  special cases of Sec. 2.5.4 are its solutions. Near-parallel planes are
///  never averaged; a candidate is pushed out of any plane it enters by
///  rounding, so that the next sweep cannot report that plane again. The rule
///  is "closest to home"; for untruncated projections it equals the paper's
///  "longest allowed move" (Pythagoras: |d|^2 = |m|^2 - |m - d|^2).
///  By default the iteration ends at the first contact with s > 0, as in the
///  paper. With `slide_after_contact` it slides on from there (up to
///  `max_sweeps` sweeps, keeping the faces the burr still rests on), so a
///  burr crossing a crease or a rounded internal edge follows home in the
///  same iteration instead of lagging one iteration per edge; the straight
///  path from the last target to the new one (what the stage moves along) is
///  then swept as well, and cut at its first contact when it is not free.
///
/// Step() is noexcept and allocation-free (all storage is fixed-size).

#include <array>
#include <cstdint>

#include <Eigen/Core>

#include "atc/geometry/collision_world.h"

namespace atc::control {

/// Outcome of one iteration.
enum class ControlStatus : std::uint8_t {
  kFree = 0,          ///< The direct move is free: target = home.
  kContact = 1,       ///< Touching constraints; the target slid or stopped on them.
  kStuck = 2,         ///< Touching constraints with no allowed move (e.g. W = 3).
  kPenetrating = 3,   ///< The sphere at l or at the starting home penetrates: power off.
  kInvalidInput = 4,  ///< Home is NaN/Inf: target unchanged, power off.
};

/// "free", "contact", "stuck", "penetrating", "invalid".
const char* ToString(ControlStatus status);

/// Options of PositionController (mm).
struct PositionControllerOptions {
  /// Burr radius: its one home in the pipeline (PipelineOptions reads it
  /// here), in BurrRadiusRange() (common/burr.h).
  double radius_mm{2.5};
  /// Sweeps one iteration may run (>= 2: a move onto a plane and the slide).
  /// When they are used up the target is the last swept position.
  int max_sweeps{16};
  /// Slide on from a first contact at s > 0 (true) or end the iteration there
  /// as the paper does (false). Sliding reaches the exact target in every
  /// iteration but costs about 2.5x the sweeps per iteration on the benchmark
  /// (docs/controller.md).
  bool slide_after_contact{false};
  double min_move_mm{1e-12};  ///< |r_k - l| at or below this ends the iteration (step 2).
  /// A first contact reached after at most this travel counts as s = 0, so a
  /// burr lifted off a surface by rounding (e.g. by a special-case projection
  /// onto a slightly tilted edge normal) slides on instead of stalling for an
  /// iteration. Every resulting move is still swept.
  double near_contact_mm{1e-7};
  /// The controller gathers the triangles within r + cache_margin_mm of l into a
  /// geometry::SweepCache and answers its sweeps from it while l stays within
  /// half the margin of the gather (0 disables). Only speed depends on it: a
  /// cached sweep returns what the hierarchy returns. A larger margin gathers
  /// less often but reads more triangles per sweep. When a gather exceeds
  /// `cache_capacity` the margin is halved (down to 1 um) and kept smaller
  /// while the triangles near l are dense; the hierarchy answers what the
  /// cache cannot.
  double cache_margin_mm{0.25};
  int cache_capacity{4096};        ///< Triangles one gather may hold.
  geometry::SweepOptions sweep{};  ///< Contact tolerances of every sweep.
  /// @throws atc::Error naming the field, its value and the rule.
  void Validate() const;
};

/// What one iteration produced.
struct ControlOutput {
  static constexpr int kMaxNormals = geometry::SweepResult::kMaxContacts;
  Eigen::Vector3d target{Eigen::Vector3d::Zero()};  ///< New burr centre (mm, constraint frame).
  double s{1.0};  ///< Contact factor of the chosen move (1 when it reached its projected home).
  ControlStatus status{ControlStatus::kFree};
  int phases{0};  ///< Sweeps of the move in this iteration (0..max_sweeps).
  /// W of the last projection: 1 plane, 2 line, 3 no allowed move; 0 when the
  /// iteration needed none.
  int rank{0};
  int sweeps{0};            ///< Sweeps run in this iteration (with the start check).
  int cached_sweeps{0};     ///< Of those, answered from the sweep cache (statistics).
  int triangles_tested{0};  ///< Narrow-phase tests of those sweeps (statistics).
  bool gathered{false};     ///< The sweep cache was refilled in this iteration (statistics).
  /// A projection left some of the planes its move entered (W below their
  /// rank): a case that the paper's Sec. 2.5.4 handles specially.
  bool special_case{false};
  int num_normals{0};  ///< Move plane normals of the last projection.
  std::array<Eigen::Vector3d, kMaxNormals> normals{};
  double penetration_mm{0.0};  ///< When kPenetrating.
};

/// The iterative position controller. Holds the last valid position l.
class PositionController {
 public:
  /// @param world constraint triangles; must outlive the controller.
  /// @throws atc::Error when the options are invalid. Allocates the sweep cache.
  PositionController(const geometry::CollisionWorld* world,
                     const PositionControllerOptions& options);

  /// Forgets l: the next Step() starts at its home position (if that is free).
  void Reset() noexcept { has_last_valid_ = false; }

  /// Re-seeds l with the burr's measured position p (after a safe state, when
  /// the joints did not follow the targets). With a last valid position, p is
  /// accepted only if the straight move l -> p crosses no constraint (a burr
  /// dragged through a constraint while powered off must not be taken as
  /// valid on the far side); without one, only if the sphere at p does not
  /// penetrate. Returns false and keeps l otherwise. noexcept, allocation-free.
  bool ResetAt(const Eigen::Vector3d& p) noexcept;

  /// One iteration toward `home` (constraint frame, mm). The target becomes l
  /// for the next iteration. noexcept, allocation-free.
  const ControlOutput& Step(const Eigen::Vector3d& home) noexcept;

  bool has_last_valid() const { return has_last_valid_; }
  const Eigen::Vector3d& last_valid() const { return last_valid_; }
  const ControlOutput& output() const { return out_; }
  const PositionControllerOptions& options() const { return options_; }

 private:
  struct Slide;
  enum class PhaseEnd : std::uint8_t;
  // The steps of Step() (see the .cc).
  void ResetOutput() noexcept;
  const ControlOutput& StartAt(const Eigen::Vector3d& home) noexcept;
  PhaseEnd SlidePhase(const Eigen::Vector3d& home, const geometry::SweepCache* cache,
                      Slide* slide) noexcept;
  bool AddContactNormals(double move_mm) noexcept;
  bool AddNormal(const Eigen::Vector3d& eta, std::int32_t face) noexcept;
  void KeepTouchedFaces(const Eigen::Vector3d& l) noexcept;
  /// Refills the sweep cache when l has left its inner half (see cache_margin_mm).
  void RefillCache(const Eigen::Vector3d& l, ControlOutput* out) noexcept;
  /// The target whose straight path from `start` is free (see the .cc).
  Eigen::Vector3d ChordTarget(const Eigen::Vector3d& start, const Eigen::Vector3d& first_stop,
                              const Eigen::Vector3d& end, const Eigen::Vector3d& home,
                              const geometry::SweepCache* cache, ControlOutput* out) noexcept;

  const geometry::CollisionWorld* world_;
  PositionControllerOptions options_;
  bool has_last_valid_{false};
  Eigen::Vector3d last_valid_{Eigen::Vector3d::Zero()};
  ControlOutput out_{};
  /// For each of out_.normals: the triangle whose face contact gave it, or -1
  /// (an edge or vertex contact), so a slide on from a later contact can keep
  /// the faces it still rests on (see KeepTouchedFaces in the .cc).
  std::array<std::int32_t, ControlOutput::kMaxNormals> normal_faces_{};
  geometry::SweepResult sweep_{};
  geometry::SweepCache cache_;
  double cache_margin_mm_;  ///< Current margin (see cache_margin_mm).
};

}  // namespace atc::control
