#include "atc/experiment/scan_study.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <tuple>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/common/version.h"
#include "atc/control/modes.h"
#include "atc/datasets/plan.h"
#include "atc/eval/cloud_io.h"
#include "atc/eval/fit/library_versions.h"
#include "atc/eval/milling/nominal_surface.h"
#include "atc/eval/registration/fiducial_registration.h"
#include "atc/eval/scan_volume.h"
#include "atc/eval/surface_deviation.h"
#include "atc/experiment/trial_evaluation.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

constexpr const char* kColumns[] = {"user", "mode", "geometry", "trial", "cloud", "fiducials"};
// The optional column: a manifest without it reads as before.
constexpr const char* kScanMeshColumn = "scan_mesh";

// Fewer points than this on the patch is a registration or selection failure,
// not a measurement (the simulated digitizer takes at least 1200).
constexpr int kMinPatchPoints = 20;

std::string Trim(const std::string& s) {
  std::size_t b = 0;
  std::size_t e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

std::vector<std::string> SplitCommas(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(Trim(item));
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

ScanStudyRow ParseRow(const std::vector<std::string>& f, const std::vector<int>& col,
                      const fs::path& base, const std::string& where, int line) {
  ScanStudyRow r;
  r.line = line;
  r.user = f[col[0]];
  ATC_THROW_UNLESS(!r.user.empty(), where << ": user is empty");
  try {
    r.mode = std::string(control::ToString(control::ParseMode(f[col[1]])));
  } catch (const atc::Error&) {
    ATC_THROW_UNLESS(false, where << ": mode '" << f[col[1]] << "' (expected PCM, EM, SM or SAM)");
  }
  r.geometry = f[col[2]];
  ATC_THROW_UNLESS(r.geometry == "cuboid" || r.geometry == "half_sphere",
                   where << ": geometry '" << r.geometry << "' (expected cuboid or half_sphere)");
  const std::string& t = f[col[3]];
  std::size_t used = 0;
  long value = 0;
  try {
    value = std::stol(t, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  ATC_THROW_UNLESS(used == t.size() && used > 0 && value >= 1 && value <= 1000000,
                   where << ": trial '" << t << "' (expected an integer >= 1)");
  r.trial = static_cast<int>(value);
  ATC_THROW_UNLESS(!f[col[4]].empty(), where << ": cloud is empty");
  r.cloud = base / f[col[4]];
  const std::string& fid = f[col[5]];
  if (!fid.empty()) {
    const auto colon = fid.find(':');
    ATC_THROW_UNLESS(colon != std::string::npos && colon > 0 && colon + 1 < fid.size(),
                     where << ": fiducials '" << fid << "' (expected NOMINAL.csv:CLOUD.csv)");
    r.fiducials = std::make_pair(base / fid.substr(0, colon), base / fid.substr(colon + 1));
  }
  if (col[6] >= 0 && !f[col[6]].empty()) r.scan_mesh = base / f[col[6]];
  return r;
}

// Column indices of the header: the six of kColumns, then scan_mesh's (-1
// when absent), then the header's field count (every row's).
std::vector<int> HeaderColumns(const std::vector<std::string>& f, const std::string& where) {
  std::vector<int> col;
  for (const char* c : kColumns) {
    const auto it = std::find(f.begin(), f.end(), c);
    ATC_THROW_UNLESS(it != f.end(), where << ": header lacks column '" << c
                                          << "' (expected user,mode,geometry,trial,cloud,"
                                             "fiducials)");
    col.push_back(static_cast<int>(it - f.begin()));
  }
  const auto mesh = std::find(f.begin(), f.end(), kScanMeshColumn);
  col.push_back(mesh == f.end() ? -1 : static_cast<int>(mesh - f.begin()));
  col.push_back(static_cast<int>(f.size()));
  return col;
}

// The patch the simulated digitizer samples, with the experiment's options.
std::unique_ptr<eval::NominalSurface> MakePatch(const std::string& geometry,
                                                const ScanStudyOptions& o) {
  if (geometry == "cuboid") {
    eval::PocketFloorOptions floor;
    floor.margin = o.floor_margin_mm;
    return std::make_unique<eval::PocketFloor>(floor);
  }
  eval::HemisphereOptions bowl;
  bowl.max_polar_angle = o.half_sphere_max_polar_deg * M_PI / 180.0;
  return std::make_unique<eval::Hemisphere>(bowl);
}

// Whether p_K lies on the patch as the digitizer reaches it: along the
// patch's normal from a patch point (vertical for the floor, radial for the
// bowl), within max_distance_mm of the nominal surface.
bool OnPatch(const std::string& geometry, const eval::NominalSurface& patch,
             const ScanStudyOptions& o, const Eigen::Vector3d& p_K) {
  if (std::abs(patch.SignedDistance(p_K)) > o.max_distance_mm) return false;
  if (geometry == "cuboid") return patch.AtXY(p_K.x(), p_K.y()).has_value();
  const auto& h = static_cast<const eval::Hemisphere&>(patch).options();
  const Eigen::Vector3d v = p_K - h.centre_K;
  const double r = v.norm();
  return r > 0 && std::acos(std::clamp(-v.z() / r, -1.0, 1.0)) <= h.max_polar_angle;
}

// The plan surfaces the scan meshes are integrated against, one AABB tree per
// geometry, built when a row first needs it.
class PlanSurfaces {
 public:
  const eval::SignedSurfaceDistance& Get(const std::string& geometry) {
    auto it = plans_.find(geometry);
    if (it == plans_.end()) {
      it = plans_
               .emplace(geometry, eval::SignedSurfaceDistance(ScanStudyPlanMesh(geometry),
                                                              PlanName(geometry)))
               .first;
    }
    return it->second;
  }
  static std::string PlanName(const std::string& geometry) {
    return "the " + geometry + " plan surface (ScanStudyPlanMesh)";
  }

 private:
  std::map<std::string, eval::SignedSurfaceDistance> plans_;
};

// The volumes of the row's scan mesh against its plan, the mesh mapped into K
// by the cloud's X_KS: "overcut_volume_mm3", "undercut_volume_mm3" and
// "scan_volume" with the fields of `atc eval volume`'s output but its
// "registration" (the trial's) and "conventions" (the study's).
// @throws atc::Error naming the mesh (the caller adds the manifest line).
json ScanMeshVolumes(const ScanStudyRow& row, const geometry::RigidTransform& X_KS,
                     const ScanStudyOptions& o, PlanSurfaces* plans) {
  const std::string name = row.scan_mesh.string();
  geometry::MeshLoadOptions load;
  load.scale_to_mm = o.unit == "m" ? 1000.0 : 1.0;
  geometry::TriangleMesh scan = geometry::LoadMesh(row.scan_mesh, load).mesh;
  eval::ValidateScanMesh(scan, name);
  const eval::SignedSurfaceDistance& plan = plans->Get(row.geometry);
  eval::CheckScanMeshUnits(scan, name, plan.mesh(), plan.source_name());
  scan.Transform(X_KS);
  eval::ScanVolumeOptions vo;
  vo.max_distance_mm = o.max_distance_mm;
  vo.Validate();
  const eval::ScanVolumeResult v = eval::ComputeScanVolumes(plan, scan, vo, name);
  json scan_volume{{"scan", name}, {"nominal", PlanSurfaces::PlanName(row.geometry)}};
  scan_volume.update(eval::ScanVolumeJson(v, vo));
  return json{{"overcut_volume_mm3", v.overcut_volume_mm3},
              {"undercut_volume_mm3", v.undercut_volume_mm3},
              {"scan_volume", std::move(scan_volume)}};
}

struct EvaluatedRow {
  json trial;
  std::string dir;
  std::string deviations_csv;
  std::string map_csv;
};

// @throws atc::Error naming the cloud or fiducial file (the caller adds the
// manifest line).
EvaluatedRow EvaluateRow(const ScanStudyRow& row, int k, const ScanStudyOptions& o,
                         PlanSurfaces* plans) {
  const std::string cloud_name = row.cloud.string();
  eval::CloudReadOptions read;
  read.unit = eval::ParseLengthUnit(o.unit);
  const eval::PointCloud cloud = eval::ReadPointCloud(row.cloud, read);
  geometry::RigidTransform X_KS;
  json reg{{"method", "none"}, {"fre_mm", nullptr}};
  if (row.fiducials) {
    const std::string nominal = row.fiducials->first.string();
    const std::string scanned = row.fiducials->second.string();
    const auto fid =
        eval::registration::RegisterFiducialFiles(row.fiducials->first, row.fiducials->second);
    X_KS = fid.X_KS;
    reg = json{{"method", "fiducials"},
               {"fre_mm", fid.fre_mm},
               {"max_residual_mm", fid.max_residual_mm},
               {"nominal", nominal},
               {"cloud", scanned}};
  }
  reg["X_KS"] = eval::registration::TransformJson(X_KS);
  const auto patch = MakePatch(row.geometry, o);
  std::vector<Eigen::Vector3d> kept;
  for (Eigen::Index i = 0; i < cloud.points_mm.cols(); ++i) {
    const Eigen::Vector3d p_K = X_KS * Eigen::Vector3d(cloud.points_mm.col(i));
    if (OnPatch(row.geometry, *patch, o, p_K)) kept.push_back(p_K);
  }
  ATC_THROW_UNLESS(static_cast<int>(kept.size()) >= kMinPatchPoints,
                   cloud_name << ": only " << kept.size() << " of " << cloud.points_mm.cols()
                              << " points lie within " << o.max_distance_mm << " mm of the "
                              << row.geometry << " patch (at least " << kMinPatchPoints
                              << "): wrong fiducials, unit or geometry?");
  Eigen::Matrix3Xd pts(3, static_cast<Eigen::Index>(kept.size()));
  for (std::size_t i = 0; i < kept.size(); ++i) pts.col(static_cast<Eigen::Index>(i)) = kept[i];
  const CloudEvaluation ev = EvaluateCloud(row.geometry, pts);
  EvaluatedRow out;
  out.dir = "trials/" + row.geometry + "_" + row.mode + "_" + std::to_string(k);
  out.deviations_csv = "x_mm,y_mm,z_mm,d_mm\n";
  out.map_csv = "x_mm,y_mm,d_mm\n";
  char buf[160];
  for (std::size_t i = 0; i < kept.size(); ++i) {
    const Eigen::Vector3d& p = kept[i];
    std::snprintf(buf, sizeof(buf), "%.9g,%.9g,%.9g,%.9g\n", p.x(), p.y(), p.z(), ev.d_mm[i]);
    out.deviations_csv += buf;
    std::snprintf(buf, sizeof(buf), "%.9g,%.9g,%.9g\n", p.x(), p.y(), patch->SignedDistance(p));
    out.map_csv += buf;
  }
  out.trial = DigitizedTrialJson(row.geometry, k, row.mode, row.user, ev.stats, ev.pv_minzone_mm,
                                 json::parse(ev.model_json));
  out.trial.update(json{{"files",
                         {{"deviations_csv", out.dir + "/deviations.csv"},
                          {"deviation_map_csv", out.dir + "/deviation_map.csv"},
                          {"cloud_pcd", nullptr}}},
                        {"fit",
                         {{"converged", ev.fit.converged},
                          {"termination", ev.fit.termination},
                          {"iterations", ev.fit.iterations},
                          {"message", ev.fit.message}}},
                        {"user", row.user},
                        {"user_trial", row.trial},
                        {"manifest_line", row.line},
                        {"cloud", cloud_name},
                        {"registration", reg},
                        {"selection",
                         {{"points_read", cloud.points_mm.cols()},
                          {"points_on_patch", kept.size()},
                          {"max_distance_mm", o.max_distance_mm}}}});
  // No mesh: no volume fields (not computed), and the trial reads as before.
  if (!row.scan_mesh.empty()) out.trial.update(ScanMeshVolumes(row, X_KS, o, plans));
  return out;
}

}  // namespace

std::vector<ScanStudyRow> ReadScanManifest(const fs::path& manifest) {
  const std::string text = ReadFileToString(manifest);
  const std::string name = manifest.string();
  const fs::path base = manifest.parent_path();
  std::vector<ScanStudyRow> rows;
  std::vector<int> col;
  std::stringstream ss(text);
  std::string raw;
  int line = 0;
  std::map<std::tuple<std::string, std::string, std::string, int>, int> seen;
  while (std::getline(ss, raw)) {
    ++line;
    const std::string l = Trim(raw);
    if (l.empty() || l[0] == '#') continue;
    const std::vector<std::string> f = SplitCommas(l);
    const std::string where = name + ":" + std::to_string(line);
    if (col.empty()) {
      col = HeaderColumns(f, where);
      continue;
    }
    ATC_THROW_UNLESS(static_cast<int>(f.size()) == col.back(),
                     where << ": " << f.size() << " fields, the header has " << col.back());
    ScanStudyRow r = ParseRow(f, col, base, where, line);
    const auto key = std::make_tuple(r.user, r.mode, r.geometry, r.trial);
    const auto [it, fresh] = seen.emplace(key, line);
    ATC_THROW_UNLESS(fresh, where << ": user " << r.user << ", mode " << r.mode << ", "
                                  << r.geometry << ", trial " << r.trial
                                  << " was given already on line " << it->second);
    rows.push_back(std::move(r));
  }
  ATC_THROW_UNLESS(!rows.empty(), name << ": no rows (header user,mode,geometry,trial,cloud,"
                                          "fiducials, then one row per scanned block)");
  return rows;
}

geometry::TriangleMesh ScanStudyPlanMesh(const std::string& geometry) {
  ATC_THROW_UNLESS(geometry == "cuboid" || geometry == "half_sphere",
                   "scan study: geometry '" << geometry << "' (expected cuboid or half_sphere)");
  const datasets::Plan plan =
      datasets::ShippedPlan(geometry == "cuboid" ? "cuboid_pocket" : geometry);
  return datasets::PlanMeshNamed(plan, "constraint");
}

void ScanStudyOptions::Validate() const {
  ATC_THROW_UNLESS(std::isfinite(floor_margin_mm) && floor_margin_mm >= 0 && floor_margin_mm < 15,
                   "floor_margin_mm must be in [0, 15), got " << floor_margin_mm);
  ATC_THROW_UNLESS(
      std::isfinite(half_sphere_max_polar_deg) && half_sphere_max_polar_deg > 0 &&
          half_sphere_max_polar_deg <= 90,
      "half_sphere_max_polar_deg must be in (0, 90], got " << half_sphere_max_polar_deg);
  ATC_THROW_UNLESS(std::isfinite(max_distance_mm) && max_distance_mm > 0,
                   "max_distance_mm must be > 0, got " << max_distance_mm);
  ATC_THROW_UNLESS(unit == "mm" || unit == "m", "unit must be mm or m, got '" << unit << "'");
}

int RunScanStudy(const fs::path& manifest, const fs::path& out_dir,
                 const ScanStudyOptions& options) {
  options.Validate();
  const std::vector<ScanStudyRow> rows = ReadScanManifest(manifest);
  // (user, trial) -> the study's trial number, in order of first appearance.
  std::map<std::pair<std::string, int>, int> pair_number;
  std::vector<EvaluatedRow> evaluated;
  PlanSurfaces plans;
  for (const ScanStudyRow& r : rows) {
    const auto [it, fresh] = pair_number.emplace(std::make_pair(r.user, r.trial),
                                                 static_cast<int>(pair_number.size()) + 1);
    try {
      evaluated.push_back(EvaluateRow(r, it->second, options, &plans));
    } catch (const Error& e) {
      // The row's line first, so that a lab finds the scan in its manifest.
      ATC_THROW_UNLESS(false, manifest.string() << ":" << r.line << ": " << e.what());
    }
  }
  json j;
  j["toolkit_version"] = kVersion;
  j["git_describe"] = kGitDescribe;
  const eval::LibraryVersions v = eval::CompiledLibraryVersions();
  j["library_versions"] = {{"eigen", v.eigen},
                           {"ceres", v.ceres},
                           {"cgal", v.cgal},
                           {"pcl", v.pcl},
                           {"compiler", v.compiler}};
  j["config"] = {{"kind", "scan_study"},
                 {"manifest", manifest.string()},
                 {"floor_margin_mm", options.floor_margin_mm},
                 {"half_sphere_max_polar_deg", options.half_sphere_max_polar_deg},
                 {"max_distance_mm", options.max_distance_mm},
                 {"unit", options.unit}};
  j["trials"] = json::array();
  for (const EvaluatedRow& e : evaluated) {
    WriteFileAtomically(out_dir / e.dir / "deviations.csv", e.deviations_csv);
    WriteFileAtomically(out_dir / e.dir / "deviation_map.csv", e.map_csv);
    j["trials"].push_back(e.trial);
  }
  WriteFileAtomically(out_dir / "results.json", j.dump(2) + "\n");
  return static_cast<int>(evaluated.size());
}

}  // namespace atc::experiment
