#include "atc/eval/results_file.h"

#include <limits>
#include <set>
#include <tuple>
#include <utility>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"
#include "atc/control/modes.h"

namespace atc::eval {
namespace {

using json = nlohmann::json;

constexpr std::int64_t kInt64Max = std::numeric_limits<std::int64_t>::max();
constexpr std::int64_t kIntMin = std::numeric_limits<int>::min();
constexpr std::int64_t kIntMax = std::numeric_limits<int>::max();

// The counters only the runner reads ("ticks", "digitizer", "sam"): a whole
// number stored as 3 or 3.0, as results.json has always been read back;
// absent, *out keeps its value.
void ReadCounter(const JsonFields& f, std::string_view key, int* out) {
  *out = static_cast<int>(f.WholeNumber(key, *out, kIntMin, kIntMax));
}
void ReadCounter(const JsonFields& f, std::string_view key, std::int64_t* out) {
  *out = f.WholeNumber(key, *out, std::numeric_limits<std::int64_t>::min(), kInt64Max);
}

std::optional<double> OptionalNumber(const JsonFields& f, std::string_view key,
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

// "iterations" before "termination": a wrong count is named even when the
// termination is missing too.
ResultsFitRecord ReadFit(const JsonFields& f) {
  ResultsFitRecord fit;
  fit.converged = f.Bool("converged");
  fit.iterations = f.Integer("iterations", 0, 0, kInt64Max);
  fit.termination = f.String("termination");
  fit.message = f.String("message", "");
  return fit;
}

ResultsCutPlaneRecord ReadCutPlane(const JsonFields& c, ResultsCheck check) {
  const FieldRange any = FieldRange::Any();
  const FieldRange non_negative = FieldRange::AtLeast(0);
  ResultsCutPlaneRecord p;
  p.name = c.String("name");
  p.n = c.Integer("n", 0, kInt64Max);
  p.rms_mm = c.Number("rms_mm", non_negative);
  p.pv_mm = c.Number("pv_mm", non_negative);
  p.position_error_mm = c.Number("position_error_mm", any);
  p.angle_error_deg = c.Number("angle_error_deg", non_negative);
  // The rest is the runner's own (a report never shows it): required where
  // the runner reads it back, so that a resumed trial is written unchanged.
  const auto read = [&](std::string_view key) {
    return check == ResultsCheck::kResume || c.Has(key);
  };
  if (read("planned_min_mm")) p.planned_min_mm = c.Number("planned_min_mm", any);
  if (read("planned_max_mm")) p.planned_max_mm = c.Number("planned_max_mm", any);
  if (read("normal")) {
    const std::vector<double> normal = c.Numbers("normal", 3, any);
    p.normal = {normal[0], normal[1], normal[2]};
  }
  if (read("offset_mm")) p.offset_mm = c.Number("offset_mm", any);
  if (read("fit")) p.fit = ReadFit(c.Object("fit"));
  return p;
}

ResultsSamRecord ReadSam(const JsonFields& m) {
  ResultsSamRecord sam;
  ReadCounter(m, "stations", &sam.stations);
  ReadCounter(m, "stations_held", &sam.stations_held);
  ReadCounter(m, "cells", &sam.cells);
  ReadCounter(m, "done_cells", &sam.done_cells);
  ReadCounter(m, "skipped_cells", &sam.skipped_cells);
  sam.finished = m.Bool("finished");
  return sam;
}

ResultsDigitizerRecord ReadDigitizer(const JsonFields& d) {
  ResultsDigitizerRecord r;
  ReadCounter(d, "requested", &r.requested);
  ReadCounter(d, "attempts", &r.attempts);
  ReadCounter(d, "misses", &r.misses);
  ReadCounter(d, "started_inside", &r.started_inside);
  ReadCounter(d, "points", &r.points);
  return r;
}

// One of control::kModeNames ("expected one of: PCM, EM, SM, SAM, got 'XM'").
std::string ReadMode(const JsonFields& t) {
  const json& v = t.Value("mode");
  bool known = false;
  std::string list;
  for (const std::string_view name : control::kModeNames) {
    known = known || (v.is_string() && v.get_ref<const std::string&>() == name);
    list += (list.empty() ? "" : ", ") + std::string(name);
  }
  if (!known) t.Expected("mode", "one of: " + list, v);
  return v.get<std::string>();
}

ResultsTrialKey ReadKey(const JsonFields& t, ResultsCheck check) {
  ResultsTrialKey k;
  k.geometry = t.String("geometry");
  if (!IsGeometryName(k.geometry)) t.Expected("geometry", kGeometryNameRule, t.Value("geometry"));
  // A report numbers trials from 1; a resume reads any record and skips
  // another config's (trial numbers as the runner has always read them).
  k.trial =
      static_cast<int>(check == ResultsCheck::kReport ? t.Integer("trial", 1, 1000000)
                                                      : t.WholeNumber("trial", kIntMin, kIntMax));
  k.mode = ReadMode(t);
  k.seed = t.Unsigned("seed");
  return k;
}

// The deviation statistics of the digitized points (paper Sec. 2.8.1).
void ReadStatistics(const JsonFields& t, ResultsTrialRecord* r) {
  const FieldRange any = FieldRange::Any();
  const FieldRange non_negative = FieldRange::AtLeast(0);
  r->rms_mm = t.Number("rms_mm", non_negative);
  r->var_mm2 = t.Number("var_mm2", non_negative);
  r->min_mm = t.Number("min_mm", any);
  r->max_mm = t.Number("max_mm", any);
  if (r->min_mm > r->max_mm) {
    t.Fail("min_mm", "exceeds max_mm (min_mm is the most negative deviation)");
  }
  r->mean_mm = t.Number("mean_mm", any);
  if (r->mean_mm < r->min_mm - 1e-9 || r->mean_mm > r->max_mm + 1e-9) {
    t.Fail("mean_mm", "lies outside [min_mm, max_mm]");
  }
  r->pv_mm = OptionalNumber(t, "pv_mm", non_negative);
  r->pv_minzone_mm = OptionalNumber(t, "pv_minzone_mm", non_negative);
}

// The record after its key and "n".
void ReadRest(const JsonFields& t, ResultsCheck check, ResultsTrialRecord* r) {
  const FieldRange non_negative = FieldRange::AtLeast(0);
  r->operator_name = t.String("operator");
  ReadStatistics(t, r);
  r->milling_time_s = OptionalNumber(t, "milling_time_s", non_negative);
  r->wall_time_s = OptionalNumber(t, "wall_time_s", non_negative);
  ReadCounter(t, "ticks", &r->ticks);
  ReadCounter(t, "powered_ticks", &r->powered_ticks);
  ReadCounter(t, "safe_ticks", &r->safe_ticks);
  ReadCounter(t, "interval_overflows", &r->interval_overflows);
  // Optional: results written before the volumes against the plan existed.
  r->overcut_volume_mm3 = OptionalNumber(t, "overcut_volume_mm3", non_negative);
  r->undercut_volume_mm3 = OptionalNumber(t, "undercut_volume_mm3", non_negative);
  // The runner writes the model back as it read it: it must be there.
  if (check == ResultsCheck::kResume || t.HasValue("model")) {
    r->model_json = t.Object("model").json().dump();
  }
  if (const auto files = t.OptionalObject("files")) {
    r->files.deviations_csv = OptionalPath(*files, "deviations_csv");
    r->files.deviation_map_csv = OptionalPath(*files, "deviation_map_csv");
    r->files.mesh_ply = OptionalPath(*files, "mesh_ply");
    r->files.cloud_pcd = OptionalPath(*files, "cloud_pcd");
  }
  if (t.HasValue("fit")) r->fit = ReadFit(t.Object("fit"));
  if (t.HasValue("digitizer")) r->digitizer = ReadDigitizer(t.Object("digitizer"));
  if (t.HasValue("cut_planes")) {
    for (const JsonFields& c : t.Objects("cut_planes")) {
      r->cut_planes.push_back(ReadCutPlane(c, check));
    }
  }
  if (t.HasValue("sam")) r->sam = ReadSam(t.Object("sam"));
}

// The top-level fields but "trials".
void ReadHeader(const JsonFields& f, ResultsCheck check, ResultsFile* out) {
  const bool report = check == ResultsCheck::kReport;
  out->toolkit_version = report ? f.String("toolkit_version") : f.String("toolkit_version", "");
  out->git_describe = f.String("git_describe", "");
  if (!report && !f.Has("config")) return;
  const json& config = f.Value("config");
  out->config_json = config.dump(2);
  if (config.is_object()) {
    // The seed is shown when the config has one; any other config is the run's business.
    const auto seed = config.find("seed");
    if (seed != config.end() && seed->is_number_integer() &&
        (seed->is_number_unsigned() || seed->get<std::int64_t>() >= 0)) {
      out->config_seed = seed->get<std::uint64_t>();
    }
  }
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

ResultsFile ParseResultsFile(std::string_view text, const std::string& source_name,
                             const ResultsFileOptions& options) {
  const json doc = ParseExternalJson<json>(text, source_name, "malformed JSON");
  const JsonFields f(doc, source_name);
  ResultsFile out;
  out.source = source_name;
  ReadHeader(f, options.check, &out);
  const std::vector<JsonFields> trials = f.Objects("trials");
  if (trials.empty() && options.check == ResultsCheck::kReport) {
    f.Fail("trials", "expected a non-empty array of trial objects (nothing to report)");
  }
  std::set<std::tuple<std::string, int, std::string>> seen;
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const JsonFields& t = trials[i];
    ResultsTrialRecord r;
    r.index = i;
    r.key = ReadKey(t, options.check);
    r.n = t.Integer("n", 0, kInt64Max);
    if (!seen.emplace(r.key.geometry, r.key.trial, r.key.mode).second) {
      t.Fail("", "duplicate entry for geometry " + r.key.geometry + ", trial " +
                     std::to_string(r.key.trial) + ", mode " + r.key.mode);
    }
    if (options.keep && !options.keep(r.key)) continue;
    ReadRest(t, options.check, &r);
    out.trials.push_back(std::move(r));
  }
  return out;
}

ResultsFile LoadResultsFile(const std::filesystem::path& path, const ResultsFileOptions& options) {
  return ParseResultsFile(ReadFileToString(path), path.string(), options);
}

}  // namespace atc::eval
