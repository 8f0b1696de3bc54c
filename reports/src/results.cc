#include "atc/reports/results.h"

#include <cmath>
#include <set>
#include <tuple>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"

namespace atc::reports {
namespace {

using json = nlohmann::json;

std::string Kind(const json& v) {
  if (v.is_null()) return "null";
  if (v.is_boolean()) return "a boolean";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "an array";
  return "an object";
}

[[noreturn]] void Fail(const std::string& where, const std::string& what) {
  throw Error(where + ": " + what);
}

const json& Require(const json& obj, const std::string& where, const char* key) {
  const auto it = obj.find(key);
  if (it == obj.end()) Fail(where, std::string("missing field '") + key + "'");
  return *it;
}

double Number(const json& obj, const std::string& where, const char* key) {
  const json& v = Require(obj, where, key);
  const std::string field = where + "." + key;
  if (!v.is_number()) Fail(field, "expected a number, got " + Kind(v));
  const double x = v.get<double>();
  if (!std::isfinite(x)) Fail(field, "must be finite");
  return x;
}

std::optional<double> OptionalNumber(const json& obj, const std::string& where, const char* key) {
  const auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return std::nullopt;
  return Number(obj, where, key);
}

std::int64_t Integer(const json& obj, const std::string& where, const char* key) {
  const json& v = Require(obj, where, key);
  if (!v.is_number_integer()) Fail(where + "." + key, "expected an integer, got " + Kind(v));
  if (v.is_number_unsigned() && v.get<std::uint64_t>() > 1ull << 62) {
    Fail(where + "." + key, "out of range");
  }
  return v.get<std::int64_t>();
}

std::string String(const json& obj, const std::string& where, const char* key) {
  const json& v = Require(obj, where, key);
  if (!v.is_string()) Fail(where + "." + key, "expected a string, got " + Kind(v));
  return v.get<std::string>();
}

std::string OptionalPath(const json& files, const std::string& where, const char* key) {
  const auto it = files.find(key);
  if (it == files.end() || it->is_null()) return {};
  if (!it->is_string()) Fail(where + "." + key, "expected a path string or null, got " + Kind(*it));
  return it->get<std::string>();
}

TrialResult ParseTrial(const json& t, const std::string& where, std::size_t index) {
  if (!t.is_object()) Fail(where, "expected an object, got " + Kind(t));
  TrialResult r;
  r.index = index;
  r.geometry = String(t, where, "geometry");
  if (r.geometry != "cuboid" && r.geometry != "half_sphere") {
    Fail(where + ".geometry", "'" + r.geometry + "' is not \"cuboid\" or \"half_sphere\"");
  }
  const std::int64_t trial = Integer(t, where, "trial");
  if (trial < 1 || trial > 1000000) Fail(where + ".trial", "must be in [1, 1000000]");
  r.trial = static_cast<int>(trial);
  r.mode = String(t, where, "mode");
  if (r.mode != "PCM" && r.mode != "EM" && r.mode != "SM") {
    Fail(where + ".mode", "'" + r.mode + "' is not \"PCM\", \"EM\" or \"SM\"");
  }
  r.operator_name = String(t, where, "operator");
  {
    const json& seed = Require(t, where, "seed");
    if (!seed.is_number_integer() ||
        (seed.is_number_integer() && !seed.is_number_unsigned() && seed.get<std::int64_t>() < 0)) {
      Fail(where + ".seed", "expected a non-negative integer, got " + Kind(seed));
    }
    r.seed = seed.get<std::uint64_t>();
  }
  r.n = Integer(t, where, "n");
  if (r.n < 0) Fail(where + ".n", "must be >= 0");
  r.rms_mm = Number(t, where, "rms_mm");
  if (r.rms_mm < 0) Fail(where + ".rms_mm", "must be >= 0");
  r.var_mm2 = Number(t, where, "var_mm2");
  if (r.var_mm2 < 0) Fail(where + ".var_mm2", "must be >= 0");
  r.min_mm = Number(t, where, "min_mm");
  r.max_mm = Number(t, where, "max_mm");
  if (r.min_mm > r.max_mm) {
    Fail(where + ".min_mm", "exceeds max_mm (min_mm is the most negative deviation)");
  }
  r.mean_mm = Number(t, where, "mean_mm");
  if (r.mean_mm < r.min_mm - 1e-9 || r.mean_mm > r.max_mm + 1e-9) {
    Fail(where + ".mean_mm", "lies outside [min_mm, max_mm]");
  }
  r.pv_minzone_mm = OptionalNumber(t, where, "pv_minzone_mm");
  if (r.pv_minzone_mm && *r.pv_minzone_mm < 0) Fail(where + ".pv_minzone_mm", "must be >= 0");
  r.milling_time_s = OptionalNumber(t, where, "milling_time_s");
  if (r.milling_time_s && *r.milling_time_s < 0) Fail(where + ".milling_time_s", "must be >= 0");
  if (const auto it = t.find("model"); it != t.end() && !it->is_null()) {
    if (!it->is_object()) Fail(where + ".model", "expected an object, got " + Kind(*it));
    r.model_json = it->dump();
  }
  if (const auto it = t.find("files"); it != t.end() && !it->is_null()) {
    const std::string fw = where + ".files";
    if (!it->is_object()) Fail(fw, "expected an object, got " + Kind(*it));
    r.files.deviations_csv = OptionalPath(*it, fw, "deviations_csv");
    r.files.deviation_map_csv = OptionalPath(*it, fw, "deviation_map_csv");
    r.files.mesh_ply = OptionalPath(*it, fw, "mesh_ply");
    r.files.cloud_pcd = OptionalPath(*it, fw, "cloud_pcd");
  }
  if (const auto it = t.find("fit"); it != t.end() && !it->is_null()) {
    const std::string fw = where + ".fit";
    if (!it->is_object()) Fail(fw, "expected an object, got " + Kind(*it));
    TrialFit fit;
    const json& converged = Require(*it, fw, "converged");
    if (!converged.is_boolean()) {
      Fail(fw + ".converged", "expected true or false, got " + Kind(converged));
    }
    fit.converged = converged.get<bool>();
    if (it->contains("termination")) fit.termination = String(*it, fw, "termination");
    if (it->contains("iterations")) fit.iterations = Integer(*it, fw, "iterations");
    r.fit = fit;
  }
  return r;
}

}  // namespace

std::vector<const TrialResult*> RunResults::Trials(std::string_view geometry) const {
  std::vector<const TrialResult*> out;
  for (const auto& t : trials) {
    if (t.geometry == geometry) out.push_back(&t);
  }
  return out;
}

RunResults ParseRunResults(std::string_view json_text, const std::string& source_name) {
  const json doc = ParseExternalJson<json>(json_text, source_name, "malformed JSON");
  if (!doc.is_object()) Fail(source_name, "expected a JSON object at the top level");
  RunResults run;
  run.source = source_name;
  run.toolkit_version = String(doc, source_name, "toolkit_version");
  if (const auto it = doc.find("git_describe"); it != doc.end()) {
    if (!it->is_string())
      Fail(source_name + ": git_describe", "expected a string, got " + Kind(*it));
    run.git_describe = it->get<std::string>();
  }
  const json& config = Require(doc, source_name, "config");
  run.config_json = config.dump(2);
  if (config.is_object()) {
    const auto seed = config.find("seed");
    if (seed != config.end() && seed->is_number_integer() &&
        (seed->is_number_unsigned() || seed->get<std::int64_t>() >= 0)) {
      run.config_seed = seed->get<std::uint64_t>();
    }
  }
  const json& trials = Require(doc, source_name, "trials");
  if (!trials.is_array()) Fail(source_name + ": trials", "expected an array, got " + Kind(trials));
  if (trials.empty()) Fail(source_name + ": trials", "is empty (nothing to report)");
  std::set<std::tuple<std::string, int, std::string>> seen;
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const std::string where = source_name + ": trials[" + std::to_string(i) + "]";
    TrialResult r = ParseTrial(trials[i], where, i);
    if (!seen.emplace(r.geometry, r.trial, r.mode).second) {
      Fail(where, "duplicate entry for geometry " + r.geometry + ", trial " +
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
