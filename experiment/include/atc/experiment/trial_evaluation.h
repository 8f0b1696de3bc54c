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

/// The fit and statistics of one digitized cloud.
struct CloudEvaluation {
  std::vector<double> d_mm;  ///< Signed deviation per point (see the file comment).
  eval::DeviationStats stats{};
  double pv_minzone_mm{0};
  std::string model_json;  ///< The fitted model as a JSON object.
  FitQuality fit{};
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
