#pragma once
/// @file
/// What one trial computes from its milled block and digitized cloud: the
/// signed deviations of Tables 1 and 2, the fit's quality, and the deviation
/// map of Fig. 11.
///
/// One sign everywhere (the results.json contract, reports/README.md): a
/// deviation is positive on the free side of the surface, along the normal
/// out of the material. For the cuboid the free side is +z (into the pocket):
/// d = n.p - offset with the fitted normal oriented to +z. Inside the half
/// sphere the free side is toward the centre: d = R - |p - c|. So an overcut
/// (material removed beyond the plan) is negative in both tables and in both
/// maps, and material left standing is positive.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "atc/eval/fit/deviation_stats.h"
#include "atc/eval/milling/dexel_block.h"
#include "atc/eval/milling/nominal_surface.h"
#include "atc/eval/milling/plan_volume.h"

namespace atc::experiment {

/// Half-sphere radius from CAD (Table 2 fits the centre only), mm.
inline constexpr double kHalfSphereRadiusMm = 15.0;

/// How the fit of a trial ended (after Ceres' summary, eval::FitSummary).
/// A fit that did not converge still gives finite numbers; the trial keeps
/// them and is flagged (results.json "fit", the report's inputs section).
struct FitQuality {
  /// Ceres reported convergence (function, gradient or step test), so the
  /// parameters are a least-squares minimum (eval::FitSummary::IsUsable).
  bool converged{false};
  std::string termination{"failure"};  ///< "converged", "no_convergence", "failure".
  int iterations{0};                   ///< Levenberg-Marquardt iterations.
  std::string message;                 ///< Ceres' message.
};

/// A planned cut plane of the osteotomy (paper Sec. 2.8.2): the disk of the
/// plan's cad mesh where the plane crosses the bone, frame K, mm.
struct PlannedCutPlane {
  std::string name;                                   ///< "distal_cut", "proximal_cut".
  Eigen::Vector3d centre_K{Eigen::Vector3d::Zero()};  ///< Centre of the disk.
  /// Unit normal from the protected bone into the slab (the free side).
  Eigen::Vector3d normal_K{Eigen::Vector3d::UnitX()};
  double radius_mm{0};  ///< Radius of the bone section in the plane.
};

/// One milled cut face against its planned plane (results.json "cut_planes",
/// reports/README.md). Signs as in the file comment: positive on the free
/// side (into the slab), so a cut into the protected bone is negative.
struct CutPlaneEvaluation {
  std::string name;  ///< As the planned plane.
  std::size_t n{0};  ///< Digitized points on the face.
  /// Flatness: RMS and peak-to-valley of the residuals from the fitted plane.
  double rms_mm{0};
  double pv_mm{0};
  /// Signed distance from the planned plane to the fitted one along the
  /// planned normal, at the planned centre: > 0 material left standing in
  /// front of the plane, < 0 the face lies inside the protected bone.
  double position_error_mm{0};
  /// Angle between the fitted and the planned normal, degrees (>= 0).
  double angle_error_deg{0};
  /// Signed distances of the points from the planned plane: planned_min_mm is
  /// the deepest point into the protected bone when negative.
  double planned_min_mm{0};
  double planned_max_mm{0};
  Eigen::Vector3d normal_K{Eigen::Vector3d::UnitX()};  ///< Fitted, toward the free side.
  double offset_mm{0};                                 ///< Fitted: normal_K . p = offset_mm.
  FitQuality fit{};
};

/// The fit and statistics of one digitized cloud.
struct CloudEvaluation {
  std::vector<double> d_mm;  ///< Signed deviation per point (see the file comment).
  eval::DeviationStats stats{};
  double pv_minzone_mm{0};
  std::string model_json;  ///< The fitted model as a JSON object.
  FitQuality fit{};
  /// The osteotomy's cut faces (EvaluateCutPlanes); empty for the paper's
  /// geometries.
  std::vector<CutPlaneEvaluation> cut_planes{};
};

/// The leading fields of one trial of results.json (reports/README.md) for a
/// digitized cloud evaluated here rather than milled in simulation, in the
/// contract's order: geometry, trial, mode, operator, seed (0), n, rms_mm,
/// var_mm2, min_mm, max_mm, mean_mm, pv_mm, pv_minzone_mm (null: not
/// computed), model and milling_time_s (null). Callers append the rest.
nlohmann::ordered_json DigitizedTrialJson(const std::string& geometry, std::int64_t trial,
                                          const std::string& mode, const std::string& operator_name,
                                          const eval::DeviationStats& s,
                                          const nlohmann::ordered_json& pv_minzone_mm,
                                          const nlohmann::ordered_json& model);

/// Fits the reference of `geometry` ("cuboid": least-squares plane;
/// "half_sphere": sphere of kHalfSphereRadiusMm, centre fitted) to the
/// columns of `points_K` (frame K, mm) and computes the deviations.
/// @throws atc::Error for an unknown geometry, degenerate points, or a fit
///         whose parameters or deviations are not finite (no number to flag).
CloudEvaluation EvaluateCloud(const std::string& geometry,
                              const Eigen::Ref<const Eigen::Matrix3Xd>& points_K);

/// Fits a plane (eval::FitPlane, oriented to the planned normal) to the
/// columns of `points_K` and compares it with `plan`; see CutPlaneEvaluation.
/// @throws atc::Error for fewer than 3 or degenerate points or a fit that is
///         not finite.
CutPlaneEvaluation EvaluateCutPlane(const PlannedCutPlane& plan,
                                    const Eigen::Ref<const Eigen::Matrix3Xd>& points_K);

/// The osteotomy's cloud: each point goes to the planned plane it lies
/// nearest to, each face is evaluated by EvaluateCutPlane (in the order of
/// `planes`), and the cloud's deviations are the residuals from each point's
/// own fitted plane (free side positive). model_json is {"type":
/// "cut_planes", "planes": [{"name", "normal", "offset_mm"}, ...]};
/// pv_minzone_mm the largest of the faces' minimum-zone widths; fit the first
/// face fit that did not converge, else the first.
/// @throws atc::Error as EvaluateCutPlane, or for an empty `planes`.
CloudEvaluation EvaluateCutPlanes(const std::vector<PlannedCutPlane>& planes,
                                  const Eigen::Ref<const Eigen::Matrix3Xd>& points_K);

/// The deviation map of the milled surface from the nominal one as CSV
/// (x_mm,y_mm,d_mm) on a 0.25 mm grid over the region the table evaluates
/// (where `nominal` has a point: the pocket floor inside its margin, the bowl
/// up to its polar limit). Each cell is probed as the digitizer probes a
/// point: from 3 mm out along the nominal normal, inward, to the first
/// material (dexel probe); d = 3 mm - the distance travelled, the material's
/// height above the nominal surface along its normal (sign as in the file
/// comment). So material overhanging the pocket or the bowl, which the
/// pointer never touches, does not show as floor. Cells whose probe finds no
/// material within 5 mm beyond the nominal, or starts inside material, are
/// left out.
std::string DeviationMapCsv(const eval::DexelBlock& block, const eval::NominalSurface& nominal);

/// Overcut and undercut volume of the milled block against the trial's plan
/// (eval::ComputePlanVolumes): the cavity is the pocket's box from its floor
/// up (PocketFloor: centre, length_x, length_y) or the ball below the
/// half sphere's centre plane (Hemisphere: centre, radius).
/// @throws atc::Error for a nominal surface of another kind.
eval::PlanVolumes TrialPlanVolumes(const eval::DexelBlock& block,
                                   const eval::NominalSurface& nominal);

}  // namespace atc::experiment
