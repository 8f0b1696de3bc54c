#pragma once
/// @file
/// The intended path of the simulated surgeon's hand: where the *home position*
/// of the burr (the burr centre with zero deflection) should go, and where the
/// shaft points, before tremor, drift and the PCM hold-back are added
/// (operator.h). All in the block frame K: block top z = 0, +z up, mm.
///
/// Geometries (Sec. 2.8.1 of the paper, 5 mm burr):
///  - cuboid pocket: x, y in [-w, w], z in [-D, 0] (w = 15, D = 15). The burr
///    centre may go to |x|, |y| <= w - r and z >= -D + r.
///  - half sphere: cavity of radius R = 15 centred at the origin, the bowl
///    z <= 0. The burr centre may go to |c| <= R - r.
///  - osteotomy slab (Sec. 2.8.2): the layer x in [-a, a] of a bone section of
///    radius R about the x axis (the neck axis), a = 5 and R ~ 15.7 in the
///    shipped plan. The burr centre may go to |x| <= a - r; the cut faces
///    x = -a and x = +a are milled by the burr's sides.
///
/// Strategies, as a freehand user would mill them:
///  - Pocket raster. Layers from the top down: roughing layers whose burr bottom
///    is at k * depth_of_cut (k = 1, 2, ...) while above D - stock, then one at
///    D - stock, then the final layer at D + push (burr centre z = -D + r - push).
///    Each layer is a boustrophedon of strokes along x, alternating directions,
///    stroke spacing s in y (the last stroke lies on the far wall, so the last
///    gap can be narrower than s). Stroke ends, in every layer, lie push beyond
///    the walls (|x|, |y| = w - r + push): the user pushes into every boundary he
///    does not feel. Entry from above: the hand comes down vertically at the
///    nominal corner, then moves into the pushed corner; layers are joined by a
///    vertical plunge where the previous one ended; the end is a vertical retract.
///  - Slab raster (osteotomy). Layers from the top of the section down: burr
///    centre z = R + r - k * depth_of_cut (k = 1, 2, ...) while above -R, then
///    the final layer at z = -R - push, below the section, so that the burr's
///    sides reach the cut faces down to the bottom of the bone. Each layer is a
///    boustrophedon of strokes along y across the section, stroke spacing s in
///    x from wall to wall (|x| = a - r + push: pushed into both cut planes, as
///    into the pocket's walls); a stroke runs to |y| = w + r + push, w the half
///    chord of the section at the height within the burr's reach nearest the
///    axis: the user crosses the bone he sees, plus the burr. Entry from above
///    at the slab centre, a vertical plunge between layers at the stroke end
///    (then along the wall to the next layer's stroke end), vertical retract.
///    The shaft is +z_K throughout (approached from +z).
///  - Half-sphere spiral. Concentric spherical shells whose milled surface radius
///    grows from the inside out: R - stock - j * depth_of_cut (j = ..., 1, 0; only
///    shells with a centre radius >= r / 2), then the final shell at R + push
///    (centre radius R - r + push). Each shell is one full circle on the rim
///    (z = 0), then a spiral down to the pole whose turns are s apart on the
///    milled surface (polar-angle step s / (rho + r) per turn) -- or the reverse,
///    pole to rim, with `spiral_from_pole`. Shells are joined through the
///    clearance height (lift, move over, descend). The shaft is
///    normalize((1 - b) z_K + b n), n the inward surface normal, b the profile's
///    shaft_normal_blend; in the pocket it is +z_K.
/// Curved parts are polylines with segments <= max_segment_mm; the hand moves
/// along the polyline at constant speed (operator.h).

#include <cstdint>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "atc/eval/operator/operator_profile.h"

namespace atc::eval {

/// What the hand is doing on a segment.
enum class PathSegmentKind : std::uint8_t {
  kApproach = 0,  ///< From above the block down to the first layer.
  kRough = 1,     ///< A roughing layer (strokes, step-overs, the plunge into it).
  kFinish = 2,    ///< The final layer, push_mm beyond the constraint.
  kTransit = 3,   ///< Between shells through the clearance height (half sphere).
  kRetract = 4,   ///< Up and out after the last layer.
};

/// "approach", "rough", "finish", "transit", "retract".
const char* ToString(PathSegmentKind kind);

/// A polyline vertex: intended burr home position and shaft direction.
struct PathVertex {
  Eigen::Vector3d p_K{Eigen::Vector3d::Zero()};       ///< mm, frame K.
  Eigen::Vector3d shaft_K{Eigen::Vector3d::UnitZ()};  ///< Unit, from burr toward handle.
};

/// The path at one arc length.
struct PathSample {
  Eigen::Vector3d p_K{Eigen::Vector3d::Zero()};
  Eigen::Vector3d shaft_K{Eigen::Vector3d::UnitZ()};  ///< Normalised linear interpolation.
  Eigen::Vector3d tangent_K{
      Eigen::Vector3d::Zero()};  ///< Unit direction of travel (0 on an empty path).
  double s_mm{0.0};              ///< Arc length, clamped to [0, length].
  int segment{0};                ///< Index of the segment (0 on an empty path).
  PathSegmentKind kind{PathSegmentKind::kApproach};
  int layer{0};
};

/// A polyline with arc-length parametrisation. Built once, then read-only.
class MillingPath {
 public:
  /// An empty path at the origin.
  MillingPath();
  /// A path that starts at `start_K` with shaft `shaft_K` (normalised here).
  MillingPath(const Eigen::Vector3d& start_K, const Eigen::Vector3d& shaft_K);

  /// Appends a straight segment to `p_K`; a segment shorter than 1e-12 mm is
  /// dropped. `layer` >= 0 numbers the cutting layers from the first.
  void LineTo(const Eigen::Vector3d& p_K, const Eigen::Vector3d& shaft_K, PathSegmentKind kind,
              int layer);

  double length_mm() const { return arc_length_.back(); }
  int num_segments() const { return static_cast<int>(kinds_.size()); }
  const std::vector<PathVertex>& vertices() const { return vertices_; }
  /// Arc length at vertex i (i in [0, num_segments()]).
  double arc_length_mm(int vertex) const { return arc_length_[vertex]; }
  /// Segment i joins vertex i to vertex i + 1.
  PathSegmentKind kind(int segment) const { return kinds_[segment]; }
  int layer(int segment) const { return layers_[segment]; }
  /// 1 + the largest layer index (0 on an empty path).
  int num_layers() const { return num_layers_; }

  /// The path at arc length s (clamped). Binary search; noexcept, no allocation.
  PathSample Sample(double s_mm) const noexcept;
  /// Same, starting the search at *segment_hint and storing the segment found
  /// there: O(1) for monotone queries.
  PathSample Sample(double s_mm, int* segment_hint) const noexcept;

 private:
  PathSample SampleSegment(int segment, double s_mm) const noexcept;

  std::vector<PathVertex> vertices_;
  std::vector<double> arc_length_;
  std::vector<PathSegmentKind> kinds_;
  std::vector<int> layers_;
  int num_layers_{0};
};

/// The two test geometries of the paper's Sec. 2.8.1 and the femoral neck
/// osteotomy of Sec. 2.8.2.
enum class TaskGeometry : std::uint8_t { kCuboidPocket = 0, kHalfSphere = 1, kOsteotomySlab = 2 };

/// "cuboid_pocket", "half_sphere", "osteotomy_slab".
const char* ToString(TaskGeometry geometry);

/// What is milled, and with which burr (mm).
struct MillingTaskOptions {
  TaskGeometry geometry{TaskGeometry::kCuboidPocket};
  double burr_radius_mm{2.5};         ///< 5 mm burr (Sec. 2.8.1).
  double pocket_half_width_mm{15.0};  ///< Pocket x, y in [-w, w].
  double pocket_depth_mm{15.0};       ///< Pocket z in [-D, 0].
  double sphere_radius_mm{15.0};      ///< Cavity radius, centre at the origin.
  /// Osteotomy: the slab is x in [-a, a] (a = slab_half_thickness_mm) of a
  /// section of radius slab_section_radius_mm about the x axis. The
  /// experiment sets both from the plan (its cad cut-plane disks).
  double slab_half_thickness_mm{5.0};
  double slab_section_radius_mm{15.7};
  /// Height of the burr *bottom* above the block top when the hand enters,
  /// moves between shells and leaves.
  double clearance_mm{5.0};
  /// Longest polyline segment on curved parts (chord error l^2 / (8 rho):
  /// 0.6 um at 0.25 mm on a 12.5 mm circle; near the pole, where the spiral's
  /// turns are small, the azimuth step is also capped at 0.25 rad).
  double max_segment_mm{0.25};
  /// How often the final layer (pocket) or final shell (half sphere) is
  /// milled: 1 is the strategy above; each further pass repeats it, the pocket
  /// raster continuing back and forth from where the last pass ended, the
  /// sphere again from its start after the usual transit through the
  /// clearance height. Every pass is PathSegmentKind::kFinish with its own
  /// layer index. In [1, 10].
  int finishing_passes{1};
  /// @throws atc::Error naming the field, its value and the rule.
  void Validate() const;
};

/// The intended path for `task` as milled by `profile` (see the file comment).
/// @throws atc::Error when either is invalid, when the stroke spacing exceeds
///   the burr diameter (strips would stay uncut) or the geometry is smaller
///   than the burr.
MillingPath PlanMillingPath(const MillingTaskOptions& task, const OperatorProfile& profile);

/// Cuboid pocket: burr-centre z of every layer, top down (the last is the
/// final layer). Exposed for the experiment runner and tests.
std::vector<double> PocketLayerCentreZ(const MillingTaskOptions& task,
                                       const OperatorProfile& profile);

/// Osteotomy slab: burr-centre z of every layer, top down (the last is the
/// final layer below the section).
std::vector<double> SlabLayerCentreZ(const MillingTaskOptions& task,
                                     const OperatorProfile& profile);

/// Half sphere: burr-centre radius of every shell, inside out (the last is the
/// final shell).
std::vector<double> SphereShellCentreRadii(const MillingTaskOptions& task,
                                           const OperatorProfile& profile);

/// The shaft direction of the half-sphere strategy at burr centre c_K (unit).
Eigen::Vector3d HalfSphereShaft(const Eigen::Vector3d& c_K, double shaft_normal_blend);

}  // namespace atc::eval
