#include "atc/experiment/trial_evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/eval/digitize/digitizer.h"
#include "atc/eval/fit/min_zone.h"
#include "atc/eval/fit/plane_fit.h"
#include "atc/eval/fit/sphere_fit.h"

namespace atc::experiment {
namespace {

using Eigen::Vector3d;
using nlohmann::json;

FitQuality Quality(const eval::FitSummary& s) {
  FitQuality q;
  q.converged = s.IsUsable();
  q.termination = std::string(eval::ToString(s.termination));
  q.iterations = s.iterations;
  q.message = s.message;
  return q;
}

// A failed solve can leave NaN parameters: there is then no number to report
// (results.json holds finite numbers only), so the trial fails, naming why.
void RequireFinite(const std::vector<double>& d, const std::string& geometry,
                   const eval::FitSummary& s) {
  for (double x : d) {
    ATC_THROW_UNLESS(std::isfinite(x), geometry << " fit: non-finite deviations (termination "
                                                << eval::ToString(s.termination) << ", "
                                                << s.iterations << " iterations: " << s.message
                                                << ")");
  }
}

}  // namespace

CutPlaneEvaluation EvaluateCutPlane(const PlannedCutPlane& plan,
                                    const Eigen::Ref<const Eigen::Matrix3Xd>& points_K) {
  ATC_THROW_UNLESS(points_K.cols() >= 3, "EvaluateCutPlane: " << plan.name << ": "
                                                              << points_K.cols()
                                                              << " points (need at least 3)");
  const Vector3d n_plan = plan.normal_K.normalized();
  eval::PlaneFitOptions fo;
  fo.outward_hint = n_plan;  // Out of the protected bone, into the slab.
  const eval::PlaneFitResult fit = eval::FitPlane(points_K, fo);
  CutPlaneEvaluation out;
  out.name = plan.name;
  out.n = static_cast<std::size_t>(points_K.cols());
  std::vector<double> d(out.n);
  for (std::size_t i = 0; i < out.n; ++i) {
    d[i] = fit.plane.SignedDistance(points_K.col(static_cast<Eigen::Index>(i)));
  }
  RequireFinite(d, plan.name, fit.summary);
  const eval::DeviationStats stats = eval::ComputeDeviationStats(d);
  out.rms_mm = stats.rms;
  out.pv_mm = stats.pv;
  const Vector3d& n_fit = fit.plane.normal;
  // Where the planned normal through the planned centre meets the fitted
  // plane: c + t n_plan with n_fit . (c + t n_plan) = offset.
  const double cos_angle = n_fit.dot(n_plan);
  ATC_THROW_UNLESS(cos_angle > 1e-6, "EvaluateCutPlane: " << plan.name
                                                          << ": fitted plane perpendicular to "
                                                             "the planned one");
  out.position_error_mm = (fit.plane.offset_mm - n_fit.dot(plan.centre_K)) / cos_angle;
  out.angle_error_deg = std::atan2(n_fit.cross(n_plan).norm(), cos_angle) * 180.0 / M_PI;
  out.planned_min_mm = std::numeric_limits<double>::infinity();
  out.planned_max_mm = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < points_K.cols(); ++i) {
    const double dp = n_plan.dot(points_K.col(i) - plan.centre_K);
    out.planned_min_mm = std::min(out.planned_min_mm, dp);
    out.planned_max_mm = std::max(out.planned_max_mm, dp);
  }
  out.normal_K = n_fit;
  out.offset_mm = fit.plane.offset_mm;
  out.fit = Quality(fit.summary);
  return out;
}

CloudEvaluation EvaluateCutPlanes(const std::vector<PlannedCutPlane>& planes,
                                  const Eigen::Ref<const Eigen::Matrix3Xd>& points_K) {
  ATC_THROW_UNLESS(!planes.empty(), "EvaluateCutPlanes: no planned planes");
  const Eigen::Index n = points_K.cols();
  std::vector<std::vector<Eigen::Index>> members(planes.size());
  for (Eigen::Index i = 0; i < n; ++i) {
    std::size_t best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < planes.size(); ++k) {
      const double dk =
          std::abs(planes[k].normal_K.normalized().dot(points_K.col(i) - planes[k].centre_K));
      if (dk < best_d) {
        best_d = dk;
        best = k;
      }
    }
    members[best].push_back(i);
  }
  CloudEvaluation out;
  out.d_mm.resize(static_cast<std::size_t>(n));
  json model_planes = json::array();
  for (std::size_t k = 0; k < planes.size(); ++k) {
    Eigen::Matrix3Xd pts(3, static_cast<Eigen::Index>(members[k].size()));
    for (std::size_t j = 0; j < members[k].size(); ++j) {
      pts.col(static_cast<Eigen::Index>(j)) = points_K.col(members[k][j]);
    }
    CutPlaneEvaluation e = EvaluateCutPlane(planes[k], pts);
    for (const Eigen::Index i : members[k]) {
      out.d_mm[static_cast<std::size_t>(i)] = e.normal_K.dot(points_K.col(i)) - e.offset_mm;
    }
    out.pv_minzone_mm =
        std::max(out.pv_minzone_mm, eval::ComputePlaneMinZone(pts, e.normal_K).pv_mm);
    model_planes.push_back({{"name", e.name},
                            {"normal", {e.normal_K.x(), e.normal_K.y(), e.normal_K.z()}},
                            {"offset_mm", e.offset_mm}});
    out.cut_planes.push_back(std::move(e));
  }
  out.fit = out.cut_planes.front().fit;
  for (const CutPlaneEvaluation& e : out.cut_planes) {
    if (!e.fit.converged) {
      out.fit = e.fit;
      break;
    }
  }
  out.model_json = json{{"type", "cut_planes"}, {"planes", model_planes}}.dump();
  out.stats = eval::ComputeDeviationStats(out.d_mm);
  return out;
}

CloudEvaluation EvaluateCloud(const std::string& geometry,
                              const Eigen::Ref<const Eigen::Matrix3Xd>& points_K) {
  ATC_THROW_UNLESS(geometry == "cuboid" || geometry == "half_sphere",
                   "EvaluateCloud: geometry '" << geometry << "' (expected cuboid or half_sphere)");
  CloudEvaluation out;
  const auto n = static_cast<std::size_t>(points_K.cols());
  out.d_mm.resize(n);
  if (geometry == "cuboid") {
    eval::PlaneFitOptions fo;
    fo.outward_hint = Vector3d::UnitZ();  // Out of the material, into the pocket.
    const eval::PlaneFitResult fit = eval::FitPlane(points_K, fo);
    for (std::size_t i = 0; i < n; ++i) {
      out.d_mm[i] = fit.plane.SignedDistance(points_K.col(static_cast<Eigen::Index>(i)));
    }
    RequireFinite(out.d_mm, geometry, fit.summary);
    out.fit = Quality(fit.summary);
    out.pv_minzone_mm = eval::ComputePlaneMinZone(points_K, fit.plane.normal).pv_mm;
    out.model_json =
        json{{"type", "plane"},
             {"normal", {fit.plane.normal.x(), fit.plane.normal.y(), fit.plane.normal.z()}},
             {"offset_mm", fit.plane.offset_mm},
             {"normal_sigma", {fit.normal_sigma.x(), fit.normal_sigma.y(), fit.normal_sigma.z()}},
             {"offset_sigma_mm", fit.offset_sigma_mm}}
            .dump();
  } else {
    const eval::SphereFitResult fit = eval::FitSphereGivenRadius(points_K, kHalfSphereRadiusMm);
    // Inside the bowl the free side is toward the centre: d = R - |p - c|,
    // the negative of the sphere's outward signed distance.
    for (std::size_t i = 0; i < n; ++i) {
      out.d_mm[i] = -fit.sphere.SignedDistance(points_K.col(static_cast<Eigen::Index>(i)));
    }
    RequireFinite(out.d_mm, geometry, fit.summary);
    out.fit = Quality(fit.summary);
    out.pv_minzone_mm = eval::ComputeSphereMinZone(points_K, fit.sphere.center_mm).pv_mm;
    const auto& c = fit.sphere.center_mm;
    out.model_json =
        json{{"type", "sphere"},
             {"center_mm", {c.x(), c.y(), c.z()}},
             {"radius_mm", fit.sphere.radius_mm},
             {"center_sigma_mm",
              {fit.center_sigma_mm.x(), fit.center_sigma_mm.y(), fit.center_sigma_mm.z()}}}
            .dump();
  }
  out.stats = eval::ComputeDeviationStats(out.d_mm);
  return out;
}

std::string DeviationMapCsv(const eval::DexelBlock& block, const eval::NominalSurface& nominal) {
  // The digitizer's probe (DigitizerOptions' standoff and depth), on dexels:
  // their error across a column (< resolution / 2) is far below a map cell.
  const eval::DigitizerOptions probe;
  std::string map = "x_mm,y_mm,d_mm\n";
  const double step = 0.25;
  char line[96];
  for (double y = -15 + step / 2; y < 15; y += step) {
    for (double x = -15 + step / 2; x < 15; x += step) {
      const auto s = nominal.AtXY(x, y);
      if (!s) continue;
      const Vector3d start = s->p_K + probe.standoff * s->n_K;
      const eval::ProbeHit hit =
          block.FirstHit(start, -s->n_K, probe.standoff + probe.max_depth, eval::ProbeMode::kDexel);
      if (!hit.hit || hit.distance <= 0.0) continue;
      std::snprintf(line, sizeof(line), "%.4f,%.4f,%.5f\n", x, y, probe.standoff - hit.distance);
      map += line;
    }
  }
  return map;
}

eval::PlanVolumes TrialPlanVolumes(const eval::DexelBlock& block,
                                   const eval::NominalSurface& nominal) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (const auto* floor = dynamic_cast<const eval::PocketFloor*>(&nominal)) {
    const eval::PocketFloorOptions& o = floor->options();
    const Vector3d half(o.length_x / 2, o.length_y / 2, 0.0);
    // Everything above the floor inside the pocket's footprint is planned
    // removal; the block's top face bounds it.
    const eval::BoxCavity cavity(
        o.centre_K - half, Vector3d(o.centre_K.x() + half.x(), o.centre_K.y() + half.y(), kInf));
    return eval::ComputePlanVolumes(block, cavity);
  }
  if (const auto* bowl = dynamic_cast<const eval::Hemisphere*>(&nominal)) {
    const eval::HemisphereOptions& o = bowl->options();
    return eval::ComputePlanVolumes(block,
                                    eval::SphereCapCavity(o.centre_K, o.radius, o.centre_K.z()));
  }
  ATC_THROW_UNLESS(false, "TrialPlanVolumes: no planned cavity for this nominal surface");
}

nlohmann::ordered_json DigitizedTrialJson(const std::string& geometry, std::int64_t trial,
                                          const std::string& mode, const std::string& operator_name,
                                          const eval::DeviationStats& s,
                                          const nlohmann::ordered_json& pv_minzone_mm,
                                          const nlohmann::ordered_json& model) {
  return nlohmann::ordered_json{{"geometry", geometry},
                                {"trial", trial},
                                {"mode", mode},
                                {"operator", operator_name},
                                {"seed", 0},
                                {"n", s.n},
                                {"rms_mm", s.rms},
                                {"var_mm2", s.var},
                                {"min_mm", s.min},
                                {"max_mm", s.max},
                                {"mean_mm", s.mean},
                                {"pv_mm", s.pv},
                                {"pv_minzone_mm", pv_minzone_mm},
                                {"model", model},
                                {"milling_time_s", nullptr}};
}

}  // namespace atc::experiment
