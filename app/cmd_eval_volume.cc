// `atc eval volume`: overcut and undercut volume between a scanned surface
// mesh of a milled block and the planned surface (eval/scan_volume.h).
//
//   atc eval volume NOMINAL SCAN_MESH [--fiducials NOMINAL.csv:SCAN.csv] [--icp]
//       [--max-distance-mm D] [--max-subdivision N] [--json] [--out DIR]
//       [--unit mm|m]
//
// The result is one JSON object (stdout with --json, else one line of text;
// DIR/volume.json with --out, written atomically so that a killed run leaves
// no half file). Failed work (unreadable or empty mesh, a non-manifold scan,
// degenerate fiducials or a bad fiducial row, units off by 1000, ICP that
// does not converge, every triangle an outlier) throws atc::Error naming the
// file (and line): main prints one line and exits 1.
#include "cmd_eval_volume.h"

#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/eval/registration/fiducial_registration.h"
#include "atc/eval/registration/icp_registration.h"
#include "atc/eval/scan_volume.h"
#include "atc/eval/surface_deviation.h"
#include "atc/geometry/triangle_mesh.h"

#include "eval_support.h"

namespace atc::app {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

struct VolumeArgs {
  std::string nominal;
  std::string scan;
  std::string fiducials;
  bool icp{false};
  double max_distance_mm{2.0};
  int max_subdivision{3};
  bool json{false};
  std::string out_dir;
  std::string unit{"mm"};
};

constexpr const char* kConventions =
    "overcut = material removed inside the planned remaining material (d < 0, beyond the plan), "
    "undercut = planned removal left standing (d > 0), d the signed distance to NOMINAL "
    "(positive on the side its normals point to); volumes = integral over the scan of "
    "max(0, -d) and max(0, d) times |n_scan . n_nominal| (the area projected on the plan), "
    "exact over planar plan faces; scan triangles with a corner farther than max_distance_mm "
    "are excluded; X_KS maps the scan frame S to the plan frame K, 4x4 row-major";

// One line of text; an ostream, not a fixed buffer, so no path is cut.
void PrintText(const VolumeArgs& args, const eval::ScanVolumeResult& v, const json& reg) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(4) << args.scan << ": overcut " << v.overcut_volume_mm3
    << " mm^3, undercut " << v.undercut_volume_mm3 << " mm^3 over " << std::setprecision(3)
    << v.area_mm2 << " mm^2 of scan (" << v.projected_area_mm2 << " mm^2 projected on the plan, "
    << v.approximated_area_mm2 << " mm^2 approximated); excluded " << v.excluded_triangles
    << " triangles (" << v.excluded_area_mm2 << " mm^2) farther than " << std::defaultfloat
    << args.max_distance_mm << " mm; registration " << reg["method"].get<std::string>();
  if (!reg["fre_mm"].is_null()) o << ", FRE " << reg["fre_mm"].get<double>() << " mm";
  if (!reg["icp_rms_mm"].is_null()) o << ", ICP RMS " << reg["icp_rms_mm"].get<double>() << " mm";
  std::cout << "# volume: " << kConventions << "\n" << o.str() << "\n";
}

// Refines X_KS by point-to-plane ICP of the scan's vertices against the
// plan, as `atc eval mesh --icp` does for a cloud; adds its fields to `reg`.
// Every face of the plan takes part: the volumes integrate the whole scan
// against the whole plan, so the pose is fitted to the same surface (a
// subset would leave the reported volume of the rest out of the fit), and
// the outlier distance already keeps the fixture and the block's sides out.
geometry::RigidTransform RefineScanByIcp(const VolumeArgs& args,
                                         const eval::SignedSurfaceDistance& surface,
                                         const geometry::TriangleMesh& scan_S,
                                         const geometry::RigidTransform& X_KS_initial, json* reg) {
  Eigen::Matrix3Xd p_SQ(3, static_cast<Eigen::Index>(scan_S.vertices.size()));
  for (Eigen::Index i = 0; i < p_SQ.cols(); ++i) {
    p_SQ.col(i) = scan_S.vertices[static_cast<std::size_t>(i)];
  }
  eval::registration::IcpOptions options;
  options.max_distance_mm = args.max_distance_mm;
  const auto icp =
      eval::registration::RefineByIcp(surface, p_SQ, X_KS_initial, {}, options, args.scan);
  ATC_THROW_UNLESS(icp.converged, icp.message);
  (*reg)["icp_rms_mm"] = icp.rms_mm;
  (*reg)["icp_converged"] = icp.converged;
  (*reg)["icp_iterations"] = icp.iterations;
  (*reg)["icp_points"] = icp.points_used;
  return icp.X_KS;
}

// Maps the scan from its frame S into the plan frame K by the paired
// fiducials, then (--icp) ICP; identity without either. Returns the
// "registration" object.
json RegisterScan(const VolumeArgs& args, const eval::SignedSurfaceDistance& surface,
                  geometry::TriangleMesh* scan) {
  json reg{{"method", "none"}, {"fre_mm", nullptr}, {"icp_rms_mm", nullptr}};
  geometry::RigidTransform X_KS;
  std::string method;
  if (!args.fiducials.empty()) {
    FiducialStep fid = RegisterFiducialPair(args.fiducials, "scan");
    X_KS = fid.registration.X_KS;
    method = "fiducials";
    reg["fre_mm"] = fid.registration.fre_mm;
    reg["fiducials"] = std::move(fid.fiducials);
  }
  if (args.icp) {
    X_KS = RefineScanByIcp(args, surface, *scan, X_KS, &reg);
    method = method.empty() ? "icp" : method + "+icp";
  }
  reg["method"] = method.empty() ? "none" : method;
  scan->Transform(X_KS);
  reg["X_KS"] = eval::registration::TransformJson(X_KS);
  return reg;
}

void Run(const VolumeArgs& args) {
  eval::ScanVolumeOptions options;
  options.max_distance_mm = args.max_distance_mm;
  options.max_subdivision = args.max_subdivision;
  options.Validate();
  // Malformed: fail before loading.
  if (!args.fiducials.empty()) SplitFiducialPair(args.fiducials, "scan");
  const eval::SignedSurfaceDistance surface(geometry::LoadMesh(args.nominal).mesh, args.nominal);
  geometry::MeshLoadOptions scan_options;
  scan_options.scale_to_mm = args.unit == "m" ? 1000.0 : 1.0;
  geometry::TriangleMesh scan = geometry::LoadMesh(args.scan, scan_options).mesh;
  eval::ValidateScanMesh(scan, args.scan);
  // Before any registration: ICP from a scale 1000 off would fail with a
  // misleading reason (too few points) or not at all.
  eval::CheckScanMeshUnits(scan, args.scan, surface.mesh(), args.nominal);
  const json reg = RegisterScan(args, surface, &scan);
  const eval::ScanVolumeResult v = eval::ComputeScanVolumes(surface, scan, options, args.scan);
  json out{{"scan", args.scan}, {"nominal", args.nominal}};
  out.update(eval::ScanVolumeJson(v, options));
  out["registration"] = reg;
  out["conventions"] = kConventions;
  if (!args.out_dir.empty()) {
    WriteFileAtomically(fs::path(args.out_dir) / "volume.json", out.dump(2) + "\n");
  }
  if (args.json) {
    std::cout << out.dump(2) << "\n";
  } else {
    PrintText(args, v, reg);
  }
}

}  // namespace

void AddEvalVolumeCommand(CLI::App& eval) {
  auto a = std::make_shared<VolumeArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "volume", "Overcut and undercut volume (mm^3) of a scanned surface mesh against the plan");
  cmd->add_option("nominal", a->nominal, "Planned surface mesh (.stl, .ply, .obj, .off), mm")
      ->required();
  cmd->add_option("scan_mesh", a->scan, "Scanned surface mesh of the milled block")->required();
  cmd->add_option("--fiducials", a->fiducials,
                  "NOMINAL.csv:SCAN.csv paired fiducials (x_mm,y_mm,z_mm) registering the scan");
  cmd->add_flag("--icp", a->icp,
                "Refine the registration by point-to-plane ICP of the scan's vertices on the plan");
  cmd->add_option("--max-distance-mm", a->max_distance_mm,
                  "Scan triangles with a corner farther from the plan are outliers (excluded)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--max-subdivision", a->max_subdivision,
                  "Subdivision levels for triangles over creases of the plan")
      ->check(CLI::Range(0, 8))
      ->capture_default_str();
  cmd->add_flag("--json", a->json, "Print JSON");
  cmd->add_option("--out", a->out_dir, "Also write DIR/volume.json (atomically)");
  cmd->add_option("--unit", a->unit, "Unit of the scan mesh coordinates")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  cmd->callback([a] { Run(*a); });
}

}  // namespace atc::app
