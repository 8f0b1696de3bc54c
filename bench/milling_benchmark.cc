// Material removal benchmarks. BM_MillTrial mills one full trial as the
// experiment cuts it (steps merged within the experiment's cut_tolerance_mm):
// the default pocket raster (99.4 s of motion at 1 kHz, 15 mm/s, 7 layers,
// tremor and drift, fixed seed) into the default 50 x 50 x 30 mm block at
// 0.05 mm. BM_MillTrial_StepByStep cuts every 1 kHz step, the baseline in
// the same run.
#include <chrono>
#include <cstdint>
#include <memory>
#include <random>

#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include "atc/eval/digitize/digitizer.h"
#include "atc/eval/milling/dexel_block.h"
#include "atc/eval/milling/merged_cut.h"
#include "atc/eval/milling/surface_mesh.h"
#include "atc/eval/milling/test_trajectories.h"
#include "atc/experiment/experiment.h"

#ifdef ATC_HAVE_OPENVDB
#include <openvdb/openvdb.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/ParticlesToLevelSet.h>
#endif

namespace atc::eval {
namespace {

const BurrTrajectory& PocketTrial() {
  static const BurrTrajectory trajectory = [] {
    std::mt19937_64 rng(20240501);
    return GeneratePocketRaster(PocketRasterOptions{}, rng);
  }();
  return trajectory;
}

double PeakRssMiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

// Mills the trajectory through a MergedCut of tolerance `tolerance_mm` (0:
// every step as it is).
void MillMerged(const BurrTrajectory& trajectory, double tolerance_mm, DexelBlock* block) {
  MergedCut cut(block, {.tolerance_mm = tolerance_mm});
  for (std::size_t k = 1; k < trajectory.p_KT.size(); ++k) {
    cut.Step(trajectory.p_KT[k - 1], trajectory.p_KT[k], trajectory.burr_radius,
             trajectory.cutting[k] != 0);
  }
  cut.Flush();
}

void MillTrialBenchmark(benchmark::State& state, double tolerance_mm) {
  const BurrTrajectory& trajectory = PocketTrial();
  DexelBlockOptions options;
  options.resolution = 0.05;
  options.max_intervals = static_cast<int>(state.range(0));
  options.reserve_capsules = static_cast<std::int64_t>(trajectory.p_KT.size());
  DexelBlockStats stats;
  std::size_t bytes = 0;
  double removed = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    auto block = std::make_unique<DexelBlock>(options);
    state.ResumeTiming();
    MillMerged(trajectory, tolerance_mm, block.get());
    benchmark::DoNotOptimize(block->RemovedVolume());
    state.PauseTiming();
    stats = block->stats();
    bytes = block->MemoryBytes();
    removed = block->RemovedVolume();
    block.reset();
    state.ResumeTiming();
  }
  const double steps = static_cast<double>(trajectory.p_KT.size() - 1);
  state.counters["capsules"] = steps;
  state.counters["cut_capsules"] = static_cast<double>(stats.cutting_steps);
  state.counters["capsules_per_s"] =
      benchmark::Counter(steps, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["motion_s"] = trajectory.duration();
  state.counters["overflows"] = static_cast<double>(stats.overflows);
  state.counters["max_intervals_used"] = static_cast<double>(stats.max_intervals_used);
  state.counters["columns_per_capsule"] =
      static_cast<double>(stats.column_evaluations) / std::max(1.0, steps);
  state.counters["skipped_columns_per_capsule"] =
      static_cast<double>(stats.skipped_columns) / std::max(1.0, steps);
  state.counters["block_MiB"] = static_cast<double>(bytes) / (1024.0 * 1024.0);
  state.counters["peak_rss_MiB"] = PeakRssMiB();
  state.counters["removed_mm3"] = removed;
}
void BM_MillTrial(benchmark::State& state) {
  MillTrialBenchmark(state, experiment::ExperimentConfig{}.cut_tolerance_mm);
}
BENCHMARK(BM_MillTrial)->Arg(12)->Arg(8)->Arg(4)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_MillTrial_StepByStep(benchmark::State& state) { MillTrialBenchmark(state, 0.0); }
BENCHMARK(BM_MillTrial_StepByStep)->Arg(12)->Unit(benchmark::kMillisecond)->Iterations(2);

// Blocks milled once with the default pocket raster and half-sphere milling.
const DexelBlock& MilledBlock(int which) {
  static const DexelBlock* blocks[2] = {nullptr, nullptr};
  if (blocks[which] == nullptr) {
    std::mt19937_64 rng(20240501);
    auto* block = new DexelBlock();
    MillTrajectory(which == 0 ? PocketTrial() : GenerateHemisphereMilling({}, rng), block);
    blocks[which] = block;
  }
  return *blocks[which];
}

// One digitized cloud of 3500 points (the paper's maximum) with exact or
// dexel-only contact: arg 0 = pocket floor, 1 = half sphere; arg 1 = mode.
void BM_DigitizeCloud(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  const DexelBlock& block = MilledBlock(which);
  const PocketFloor floor;
  const Hemisphere sphere;
  const NominalSurface& surface = which == 0 ? static_cast<const NominalSurface&>(floor) : sphere;
  DigitizerOptions options;
  options.min_points = options.max_points = 3500;
  options.probe_mode = state.range(1) == 0 ? ProbeMode::kExact : ProbeMode::kDexel;
  std::mt19937_64 rng(7);
  std::size_t points = 0;
  for (auto _ : state) {
    const DigitizedCloud cloud = Digitize(block, surface, options, rng);
    points = cloud.points_K.size();
    benchmark::DoNotOptimize(cloud.points_K.data());
  }
  state.counters["points"] = static_cast<double>(points);
  state.counters["points_per_s"] = benchmark::Counter(
      static_cast<double>(points), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_DigitizeCloud)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->ArgNames({"sphere", "dexel_only"})
    ->Unit(benchmark::kMillisecond);

// Surface mesh of the milled pocket block at the default 0.2 mm lattice.
void BM_SurfaceMesh(benchmark::State& state) {
  const DexelBlock& block = MilledBlock(0);
  std::size_t triangles = 0;
  for (auto _ : state) {
    const SurfaceMesh mesh = ExtractSurfaceMesh(block);
    triangles = mesh.triangles.size();
    benchmark::DoNotOptimize(mesh.vertices_K.data());
  }
  state.counters["triangles"] = static_cast<double>(triangles);
}
BENCHMARK(BM_SurfaceMesh)->Unit(benchmark::kMillisecond);

#ifdef ATC_HAVE_OPENVDB
// Peer (option ATC_WITH_OPENVDB, libopenvdb-dev 10.0.1): the same first steps
// of the pocket trial subtracted from an OpenVDB narrow-band level set of the
// block at the same 0.05 mm. 10.0.1 has no capsule level sets, so each step is
// the sphere at its end point (a sphere chain); spheres are rasterised in
// batches (ParticlesToLevelSet) and each batch removed with one csgDifference,
// the fastest use measured in the milling peers' notes. Compare
// with BM_MillPeer_Dexel on the same steps for the ratio.
constexpr int kPeerSteps = 2000;
constexpr int kPeerBatch = 250;

struct SphereBatch {
  using PosType = openvdb::Vec3R;
  std::vector<openvdb::Vec3R> centres;
  double radius{2.5};
  std::size_t size() const { return centres.size(); }
  void getPos(std::size_t n, openvdb::Vec3R& xyz) const { xyz = centres[n]; }
  void getPosRad(std::size_t n, openvdb::Vec3R& xyz, openvdb::Real& rad) const {
    xyz = centres[n];
    rad = radius;
  }
};

void BM_MillPeer_OpenVDB(benchmark::State& state) {
  openvdb::initialize();
  const BurrTrajectory& trajectory = PocketTrial();
  const double voxel = 0.05;
  const float half_width = 3.0f;
  const auto transform = openvdb::math::Transform::createLinearTransform(voxel);
  double build_s = 0.0;
  double mem_mib = 0.0;
  double active = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    const auto t0 = std::chrono::steady_clock::now();
    const openvdb::BBoxd box(openvdb::Vec3d(-25.0, -25.0, -30.0), openvdb::Vec3d(25.0, 25.0, 0.0));
    openvdb::FloatGrid::Ptr block =
        openvdb::tools::createLevelSetBox<openvdb::FloatGrid>(box, *transform, half_width);
    build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    state.ResumeTiming();
    for (int first = 1; first <= kPeerSteps; first += kPeerBatch) {
      SphereBatch batch;
      batch.radius = trajectory.burr_radius;
      for (int k = first; k < std::min(first + kPeerBatch, kPeerSteps + 1); ++k) {
        const Eigen::Vector3d& p = trajectory.p_KT[k];
        batch.centres.emplace_back(p.x(), p.y(), p.z());
      }
      openvdb::FloatGrid::Ptr spheres =
          openvdb::createLevelSet<openvdb::FloatGrid>(voxel, half_width);
      openvdb::tools::ParticlesToLevelSet<openvdb::FloatGrid> raster(*spheres);
      raster.setRmin(0.0);
      raster.rasterizeSpheres(batch);
      raster.finalize(true);
      openvdb::tools::csgDifference(*block, *spheres);
    }
    state.PauseTiming();
    mem_mib = static_cast<double>(block->memUsage()) / (1024.0 * 1024.0);
    active = static_cast<double>(block->activeVoxelCount());
    state.ResumeTiming();
  }
  state.counters["steps"] = kPeerSteps;
  state.counters["steps_per_s"] =
      benchmark::Counter(kPeerSteps, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["block_build_s"] = build_s;
  state.counters["grid_MiB"] = mem_mib;
  state.counters["active_voxels"] = active;
}
// Wall clock: OpenVDB runs on all cores through TBB.
BENCHMARK(BM_MillPeer_OpenVDB)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
#endif

// The dexel grid on the same first steps as the OpenVDB peer (for the ratio).
void BM_MillPeer_Dexel(benchmark::State& state) {
  const BurrTrajectory& trajectory = PocketTrial();
  constexpr int kSteps = 2000;  // = kPeerSteps
  for (auto _ : state) {
    state.PauseTiming();
    auto block = std::make_unique<DexelBlock>();
    state.ResumeTiming();
    for (int k = 1; k <= kSteps; ++k) {
      block->Cut(trajectory.p_KT[k - 1], trajectory.p_KT[k], trajectory.burr_radius, true);
    }
    state.PauseTiming();
    block.reset();
    state.ResumeTiming();
  }
  state.counters["steps_per_s"] =
      benchmark::Counter(kSteps, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_MillPeer_Dexel)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace atc::eval
