#pragma once
/// @file
/// The position control algorithm of the behaviour controller (Sec. 2.5 of the
/// paper). Each iteration moves the burr sphere from the last valid position l
/// toward the home position r without penetrating any constraint, sliding along
/// the constraints it touches:
///
///  phase k = 0..2: sweep l -> r_k (r_0 = r). Free: the target is r_k. First
///  contact at s > 0: the target is l + s (r_k - l). Contact at s = 0: the move
///  plane normals Lambda_k of the contacts at s = 0 and the restriction basis
///  N_(k-1) of the earlier phases form (Lambda_k N_(k-1))^T; its SVD gives W
///  right-singular vectors with singular values above `rank_tolerance` times the
///  largest. W = 1: the move m = r - l is projected onto the plane, W = 2 onto
///  the line v0 x v1, W = 3: stuck. The projected home is r_(k+1).
///
///  Special cases (Sec. 2.5.4): the move is also projected onto each individual
///  touched constraint and, with three or more distinct normals, onto the line of
///  each pair. Each candidate is itself swept; the longest allowed move wins.
///  Deviation from the paper, for safety and robustness: (a) the special cases are
///  evaluated whenever two or more distinct normals are touched, also when the
///  rank tolerance merged near-parallel normals into W = 1; (b) later phases do
///  not skip the triangles of earlier phases -- they are swept again, and the
///  sweep reports a touched triangle only when the projected move points into it,
///  so projections that drift by rounding can never enter an earlier constraint.
///
/// Rank tolerance: for two unit normals at angle theta the singular values are
/// sqrt(2) cos(theta/2) and sqrt(2) sin(theta/2), so the default 1e-4 treats
/// normals closer than 2e-4 rad (0.011 deg) as one plane: a tessellation error
/// of 1e-6 rad never produces a spurious line.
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
  double radius_mm{2.5};        ///< Burr radius.
  double rank_tolerance{1e-4};  ///< Relative singular-value threshold (see file comment).
  double min_move_mm{1e-12};    ///< |r_k - l| at or below this ends the iteration (step 2).
  /// A first contact reached after at most this travel counts as s = 0, so a
  /// burr lifted off a surface by rounding (e.g. by a special-case projection
  /// onto a slightly tilted edge normal) slides on instead of stalling for an
  /// iteration. Every resulting move is still swept.
  double near_contact_mm{1e-7};
  bool special_cases{true};  ///< Sec. 2.5.4 projections.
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
  static constexpr int kMaxNormals = 16;
  Eigen::Vector3d target{Eigen::Vector3d::Zero()};  ///< New burr centre (mm, constraint frame).
  double s{1.0};  ///< Contact factor of the chosen move (1 when it reached its projected home).
  ControlStatus status{ControlStatus::kFree};
  int phases{0};             ///< Phases of the standard path that ran a sweep (0..3).
  int rank{0};               ///< W of the last phase (0 when no contact at s = 0).
  int sweeps{0};             ///< Sweeps run in this iteration (standard path and special cases).
  int cached_sweeps{0};      ///< Of those, answered from the sweep cache (statistics).
  int triangles_tested{0};   ///< Narrow-phase tests of those sweeps (statistics).
  bool gathered{false};      ///< The sweep cache was refilled in this iteration (statistics).
  bool special_case{false};  ///< The chosen move came from Sec. 2.5.4.
  int num_normals{0};        ///< Distinct move plane normals touched at s = 0.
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
  const geometry::CollisionWorld* world_;
  PositionControllerOptions options_;
  bool has_last_valid_{false};
  Eigen::Vector3d last_valid_{Eigen::Vector3d::Zero()};
  ControlOutput out_{};
  geometry::SweepResult sweep_{};
  geometry::SweepCache cache_;
  double cache_margin_mm_;  ///< Current margin (see cache_margin_mm).
};

}  // namespace atc::control
