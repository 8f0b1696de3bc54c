#include "atc/experiment/experiment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <fstream>
#include <future>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <thread>
#include <type_traits>
#include <utility>

#include <nlohmann/json.hpp>

#include "atc/common/burr.h"
#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"
#include "atc/common/version.h"
#include "atc/eval/cloud_io.h"
#include "atc/eval/digitize/digitizer.h"
#include "atc/eval/fit/deviation_stats.h"
#include "atc/eval/fit/library_versions.h"
#include "atc/eval/milling/dexel_block.h"
#include "atc/eval/milling/merged_cut.h"
#include "atc/eval/milling/nominal_surface.h"
#include "atc/eval/operator/burr_spindle.h"
#include "atc/eval/operator/operator.h"
#include "atc/eval/operator/operator_profile.h"
#include "atc/eval/results_file.h"
#include "atc/experiment/trial_evaluation.h"
#include "atc/geometry/primitives.h"
#include "atc/hw/simulated_stage.h"
#include "atc/hw/tracking/simulated_camera.h"
#include "atc/kinematics/xyz_stage.h"
#include "atc/pipeline/atc_pipeline.h"
#include "atc/pipeline/pose_predictor_json.h"

#include "osteotomy.h"
#include "trial_geometry.h"
#include "trial_setup.h"

namespace atc::experiment {
namespace {

using Eigen::Vector3d;
using nlohmann::json;

// The number fields of a config and the interval each accepts: far outside
// any real run but inside what RunTrial can compute (settle_s * rate_hz and
// the operator's steps are cast to int64, and the dexel grid is (block size /
// resolution_mm)^2 columns). The reader and Validate share them.
struct NumberField {
  const char* key;
  double ExperimentConfig::*member;
  FieldRange range;
};
// More passes over the final layer than any user would mill.
constexpr int kMaxFinishingPasses = 10;

const NumberField kNumberFields[] = {
    {"burr_radius_mm", &ExperimentConfig::burr_radius_mm, BurrRadiusRange()},
    {"rate_hz", &ExperimentConfig::rate_hz, FieldRange::AboveUpTo(0, 1e5)},
    {"camera_rate_hz", &ExperimentConfig::camera_rate_hz, FieldRange::AboveUpTo(0, 1e4)},
    {"camera_latency_s", &ExperimentConfig::camera_latency_s, {0, 1, true, false}},
    {"camera_noise_mm", &ExperimentConfig::camera_noise_mm, FieldRange::Closed(0, 10)},
    {"camera_rotation_noise_rad", &ExperimentConfig::camera_rotation_noise_rad,
     FieldRange::Closed(0, 1)},
    {"pcm_release_band_mm", &ExperimentConfig::pcm_release_band_mm, FieldRange::Closed(0, 5)},
    {"spin_up_s", &ExperimentConfig::spin_up_s, FieldRange::Closed(0, 10)},
    {"spin_down_s", &ExperimentConfig::spin_down_s, FieldRange::Closed(0, 10)},
    {"dead_time_s", &ExperimentConfig::dead_time_s, FieldRange::Closed(0, 10)},
    {"sm_amplitude_mm", &ExperimentConfig::sm_amplitude_mm, FieldRange::Closed(0, 10)},
    {"sm_frequency_hz", &ExperimentConfig::sm_frequency_hz, FieldRange::AboveUpTo(0, 1000)},
    {"stage_time_constant_s", &ExperimentConfig::stage_time_constant_s,
     FieldRange::AboveUpTo(0, 10)},
    {"stage_max_accel_mm_per_s2", &ExperimentConfig::stage_max_accel_mm_per_s2,
     FieldRange::AboveUpTo(0, 1e9)},
    {"resolution_mm", &ExperimentConfig::resolution_mm, FieldRange::Closed(0.005, 5)},
    {"cut_tolerance_mm", &ExperimentConfig::cut_tolerance_mm,
     FieldRange::Closed(0, eval::MergedCutOptions::kMaxToleranceMm)},
    {"pointer_sigma_mm", &ExperimentConfig::pointer_sigma_mm, FieldRange::AboveUpTo(0, 10)},
    {"half_sphere_max_polar_deg", &ExperimentConfig::half_sphere_max_polar_deg,
     FieldRange::AboveUpTo(0, 90)},
    {"floor_margin_mm", &ExperimentConfig::floor_margin_mm, FieldRange::Closed(0, 10)},
    {"settle_s", &ExperimentConfig::settle_s, FieldRange::Closed(0, 3600)},
    {"sam_step_mm", &ExperimentConfig::sam_step_mm, FieldRange::AboveUpTo(0, 10)},
    {"sam_feed_mm_per_s", &ExperimentConfig::sam_feed_mm_per_s, FieldRange::AboveUpTo(0, 500)},
    {"sam_max_time_s", &ExperimentConfig::sam_max_time_s, FieldRange::AboveUpTo(0, 86400)},
};

// "operators": profile names, JSON objects or profile files (relative to the
// config file, whose path is source_name).
std::vector<eval::OperatorProfile> ParseOperators(const JsonFields& f) {
  const json& list = f.Value("operators");
  if (!list.is_array()) f.Expected("operators", "an array", list);
  std::vector<eval::OperatorProfile> out;
  const std::filesystem::path config_dir = std::filesystem::path(f.file()).parent_path();
  for (std::size_t i = 0; i < list.size(); ++i) {
    const json& entry = list[i];
    const std::string key = "operators[" + std::to_string(i) + "]";
    const std::string where = f.Where(key);
    if (entry.is_object()) {
      out.push_back(eval::ParseOperatorProfileJson(entry.dump(), where));
      continue;
    }
    if (!entry.is_string()) {
      f.Expected(key, "a profile name, a JSON object or a file path", entry);
    }
    const std::string text = entry.get<std::string>();
    const std::filesystem::path file(text);
    try {
      if (file.extension() == ".json") {
        out.push_back(eval::LoadOperatorProfile(file.is_absolute() ? file : config_dir / file));
      } else {
        out.push_back(eval::MakeOperatorProfile(text));
      }
    } catch (const std::exception& e) {
      ATC_THROW_UNLESS(false, where << ": " << e.what());
    }
  }
  return out;
}

}  // namespace

void ExperimentConfig::Validate() const {
  ATC_THROW_UNLESS(!geometries.empty(), "experiment: field 'geometries' is empty");
  for (const auto& g : geometries) {
    ATC_THROW_UNLESS(internal::FindTrialGeometry(g) != nullptr,
                     "experiment: field 'geometries': '"
                         << g << "' (expected cuboid, half_sphere or osteotomy)");
  }
  ATC_THROW_UNLESS(!modes.empty(), "experiment: field 'modes' is empty");
  ATC_THROW_UNLESS(!operators.empty(), "experiment: field 'operators' is empty");
  ATC_THROW_UNLESS(trials >= 1 && trials <= 1000,
                   "experiment: field 'trials' = " << trials << " out of [1, 1000]");
  for (const NumberField& f : kNumberFields) {
    const double v = this->*f.member;
    ATC_THROW_UNLESS(f.range.Contains(v), "experiment: field '" << f.key << "' = " << v
                                                                << " out of "
                                                                << f.range.Interval());
  }
  ATC_THROW_UNLESS(finishing_passes >= 1 && finishing_passes <= kMaxFinishingPasses,
                   "experiment: field 'finishing_passes' = " << finishing_passes << " out of [1, "
                                                             << kMaxFinishingPasses << "]");
  // The circle's peak speed must stay within what the stage follows; checked
  // here so that a bad pair of fields is reported before any trial runs.
  control::SmoothingOscillatorOptions sm;
  sm.amplitude_mm = sm_amplitude_mm;
  sm.frequency_hz = sm_frequency_hz;
  try {
    sm.Validate();
  } catch (const std::exception& e) {
    ATC_THROW_UNLESS(false, "experiment: fields 'sm_amplitude_mm'/'sm_frequency_hz': " << e.what());
  }
  // SAM's step against the burr (the rest of its options are the pipeline's).
  pipeline::SemiAutomaticOptions sam;
  sam.region_max_K = Eigen::Vector3d::Ones();
  sam.SetStep(sam_step_mm);
  sam.feed_mm_per_s = sam_feed_mm_per_s;
  try {
    sam.Validate(burr_radius_mm);
  } catch (const std::exception& e) {
    ATC_THROW_UNLESS(false, "experiment: fields 'sam_step_mm'/'sam_feed_mm_per_s': " << e.what());
  }
  ATC_THROW_UNLESS(min_points >= 10 && max_points >= min_points && max_points <= 10000000,
                   "experiment: fields 'min_points'/'max_points' must satisfy 10 <= min <= max "
                   "<= 1e7");
  prediction.Validate();
  ATC_THROW_UNLESS(
      device == "stage" || device == "handheld_2r1p",
      "experiment: field 'device' = '" << device << "' (expected stage or handheld_2r1p)");
  for (std::size_t i = 0; i < operators.size(); ++i) {
    try {
      operators[i].Validate();
    } catch (const std::exception& e) {
      ATC_THROW_UNLESS(false, "experiment: field 'operators[" << i << "]': " << e.what());
    }
  }
}

ExperimentConfig LoadExperimentConfig(const std::filesystem::path& path) {
  return ParseExperimentConfig(ReadFileToString(path), path.string());
}

ExperimentConfig ParseExperimentConfig(std::string_view text, const std::string& source_name) {
  const json j = ParseExternalJson<json>(text, source_name);
  const JsonFields f(j, source_name);
  std::vector<std::string> known = {
      "name",       "geometries",       "modes",   "operators", "trials",     "seed",  "min_points",
      "max_points", "finishing_passes", "comment", "ablation",  "prediction", "device"};
  for (const NumberField& n : kNumberFields) known.emplace_back(n.key);
  f.RejectUnknown(known);
  ExperimentConfig c;
  c.name = f.String("name", c.name);
  if (f.Has("geometries")) {
    c.geometries = f.Strings("geometries");
    for (std::size_t i = 0; i < c.geometries.size(); ++i) {
      const std::string& g = c.geometries[i];
      if (internal::FindTrialGeometry(g) == nullptr) {
        // The paper's two foam blocks (Sec. 2.8.1) and the osteotomy (Sec. 2.8.2).
        f.Expected("geometries[" + std::to_string(i) + "]",
                   "one of: cuboid, half_sphere, osteotomy", json(g));
      }
    }
  }
  if (f.Has("modes")) {
    const std::vector<std::string> modes = f.Strings("modes");
    c.modes.clear();
    for (std::size_t i = 0; i < modes.size(); ++i) {
      try {
        c.modes.push_back(control::ParseMode(modes[i]));
      } catch (const std::exception&) {
        f.Expected("modes[" + std::to_string(i) + "]", "PCM, EM, SM or SAM", json(modes[i]));
      }
    }
  }
  if (f.Has("operators")) c.operators = ParseOperators(f);
  // Integral numbers written as 2.0 have always been accepted here.
  c.trials = static_cast<int>(f.WholeNumber("trials", c.trials, 1, 1000));
  if (f.Has("seed")) {
    c.seed = f.Value("seed").is_number_float()
                 ? static_cast<std::uint64_t>(
                       f.WholeNumber("seed", 0, std::numeric_limits<std::int64_t>::max()))
                 : f.Unsigned("seed");
  }
  c.min_points = static_cast<int>(f.WholeNumber("min_points", c.min_points, 10, 10000000));
  c.max_points = static_cast<int>(f.WholeNumber("max_points", c.max_points, 10, 10000000));
  c.finishing_passes = static_cast<int>(
      f.WholeNumber("finishing_passes", c.finishing_passes, 1, kMaxFinishingPasses));
  // "ablation": the fields in which an ablation config differs from the
  // baseline config it ablates (documentation for readers and the test that
  // checks ablation configs against it); the run does not use it.
  if (f.Has("ablation")) static_cast<void>(f.Strings("ablation"));
  for (const NumberField& n : kNumberFields) {
    c.*n.member = f.Number(n.key, c.*n.member, n.range);
  }
  c.prediction = pipeline::ReadPosePredictorOptions(f, "prediction");
  if (f.Has("device")) c.device = f.Choice("device", {"stage", "handheld_2r1p"});
  try {
    c.Validate();
  } catch (const std::exception& e) {
    ATC_THROW_UNLESS(false, source_name << ": " << e.what());
  }
  return c;
}

std::string ExperimentConfigToJson(const ExperimentConfig& c) {
  json j;
  j["name"] = c.name;
  j["geometries"] = c.geometries;
  std::vector<std::string> modes;
  for (auto m : c.modes) modes.emplace_back(control::ToString(m));
  j["modes"] = modes;
  // Whole profiles, so that results.json alone reproduces the run.
  j["operators"] = json::array();
  for (const auto& profile : c.operators) {
    j["operators"].push_back(json::parse(eval::OperatorProfileToJson(profile)));
  }
  j["trials"] = c.trials;
  j["seed"] = c.seed;
  j["burr_radius_mm"] = c.burr_radius_mm;
  j["rate_hz"] = c.rate_hz;
  j["camera_rate_hz"] = c.camera_rate_hz;
  j["camera_latency_s"] = c.camera_latency_s;
  j["camera_noise_mm"] = c.camera_noise_mm;
  j["camera_rotation_noise_rad"] = c.camera_rotation_noise_rad;
  j["pcm_release_band_mm"] = c.pcm_release_band_mm;
  j["spin_up_s"] = c.spin_up_s;
  j["spin_down_s"] = c.spin_down_s;
  j["dead_time_s"] = c.dead_time_s;
  j["sm_amplitude_mm"] = c.sm_amplitude_mm;
  j["sm_frequency_hz"] = c.sm_frequency_hz;
  j["sam_step_mm"] = c.sam_step_mm;
  j["sam_feed_mm_per_s"] = c.sam_feed_mm_per_s;
  j["sam_max_time_s"] = c.sam_max_time_s;
  j["stage_time_constant_s"] = c.stage_time_constant_s;
  j["stage_max_accel_mm_per_s2"] = c.stage_max_accel_mm_per_s2;
  j["resolution_mm"] = c.resolution_mm;
  j["cut_tolerance_mm"] = c.cut_tolerance_mm;
  j["min_points"] = c.min_points;
  j["max_points"] = c.max_points;
  j["pointer_sigma_mm"] = c.pointer_sigma_mm;
  j["half_sphere_max_polar_deg"] = c.half_sphere_max_polar_deg;
  j["floor_margin_mm"] = c.floor_margin_mm;
  j["settle_s"] = c.settle_s;
  j["finishing_passes"] = c.finishing_passes;
  j["prediction"] = pipeline::PosePredictorOptionsJson(c.prediction);
  j["device"] = c.device;
  return j.dump(2);
}

namespace {

json LibraryVersionsJson() {
  const eval::LibraryVersions v = eval::CompiledLibraryVersions();
  return {{"eigen", v.eigen}, {"ceres", v.ceres},       {"cgal", v.cgal},
          {"pcl", v.pcl},     {"compiler", v.compiler}, {"standard_library", v.standard_library}};
}

// A value that may be absent (a trial resumed from an older results.json): null.
json OptionalJson(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json CutPlaneJson(const CutPlaneEvaluation& c) {
  return {{"name", c.name},
          {"n", c.n},
          {"rms_mm", c.rms_mm},
          {"pv_mm", c.pv_mm},
          {"position_error_mm", c.position_error_mm},
          {"angle_error_deg", c.angle_error_deg},
          {"planned_min_mm", c.planned_min_mm},
          {"planned_max_mm", c.planned_max_mm},
          {"normal", {c.normal_K.x(), c.normal_K.y(), c.normal_K.z()}},
          {"offset_mm", c.offset_mm},
          {"fit",
           {{"converged", c.fit.converged},
            {"termination", c.fit.termination},
            {"iterations", c.fit.iterations},
            {"message", c.fit.message}}}};
}

json TrialCoreJson(const TrialResult& t) {
  return {{"geometry", t.geometry},
          {"trial", t.trial},
          {"mode", t.mode},
          {"operator", t.operator_name},
          {"seed", t.seed},
          {"n", t.n},
          {"rms_mm", t.rms_mm},
          {"var_mm2", t.var_mm2},
          {"min_mm", t.min_mm},
          {"max_mm", t.max_mm},
          {"mean_mm", t.mean_mm},
          {"pv_mm", t.pv_mm},
          {"pv_minzone_mm", t.pv_minzone_mm},
          {"model", json::parse(t.model_json)},
          {"milling_time_s", t.milling_time_s},
          {"wall_time_s", t.wall_time_s},
          {"ticks", t.ticks},
          {"powered_ticks", t.powered_ticks},
          {"safe_ticks", t.safe_ticks},
          {"interval_overflows", t.overflows},
          {"overcut_volume_mm3", OptionalJson(t.overcut_volume_mm3)},
          {"undercut_volume_mm3", OptionalJson(t.undercut_volume_mm3)},
          {"files",
           {{"deviations_csv", t.dir + "/deviations.csv"},
            {"cloud_pcd", t.dir + "/cloud.pcd"},
            // The osteotomy's faces are vertical: no map over x, y (trial.cc).
            {"deviation_map_csv",
             t.cut_planes.empty() ? json(t.dir + "/deviation_map.csv") : json(nullptr)}}},
          {"fit",
           {{"converged", t.fit.converged},

            {"termination", t.fit.termination},
            {"iterations", t.fit.iterations},
            {"message", t.fit.message}}},
          {"digitizer",
           {{"requested", t.digitizer.requested},
            {"attempts", t.digitizer.attempts},
            {"misses", t.digitizer.misses},
            {"started_inside", t.digitizer.started_inside},
            {"points", t.digitizer.points}}}};
}

json TrialJson(const TrialResult& t) {
  json j = TrialCoreJson(t);
  // Only the osteotomy's trials have the record: the paper's stay as they were.
  if (!t.cut_planes.empty()) {
    j["cut_planes"] = json::array();
    for (const CutPlaneEvaluation& c : t.cut_planes) j["cut_planes"].push_back(CutPlaneJson(c));
  }
  // Only SAM trials have the record.
  if (t.sam) {
    j["sam"] = {{"stations", t.sam->stations},
                {"stations_held", t.sam->stations_held},
                {"cells", t.sam->cells},
                {"done_cells", t.sam->done_cells},
                {"skipped_cells", t.sam->skipped_cells},
                {"finished", t.sam->finished}};
  }
  return j;
}

}  // namespace

void WriteResults(const ExperimentConfig& config, const std::vector<TrialResult>& trials,
                  const std::filesystem::path& out_dir) {
  json j;
  j["toolkit_version"] = kVersion;
  j["git_describe"] = kGitDescribe;
  j["library_versions"] = LibraryVersionsJson();
  j["config"] = json::parse(ExperimentConfigToJson(config));
  j["options"] = internal::TrialSetupJson(internal::MakeTrialSetup(config, control::Mode::kEm));
  if (std::find(config.geometries.begin(), config.geometries.end(), "osteotomy") !=
      config.geometries.end()) {
    j["options"]["osteotomy"] = internal::OsteotomyOptionsJson(config);
  }
  j["trials"] = json::array();
  for (const auto& t : trials) {
    j["trials"].push_back(TrialJson(t));
  }
  WriteFileAtomically(out_dir / "results.json", j.dump(2) + "\n");
}

namespace {

// Trials of another configuration must not be mixed into this one.
void CheckSameConfig(const eval::ResultsFile& file, const ExperimentConfig& config) {
  if (file.config_json.empty()) return;
  const json then = json::parse(file.config_json);
  if (!then.is_object()) return;
  const json now = json::parse(ExperimentConfigToJson(config));
  for (const auto& [key, value] : now.items()) {
    ATC_THROW_UNLESS(then.contains(key) && then.at(key) == value,
                     file.source << ": cannot resume, it was written with another config (field '"
                                 << key << "' differs); use another --out or drop --resume");
  }
}

// FitQuality counts in an int; the reader allows any count >= 0.
FitQuality ToFitQuality(const eval::ResultsFitRecord& f, const std::string& where) {
  ATC_THROW_UNLESS(f.iterations <= std::numeric_limits<int>::max(),
                   where << ".iterations': expected an integer in [0, "
                         << std::numeric_limits<int>::max() << "], got " << f.iterations);
  return {f.converged, f.termination, static_cast<int>(f.iterations), f.message};
}

CutPlaneEvaluation ToCutPlane(const eval::ResultsCutPlaneRecord& c, const std::string& where) {
  CutPlaneEvaluation e;
  e.name = c.name;
  e.n = static_cast<std::size_t>(c.n);
  e.rms_mm = c.rms_mm;
  e.pv_mm = c.pv_mm;
  e.position_error_mm = c.position_error_mm;
  e.angle_error_deg = c.angle_error_deg;
  e.planned_min_mm = c.planned_min_mm;
  e.planned_max_mm = c.planned_max_mm;
  e.normal_K = Eigen::Vector3d(c.normal[0], c.normal[1], c.normal[2]);
  e.offset_mm = c.offset_mm;
  e.fit = ToFitQuality(c.fit, where + ".fit");
  return e;
}

// A kept record as the trial it records.
TrialResult ToTrialResult(const eval::ResultsTrialRecord& t, const std::string& source) {
  const std::string where = source + ": field 'trials[" + std::to_string(t.index) + "]";
  TrialResult r;
  r.geometry = t.key.geometry;
  r.mode = t.key.mode;
  r.trial = t.key.trial;
  r.seed = t.key.seed;
  r.operator_name = t.operator_name;
  r.n = static_cast<std::size_t>(t.n);
  r.rms_mm = t.rms_mm;
  r.var_mm2 = t.var_mm2;
  r.min_mm = t.min_mm;
  r.max_mm = t.max_mm;
  r.mean_mm = t.mean_mm;
  r.pv_mm = t.pv_mm.value_or(0.0);
  r.pv_minzone_mm = t.pv_minzone_mm.value_or(0.0);
  r.model_json = t.model_json;
  r.milling_time_s = t.milling_time_s.value_or(0.0);
  r.wall_time_s = t.wall_time_s.value_or(0.0);
  r.ticks = t.ticks;
  r.powered_ticks = t.powered_ticks;
  r.safe_ticks = t.safe_ticks;
  r.overflows = t.interval_overflows;
  r.overcut_volume_mm3 = t.overcut_volume_mm3;
  r.undercut_volume_mm3 = t.undercut_volume_mm3;
  r.fit = ToFitQuality(*t.fit, where + ".fit");
  if (t.digitizer) {
    r.digitizer = {t.digitizer->requested, t.digitizer->attempts, t.digitizer->misses,
                   t.digitizer->started_inside, t.digitizer->points};
  }
  for (std::size_t i = 0; i < t.cut_planes.size(); ++i) {
    r.cut_planes.push_back(
        ToCutPlane(t.cut_planes[i], where + ".cut_planes[" + std::to_string(i) + "]"));
  }
  if (t.sam) {
    r.sam = TrialResult::Sam{t.sam->stations,   t.sam->stations_held, t.sam->cells,
                             t.sam->done_cells, t.sam->skipped_cells, t.sam->finished};
  }
  r.dir = "trials/" + r.geometry + "_" + r.mode + "_" + std::to_string(r.trial);
  return r;
}

}  // namespace

std::vector<TrialResult> ReadFinishedTrials(const ExperimentConfig& config,
                                            const std::filesystem::path& out_dir) {
  std::vector<TrialResult> done;
  const std::filesystem::path path = out_dir / "results.json";
  if (!std::filesystem::exists(path)) return done;
  // A record this config would not run the same way (another geometry or
  // seed) is skipped unread: another config's trial, not an error.
  eval::ResultsFileOptions options;
  options.check = eval::ResultsCheck::kResume;
  options.keep = [&](const eval::ResultsTrialKey& k) {
    const internal::TrialGeometry* geometry = internal::FindTrialGeometry(k.geometry);
    return geometry != nullptr && k.seed == internal::TrialSeed(config, *geometry, k.trial);
  };
  // A results.json that is not what WriteResults writes (edited, or from
  // another version) is refused in the wording of every reader, naming the
  // record's field: "<file>: field 'trials[3].seed': expected ..., got ...".
  eval::ResultsFile file;
  try {
    file = eval::LoadResultsFile(path, options);
    for (const eval::ResultsTrialRecord& t : file.trials) {
      // A trial without a fit record predates the half-sphere sign of the
      // contract: it is run again rather than mixed into this run.
      if (t.fit) done.push_back(ToTrialResult(t, file.source));
    }
  } catch (const Error& e) {
    throw Error(std::string(e.what()) + " (cannot resume; use another --out or drop --resume)");
  }
  CheckSameConfig(file, config);
  return done;
}

}  // namespace atc::experiment
