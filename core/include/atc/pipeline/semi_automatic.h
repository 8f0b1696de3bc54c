#pragma once
/// @file
/// The semi-automatic mode (SAM), the paper's future work (Sec. 4): "the HHRD
/// automatically removes material inside its workspace while the user simply
/// holds the device close to the milled structures. As soon as the reachable
/// material is completely removed, the user moves the HHRD to the next
/// position."
///
/// SemiAutomaticMode replaces the hand's home position by a home of its own
/// while the hand is held still; the behaviour controller (EM's position
/// controller) turns that home into the target as for the hand, so SAM
/// inherits its guarantee: the burr never penetrates a constraint, whatever
/// the coverage path asks for. The path only decides where to go.
///
/// What is milled (frames as in atc_pipeline.h: K constraint frame, C joint
/// frame). The plan's volume is given as a box in K (`region_min_K`,
/// `region_max_K`) that the constraints cut to shape. The box bounds the
/// burr's centre: where no constraint stops it, the cut reaches a radius
/// beyond the box. A lattice of burr-centre cells of `step_mm` covers the box
/// (one byte per cell, cleared at the start of each pass). A station, once the
/// hand is still, mills the cells that are
///  - free: the burr at the cell's centre touches no constraint;
///  - connected to the burr through free cells (6-neighbours): with step_mm
///    below the burr radius two free neighbours cannot have a constraint
///    between them (a surface crossing the segment would lie within step_mm
///    of one of them), so the flood fill never crosses a constraint, and the
///    part of the box behind a wall is never reached;
///  - reachable: inside the joints' limits at the station's pose with a
///    margin of hold_margin_mm + overshoot_mm, so a hand that drifts up to
///    hold_margin_mm keeps every target reachable;
///  - not yet done (the lattice is kept across stations in K).
/// The flood fill runs `cells_per_tick` cells per tick (bounded tick time).
///
/// The path: layers from the top (the K axis nearest the shaft, toward the
/// handle) down, in each layer rows along a second axis, boustrophedon. A
/// cell next to a constraint (a 6-neighbour not free) gets its waypoint
/// pushed by overshoot_mm toward the constraint: the controller stops the
/// burr on the constraint itself, so walls and floor are finished exactly
/// instead of a cell short. The home moves from waypoint to waypoint at
/// feed_mm_per_s; a cell is done once the home reached its waypoint and the
/// burr centre came within step_mm (plus the push) of the cell's centre, and
/// skipped after waypoint_timeout_s (a non-convex detour the controller does
/// not slide around).
///
/// When a pass ends the station plans again from where the burr is; when a
/// pass leaves nothing new to do (or nothing was reachable) the station is
/// done: SAM says so (SamState::kDone) and the hand drives the burr again
/// until it is held still at least hold_margin_mm away. A hand that leaves
/// the station by more than hold_margin_mm while milling hands the burr back
/// (kFollowing). Outside kPlanning and kMilling the hand drives, as in EM;
/// the home returns to the hand's at handback_speed_mm_per_s first.
///
/// Step() is noexcept and allocation-free; the lattice is allocated once.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "atc/geometry/collision_world.h"
#include "atc/geometry/rigid_transform.h"
#include "atc/kinematics/kinematic_model.h"

namespace atc::pipeline {

/// What the semi-automatic mode is doing (telemetry `sam_state`).
enum class SamState : std::uint8_t {
  kInactive = 0,   ///< Not in SAM.
  kFollowing = 1,  ///< The hand drives the burr (EM) until it is held still.
  kPlanning = 2,   ///< Finding the reachable material of this station.
  kMilling = 3,    ///< The burr follows the coverage path.
  kDone = 4,       ///< Nothing reachable is left here: move on.
};
inline constexpr int kNumSamStates = 5;
/// "inactive", "following", "planning", "milling", "done".
const char* ToString(SamState state) noexcept;

/// Parameters of SemiAutomaticMode (mm, s).
struct SemiAutomaticOptions {
  /// The plan's volume as a box in K (see the file comment). Empty (min ==
  /// max, the default) means no SAM; the pipeline refuses mode SAM then.
  Eigen::Vector3d region_min_K{Eigen::Vector3d::Zero()};
  Eigen::Vector3d region_max_K{Eigen::Vector3d::Zero()};
  /// Spacing of rows and layers. Why 1 mm: the ridge left between two
  /// passes of a sphere of radius r is r - sqrt(r^2 - step^2 / 4), 51 um for
  /// the 2.5 mm burr, a quarter of the paper's best 0.19 mm; the path grows
  /// as 1 / step^2 (0.5 mm: 13 um, four times the milling time). Must be
  /// below the burr radius for the flood fill (file comment).
  double step_mm{1.0};
  /// The home's speed along the path. Why 20 mm/s: the users' own feed in
  /// the paper's trials (15-20 mm/s), so the spindle meets the material as
  /// in EM and SM and the comparison is the path's.
  double feed_mm_per_s{20.0};
  /// How far beyond a cell next to a constraint its waypoint is pushed
  /// (>= step_mm, so the pushed home lies beyond the constraint: the cell's
  /// centre is at most a step from where the burr would touch it).
  double overshoot_mm{1.25};
  /// The hand counts as still once it stayed within this of one point for
  /// still_time_s. Why 1.5 mm and 0.3 s: a held hand's tremor (~0.2 mm rms)
  /// and drift (~0.5 mm rms below 1 Hz) stay inside, while a hand moving at
  /// the users' 12-17 mm/s leaves it in about 0.1 s.
  double still_radius_mm{1.5};
  double still_time_s{0.3};
  /// The drift a station tolerates (see the file comment).
  double hold_margin_mm{3.0};
  /// When the hand takes over again (the station done, or the hand left it)
  /// the home returns from the path to the hand's at this speed instead of
  /// jumping there: a jump of several mm in one tick is beyond the stage's
  /// following-error limit. Why 50 mm/s: faster than any hand in the
  /// paper's trials, so the burr catches up, far below the stage's 877 mm/s.
  double handback_speed_mm_per_s{50.0};
  /// A waypoint the burr has not come to this long after the home is skipped.
  double waypoint_timeout_s{0.3};
  /// Flood-fill cells examined per tick (one distance and one IK each).
  int cells_per_tick{256};
  /// Planning passes per station before it is done.
  int max_passes{3};
  /// The lattice's size limit (one byte and one index per cell).
  std::int64_t max_cells{8'000'000};

  /// True when a region is given.
  bool enabled() const { return (region_max_K - region_min_K).minCoeff() > 0.0; }
  /// Sets step_mm and raises overshoot_mm to it when shorter: the push of a
  /// waypoint toward a constraint must reach at least one lattice step. The
  /// burr touches the constraint up to a step beyond a cell next to it, so a
  /// shorter push can leave the home short of the constraint and the wall a
  /// step short (see overshoot_mm). The one place that rule is applied, for
  /// every caller that chooses the step without the push (the experiment's
  /// `sam_step_mm`, a "sam" object without "overshoot_mm"); an overshoot_mm
  /// set below step_mm explicitly is rejected by Validate instead.
  void SetStep(double step);
  bool operator==(const SemiAutomaticOptions&) const = default;
  /// @throws atc::Error naming the field, its value and the rule it breaks
  ///         (step_mm must also be below radius_mm).
  void Validate(double radius_mm) const;
};

/// Progress of SAM (for the status line, telemetry and the experiment).
struct SamStatus {
  SamState state{SamState::kInactive};
  int stations{0};                ///< Stations started (hand held still).
  int passes{0};                  ///< Passes planned at the current station.
  std::int64_t station_cells{0};  ///< Cells planned in the current pass.
  std::int64_t done_cells{0};     ///< Cells done, all stations.
  std::int64_t skipped_cells{0};  ///< Waypoints skipped (timeout), all stations.
};

/// The semi-automatic mode (see the file comment). Not thread-safe.
class SemiAutomaticMode {
 public:
  /// `world` and `model` must outlive this.
  /// @throws atc::Error when options.Validate(radius_mm) fails or the lattice
  ///         would exceed max_cells.
  SemiAutomaticMode(const geometry::CollisionWorld* world, const kinematics::KinematicModel* model,
                    double radius_mm, const SemiAutomaticOptions& options);

  /// One tick at time t_s. p_KH: the hand's home in K; X_CK: K in the joint
  /// frame C at this tick; p_K_burr: where the burr is (measured, K);
  /// shaft_K: unit shaft (toward the handle). Returns the home the behaviour
  /// controller is to follow: the hand's outside kMilling. noexcept,
  /// allocation-free.
  Eigen::Vector3d Step(double t_s, const Eigen::Vector3d& p_KH,
                       const geometry::RigidTransform& X_CK, const Eigen::Vector3d& p_K_burr,
                       const Eigen::Vector3d& shaft_K) noexcept;

  /// Back to kFollowing (the hand drives), e.g. when the mode changes or the
  /// pipeline enters the safe state. The done cells are kept.
  void Pause() noexcept;

  const SamStatus& status() const { return status_; }
  const SemiAutomaticOptions& options() const { return options_; }
  /// True when the cell nearest p_K is done (tests, reports).
  bool IsDone(const Eigen::Vector3d& p_K) const noexcept;
  /// Number of lattice cells.
  std::int64_t num_cells() const { return static_cast<std::int64_t>(flags_.size()); }

  /// The free cells connected to the cell nearest a start point, whatever
  /// the joints reach: the plan's volume as the burr's centre can fill it.
  struct FreeVolume {
    Eigen::Vector3d min_K{Eigen::Vector3d::Constant(NAN)};  ///< Bounding box of the
    Eigen::Vector3d max_K{Eigen::Vector3d::Constant(NAN)};  ///< cells' centres.
    std::int64_t cells{0};                                  ///< Free cells connected to the start.
    std::int64_t done_cells{0};                             ///< Of those, done.
  };
  /// The free volume from start_K (empty, NaN box, when its cell is not
  /// free): for laying out stations, and for the coverage of a run. Runs the
  /// whole flood fill at once with its own scratch (allocates: not for the
  /// loop); changes nothing.
  FreeVolume FindFreeVolume(const Eigen::Vector3d& start_K) const;

 private:
  using Index = std::int32_t;
  Index CellOf(const Eigen::Vector3i& ijk) const noexcept;
  Eigen::Vector3i Ijk(Index cell) const noexcept;
  Eigen::Vector3d Centre(const Eigen::Vector3i& ijk) const noexcept;
  bool Free(Index cell) noexcept;
  bool FreeNoCache(Index cell) const noexcept;
  bool NearConstraint(Index cell) noexcept;
  void Follow(double t_s, const Eigen::Vector3d& p_KH) noexcept;
  void StartPlanning(const Eigen::Vector3d& p_K_burr, const Eigen::Vector3d& shaft_K) noexcept;
  void Plan() noexcept;
  bool NextWaypoint() noexcept;
  void Mill(double t_s, const Eigen::Vector3d& p_K_burr) noexcept;
  Eigen::Vector3d SamHome(double t_s, const Eigen::Vector3d& p_KH,
                          const geometry::RigidTransform& X_CK, const Eigen::Vector3d& p_K_burr,
                          bool still, bool left, const Eigen::Vector3d& shaft_K) noexcept;

  const geometry::CollisionWorld* world_;
  const kinematics::KinematicModel* model_;
  double radius_mm_;
  SemiAutomaticOptions options_;
  Eigen::Vector3i n_{Eigen::Vector3i::Zero()};  ///< Cells per axis.
  std::vector<std::uint8_t> flags_;             ///< Per cell (see the .cc).
  std::vector<Index> queue_;                    ///< Flood-fill queue.
  std::size_t queue_head_{0};
  std::size_t queue_tail_{0};

  SamStatus status_{};
  // Stillness of the hand.
  Eigen::Vector3d still_at_K_{Eigen::Vector3d::Constant(NAN)};
  double still_since_s_{0.0};
  // The station.
  Eigen::Vector3d anchor_K_{Eigen::Vector3d::Constant(NAN)};
  Eigen::Vector3d done_anchor_K_{Eigen::Vector3d::Constant(NAN)};
  geometry::RigidTransform X_CK_anchor_{};
  Eigen::Vector3d seed_K_{Eigen::Vector3d::Zero()};
  std::int64_t done_at_pass_start_{0};
  // The path: layer axis (up), row axis, row-index axis; cursor over cells.
  int up_{2}, along_{0}, across_{1};
  int up_sign_{1};
  int layer_{0}, row_{0}, col_{0};  ///< Cursor in (up, across, along) order.
  Index waypoint_cell_{-1};
  Eigen::Vector3d home_K_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d waypoint_K_{Eigen::Vector3d::Zero()};
  double waypoint_since_s_{-1.0};
  double last_t_s_{0.0};
  Eigen::Vector3d out_K_{Eigen::Vector3d::Constant(NAN)};  ///< The home last returned.
  bool handed_back_{true};  ///< The home is the hand's again (after a pass or a pause).
};

}  // namespace atc::pipeline
