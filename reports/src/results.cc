#include "atc/reports/results.h"

#include <utility>

#include "atc/common/file_io.h"

namespace atc::reports {
namespace {

TrialResult ToTrial(eval::ResultsTrialRecord&& r) {
  TrialResult t;
  t.index = r.index;
  t.geometry = std::move(r.key.geometry);
  t.trial = r.key.trial;
  t.mode = std::move(r.key.mode);
  t.operator_name = std::move(r.operator_name);
  t.seed = r.key.seed;
  t.n = r.n;
  t.rms_mm = r.rms_mm;
  t.var_mm2 = r.var_mm2;
  t.min_mm = r.min_mm;
  t.max_mm = r.max_mm;
  t.mean_mm = r.mean_mm;
  t.pv_minzone_mm = r.pv_minzone_mm;
  t.milling_time_s = r.milling_time_s;
  t.overcut_volume_mm3 = r.overcut_volume_mm3;
  t.undercut_volume_mm3 = r.undercut_volume_mm3;
  t.model_json = std::move(r.model_json);
  t.files = {std::move(r.files.deviations_csv), std::move(r.files.deviation_map_csv),
             std::move(r.files.mesh_ply), std::move(r.files.cloud_pcd)};
  if (r.fit) t.fit = TrialFit{r.fit->converged, std::move(r.fit->termination), r.fit->iterations};
  for (eval::ResultsCutPlaneRecord& c : r.cut_planes) {
    t.cut_planes.push_back(
        {std::move(c.name), c.n, c.rms_mm, c.pv_mm, c.position_error_mm, c.angle_error_deg});
  }
  return t;
}

}  // namespace

std::vector<const TrialResult*> RunResults::Trials(std::string_view geometry) const {
  std::vector<const TrialResult*> out;
  for (const auto& t : trials) {
    if (t.geometry == geometry) out.push_back(&t);
  }
  return out;
}

std::vector<std::string> RunResults::Geometries() const {
  std::vector<std::string> out;
  for (const auto& t : trials) {
    bool seen = false;
    for (const auto& g : out) seen = seen || g == t.geometry;
    if (!seen) out.push_back(t.geometry);
  }
  return out;
}

RunResults ParseRunResults(std::string_view json_text, const std::string& source_name) {
  eval::ResultsFile file = eval::ParseResultsFile(json_text, source_name);
  RunResults run;
  run.source = std::move(file.source);
  run.toolkit_version = std::move(file.toolkit_version);
  run.git_describe = std::move(file.git_describe);
  run.config_json = std::move(file.config_json);
  run.config_seed = file.config_seed;
  for (eval::ResultsTrialRecord& r : file.trials) run.trials.push_back(ToTrial(std::move(r)));
  return run;
}

RunResults LoadRunResults(const std::filesystem::path& path) {
  return ParseRunResults(ReadFileToString(path), path.string());
}

}  // namespace atc::reports
