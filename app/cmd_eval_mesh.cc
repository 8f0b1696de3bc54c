// `atc eval mesh`: signed deviation of digitised clouds from the planned
// surface, after registering each cloud to the plan (docs/eval-mesh.md).
//
//   atc eval mesh NOMINAL CLOUD... [--fiducials NOMINAL.csv:CLOUD.csv]... [--icp]
//       [--region NAME]... [--box NAME:X0,Y0,Z0,X1,Y1,Z1]... [--max-distance-mm D]
//       [--json] [--out DIR] [--unit mm|m]
//
// Failed work (unreadable file, degenerate fiducials, ICP that does not
// converge, an empty region, units off by 1000) throws atc::Error naming the
// file: main prints one line and exits 1.
#include "cmd_eval_mesh.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/eval/cloud_io.h"
#include "atc/eval/registration/fiducial_registration.h"
#include "atc/eval/registration/icp_registration.h"
#include "atc/eval/surface_deviation.h"
#include "atc/geometry/triangle_mesh.h"

#include "eval_support.h"

namespace atc::app {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

struct MeshArgs {
  std::string nominal;
  std::vector<std::string> clouds;
  std::vector<std::string> fiducials;
  bool icp{false};
  std::vector<std::string> regions;
  std::vector<std::string> boxes;
  double max_distance_mm{2.0};
  std::vector<double> up{0, 0, 1};
  bool json{false};
  std::string out_dir;
  std::string unit{"mm"};
};

constexpr const char* kConventions =
    "d = signed distance to the exact closest point of NOMINAL, positive on the side the "
    "triangle normals point to (free side: material left, undercut), negative inside the "
    "material (overcut); overcut_max_mm = max(0, -min), undercut_max_mm = max(0, max); "
    "overcut_fraction = share of points with d < 0; percentiles interpolate linearly; outliers "
    "(|d| > max_distance_mm) are excluded from every statistic; X_KS maps cloud frame S to "
    "plan frame K, 4x4 row-major";

json SummaryJson(const eval::DeviationSummary& s) {
  return json{{"n", s.n},
              {"rms_mm", s.rms_mm},
              {"mean_mm", s.mean_mm},
              {"min_mm", s.min_mm},
              {"max_mm", s.max_mm},
              {"p05_mm", s.p05_mm},
              {"p95_mm", s.p95_mm},
              {"overcut_max_mm", s.overcut_max_mm},
              {"undercut_max_mm", s.undercut_max_mm},
              {"overcut_fraction", s.overcut_fraction}};
}

// "NAME:X0,Y0,Z0,X1,Y1,Z1" in the plan frame, mm.
eval::BoxRegion ParseBox(const std::string& text) {
  const auto colon = text.find(':');
  ATC_THROW_UNLESS(colon != std::string::npos && colon > 0,
                   "--box " << text << ": expected NAME:X0,Y0,Z0,X1,Y1,Z1");
  eval::BoxRegion box;
  box.name = text.substr(0, colon);
  std::vector<double> v;
  std::stringstream ss(text.substr(colon + 1));
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    ATC_THROW_UNLESS(used == item.size() && used > 0 && std::isfinite(x),
                     "--box " << text << ": '" << item << "' is not a number");
    v.push_back(x);
  }
  ATC_THROW_UNLESS(v.size() == 6, "--box " << text << ": expected 6 numbers, got " << v.size());
  box.min_K = Eigen::Vector3d(v[0], v[1], v[2]);
  box.max_K = Eigen::Vector3d(v[3], v[4], v[5]);
  return box;
}

// Diagonal of the bounding box of the columns.
double Extent(const Eigen::Matrix3Xd& p) {
  // Column by column: GCC 12 reports a false maybe-uninitialized on rowwise().
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (Eigen::Index i = 0; i < p.cols(); ++i) {
    lo = lo.cwiseMin(Eigen::Vector3d(p.col(i)));
    hi = hi.cwiseMax(Eigen::Vector3d(p.col(i)));
  }
  return p.cols() == 0 ? 0.0 : (hi - lo).norm();
}

// A cloud whose extent differs from the nominal's by a factor of 100 or more
// is in the wrong unit (m read as mm or the reverse), not a milled block.
void CheckUnits(const Eigen::Matrix3Xd& cloud, const std::string& file, double mesh_extent,
                const std::string& nominal) {
  const double e = Extent(cloud);
  const double ratio = e / mesh_extent;
  ATC_THROW_UNLESS(ratio > 0.01 && ratio < 100,
                   file << ": the cloud spans " << e << " mm but " << nominal << " spans "
                        << mesh_extent << " mm (ratio " << ratio
                        << "): units off by 1000? (--unit says the cloud's unit)");
}

struct CloudOutcome {
  json object;
  std::string file;
  eval::SurfaceDeviationResult deviation;
};

CloudOutcome EvaluateCloud(const MeshArgs& args, const std::string& file,
                           const std::string* fiducial_pair,
                           const eval::SignedSurfaceDistance& surface,
                           const eval::FaceRegions& regions,
                           const eval::SurfaceDeviationOptions& dev_options) {
  eval::CloudReadOptions read_options;
  read_options.unit = eval::ParseLengthUnit(args.unit);
  const eval::PointCloud cloud = eval::ReadPointCloud(file, read_options);
  Eigen::Matrix3Xd vertices(3, static_cast<Eigen::Index>(surface.mesh().vertices.size()));
  for (Eigen::Index i = 0; i < vertices.cols(); ++i) {
    vertices.col(i) = surface.mesh().vertices[static_cast<std::size_t>(i)];
  }
  CheckUnits(cloud.points_mm, file, Extent(vertices), args.nominal);
  json reg{{"method", "none"}, {"fre_mm", nullptr}, {"icp_rms_mm", nullptr}};
  geometry::RigidTransform X_KS;
  std::string method;
  if (fiducial_pair != nullptr) {
    FiducialStep fid = RegisterFiducialPair(*fiducial_pair, "cloud");
    X_KS = fid.registration.X_KS;
    method = "fiducials";
    reg["fre_mm"] = fid.registration.fre_mm;
    reg["fiducials"] = std::move(fid.fiducials);
  }
  if (args.icp) {
    std::vector<bool> face_used;
    if (!args.regions.empty()) {
      face_used.assign(surface.mesh().num_triangles(), false);
      for (std::size_t f = 0; f < face_used.size(); ++f) {
        const std::string& name = regions.names[static_cast<std::size_t>(regions.face_region[f])];
        face_used[f] =
            std::find(args.regions.begin(), args.regions.end(), name) != args.regions.end();
      }
    }
    eval::registration::IcpOptions icp_options;
    icp_options.max_distance_mm = args.max_distance_mm;
    const auto icp = eval::registration::RefineByIcp(surface, cloud.points_mm, X_KS, face_used,
                                                     icp_options, file);
    ATC_THROW_UNLESS(icp.converged, icp.message);
    X_KS = icp.X_KS;
    method = method.empty() ? "icp" : method + "+icp";
    reg["icp_rms_mm"] = icp.rms_mm;
    reg["icp_converged"] = icp.converged;
    reg["icp_iterations"] = icp.iterations;
    reg["icp_points"] = icp.points_used;
  }
  reg["method"] = method.empty() ? "none" : method;
  reg["X_KS"] = eval::registration::TransformJson(X_KS);

  Eigen::Matrix3Xd p_K(3, cloud.points_mm.cols());
  for (Eigen::Index i = 0; i < p_K.cols(); ++i)
    p_K.col(i) = X_KS * Eigen::Vector3d(cloud.points_mm.col(i));
  CloudOutcome out;
  out.file = file;
  out.deviation = eval::ComputeSurfaceDeviation(surface, regions, p_K, dev_options, file);
  for (const std::string& name : args.regions) {
    ATC_THROW_UNLESS(out.deviation.regions.count(name) != 0,
                     file << ": region '" << name << "' holds no point within "
                          << args.max_distance_mm << " mm of " << args.nominal);
  }
  json regions_json = json::object();
  for (const auto& [name, s] : out.deviation.regions) regions_json[name] = SummaryJson(s);
  out.object = json{{"file", file},
                    {"nominal", args.nominal},
                    {"n", out.deviation.overall.n},
                    {"points_read", cloud.points_mm.cols()},
                    {"outliers", json{{"count", out.deviation.outliers},
                                      {"max_distance_mm", args.max_distance_mm}}},
                    {"registration", reg},
                    {"deviation", SummaryJson(out.deviation.overall)},
                    {"regions", regions_json},
                    {"empty_regions", out.deviation.empty_regions},
                    {"conventions", kConventions}};
  if (!args.out_dir.empty()) {
    const std::string name = fs::path(file).stem().string() + "_deviations.csv";
    eval::WriteCloudCsv(fs::path(args.out_dir) / name, p_K, out.deviation.deviations_mm, "d");
    out.object["deviations_csv"] = name;
  }
  return out;
}

void PrintText(const std::vector<CloudOutcome>& rows) {
  std::cout << "# mesh: " << kConventions << "\n";
  char buf[512];
  std::snprintf(buf, sizeof(buf), "%-24s %-10s %7s %9s %9s %9s %9s %9s %9s %8s\n", "cloud",
                "region", "n", "rms_mm", "mean_mm", "min_mm", "max_mm", "p05_mm", "p95_mm",
                "overcut");
  std::cout << buf;
  auto line = [&](const std::string& file, const std::string& region,
                  const eval::DeviationSummary& s) {
    std::snprintf(buf, sizeof(buf),
                  "%-24s %-10s %7zu %9.4f %9.4f %9.4f %9.4f %9.4f %9.4f %7.1f%%\n", file.c_str(),
                  region.c_str(), s.n, s.rms_mm, s.mean_mm, s.min_mm, s.max_mm, s.p05_mm, s.p95_mm,
                  100 * s.overcut_fraction);
    std::cout << buf;
  };
  for (const auto& r : rows) {
    line(r.file, "all", r.deviation.overall);
    for (const auto& [name, s] : r.deviation.regions) line(r.file, name, s);
    const json& reg = r.object["registration"];
    std::cout << r.file << ": registration " << reg["method"].get<std::string>();
    if (!reg["fre_mm"].is_null()) std::cout << ", FRE " << reg["fre_mm"].get<double>() << " mm";
    if (!reg["icp_rms_mm"].is_null()) {
      std::cout << ", ICP RMS " << reg["icp_rms_mm"].get<double>() << " mm";
    }
    std::cout << "; outliers " << r.deviation.outliers << "\n";
  }
}

void Run(const MeshArgs& args) {
  if (!args.fiducials.empty()) {
    ATC_THROW_UNLESS(args.fiducials.size() == args.clouds.size(),
                     "--fiducials given " << args.fiducials.size() << " times for "
                                          << args.clouds.size()
                                          << " clouds; give one NOMINAL.csv:CLOUD.csv per cloud");
    for (const std::string& f : args.fiducials) SplitFiducialPair(f, "cloud");
  }
  const Eigen::Vector3d up(args.up[0], args.up[1], args.up[2]);
  eval::RegionRuleOptions rule;
  rule.up_K = up;
  eval::SurfaceDeviationOptions dev_options;
  dev_options.max_distance_mm = args.max_distance_mm;
  for (const std::string& b : args.boxes) dev_options.boxes.push_back(ParseBox(b));
  dev_options.Validate();
  geometry::LoadedMesh loaded = geometry::LoadMesh(args.nominal);
  const eval::FaceRegions regions = eval::ClassifyFaceRegions(loaded.mesh, rule);
  const eval::SignedSurfaceDistance surface(std::move(loaded.mesh), args.nominal);
  for (const std::string& name : args.regions) {
    const bool known =
        std::find(regions.names.begin(), regions.names.end(), name) != regions.names.end() ||
        std::any_of(dev_options.boxes.begin(), dev_options.boxes.end(),
                    [&](const eval::BoxRegion& b) { return b.name == name; });
    std::string have;
    for (const auto& n : regions.names) have += (have.empty() ? "" : ", ") + n;
    ATC_THROW_UNLESS(known, args.nominal << ": no region '" << name << "' (the plan has: " << have
                                         << "; or define it with --box)");
  }
  std::vector<CloudOutcome> rows;
  std::set<std::string> stems;
  for (std::size_t k = 0; k < args.clouds.size(); ++k) {
    const std::string* pair = args.fiducials.empty() ? nullptr : &args.fiducials[k];
    rows.push_back(EvaluateCloud(args, args.clouds[k], pair, surface, regions, dev_options));
    ATC_THROW_UNLESS(args.out_dir.empty() || stems.insert(fs::path(args.clouds[k]).stem()).second,
                     args.clouds[k] << ": another cloud has the same name; --out would overwrite "
                                       "its deviations");
  }
  json all = json::array();
  for (const auto& r : rows) all.push_back(r.object);
  if (!args.out_dir.empty()) {
    WriteFileAtomically(fs::path(args.out_dir) / "summary.json", all.dump(2) + "\n");
  }
  if (args.json) {
    std::cout << (rows.size() == 1 ? rows.front().object : all).dump(2) << "\n";
  } else {
    PrintText(rows);
  }
}

}  // namespace

void AddEvalMeshCommand(CLI::App& eval) {
  auto a = std::make_shared<MeshArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "mesh", "Signed deviation of registered clouds from the planned mesh (overcut < 0)");
  cmd->add_option("nominal", a->nominal, "Planned surface mesh (.stl, .ply, .obj, .off), mm")
      ->required();
  cmd->add_option("clouds", a->clouds, "Point clouds (.pcd, .ply, .csv, .txt, .xyz, .asc)")
      ->required();
  cmd->add_option("--fiducials", a->fiducials,
                  "NOMINAL.csv:CLOUD.csv paired fiducials (x_mm,y_mm,z_mm), one per cloud");
  cmd->add_flag("--icp", a->icp, "Refine the registration by point-to-plane ICP on the mesh");
  cmd->add_option("--region", a->regions,
                  "Region (floor, walls, bowl, top, or a --box) for ICP; must not be empty");
  cmd->add_option("--box", a->boxes, "Extra region NAME:X0,Y0,Z0,X1,Y1,Z1 (plan frame, mm)");
  cmd->add_option("--max-distance-mm", a->max_distance_mm,
                  "Points farther from the mesh are outliers (counted, excluded)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--up", a->up, "Plan's up axis X Y Z (region rule)")->expected(3);
  cmd->add_flag("--json", a->json, "Print JSON (one object per cloud, an array for several)");
  cmd->add_option("--out", a->out_dir,
                  "Write <stem>_deviations.csv (x,y,z in the plan frame, d) and summary.json");
  cmd->add_option("--unit", a->unit, "Unit of the cloud coordinates")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  cmd->callback([a] { Run(*a); });
}

}  // namespace atc::app
