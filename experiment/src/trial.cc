// One trial of the simulated experiment, in named steps: the geometry, the
// simulated milling (operator -> camera -> ATC pipeline -> stage -> spindle ->
// dexel block), the digitizing and fit, the trial's files.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <random>
#include <vector>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/eval/cloud_io.h"
#include "atc/eval/digitize/digitizer.h"
#include "atc/eval/milling/dexel_block.h"
#include "atc/eval/operator/burr_spindle.h"
#include "atc/eval/operator/operator.h"
#include "atc/experiment/experiment.h"
#include "atc/experiment/trial_evaluation.h"
#include "atc/geometry/primitives.h"
#include "atc/hw/simulated_stage.h"
#include "atc/hw/tracking/simulated_camera.h"
#include "atc/kinematics/xyz_stage.h"
#include "atc/pipeline/atc_pipeline.h"

#include "milling_rig.h"
#include "osteotomy.h"
#include "sam_trial.h"
#include "trial_device.h"
#include "trial_geometry.h"
#include "trial_setup.h"

namespace atc::experiment {
namespace internal {
namespace {

constexpr TrialGeometry kGeometries[] = {
    {"cuboid", eval::TaskGeometry::kCuboidPocket, 0ull},
    {"half_sphere", eval::TaskGeometry::kHalfSphere, 7ull},
    {"osteotomy", eval::TaskGeometry::kOsteotomySlab, 13ull},
};

geometry::TriangleMesh BlockTopRing(double inner_half, double outer_half, int cells) {
  using geometry::MakeQuadPatch;
  const double a = inner_half, b = outer_half;
  geometry::TriangleMesh m = MakeQuadPatch({-b, -b, 0}, {2 * b, 0, 0}, {0, b - a, 0}, cells, 2);
  m.Append(MakeQuadPatch({-b, a, 0}, {2 * b, 0, 0}, {0, b - a, 0}, cells, 2));
  m.Append(MakeQuadPatch({-b, -a, 0}, {b - a, 0, 0}, {0, 2 * a, 0}, 2, cells));
  m.Append(MakeQuadPatch({a, -a, 0}, {b - a, 0, 0}, {0, 2 * a, 0}, 2, cells));
  return m;
}

geometry::TriangleMesh PocketConstraints() {
  geometry::TriangleMesh m = geometry::MakeBox({-15, -15, -15}, {15, 15, 0}, 6, true);
  m.Append(BlockTopRing(15, 25, 8));
  return m;
}

// The bowl of R 15 (fine tessellation: chord error < 2 um) plus the block top
// outside the rim (an annulus approximated by a ring of quads).
geometry::TriangleMesh HalfSphereConstraints() {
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

}  // namespace

const TrialGeometry* FindTrialGeometry(const std::string& name) {
  for (const TrialGeometry& g : kGeometries) {
    if (name == g.name) return &g;
  }
  return nullptr;
}

const TrialGeometry& GetTrialGeometry(const std::string& name) {
  const TrialGeometry* g = FindTrialGeometry(name);
  ATC_THROW_UNLESS(g != nullptr, "experiment: geometry '"
                                     << name << "' (expected cuboid, half_sphere or osteotomy)");
  return *g;
}

std::uint64_t TrialSeed(const ExperimentConfig& config, const TrialGeometry& geometry, int trial) {
  return config.seed * 1000003ull + static_cast<std::uint64_t>(trial) * 101ull +
         geometry.seed_offset;
}

geometry::TriangleMesh ConstraintMesh(const TrialGeometry& geometry) {
  switch (geometry.task) {
    case eval::TaskGeometry::kCuboidPocket:
      return PocketConstraints();
    case eval::TaskGeometry::kHalfSphere:
      return HalfSphereConstraints();
    case eval::TaskGeometry::kOsteotomySlab:
      return GetOsteotomyPlan().constraint;
  }
  ATC_THROW_UNLESS(false, "experiment: no constraints for geometry '" << geometry.name << "'");
}

std::unique_ptr<eval::NominalSurface> MakeNominal(const TrialGeometry& geometry,
                                                  const TrialSetup& setup) {
  switch (geometry.task) {
    case eval::TaskGeometry::kCuboidPocket:
      return std::make_unique<eval::PocketFloor>(setup.floor);
    case eval::TaskGeometry::kHalfSphere:
      return std::make_unique<eval::Hemisphere>(setup.hemisphere);
    case eval::TaskGeometry::kOsteotomySlab:
      return std::make_unique<CutPlaneDisks>(GetOsteotomyPlan().cut_planes);
  }
  ATC_THROW_UNLESS(false, "experiment: no nominal surface for geometry '" << geometry.name << "'");
}

CloudEvaluation EvaluateTrialCloud(const TrialGeometry& geometry,
                                   const Eigen::Ref<const Eigen::Matrix3Xd>& points_K) {
  if (geometry.task == eval::TaskGeometry::kOsteotomySlab) {
    return EvaluateCutPlanes(GetOsteotomyPlan().cut_planes, points_K);
  }
  return EvaluateCloud(geometry.name, points_K);
}

eval::DexelBlockOptions StockOptions(const TrialGeometry& geometry, const TrialSetup& setup) {
  if (geometry.task != eval::TaskGeometry::kOsteotomySlab) return setup.block;
  return OsteotomyStockOptions(GetOsteotomyPlan(), setup.block);
}

eval::MillingTaskOptions TaskOptions(const TrialGeometry& geometry, const TrialSetup& setup) {
  eval::MillingTaskOptions task = setup.task;
  task.geometry = geometry.task;
  if (geometry.task == eval::TaskGeometry::kOsteotomySlab) {
    const OsteotomyPlan& plan = GetOsteotomyPlan();
    task.slab_half_thickness_mm = plan.slab_half_thickness_mm;
    task.slab_section_radius_mm = plan.section_radius_mm;
  }
  return task;
}

}  // namespace internal

namespace {

using Eigen::Vector3d;

// The trial's identity: geometry, mode, trial number, operator and seed.
TrialResult NewTrialResult(const ExperimentConfig& config, const internal::TrialGeometry& geometry,
                           control::Mode mode, int trial) {
  TrialResult res;
  res.geometry = geometry.name;
  res.mode = std::string(control::ToString(mode));
  res.trial = trial;
  res.operator_name =
      config.operators[static_cast<std::size_t>(trial - 1) % config.operators.size()].name;
  res.seed = internal::TrialSeed(config, geometry, trial);
  res.dir = "trials/" + res.geometry + "_" + res.mode + "_" + std::to_string(trial);
  return res;
}

// Runs the operator's milling through the pipeline, cutting `block`, at the
// config's rate until the plan and the settle time are done. Draws the
// operator's realisation from `rng`; fills the tick counters of `res`.
void SimulateMilling(const ExperimentConfig& config, const internal::TrialGeometry& geometry,
                     const internal::TrialSetup& setup, std::mt19937_64& rng,
                     eval::DexelBlock* block, TrialResult* res) {
  const eval::OperatorProfile& profile =
      config.operators[static_cast<std::size_t>(res->trial - 1) % config.operators.size()];
  const double dt = 1.0 / config.rate_hz;
  const eval::MillingTaskOptions task = internal::TaskOptions(geometry, setup);
  eval::Operator op(eval::PlanMillingPath(task, profile), profile, rng);
  internal::MillingRig rig(config, geometry, setup, setup.pipeline, res->seed, block);
  const std::int64_t steps =
      op.NumSteps(config.rate_hz) + static_cast<std::int64_t>(config.settle_s * config.rate_hz);
  eval::HandFeedback feedback;
  for (std::int64_t k = 0; k <= steps; ++k) {
    const eval::HandPose& hand = k == 0 ? op.pose() : op.Step(dt, feedback);
    rig.Tick(k, hand, &feedback, res);
  }
  rig.FinishCut();
  res->milling_time_s = static_cast<double>(steps) * dt;
  res->overflows = block->stats().overflows;
}

// Digitizes the milled surface (drawing from `rng`), fits the geometry's
// reference and fills the statistics of `res`.
CloudEvaluation DigitizeAndFit(const internal::TrialGeometry& geometry,
                               const eval::DexelBlock& block, const eval::NominalSurface& nominal,
                               const internal::TrialSetup& setup, std::mt19937_64& rng,
                               Eigen::Matrix3Xd* pts, TrialResult* res) {
  const eval::DigitizedCloud cloud = eval::Digitize(block, nominal, setup.digitizer, rng);
  res->digitizer = {cloud.requested, cloud.attempts, cloud.misses, cloud.started_inside,
                    static_cast<int>(cloud.points_K.size())};
  pts->resize(3, static_cast<Eigen::Index>(cloud.points_K.size()));
  for (std::size_t i = 0; i < cloud.points_K.size(); ++i)
    pts->col(static_cast<Eigen::Index>(i)) = cloud.points_K[i];
  CloudEvaluation evaluation = internal::EvaluateTrialCloud(geometry, *pts);
  res->cut_planes = evaluation.cut_planes;
  const eval::DeviationStats& stats = evaluation.stats;
  res->pv_minzone_mm = evaluation.pv_minzone_mm;
  res->fit = evaluation.fit;
  res->n = stats.n;
  res->rms_mm = stats.rms;
  res->var_mm2 = stats.var;
  res->min_mm = stats.min;
  res->max_mm = stats.max;
  res->mean_mm = stats.mean;
  res->pv_mm = stats.pv;
  res->model_json = evaluation.model_json;
  return evaluation;
}

// deviations.csv, cloud.pcd and deviation_map.csv (a 0.25 mm grid of the
// milled surface against the nominal; not for the osteotomy) under
// out_dir / res.dir.
void WriteTrialFiles(const eval::DexelBlock& block, const eval::NominalSurface& nominal,
                     const Eigen::Matrix3Xd& pts, const std::vector<double>& d,
                     const std::filesystem::path& out_dir, const TrialResult& res) {
  const auto dir = out_dir / res.dir;
  std::string csv = "x_mm,y_mm,z_mm,d_mm\n";
  char row[160];
  for (std::size_t i = 0; i < d.size(); ++i) {
    const auto p = pts.col(static_cast<Eigen::Index>(i));
    std::snprintf(row, sizeof(row), "%.9g,%.9g,%.9g,%.9g\n", p.x(), p.y(), p.z(), d[i]);
    csv += row;
  }
  WriteFileAtomically(dir / "deviations.csv", csv);
  eval::WritePcdBinary(dir / "cloud.pcd", pts, d, "d");
  // The osteotomy's cut faces are vertical: a map over x, y of K would be
  // empty (results.json names no map for those trials).
  if (res.cut_planes.empty()) {
    WriteFileAtomically(dir / "deviation_map.csv", DeviationMapCsv(block, nominal));
  }
}

}  // namespace

TrialResult RunTrial(const ExperimentConfig& config, const std::string& geometry_name,
                     control::Mode mode, int trial, const std::filesystem::path& out_dir) {
  const auto wall_start = std::chrono::steady_clock::now();
  const internal::TrialGeometry& geometry = internal::GetTrialGeometry(geometry_name);
  TrialResult res = NewTrialResult(config, geometry, mode, trial);
  // One stream per trial: the operator's realisation first, then the digitizer.
  std::mt19937_64 rng(res.seed);
  const internal::TrialSetup setup = internal::MakeTrialSetup(config, mode);
  eval::DexelBlock block(internal::StockOptions(geometry, setup));
  if (mode == control::Mode::kSam) {
    internal::SimulateSamMilling(config, geometry, setup, rng, &block, &res);
  } else {
    SimulateMilling(config, geometry, setup, rng, &block, &res);
  }
  const std::unique_ptr<eval::NominalSurface> nominal = internal::MakeNominal(geometry, setup);
  Eigen::Matrix3Xd pts;
  const CloudEvaluation evaluation =
      DigitizeAndFit(geometry, block, *nominal, setup, rng, &pts, &res);
  WriteTrialFiles(block, *nominal, pts, evaluation.d_mm, out_dir, res);
  // The osteotomy's stock is a box, not the bone: volumes against the plan
  // would count the box's corners; they stay null (results.json).
  if (geometry.task != eval::TaskGeometry::kOsteotomySlab) {
    const eval::PlanVolumes volumes = TrialPlanVolumes(block, *nominal);
    res.overcut_volume_mm3 = volumes.overcut_volume_mm3;
    res.undercut_volume_mm3 = volumes.undercut_volume_mm3;
  }
  res.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return res;
}

}  // namespace atc::experiment
