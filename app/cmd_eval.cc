// `atc eval plane|sphere`: least-squares fits and deviation statistics of
// digitised clouds, as in the paper's Tables 1 (regression plane) and 2
// (sphere with the CAD radius, centre fitted).
//
//   atc eval plane CLOUD... [--json] [--out DIR] [--unit mm|m] [--skip-nan]
//   atc eval sphere CLOUD... --radius-mm R [--free-radius] [--json] [--out DIR] ...
//
// Failed work (unreadable cloud, degenerate data, a fit that does not
// converge) throws atc::Error: main prints one line and exits 1.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/eval/cloud_io.h"
#include "atc/eval/fit/plane_fit.h"
#include "atc/eval/fit/sphere_fit.h"

#include "cmd_eval_mesh.h"
#include "command.h"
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
  std::string out_dir;
  std::string unit{"mm"};
  bool skip_nan{false};
  double radius_mm{std::numeric_limits<double>::quiet_NaN()};
  bool free_radius{false};
  std::vector<double> outward;
  std::string robust{"none"};
  double robust_scale_mm{0.5};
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
         {"radius_cad_mm", radius_cad_mm},
         {"sigma_hat_mm", Num(r.sigma_hat_mm)},
         {"termination", std::string(eval::ToString(r.summary.termination))},
         {"iterations", r.summary.iterations}};
  if (r.min_zone) j["minzone_center_mm"] = Vec(r.min_zone->center_mm);
  return j;
}

// One result row for the table and the JSON.
struct CloudResult {
  std::string file;
  json object;
  eval::DeviationStats stats;
  std::optional<double> pv_minzone;
  std::string model;  // One-line model description for the table.
  std::optional<json> robust;
};

// "<stem>_residuals.csv", made unique when two clouds share a stem.
std::string ResidualName(const std::string& cloud, std::set<std::string>* used) {
  const std::string stem = fs::path(cloud).stem().string();
  std::string name = stem + "_residuals.csv";
  for (int k = 2; used->count(name) != 0; ++k) {
    name = stem + "_" + std::to_string(k) + "_residuals.csv";
  }
  used->insert(name);
  return name;
}

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return "-";
  if (std::abs(v) < 0.5 * std::pow(10.0, -digits)) v = 0;  // No "-0.0000".
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

void PrintTable(Shape shape, const std::vector<CloudResult>& rows) {
  std::cout << (shape == Shape::kPlane ? "# plane: " : "# sphere: ")
            << (shape == Shape::kPlane ? kPlaneConventions : kSphereConventions) << "\n";
  std::size_t width = 5;
  for (const auto& r : rows) width = std::max(width, r.file.size());
  char buf[512];
  std::snprintf(buf, sizeof(buf), "%-*s %7s %9s %9s %9s %9s %9s %9s %9s\n", static_cast<int>(width),
                "cloud", "n", "rms_mm", "var_mm2", "max_mm", "min_mm", "mean_mm", "pv_mm",
                "pv_mz_mm");
  std::cout << buf;
  for (const auto& r : rows) {
    const auto& s = r.stats;
    std::snprintf(buf, sizeof(buf), "%-*s %7zu %9s %9s %9s %9s %9s %9s %9s\n",
                  static_cast<int>(width), r.file.c_str(), s.n, Fixed(s.rms, 4).c_str(),
                  Fixed(s.var, 5).c_str(), Fixed(s.max, 4).c_str(), Fixed(s.min, 4).c_str(),
                  Fixed(s.mean, 4).c_str(), Fixed(s.pv, 4).c_str(),
                  Fixed(r.pv_minzone.value_or(std::nan("")), 4).c_str());
    std::cout << buf;
  }
  std::cout << "# model (value +- standard uncertainty)\n";
  for (const auto& r : rows) std::cout << r.file << ": " << r.model << "\n";
  bool any_robust = false;
  for (const auto& r : rows) any_robust = any_robust || r.robust.has_value();
  if (any_robust) {
    std::cout << "# robust refit (reported separately; the table above is plain L2)\n";
    for (const auto& r : rows) {
      if (!r.robust) continue;
      const json& j = *r.robust;
      std::cout << r.file << ": loss " << j["loss"].get<std::string>() << " (scale "
                << j["loss_scale_mm"].get<double>() << " mm): rms "
                << Fixed(j["rms_mm"].get<double>(), 4) << " mm, max "
                << Fixed(j["max_mm"].get<double>(), 4) << ", min "
                << Fixed(j["min_mm"].get<double>(), 4) << "\n";
    }
  }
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
                "centre (%.6f +- %.1e, %.6f +- %.1e, %.6f +- %.1e) mm, radius %.6f %s",
                r.sphere.center_mm.x(), r.center_sigma_mm.x(), r.sphere.center_mm.y(),
                r.center_sigma_mm.y(), r.sphere.center_mm.z(), r.center_sigma_mm.z(),
                r.sphere.radius_mm, r.radius_fixed ? "mm (given)" : "mm (fitted)");
  std::string s = buf;
  if (!r.radius_fixed) s += " +- " + Fixed(r.radius_sigma_mm, 6) + " mm";
  return s;
}

void Run(Shape shape, const EvalArgs& args) {
  // Ceres logs through glog (e.g. a rank-deficient covariance, which the fit
  // already reports in its summary); keep stderr to our one-line errors.
  FLAGS_minloglevel = google::GLOG_FATAL;
  eval::CloudReadOptions read_options;
  read_options.unit = eval::ParseLengthUnit(args.unit);
  read_options.skip_non_finite = args.skip_nan;
  const eval::RobustLoss robust = eval::ParseRobustLoss(args.robust);

  eval::PlaneFitOptions plane_options;
  if (!args.outward.empty()) {
    plane_options.outward_hint = Eigen::Vector3d(args.outward[0], args.outward[1], args.outward[2]);
  }
  eval::SphereFitOptions sphere_options;
  plane_options.Validate();
  sphere_options.Validate();

  std::vector<CloudResult> rows;
  std::set<std::string> used_names;
  for (const std::string& file : args.clouds) {
    const eval::PointCloud cloud = eval::ReadPointCloud(file, read_options);
    if (!cloud.skipped.empty()) {
      std::string where;
      for (std::size_t k = 0; k < cloud.skipped.size() && k < 5; ++k) {
        where += (k ? ", " : "") + cloud.skipped[k];
      }
      if (cloud.skipped.size() > 5) where += ", ...";
      std::fprintf(stderr, "atc: warning: %s: skipped %zu non-finite points (%s)\n", file.c_str(),
                   cloud.skipped.size(), where.c_str());
    }
    CloudResult row;
    row.file = file;
    std::vector<double> deviations;
    json model;
    if (shape == Shape::kPlane) {
      const eval::PlaneFitResult r = eval::FitPlane(cloud.points_mm, plane_options);
      ATC_THROW_UNLESS(r.summary.IsUsable(), file << ": plane fit did not converge ("
                                                  << eval::ToString(r.summary.termination)
                                                  << "): " << r.summary.message);
      row.stats = r.stats;
      if (r.min_zone) row.pv_minzone = r.min_zone->pv_mm;
      model = PlaneModelJson(r);
      row.model = PlaneModelText(r);
      deviations = r.deviations_mm;
      if (robust != eval::RobustLoss::kNone) {
        eval::PlaneFitOptions o = plane_options;
        o.solver.loss = robust;
        o.solver.loss_scale_mm = args.robust_scale_mm;
        o.solver.compute_min_zone = false;
        const eval::PlaneFitResult rr = eval::FitPlane(cloud.points_mm, o);
        json j = StatsJson(rr.stats, std::nullopt);
        j.update(PlaneModelJson(rr));
        row.robust = j;
      }
    } else {
      const eval::SphereFitResult r =
          args.free_radius
              ? eval::FitSphereFreeRadius(cloud.points_mm, sphere_options)
              : eval::FitSphereGivenRadius(cloud.points_mm, args.radius_mm, sphere_options);
      ATC_THROW_UNLESS(r.summary.IsUsable(), file << ": sphere fit did not converge ("
                                                  << eval::ToString(r.summary.termination)
                                                  << "): " << r.summary.message);
      row.stats = r.stats;
      if (r.min_zone) row.pv_minzone = r.min_zone->pv_mm;
      model = SphereModelJson(r, args.radius_mm);
      row.model = SphereModelText(r);
      deviations = r.deviations_mm;
      if (robust != eval::RobustLoss::kNone) {
        eval::SphereFitOptions o = sphere_options;
        o.solver.loss = robust;
        o.solver.loss_scale_mm = args.robust_scale_mm;
        o.solver.compute_min_zone = false;
        const eval::SphereFitResult rr =
            args.free_radius ? eval::FitSphereFreeRadius(cloud.points_mm, o)
                             : eval::FitSphereGivenRadius(cloud.points_mm, args.radius_mm, o);
        json j = StatsJson(rr.stats, std::nullopt);
        j.update(SphereModelJson(rr, args.radius_mm));
        row.robust = j;
      }
    }
    if (row.robust) {
      (*row.robust)["loss"] = args.robust;
      (*row.robust)["loss_scale_mm"] = args.robust_scale_mm;
    }
    json obj{{"file", file},
             {"format", cloud.format},
             {"fit", shape == Shape::kPlane ? "plane" : "sphere"},
             {"skipped_non_finite", cloud.skipped.size()}};
    obj.update(StatsJson(row.stats, row.pv_minzone));
    obj.update(model);
    obj["conventions"] = shape == Shape::kPlane ? kPlaneConventions : kSphereConventions;
    if (row.robust) obj["robust"] = *row.robust;
    if (!args.out_dir.empty()) {
      const std::string name = ResidualName(file, &used_names);
      eval::WriteCloudCsv(fs::path(args.out_dir) / name, cloud.points_mm, deviations, "d");
      obj["residuals_csv"] = name;
    }
    row.object = std::move(obj);
    rows.push_back(std::move(row));
  }

  json all = json::array();
  for (const auto& r : rows) all.push_back(r.object);
  if (!args.out_dir.empty()) {
    WriteFileAtomically(fs::path(args.out_dir) / "summary.json", all.dump(2) + "\n");
  }
  if (args.json) {
    std::cout << (rows.size() == 1 ? rows.front().object : all).dump(2) << "\n";
  } else {
    PrintTable(shape, rows);
  }
}

void AddCommonOptions(CLI::App* cmd, const std::shared_ptr<EvalArgs>& a) {
  cmd->add_option("clouds", a->clouds, "Point clouds (.pcd, .ply, .csv, .txt, .xyz, .asc)")
      ->required();
  cmd->add_flag("--json", a->json, "Print JSON (one object per cloud, an array for several)");
  cmd->add_option("--out", a->out_dir,
                  "Write <stem>_residuals.csv (x,y,z,d in mm) per cloud and summary.json here");
  cmd->add_option("--unit", a->unit, "Unit of the coordinates in the files")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  cmd->add_flag("--skip-nan", a->skip_nan, "Skip (and report) points with NaN/Inf coordinates");
  cmd->add_option("--robust", a->robust,
                  "Also fit with a robust loss, reported separately (the main numbers stay L2)")
      ->check(CLI::IsMember({"none", "huber", "soft_l1", "cauchy"}))
      ->capture_default_str();
  cmd->add_option("--robust-scale-mm", a->robust_scale_mm, "Scale of the robust loss")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

void Setup(CLI::App& root) {
  CLI::App* eval = root.add_subcommand(
      "eval", "Fit planes and spheres to digitised clouds; deviation statistics (Tables 1, 2)");
  eval->require_subcommand(1);
  AddEvalMeshCommand(*eval);

  auto plane_args = std::make_shared<EvalArgs>();
  CLI::App* plane = eval->add_subcommand("plane", "Orthogonal least-squares regression plane");
  AddCommonOptions(plane, plane_args);
  plane
      ->add_option("--outward", plane_args->outward,
                   "Outward direction X Y Z: the normal is oriented along it (default: largest "
                   "component positive)")
      ->expected(3);
  plane->callback([plane_args] { Run(Shape::kPlane, *plane_args); });

  auto sphere_args = std::make_shared<EvalArgs>();
  CLI::App* sphere =
      eval->add_subcommand("sphere", "Least-squares sphere with the given (CAD) radius");
  AddCommonOptions(sphere, sphere_args);
  sphere->add_option("--radius-mm", sphere_args->radius_mm, "Radius from the CAD file, mm")
      ->required()
      ->check(CLI::PositiveNumber);
  sphere->add_flag("--free-radius", sphere_args->free_radius,
                   "Fit the radius too (radius_cad_mm is then only reported)");
  sphere->callback([sphere_args] { Run(Shape::kSphere, *sphere_args); });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
