#include "atc/reports/results.h"

#include <cstdint>
#include <limits>
#include <set>
#include <tuple>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"
#include "atc/reports/modes.h"

namespace atc::reports {
namespace {

using json = nlohmann::json;

constexpr std::int64_t kNoUpperBound = std::numeric_limits<std::int64_t>::max();

std::optional<double> OptionalNumber(const JsonFields& f, const char* key,
                                     const FieldRange& range) {
  if (!f.HasValue(key)) return std::nullopt;  // Absent or null: not computed.
  return f.Number(key, range);
}

// A file path, or "" when absent or null.
std::string OptionalPath(const JsonFields& files, const char* key) {
  if (!files.HasValue(key)) return {};
  const json& v = files.Value(key);
  if (!v.is_string()) files.Expected(key, "a path string or null", v);
  return v.get<std::string>();
}

std::optional<JsonFields> OptionalObject(const JsonFields& f, const char* key) {
  if (!f.HasValue(key)) return std::nullopt;
  return f.Object(key);
}

TrialFit ParseFit(const JsonFields& f) {
  TrialFit fit;
  fit.converged = f.Bool("converged");
  fit.termination = f.String("termination", "");
  fit.iterations = f.Integer("iterations", 0, 0, kNoUpperBound);
  return fit;
}

TrialCutPlane ParseCutPlane(const JsonFields& c) {
  TrialCutPlane p;
  p.name = c.String("name");
  p.n = c.Integer("n", 0, kNoUpperBound);
  p.rms_mm = c.Number("rms_mm", FieldRange::AtLeast(0));
  p.pv_mm = c.Number("pv_mm", FieldRange::AtLeast(0));
  p.position_error_mm = c.Number("position_error_mm", FieldRange::Any());
  p.angle_error_deg = c.Number("angle_error_deg", FieldRange::AtLeast(0));
  return p;
}

// One of kReportModes ("expected one of: PCM, EM, SM, SAM, got 'XM'").
std::string ParseMode(const JsonFields& t) {
  const json& v = t.Value("mode");
  if (!v.is_string() || FindReportMode(v.get_ref<const std::string&>()) == nullptr) {
    t.Expected("mode", "one of: " + ReportModeList(), v);
  }
  return v.get<std::string>();
}

TrialResult ParseTrial(const JsonFields& t, std::size_t index) {
  TrialResult r;
  r.index = index;
  r.geometry = t.String("geometry");
  if (!IsGeometryName(r.geometry)) t.Expected("geometry", kGeometryNameRule, t.Value("geometry"));
  r.trial = static_cast<int>(t.Integer("trial", 1, 1000000));
  r.mode = ParseMode(t);
  r.operator_name = t.String("operator");
  r.seed = t.Unsigned("seed");
  r.n = t.Integer("n", 0, kNoUpperBound);
  r.rms_mm = t.Number("rms_mm", FieldRange::AtLeast(0));
  r.var_mm2 = t.Number("var_mm2", FieldRange::AtLeast(0));
  r.min_mm = t.Number("min_mm", FieldRange::Any());
  r.max_mm = t.Number("max_mm", FieldRange::Any());
  if (r.min_mm > r.max_mm) {
    t.Fail("min_mm", "exceeds max_mm (min_mm is the most negative deviation)");
  }
  r.mean_mm = t.Number("mean_mm", FieldRange::Any());
  if (r.mean_mm < r.min_mm - 1e-9 || r.mean_mm > r.max_mm + 1e-9) {
    t.Fail("mean_mm", "lies outside [min_mm, max_mm]");
  }
  r.pv_minzone_mm = OptionalNumber(t, "pv_minzone_mm", FieldRange::AtLeast(0));
  r.milling_time_s = OptionalNumber(t, "milling_time_s", FieldRange::AtLeast(0));
  r.overcut_volume_mm3 = OptionalNumber(t, "overcut_volume_mm3", FieldRange::AtLeast(0));
  r.undercut_volume_mm3 = OptionalNumber(t, "undercut_volume_mm3", FieldRange::AtLeast(0));
  if (const auto model = OptionalObject(t, "model")) r.model_json = model->json().dump();
  if (const auto files = OptionalObject(t, "files")) {
    r.files.deviations_csv = OptionalPath(*files, "deviations_csv");
    r.files.deviation_map_csv = OptionalPath(*files, "deviation_map_csv");
    r.files.mesh_ply = OptionalPath(*files, "mesh_ply");
    r.files.cloud_pcd = OptionalPath(*files, "cloud_pcd");
  }
  if (const auto fit = OptionalObject(t, "fit")) r.fit = ParseFit(*fit);
  if (t.HasValue("cut_planes")) {
    for (const JsonFields& c : t.Objects("cut_planes")) r.cut_planes.push_back(ParseCutPlane(c));
  }
  return r;
}

}  // namespace

bool IsGeometryName(std::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  const auto letter = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); };
  if (!letter(name.front())) return false;
  for (const char c : name) {
    if (!letter(c) && !(c >= '0' && c <= '9') && c != '_' && c != '-') return false;
  }
  return true;
}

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
  const json doc = ParseExternalJson<json>(json_text, source_name, "malformed JSON");
  const JsonFields f(doc, source_name);
  RunResults run;
  run.source = source_name;
  run.toolkit_version = f.String("toolkit_version");
  run.git_describe = f.String("git_describe", "");
  const json& config = f.Value("config");
  run.config_json = config.dump(2);
  if (config.is_object()) {
    // The seed is shown when the config has one; any other config is the run's business.
    const auto seed = config.find("seed");
    if (seed != config.end() && seed->is_number_integer() &&
        (seed->is_number_unsigned() || seed->get<std::int64_t>() >= 0)) {
      run.config_seed = seed->get<std::uint64_t>();
    }
  }
  const std::vector<JsonFields> trials = f.Objects("trials");
  if (trials.empty()) {
    f.Fail("trials", "expected a non-empty array of trial objects (nothing to report)");
  }
  std::set<std::tuple<std::string, int, std::string>> seen;
  for (std::size_t i = 0; i < trials.size(); ++i) {
    TrialResult r = ParseTrial(trials[i], i);
    if (!seen.emplace(r.geometry, r.trial, r.mode).second) {
      trials[i].Fail("", "duplicate entry for geometry " + r.geometry + ", trial " +
                             std::to_string(r.trial) + ", mode " + r.mode);
    }
    run.trials.push_back(std::move(r));
  }
  return run;
}

RunResults LoadRunResults(const std::filesystem::path& path) {
  return ParseRunResults(ReadFileToString(path), path.string());
}

}  // namespace atc::reports
