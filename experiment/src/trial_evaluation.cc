#include "atc/experiment/trial_evaluation.h"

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
