// `atc eval plane|sphere`: least-squares fits and deviation statistics of
// digitised clouds, as in the paper's Tables 1 (regression plane) and 2
// (sphere with the CAD radius, centre fitted).
//
//   atc eval plane CLOUD... [--json|--csv] [--out DIR] [--unit mm|m] [--skip-nan]
//                           [--box X0,Y0,Z0,X1,Y1,Z1] [--max-distance D] [--robust LOSS]
//   atc eval sphere CLOUD... (--radius-mm R | --free-radius) [...]
//
// Failed work (unreadable cloud, degenerate data, a fit that does not
// converge) is reported per cloud, naming the file; the batch goes on, the
// good clouds' results are printed, and the command exits 1 at the end.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/common/csv.h"
#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/common/version.h"
#include "atc/control/modes.h"
#include "atc/eval/cloud_io.h"
#include "atc/eval/fit/plane_fit.h"
#include "atc/eval/fit/sphere_fit.h"
#include "atc/experiment/trial_evaluation.h"

#include "cli_checks.h"
#ifdef ATC_HAVE_REPORTS
#include "atc/reports/results.h"
#endif
#include "cmd_eval_mesh.h"
#include "cmd_eval_study.h"
#include "cmd_eval_volume.h"
#include "command.h"
#include "eval_support.h"
#include <glog/logging.h>

namespace atc::app {
namespace {

namespace fs = std::filesystem;
// Keys in the order written (not sorted), so the JSON reads like the table.
using json = nlohmann::ordered_json;

enum class Shape { kPlane, kSphere };

struct EvalArgs {
  std::vector<std::string> clouds;
  bool json{false};
  bool csv{false};
  std::string out_dir;
  std::string unit;  // Empty: the header's unit, else mm.
  bool skip_nan{false};
  double radius_mm{std::numeric_limits<double>::quiet_NaN()};
  bool free_radius{false};
  std::vector<double> outward;
  std::string robust{"none"};
  double robust_scale_mm{0.5};
  std::vector<double> box;
  double max_distance_mm{std::numeric_limits<double>::quiet_NaN()};
  std::string geometry;  // results.json geometry; default by shape.
  std::string mode{"EM"};
};

constexpr const char* kPlaneConventions =
    "orthogonal least squares (L2); d = n.p - offset_mm with n oriented outward; var = "
    "mean((d - mean)^2), divisor n (= rms^2 - mean^2); pv = max - min; pv_minzone = minimum-zone "
    "(Chebyshev) flatness; sigmas: Ceres covariance x SSR/(n - 3)";
constexpr const char* kSphereConventions =
    "geometric least squares (L2); d = |p - c| - R, positive outside; var = mean((d - mean)^2), "
    "divisor n (= rms^2 - mean^2); pv = max - min; pv_minzone = thinnest spherical shell over the "
    "centre (independent of R); sigmas: Ceres covariance x SSR/(n - p)";

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

// NaN (no uncertainty) becomes null in the JSON.
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json StatsJson(const eval::DeviationStats& s, std::optional<double> pv_minzone) {
  return json{
      {"n", s.n},         {"rms_mm", s.rms},
      {"var_mm2", s.var}, {"min_mm", s.min},
      {"max_mm", s.max},  {"mean_mm", s.mean},
      {"pv_mm", s.pv},    {"pv_minzone_mm", pv_minzone ? json(*pv_minzone) : json(nullptr)}};
}

json PlaneModelJson(const eval::PlaneFitResult& r) {
  json j{{"normal", Vec(r.plane.normal)},
         {"normal_sigma",
          json::array({Num(r.normal_sigma.x()), Num(r.normal_sigma.y()), Num(r.normal_sigma.z())})},
         {"tilt_sigma_rad", Num(r.tilt_sigma_rad)},
         {"offset_mm", r.plane.offset_mm},
         {"offset_sigma_mm", Num(r.offset_sigma_mm)},
         {"offset_at_centroid_sigma_mm", Num(r.offset_at_centroid_sigma_mm)},
         {"centroid_mm", Vec(r.centroid_mm)},
         {"sigma_hat_mm", Num(r.sigma_hat_mm)},
         {"termination", std::string(eval::ToString(r.summary.termination))},
         {"iterations", r.summary.iterations}};
  if (r.min_zone) j["minzone_normal"] = Vec(r.min_zone->normal);
  return j;
}

json SphereModelJson(const eval::SphereFitResult& r, double radius_cad_mm) {
  json j{{"center_mm", Vec(r.sphere.center_mm)},
         {"center_sigma_mm", json::array({Num(r.center_sigma_mm.x()), Num(r.center_sigma_mm.y()),
                                          Num(r.center_sigma_mm.z())})},
         {"radius_mm", r.sphere.radius_mm},
         {"radius_sigma_mm", Num(r.radius_sigma_mm)},
         {"radius_fixed", r.radius_fixed},
         {"radius_cad_mm", Num(radius_cad_mm)},
         {"sigma_hat_mm", Num(r.sigma_hat_mm)},
         {"termination", std::string(eval::ToString(r.summary.termination))},
         {"iterations", r.summary.iterations}};
  if (r.min_zone) j["minzone_center_mm"] = Vec(r.min_zone->center_mm);
  return j;
}

// One fit of one point set: what the table, the JSON, the CSV and the files need.
struct FitOutcome {
  eval::DeviationStats stats;
  std::optional<double> pv_minzone;
  json model;
  std::string text;  // One-line model description for the table.
  std::vector<double> d;
  std::function<double(const Eigen::Vector3d&)> signed_distance;
};

// One cloud's result; `error` is set (and the rest empty) when it failed.
struct CloudResult {
  std::string file;
  std::string error;
  json object;
  FitOutcome fit;
  std::optional<json> robust;
  std::vector<std::string> warnings;
  Eigen::Matrix3Xd points;  // The points fitted (after any cropping).
};

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return "-";
  if (std::abs(v) < 0.5 * std::pow(10.0, -digits)) v = 0;  // No "-0.0000".
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

std::string PlaneModelText(const eval::PlaneFitResult& r) {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "normal (%.9f %.9f %.9f) +- %.2e rad, offset %.6f +- %.2e mm (+- %.2e mm at the "
                "centroid)",
                r.plane.normal.x(), r.plane.normal.y(), r.plane.normal.z(), r.tilt_sigma_rad,
                r.plane.offset_mm, r.offset_sigma_mm, r.offset_at_centroid_sigma_mm);
  return buf;
}

std::string SphereModelText(const eval::SphereFitResult& r) {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "center (%.6f +- %.1e, %.6f +- %.1e, %.6f +- %.1e) mm, radius %.6f %s",
                r.sphere.center_mm.x(), r.center_sigma_mm.x(), r.sphere.center_mm.y(),
                r.center_sigma_mm.y(), r.sphere.center_mm.z(), r.center_sigma_mm.z(),
                r.sphere.radius_mm, r.radius_fixed ? "mm (given)" : "mm (fitted)");
  std::string s = buf;
  if (!r.radius_fixed) s += " +- " + Fixed(r.radius_sigma_mm, 6) + " mm";
  return s;
}

// Fits the shape with `loss` (kNone: the plain L2 fit of the tables).
// @throws atc::Error when the fit fails or does not converge.
FitOutcome FitShape(Shape shape, const Eigen::Matrix3Xd& points, const EvalArgs& args,
                    eval::RobustLoss loss, bool min_zone = true) {
  FitOutcome f;
  if (shape == Shape::kPlane) {
    eval::PlaneFitOptions o;
    if (!args.outward.empty()) {
      o.outward_hint = Eigen::Vector3d(args.outward[0], args.outward[1], args.outward[2]);
    }
    o.solver.loss = loss;
    o.solver.loss_scale_mm = args.robust_scale_mm;
    o.solver.compute_min_zone = min_zone && loss == eval::RobustLoss::kNone;
    o.Validate();
    const eval::PlaneFitResult r = eval::FitPlane(points, o);
    ATC_THROW_UNLESS(r.summary.IsUsable(), "plane fit did not converge ("
                                               << eval::ToString(r.summary.termination)
                                               << "): " << r.summary.message);
    f.stats = r.stats;
    if (r.min_zone) f.pv_minzone = r.min_zone->pv_mm;
    f.model = PlaneModelJson(r);
    f.text = PlaneModelText(r);
    f.d = r.deviations_mm;
    f.signed_distance = [plane = r.plane](const Eigen::Vector3d& p) {
      return plane.SignedDistance(p);
    };
    return f;
  }
  eval::SphereFitOptions o;
  o.solver.loss = loss;
  o.solver.loss_scale_mm = args.robust_scale_mm;
  o.solver.compute_min_zone = min_zone && loss == eval::RobustLoss::kNone;
  o.Validate();
  const eval::SphereFitResult r = args.free_radius
                                      ? eval::FitSphereFreeRadius(points, o)
                                      : eval::FitSphereGivenRadius(points, args.radius_mm, o);
  ATC_THROW_UNLESS(r.summary.IsUsable(), "sphere fit did not converge ("
                                             << eval::ToString(r.summary.termination)
                                             << "): " << r.summary.message);
  f.stats = r.stats;
  if (r.min_zone) f.pv_minzone = r.min_zone->pv_mm;
  f.model = SphereModelJson(r, args.radius_mm);
  f.text = SphereModelText(r);
  f.d = r.deviations_mm;
  f.signed_distance = [sphere = r.sphere](const Eigen::Vector3d& p) {
    return sphere.SignedDistance(p);
  };
  return f;
}

Eigen::Matrix3Xd Columns(const Eigen::Matrix3Xd& p, const std::vector<Eigen::Index>& keep) {
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(keep.size()));
  for (std::size_t k = 0; k < keep.size(); ++k)
    out.col(static_cast<Eigen::Index>(k)) = p.col(keep[k]);
  return out;
}

// Residuals of all points from the dominant surface: a cloud that still holds
// a wall tilts the L2 fit until floor and wall residuals blend, so the fit is
// repeated on the points within 3 robust sigmas (a trimmed least squares)
// before the second-surface check looks at the tails. nullopt when a refit
// fails (then there is nothing to tell).
std::optional<std::vector<double>> DominantSurfaceResiduals(Shape shape,
                                                            const Eigen::Matrix3Xd& points,
                                                            const EvalArgs& args,
                                                            const FitOutcome& l2) {
  std::vector<double> d = l2.d;
  try {
    for (int iteration = 0; iteration < 10; ++iteration) {
      const RobustSpread s = ComputeRobustSpread(d);
      std::vector<Eigen::Index> keep;
      for (std::size_t i = 0; i < d.size(); ++i) {
        if (std::abs(d[i] - s.median) <= 3 * s.sigma) keep.push_back(static_cast<Eigen::Index>(i));
      }
      if (keep.size() == d.size() || keep.size() < 10) break;
      const FitOutcome f =
          FitShape(shape, Columns(points, keep), args, eval::RobustLoss::kNone, false);
      for (Eigen::Index i = 0; i < points.cols(); ++i) {
        d[static_cast<std::size_t>(i)] = f.signed_distance(points.col(i));
      }
    }
  } catch (const std::exception&) {
    return std::nullopt;
  }
  return d;
}

// --box, then --max-distance from a first fit (the robust one when --robust
// is given: wall points pull an L2 plane towards them). Records what was
// kept in `crop`.
Eigen::Matrix3Xd Crop(Shape shape, const EvalArgs& args, Eigen::Matrix3Xd points, json* crop) {
  const Eigen::Index read = points.cols();
  (*crop)["points_read"] = read;
  if (!args.box.empty()) {
    points = CropToBox(points, args.box);
    (*crop)["box_mm"] = args.box;
    (*crop)["points_in_box"] = points.cols();
    ATC_THROW_UNLESS(points.cols() > 0, "--box keeps none of the " << read << " points");
  }
  if (std::isfinite(args.max_distance_mm)) {
    const FitOutcome first = FitShape(shape, points, args, eval::ParseRobustLoss(args.robust));
    std::vector<Eigen::Index> keep;
    for (std::size_t i = 0; i < first.d.size(); ++i) {
      if (std::abs(first.d[i]) <= args.max_distance_mm)
        keep.push_back(static_cast<Eigen::Index>(i));
    }
    (*crop)["max_distance_mm"] = args.max_distance_mm;
    (*crop)["points_within_max_distance"] = keep.size();
    ATC_THROW_UNLESS(!keep.empty(), "--max-distance " << args.max_distance_mm
                                                      << " mm keeps none of the " << points.cols()
                                                      << " points");
    points = Columns(points, keep);
  }
  (*crop)["points_fitted"] = points.cols();
  return points;
}

CloudResult EvalCloud(Shape shape, const EvalArgs& args, const std::string& file,
                      const eval::CloudReadOptions& read_options) {
  const eval::PointCloud cloud = eval::ReadPointCloud(file, read_options);
  CloudResult row;
  row.file = file;
  const auto warn = [&](const std::string& w) {
    std::fprintf(stderr, "atc: warning: %s: %s\n", file.c_str(), w.c_str());
    row.warnings.push_back(w);
  };
  if (!cloud.skipped.empty()) {
    std::string where;
    for (std::size_t k = 0; k < cloud.skipped.size() && k < 5; ++k) {
      where += (k ? ", " : "") + cloud.skipped[k];
    }
    if (cloud.skipped.size() > 5) where += ", ...";
    warn("skipped " + std::to_string(cloud.skipped.size()) + " non-finite points (" + where + ")");
  }
  const bool sphere = shape == Shape::kSphere;
  // Before the fit: a cloud 1000 times off may not converge at all.
  for (const std::string& w :
       ScaleWarnings(cloud.points_mm, cloud.unit == eval::LengthUnit::kMetre, cloud.unit_source,
                     sphere && std::isfinite(args.radius_mm) ? std::optional(args.radius_mm)
                                                             : std::nullopt)) {
    warn(w);
  }
  json crop;
  row.points = Crop(shape, args, cloud.points_mm, &crop);
  row.fit = FitShape(shape, row.points, args, eval::RobustLoss::kNone);
  if (const auto d = DominantSurfaceResiduals(shape, row.points, args, row.fit)) {
    if (auto w = SecondSurfaceWarning(*d, row.fit.d)) warn(*w);
  }
  const eval::RobustLoss robust = eval::ParseRobustLoss(args.robust);
  if (robust != eval::RobustLoss::kNone) {
    const FitOutcome rr = FitShape(shape, row.points, args, robust);
    json j = StatsJson(rr.stats, std::nullopt);
    j.update(rr.model);
    j["loss"] = args.robust;
    j["loss_scale_mm"] = args.robust_scale_mm;
    j.update(InlierReport(rr.d));
    row.robust = j;
  }
  json obj{{"file", file},
           {"format", cloud.format},
           {"fit", sphere ? "sphere" : "plane"},
           {"unit", cloud.unit == eval::LengthUnit::kMetre ? "m" : "mm"},
           {"unit_source", cloud.unit_source},
           {"skipped_non_finite", cloud.skipped.size()}};
  if (!args.box.empty() || std::isfinite(args.max_distance_mm)) obj["crop"] = crop;
  obj.update(StatsJson(row.fit.stats, row.fit.pv_minzone));
  obj.update(row.fit.model);
  obj["conventions"] = sphere ? kSphereConventions : kPlaneConventions;
  if (row.robust) obj["robust"] = *row.robust;
  obj["warnings"] = row.warnings;
  row.object = std::move(obj);
  return row;
}

void PrintTable(Shape shape, const std::vector<CloudResult>& rows) {
  std::cout << (shape == Shape::kPlane ? "# plane: " : "# sphere: ")
            << (shape == Shape::kPlane ? kPlaneConventions : kSphereConventions) << "\n";
  std::size_t width = 5;
  for (const auto& r : rows) width = std::max(width, r.file.size());
  char buf[512];
  std::snprintf(buf, sizeof(buf), "%-*s %7s %9s %9s %9s %9s %9s %9s %9s\n", static_cast<int>(width),
                "cloud", "n", "rms_mm", "var_mm2", "min_mm", "max_mm", "mean_mm", "pv_mm",
                "pv_mz_mm");
  std::cout << buf;
  std::size_t failed = 0;
  for (const auto& r : rows) {
    if (!r.error.empty()) {
      ++failed;
      continue;
    }
    const auto& s = r.fit.stats;
    std::snprintf(buf, sizeof(buf), "%-*s %7zu %9s %9s %9s %9s %9s %9s %9s\n",
                  static_cast<int>(width), r.file.c_str(), s.n, Fixed(s.rms, 4).c_str(),
                  Fixed(s.var, 5).c_str(), Fixed(s.min, 4).c_str(), Fixed(s.max, 4).c_str(),
                  Fixed(s.mean, 4).c_str(), Fixed(s.pv, 4).c_str(),
                  Fixed(r.fit.pv_minzone.value_or(std::nan("")), 4).c_str());
    std::cout << buf;
  }
  std::cout << "# model (value +- standard uncertainty)\n";
  for (const auto& r : rows) {
    if (r.error.empty()) std::cout << r.file << ": " << r.fit.text << "\n";
  }
  bool any_robust = false;
  for (const auto& r : rows) any_robust = any_robust || r.robust.has_value();
  if (any_robust) {
    std::cout << "# robust refit (reported separately; the table above is plain L2)\n";
    for (const auto& r : rows) {
      if (!r.robust) continue;
      const json& j = *r.robust;
      std::cout << r.file << ": loss " << j["loss"].get<std::string>() << " (scale "
                << j["loss_scale_mm"].get<double>() << " mm): rms "
                << Fixed(j["rms_mm"].get<double>(), 4) << " mm, min "
                << Fixed(j["min_mm"].get<double>(), 4) << ", max "
                << Fixed(j["max_mm"].get<double>(), 4) << "; inliers "
                << j["inliers"].get<std::size_t>() << ", outliers "
                << j["outliers"].get<std::size_t>() << " (|d - median| > "
                << Fixed(j["inlier_threshold_mm"].get<double>(), 4) << " mm)\n";
    }
  }
  if (failed > 0) {
    std::cout << "# failed: " << failed << " of " << rows.size() << " clouds (errors on stderr)\n";
  }
}

// One CSV row per cloud under one header; numbers round-trip.
void PrintCsv(Shape shape, const std::vector<CloudResult>& rows, bool robust) {
  const bool sphere = shape == Shape::kSphere;
  std::string out = "file,fit,n,rms_mm,var_mm2,min_mm,max_mm,mean_mm,pv_mm,pv_minzone_mm," +
                    std::string(sphere ? "center_x_mm,center_y_mm,center_z_mm,radius_mm"
                                       : "normal_x,normal_y,normal_z,offset_mm") +
                    (robust ? ",robust_rms_mm,robust_min_mm,robust_max_mm,inliers,outliers" : "") +
                    ",warnings,error\n";
  const auto num = [](double v) { return std::isfinite(v) ? FormatDouble(v) : std::string(); };
  for (const auto& r : rows) {
    out += CsvField(r.file) + "," + (sphere ? "sphere" : "plane");
    if (r.error.empty()) {
      const auto& s = r.fit.stats;
      out += "," + std::to_string(s.n);
      for (double v : {s.rms, s.var, s.min, s.max, s.mean, s.pv}) out += "," + num(v);
      out += "," + num(r.fit.pv_minzone.value_or(std::nan("")));
      const json& m = r.fit.model;
      const json& v = m[sphere ? "center_mm" : "normal"];
      for (int a = 0; a < 3; ++a) out += "," + num(v[a].get<double>());
      out += "," + num(m[sphere ? "radius_mm" : "offset_mm"].get<double>());
      if (robust) {
        const json& j = *r.robust;
        out += "," + num(j["rms_mm"].get<double>()) + "," + num(j["min_mm"].get<double>()) + "," +
               num(j["max_mm"].get<double>()) + "," +
               std::to_string(j["inliers"].get<std::size_t>()) + "," +
               std::to_string(j["outliers"].get<std::size_t>());
      }
    } else {
      out += std::string(robust ? 17 : 12, ',');
    }
    std::string warnings;
    for (const auto& w : r.warnings) warnings += (warnings.empty() ? "" : "; ") + w;
    out += "," + CsvField(warnings) + "," + CsvField(r.error) + "\n";
  }
  std::cout << out;
}

// DIR/results.json in the contract of reports/README.md, so that
// `atc report DIR` reads an eval run: one trial per good cloud.
void WriteResultsJson(Shape shape, const EvalArgs& args, const std::vector<CloudResult>& rows,
                      const std::vector<std::string>& names) {
  json trials = json::array();
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const CloudResult& r = rows[i];
    if (!r.error.empty()) continue;
    json trial = experiment::DigitizedTrialJson(
        args.geometry, static_cast<std::int64_t>(i + 1), args.mode, "digitized", r.fit.stats,
        r.fit.pv_minzone ? json(*r.fit.pv_minzone) : json(), r.fit.model);
    trial["cloud"] = r.file;
    trial["files"] = {{"deviations_csv", names[i]}};
    trials.push_back(std::move(trial));
  }
  if (trials.empty()) return;  // The contract needs at least one trial.
  json config{{"command", shape == Shape::kPlane ? "eval plane" : "eval sphere"},
              {"clouds", args.clouds},
              {"unit", args.unit.empty() ? "header, else mm" : args.unit},
              {"robust", args.robust}};
  if (shape == Shape::kSphere) {
    config["radius_mm"] = Num(args.radius_mm);
    config["free_radius"] = args.free_radius;
  }
  if (!args.box.empty()) config["box_mm"] = args.box;
  if (std::isfinite(args.max_distance_mm)) config["max_distance_mm"] = args.max_distance_mm;
  const json doc{{"toolkit_version", kVersion}, {"config", config}, {"trials", trials}};
  WriteFileAtomically(fs::path(args.out_dir) / "results.json", doc.dump(2) + "\n");
}

// "<file>: <what>" unless the message names the file already.
std::string NamingFile(const std::string& file, const std::string& what) {
  return what.rfind(file, 0) == 0 ? what : file + ": " + what;
}

void Run(Shape shape, const EvalArgs& args) {
  // Ceres logs through glog (e.g. a rank-deficient covariance, which the fit
  // already reports in its summary); keep stderr to our one-line errors.
  FLAGS_minloglevel = google::GLOG_FATAL;
  eval::CloudReadOptions read_options;
  if (!args.unit.empty()) read_options.unit = eval::ParseLengthUnit(args.unit);
  read_options.skip_non_finite = args.skip_nan;
  eval::ParseRobustLoss(args.robust);
  const std::vector<std::string> names = args.out_dir.empty()
                                             ? std::vector<std::string>(args.clouds.size())
                                             : ResidualNames(args.clouds);
  std::vector<CloudResult> rows;
  std::vector<std::string> failed;
  for (std::size_t i = 0; i < args.clouds.size(); ++i) {
    const std::string& file = args.clouds[i];
    try {
      CloudResult row = EvalCloud(shape, args, file, read_options);
      if (!args.out_dir.empty()) {
        eval::WriteCloudCsv(fs::path(args.out_dir) / names[i], row.points, row.fit.d, "d", "_mm");
        row.object["residuals_csv"] = names[i];
      }
      rows.push_back(std::move(row));
    } catch (const std::exception& e) {
      const std::string message = NamingFile(file, e.what());
      if (args.clouds.size() == 1) throw Error(message);
      std::fprintf(stderr, "atc: error: %s\n", message.c_str());
      CloudResult row;
      row.file = file;
      row.error = message;
      row.object = json{{"file", file}, {"error", message}};
      rows.push_back(std::move(row));
      failed.push_back(file);
    }
  }
  json all = json::array();
  for (const auto& r : rows) all.push_back(r.object);
  if (!args.out_dir.empty()) {
    WriteFileAtomically(fs::path(args.out_dir) / "summary.json", all.dump(2) + "\n");
    WriteResultsJson(shape, args, rows, names);
  }
  if (args.json) {
    std::cout << all.dump(2) << "\n";
  } else if (args.csv) {
    PrintCsv(shape, rows, eval::ParseRobustLoss(args.robust) != eval::RobustLoss::kNone);
  } else {
    PrintTable(shape, rows);
  }
  if (!failed.empty()) {
    std::string list;
    for (const auto& f : failed) list += (list.empty() ? "" : ", ") + f;
    throw WorkFailed(std::to_string(failed.size()) + " of " + std::to_string(rows.size()) +
                     " clouds failed (" + list + "); the others' results are above");
  }
}

void AddCommonOptions(CLI::App* cmd, const std::shared_ptr<EvalArgs>& a) {
  cmd->add_option("clouds", a->clouds, "Point clouds (.pcd, .ply, .csv, .txt, .xyz, .asc)")
      ->required();
  CLI::Option* json_flag =
      cmd->add_flag("--json", a->json, "Print a JSON array, one object per cloud");
  cmd->add_flag("--csv", a->csv, "Print CSV, one row per cloud")->excludes(json_flag);
  cmd->add_option("--out", a->out_dir,
                  "Write <stem>_residuals.csv (x_mm,y_mm,z_mm,d_mm) per cloud, summary.json and "
                  "results.json (the input of atc report) here");
  cmd->add_option("--unit", a->unit,
                  "Unit of the coordinates in the files (default: the header's, x_mm or x_m, "
                  "else mm); a header stating another unit is an error")
      ->check(CLI::IsMember({"mm", "m"}));
  cmd->add_flag("--skip-nan", a->skip_nan, "Skip (and report) points with NaN/Inf coordinates");
  cmd->add_option("--box", a->box,
                  "Keep only the points in the box xmin,ymin,zmin,xmax,ymax,zmax (mm)")
      ->expected(6)
      ->delimiter(',');
  cmd->add_option("--max-distance", a->max_distance_mm,
                  "Refit with only the points within D mm of a first fit (robust with --robust)")
      ->check(PositiveValue());
  cmd->add_option("--robust", a->robust,
                  "Also fit with a robust loss, reported separately with inliers and outliers "
                  "(the main numbers stay L2)")
      ->check(CLI::IsMember({"none", "huber", "soft_l1", "cauchy"}))
      ->capture_default_str();
  cmd->add_option("--robust-scale-mm", a->robust_scale_mm, "Scale of the robust loss")
      ->check(PositiveValue())
      ->capture_default_str();
  CLI::Option* geometry =
      cmd->add_option("--geometry", a->geometry,
                      "Geometry of the trials in results.json, any name of letters, digits, _ "
                      "and - (default: cuboid for plane, half_sphere for sphere)");
#ifdef ATC_HAVE_REPORTS
  // Refused here rather than by atc report: the name becomes file names there.
  geometry->check(CLI::Validator(
      [](std::string& text) {
        return reports::IsGeometryName(text)
                   ? std::string()
                   : std::string("expected ") + reports::kGeometryNameRule + ", got '" + text + "'";
      },
      "NAME", "NAME"));
#else
  (void)geometry;
#endif
  CLI::Option* mode = cmd->add_option("--mode", a->mode, "Mode of the trials in results.json")
                          ->capture_default_str();
  // Every control mode (the paper's three and SAM), from their one home; atc
  // report reads the same (reports/modes.h is checked against it).
  mode->check(CLI::IsMember(control::ModeNames()));
}

void Setup(CLI::App& root) {
  CLI::App* eval = root.add_subcommand(
      "eval", "Fit planes and spheres to digitised clouds; deviation statistics (Tables 1, 2)");
  eval->require_subcommand(1);
  AddEvalMeshCommand(*eval);
  AddEvalStudyCommand(*eval);
  AddEvalVolumeCommand(*eval);

  auto plane_args = std::make_shared<EvalArgs>();
  CLI::App* plane = eval->add_subcommand("plane", "Orthogonal least-squares regression plane");
  AddCommonOptions(plane, plane_args);
  plane
      ->add_option("--outward", plane_args->outward,
                   "Outward direction X Y Z: the normal is oriented along it (default: largest "
                   "component positive)")
      ->expected(3);
  plane->callback([plane_args] {
    if (plane_args->geometry.empty()) plane_args->geometry = "cuboid";
    Run(Shape::kPlane, *plane_args);
  });

  auto sphere_args = std::make_shared<EvalArgs>();
  CLI::App* sphere =
      eval->add_subcommand("sphere", "Least-squares sphere with the given (CAD) radius");
  AddCommonOptions(sphere, sphere_args);
  sphere
      ->add_option("--radius-mm", sphere_args->radius_mm,
                   "Radius from the CAD file, mm (required unless --free-radius)")
      ->check(PositiveValue());
  sphere->add_flag("--free-radius", sphere_args->free_radius,
                   "Fit the radius too, starting from the data (--radius-mm is then only "
                   "reported as radius_cad_mm)");
  sphere->callback([sphere_args] {
    if (!sphere_args->free_radius && !std::isfinite(sphere_args->radius_mm)) {
      throw CLI::RequiredError("--radius-mm (or --free-radius)");
    }
    if (sphere_args->geometry.empty()) sphere_args->geometry = "half_sphere";
    Run(Shape::kSphere, *sphere_args);
  });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
