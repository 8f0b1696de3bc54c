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

#include <nlohmann/json.hpp>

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
#include "atc/eval/milling/nominal_surface.h"
#include "atc/eval/operator/burr_spindle.h"
#include "atc/eval/operator/operator.h"
#include "atc/eval/operator/operator_profile.h"
#include "atc/experiment/trial_evaluation.h"
#include "atc/geometry/primitives.h"
#include "atc/hw/simulated_stage.h"
#include "atc/hw/tracking/simulated_camera.h"
#include "atc/kinematics/xyz_stage.h"
#include "atc/pipeline/atc_pipeline.h"

#include "trial_setup.h"

namespace atc::experiment {
namespace {

using Eigen::Vector3d;
using nlohmann::json;

// Constraint surfaces in the block frame K (top at z = 0): the milled target
// plus the block top around the opening. Protected: everything else.
geometry::TriangleMesh BlockTopRing(double inner_half, double outer_half, int cells) {
  using geometry::MakeQuadPatch;
  const double a = inner_half, b = outer_half;
  geometry::TriangleMesh m = MakeQuadPatch({-b, -b, 0}, {2 * b, 0, 0}, {0, b - a, 0}, cells, 2);
  m.Append(MakeQuadPatch({-b, a, 0}, {2 * b, 0, 0}, {0, b - a, 0}, cells, 2));
  m.Append(MakeQuadPatch({-b, -a, 0}, {b - a, 0, 0}, {0, 2 * a, 0}, 2, cells));
  m.Append(MakeQuadPatch({a, -a, 0}, {b - a, 0, 0}, {0, 2 * a, 0}, 2, cells));
  return m;
}

geometry::TriangleMesh ConstraintMesh(const std::string& geometry) {
  if (geometry == "cuboid") {
    geometry::TriangleMesh m = geometry::MakeBox({-15, -15, -15}, {15, 15, 0}, 6, true);
    m.Append(BlockTopRing(15, 25, 8));
    return m;
  }
  // Half sphere: the bowl of R 15 (fine tessellation: chord error < 2 um) plus
  // the block top outside the rim (an annulus approximated by a ring of quads).
  geometry::TriangleMesh m = geometry::MakeSphereCap({0, 0, 0}, 15.0, M_PI / 2, 64, 256, true);
  const int seg = 256;
  geometry::TriangleMesh ring;
  for (int j = 0; j < seg; ++j) {
    const double a = 2 * M_PI * j / seg;
    ring.vertices.emplace_back(15.0 * std::cos(a), 15.0 * std::sin(a), 0.0);
    ring.vertices.emplace_back(35.0 * std::cos(a), 35.0 * std::sin(a), 0.0);
  }
  for (int j = 0; j < seg; ++j) {
    const int k = (j + 1) % seg;
    ring.faces.push_back({2 * j, 2 * k, 2 * k + 1});
    ring.faces.push_back({2 * j, 2 * k + 1, 2 * j + 1});
  }
  m.Append(ring);
  return m;
}

std::uint64_t TrialSeed(const ExperimentConfig& c, const std::string& geometry, int trial) {
  // Mode is deliberately not part of the seed (same hand for PCM, EM, SM).
  return c.seed * 1000003ull + static_cast<std::uint64_t>(trial) * 101ull +
         (geometry == "cuboid" ? 0ull : 7ull);
}

// Integers of the trial records of a run being resumed, checked against T's
// range: nlohmann's get<int>() truncates 3.5 to 3
// and converts 1e300 with an out-of-range (undefined) cast. An integral float
// such as 3.0 is accepted.
template <typename T>
void GetInteger(const json& j, const char* key, T* out, const std::string& src) {
  static_assert(std::is_integral_v<T>);
  if (!j.contains(key)) return;
  const json& v = j.at(key);
  ATC_THROW_UNLESS(v.is_number(), src << ": field '" << key << "' has the wrong type");
  using Limits = std::numeric_limits<T>;
  bool ok = false;
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    ok = u <= static_cast<std::uint64_t>(Limits::max());
    if (ok) *out = static_cast<T>(u);
  } else if (v.is_number_integer()) {
    const auto i = v.get<std::int64_t>();
    ok = (i >= 0 || Limits::is_signed) &&
         (i < 0 || static_cast<std::uint64_t>(i) <= static_cast<std::uint64_t>(Limits::max())) &&
         (i >= 0 || i >= static_cast<std::int64_t>(Limits::min()));
    if (ok) *out = static_cast<T>(i);
  } else {
    // [min, 2^digits) holds exactly the integers of T; both bounds are exact doubles.
    const double d = v.get<double>();
    const double lo = static_cast<double>(Limits::min());
    const double hi = std::ldexp(1.0, Limits::digits);
    ok = std::isfinite(d) && d == std::floor(d) && d >= lo && d < hi;
    if (ok) *out = static_cast<T>(d);
  }
  ATC_THROW_UNLESS(ok, src << ": field '" << key << "' = " << v.dump() << " is not an integer in ["
                           << +Limits::min() << ", " << +Limits::max() << "]");
}

// The number fields of a config and the interval each accepts: far outside
// any real run but inside what RunTrial can compute (settle_s * rate_hz and
// the operator's steps are cast to int64, and the dexel grid is (block size /
// resolution_mm)^2 columns). The reader and Validate share them.
struct NumberField {
  const char* key;
  double ExperimentConfig::*member;
  FieldRange range;
};
const NumberField kNumberFields[] = {
    {"burr_radius_mm", &ExperimentConfig::burr_radius_mm, FieldRange::AboveUpTo(0, 10)},
    {"rate_hz", &ExperimentConfig::rate_hz, FieldRange::AboveUpTo(0, 1e5)},
    {"camera_rate_hz", &ExperimentConfig::camera_rate_hz, FieldRange::AboveUpTo(0, 1e4)},
    {"camera_latency_s", &ExperimentConfig::camera_latency_s, {0, 1, true, false}},
    {"camera_noise_mm", &ExperimentConfig::camera_noise_mm, FieldRange::Closed(0, 10)},
    {"pcm_release_band_mm", &ExperimentConfig::pcm_release_band_mm, FieldRange::Closed(0, 5)},
    {"spin_up_s", &ExperimentConfig::spin_up_s, FieldRange::Closed(0, 10)},
    {"spin_down_s", &ExperimentConfig::spin_down_s, FieldRange::Closed(0, 10)},
    {"dead_time_s", &ExperimentConfig::dead_time_s, FieldRange::Closed(0, 10)},
    {"stage_time_constant_s", &ExperimentConfig::stage_time_constant_s,
     FieldRange::AboveUpTo(0, 10)},
    {"stage_max_accel_mm_per_s2", &ExperimentConfig::stage_max_accel_mm_per_s2,
     FieldRange::AboveUpTo(0, 1e9)},
    {"resolution_mm", &ExperimentConfig::resolution_mm, FieldRange::Closed(0.005, 5)},
    {"pointer_sigma_mm", &ExperimentConfig::pointer_sigma_mm, FieldRange::AboveUpTo(0, 10)},
    {"half_sphere_max_polar_deg", &ExperimentConfig::half_sphere_max_polar_deg,
     FieldRange::AboveUpTo(0, 90)},
    {"floor_margin_mm", &ExperimentConfig::floor_margin_mm, FieldRange::Closed(0, 10)},
    {"settle_s", &ExperimentConfig::settle_s, FieldRange::Closed(0, 3600)},
};

constexpr std::int64_t kIntMax = std::numeric_limits<int>::max();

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

// Pose history of the hand for the camera (which asks for past acquisition
// times): one pose per tick, linear interpolation in between.
class HandHistory {
 public:
  explicit HandHistory(double dt) : dt_(dt) {}
  void Push(const geometry::RigidTransform& X_KD) { poses_.push_back(X_KD); }
  std::optional<geometry::RigidTransform> At(double t) const {
    if (poses_.empty() || !std::isfinite(t)) return std::nullopt;
    const double u = std::max(0.0, t / dt_);
    const std::size_t i = std::min(poses_.size() - 1, static_cast<std::size_t>(u));
    if (i + 1 >= poses_.size()) return poses_.back();
    const double f = u - static_cast<double>(i);
    const auto& a = poses_[i];
    const auto& b = poses_[i + 1];
    // Orientation changes slowly (< 1 deg per tick): nearest is enough for R.
    return geometry::RigidTransform(f < 0.5 ? a.rotation() : b.rotation(),
                                    (1 - f) * a.translation() + f * b.translation());
  }

 private:
  double dt_;
  std::vector<geometry::RigidTransform> poses_;
};

// Whether the sphere at p touches uncut material, and the direction out of it.
bool TouchesMaterial(const eval::DexelBlock& block, const Vector3d& p, double r, Vector3d* normal) {
  static const std::vector<Vector3d> dirs = [] {
    std::vector<Vector3d> d;
    for (int x = -1; x <= 1; ++x)
      for (int y = -1; y <= 1; ++y)
        for (int z = -1; z <= 1; ++z)
          if (x != 0 || y != 0 || z != 0) d.push_back(Vector3d(x, y, z).normalized());
    return d;
  }();
  Vector3d sum = Vector3d::Zero();
  bool hit = false;
  for (const auto& u : dirs) {
    if (block.IsMaterial(p + 0.98 * r * u)) {
      sum -= u;
      hit = true;
    }
  }
  if (hit) *normal = sum.norm() > 1e-9 ? Vector3d(sum.normalized()) : Vector3d::UnitZ();
  return hit;
}

}  // namespace

void ExperimentConfig::Validate() const {
  ATC_THROW_UNLESS(!geometries.empty(), "experiment: field 'geometries' is empty");
  for (const auto& g : geometries) {
    ATC_THROW_UNLESS(
        g == "cuboid" || g == "half_sphere",
        "experiment: field 'geometries': '" << g << "' (expected cuboid or half_sphere)");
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
  ATC_THROW_UNLESS(min_points >= 10 && max_points >= min_points && max_points <= 10000000,
                   "experiment: fields 'min_points'/'max_points' must satisfy 10 <= min <= max "
                   "<= 1e7");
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
  std::vector<std::string> known = {"name", "geometries", "modes",      "operators", "trials",
                                    "seed", "min_points", "max_points", "comment"};
  for (const NumberField& n : kNumberFields) known.emplace_back(n.key);
  f.RejectUnknown(known);
  ExperimentConfig c;
  c.name = f.String("name", c.name);
  if (f.Has("geometries")) {
    c.geometries = f.Strings("geometries");
    for (std::size_t i = 0; i < c.geometries.size(); ++i) {
      const std::string& g = c.geometries[i];
      if (g != "cuboid" && g != "half_sphere") {
        // The experiment simulates the paper's two foam blocks only.
        f.Expected("geometries[" + std::to_string(i) + "]", "one of: cuboid, half_sphere", json(g));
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
        f.Expected("modes[" + std::to_string(i) + "]", "PCM, EM or SM", json(modes[i]));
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
  for (const NumberField& n : kNumberFields) {
    c.*n.member = f.Number(n.key, c.*n.member, n.range);
  }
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
  j["pcm_release_band_mm"] = c.pcm_release_band_mm;
  j["spin_up_s"] = c.spin_up_s;
  j["spin_down_s"] = c.spin_down_s;
  j["dead_time_s"] = c.dead_time_s;
  j["stage_time_constant_s"] = c.stage_time_constant_s;
  j["stage_max_accel_mm_per_s2"] = c.stage_max_accel_mm_per_s2;
  j["resolution_mm"] = c.resolution_mm;
  j["min_points"] = c.min_points;
  j["max_points"] = c.max_points;
  j["pointer_sigma_mm"] = c.pointer_sigma_mm;
  j["half_sphere_max_polar_deg"] = c.half_sphere_max_polar_deg;
  j["floor_margin_mm"] = c.floor_margin_mm;
  j["settle_s"] = c.settle_s;
  return j.dump(2);
}

TrialResult RunTrial(const ExperimentConfig& config, const std::string& geometry,
                     control::Mode mode, int trial, const std::filesystem::path& out_dir) {
  const auto wall_start = std::chrono::steady_clock::now();
  TrialResult res;
  res.geometry = geometry;
  res.mode = std::string(control::ToString(mode));
  res.trial = trial;
  const eval::OperatorProfile& profile =
      config.operators[static_cast<std::size_t>(trial - 1) % config.operators.size()];
  res.operator_name = profile.name;
  res.seed = TrialSeed(config, geometry, trial);
  const double r = config.burr_radius_mm;
  const double dt = 1.0 / config.rate_hz;

  // Operator.
  std::mt19937_64 rng(res.seed);
  eval::MillingTaskOptions task;
  task.geometry =
      geometry == "cuboid" ? eval::TaskGeometry::kCuboidPocket : eval::TaskGeometry::kHalfSphere;
  task.burr_radius_mm = r;
  eval::Operator op(eval::PlanMillingPath(task, profile), profile, rng);

  // Constraints, kinematics (device frame D = stage frame C; the home position
  // is the origin of D, the shaft its z axis), stage, camera, pipeline.
  const geometry::CollisionWorld world(ConstraintMesh(geometry));
  const kinematics::XyzStage model{kinematics::XyzStageOptions{}};
  internal::TrialSetup setup = internal::MakeTrialSetup(config, mode);
  hw::SimulatedStage stage(setup.stage);
  stage.Configure();
  stage.Activate();
  HandHistory history(dt);
  setup.camera.seed = res.seed ^ 0x5eedull;
  hw::SimulatedCamera camera(
      setup.camera,
      [&](pipeline::TrackedBody body, double t) -> std::optional<geometry::RigidTransform> {
        if (body == pipeline::TrackedBody::kBone) return geometry::RigidTransform();
        return history.At(t);
      });
  camera.Start();
  pipeline::PipelineCalibration calibration;  // X_CD = identity, p_DH_D = 0.
  pipeline::AtcPipeline atc(&world, &model, &stage, &camera, calibration, setup.pipeline);
  eval::BurrSpindle spindle(setup.spindle);
  spindle.Reset(0.0);

  eval::DexelBlock block(setup.block);

  // Simulation.
  const std::int64_t steps =
      op.NumSteps(config.rate_hz) + static_cast<std::int64_t>(config.settle_s * config.rate_hz);
  eval::HandFeedback feedback;
  Vector3d prev_burr = op.pose().home_K();
  pipeline::JointState js;
  for (std::int64_t k = 0; k <= steps; ++k) {
    const double t = static_cast<double>(k) * dt;
    const eval::HandPose& hand = k == 0 ? op.pose() : op.Step(dt, feedback);
    history.Push(hand.X_KD);
    const pipeline::TickResult& tick = atc.Tick(t);
    stage.Read(t, &js);
    const Vector3d burr = hand.X_KD * model.Forward(js.position);
    const bool cutting = spindle.Step(dt, tick.spindle_rpm);
    block.Cut(prev_burr, burr, r, cutting);
    prev_burr = burr;
    feedback.blocked = false;
    if (!cutting) {
      Vector3d n;
      if (TouchesMaterial(block, burr, r, &n)) {
        feedback.blocked = true;
        feedback.normal_K = n;
      }
    }
    ++res.ticks;
    res.powered_ticks += tick.powered;
    res.safe_ticks += tick.safe_cause != pipeline::SafeCause::kNone;
  }
  res.milling_time_s = static_cast<double>(steps) * dt;
  res.overflows = block.stats().overflows;

  // Digitize, fit, statistics.
  std::unique_ptr<eval::NominalSurface> nominal;
  if (geometry == "cuboid") {
    nominal = std::make_unique<eval::PocketFloor>(setup.floor);
  } else {
    nominal = std::make_unique<eval::Hemisphere>(setup.hemisphere);
  }
  const eval::DigitizedCloud cloud = eval::Digitize(block, *nominal, setup.digitizer, rng);
  res.digitizer = {cloud.requested, cloud.attempts, cloud.misses, cloud.started_inside,
                   static_cast<int>(cloud.points_K.size())};
  Eigen::Matrix3Xd pts(3, static_cast<Eigen::Index>(cloud.points_K.size()));
  for (std::size_t i = 0; i < cloud.points_K.size(); ++i)
    pts.col(static_cast<Eigen::Index>(i)) = cloud.points_K[i];
  const CloudEvaluation evaluation = EvaluateCloud(geometry, pts);
  const std::vector<double>& d = evaluation.d_mm;
  const eval::DeviationStats& stats = evaluation.stats;
  res.pv_minzone_mm = evaluation.pv_minzone_mm;
  res.fit = evaluation.fit;
  res.n = stats.n;
  res.rms_mm = stats.rms;
  res.var_mm2 = stats.var;
  res.min_mm = stats.min;
  res.max_mm = stats.max;
  res.mean_mm = stats.mean;
  res.pv_mm = stats.pv;
  res.model_json = evaluation.model_json;

  // Files.
  res.dir = "trials/" + geometry + "_" + res.mode + "_" + std::to_string(trial);
  const auto dir = out_dir / res.dir;
  {
    std::string csv = "x_mm,y_mm,z_mm,d_mm\n";
    char row[160];
    for (std::size_t i = 0; i < d.size(); ++i) {
      const auto& p = cloud.points_K[i];
      std::snprintf(row, sizeof(row), "%.9g,%.9g,%.9g,%.9g\n", p.x(), p.y(), p.z(), d[i]);
      csv += row;
    }
    WriteFileAtomically(dir / "deviations.csv", csv);
  }
  eval::WritePcdBinary(dir / "cloud.pcd", pts, d, "d");
  // Deviation map of the milled surface from the nominal, on a 0.25 mm grid.
  const std::string map = DeviationMapCsv(block, *nominal);
  WriteFileAtomically(dir / "deviation_map.csv", map);
  res.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return res;
}

namespace {

json LibraryVersionsJson() {
  const eval::LibraryVersions v = eval::CompiledLibraryVersions();
  return {{"eigen", v.eigen}, {"ceres", v.ceres},       {"cgal", v.cgal},
          {"pcl", v.pcl},     {"compiler", v.compiler}, {"standard_library", v.standard_library}};
}

// The "fit" and "digitizer" records of a trial of an earlier results.json;
// false when there is no "fit" record. @throws json::exception on wrong types.
bool ReadFitAndDigitizer(const json& t, const std::string& src, TrialResult* r) {
  if (!t.contains("fit") || !t.at("fit").is_object()) return false;
  const json& f = t.at("fit");
  r->fit.converged = f.at("converged").get<bool>();
  r->fit.termination = f.at("termination").get<std::string>();
  GetInteger(f, "iterations", &r->fit.iterations, src);
  r->fit.message = f.value("message", "");
  if (const auto it = t.find("digitizer"); it != t.end() && it->is_object()) {
    GetInteger(*it, "requested", &r->digitizer.requested, src);
    GetInteger(*it, "attempts", &r->digitizer.attempts, src);
    GetInteger(*it, "misses", &r->digitizer.misses, src);
    GetInteger(*it, "started_inside", &r->digitizer.started_inside, src);
    GetInteger(*it, "points", &r->digitizer.points, src);
  }
  return true;
}

json TrialJson(const TrialResult& t) {
  return {{"geometry", t.geometry == "cuboid" ? "cuboid" : "half_sphere"},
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
          {"files",
           {{"deviations_csv", t.dir + "/deviations.csv"},
            {"cloud_pcd", t.dir + "/cloud.pcd"},
            {"deviation_map_csv", t.dir + "/deviation_map.csv"}}},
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

}  // namespace

void WriteResults(const ExperimentConfig& config, const std::vector<TrialResult>& trials,
                  const std::filesystem::path& out_dir) {
  json j;
  j["toolkit_version"] = kVersion;
  j["git_describe"] = kGitDescribe;
  j["library_versions"] = LibraryVersionsJson();
  j["config"] = json::parse(ExperimentConfigToJson(config));
  j["options"] = internal::TrialSetupJson(internal::MakeTrialSetup(config, control::Mode::kEm));
  j["trials"] = json::array();
  for (const auto& t : trials) {
    j["trials"].push_back(TrialJson(t));
  }
  WriteFileAtomically(out_dir / "results.json", j.dump(2) + "\n");
}

std::vector<TrialResult> ReadFinishedTrials(const ExperimentConfig& config,
                                            const std::filesystem::path& out_dir) {
  std::vector<TrialResult> done;
  if (std::filesystem::exists(out_dir / "results.json")) {
    const std::filesystem::path path = out_dir / "results.json";
    const std::string src = path.string();
    const json old = ParseExternalJson<json>(ReadFileToString(path), src, "cannot resume");
    ATC_THROW_UNLESS(old.is_object() && old.contains("trials") && old.at("trials").is_array(),
                     src << ": cannot resume, no 'trials' array");
    // Trials of another configuration must not be mixed into this one.
    if (old.contains("config") && old.at("config").is_object()) {
      const json now = json::parse(ExperimentConfigToJson(config));
      const json& then = old.at("config");
      for (const auto& [key, value] : now.items()) {
        ATC_THROW_UNLESS(then.contains(key) && then.at(key) == value,
                         src << ": cannot resume, it was written with another config (field '"
                             << key << "' differs); use another --out or drop --resume");
      }
    }
    try {
      for (const auto& t : old.at("trials")) {
        TrialResult r;
        r.geometry = t.at("geometry").get<std::string>();
        r.mode = t.at("mode").get<std::string>();
        // Checked integers: get<int>() of a float out of range is undefined.
        ATC_THROW_UNLESS(t.contains("trial") && t.contains("seed") && t.contains("n"),
                         src << ": cannot resume: a trial lacks 'trial', 'seed' or 'n'");
        GetInteger(t, "trial", &r.trial, src);
        GetInteger(t, "seed", &r.seed, src);
        GetInteger(t, "n", &r.n, src);
        if (r.seed != TrialSeed(config, r.geometry, r.trial)) continue;  // Other config.
        r.operator_name = t.value("operator", "");
        r.rms_mm = t.at("rms_mm");
        r.var_mm2 = t.at("var_mm2");
        r.min_mm = t.at("min_mm");
        r.max_mm = t.at("max_mm");
        r.mean_mm = t.value("mean_mm", 0.0);
        r.pv_mm = t.value("pv_mm", 0.0);
        r.pv_minzone_mm = t.value("pv_minzone_mm", 0.0);
        r.model_json = t.at("model").dump();
        r.milling_time_s = t.value("milling_time_s", 0.0);
        r.wall_time_s = t.value("wall_time_s", 0.0);
        GetInteger(t, "ticks", &r.ticks, src);
        GetInteger(t, "powered_ticks", &r.powered_ticks, src);
        GetInteger(t, "safe_ticks", &r.safe_ticks, src);
        GetInteger(t, "interval_overflows", &r.overflows, src);
        // A trial without a fit record predates the half-sphere sign of the
        // contract: it is run again rather than mixed into this run.
        if (!ReadFitAndDigitizer(t, src, &r)) continue;
        r.dir = "trials/" + r.geometry + "_" + r.mode + "_" + std::to_string(r.trial);
        done.push_back(r);
      }
    } catch (const json::exception& e) {
      // A results.json that is not what WriteResults writes (edited, or from
      // another version): a missing field or a wrong type.
      ATC_THROW_UNLESS(false, src << ": cannot resume: " << e.what());
    }
  }
  return done;
}

}  // namespace atc::experiment
