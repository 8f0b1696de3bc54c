// BM_PipelineTick/N: the whole ATC tick (tracker poses -> BC -> KC -> speed law ->
// motors -> feedback), without IO, on a terrain of about N triangles, with an
// in-memory tracker and motor bus. p99 as the user counter p99_us.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>

#include "atc/geometry/primitives.h"
#include "atc/kinematics/xyz_stage.h"
#include "atc/pipeline/atc_pipeline.h"
#include "atc/pipeline/fakes.h"

namespace {

using Eigen::Vector3d;

double Surface(double x, double y) {
  return 2.0 * std::sin(0.21 * x) * std::cos(0.17 * y) + 0.6 * std::sin(0.9 * x + 0.4 * y);
}

void BM_PipelineTick(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int cells = std::max(2, static_cast<int>(std::lround(std::sqrt(n / 2.0))));
  const auto mesh = atc::geometry::MakeHeightField(-30, 30, -30, 30, cells, Surface);
  const atc::geometry::CollisionWorld world(mesh);
  atc::pipeline::PipelineCalibration calibration;
  calibration.p_DH_D = Vector3d(0, 0, -150);
  atc::kinematics::XyzStageOptions stage;
  stage.p_CH_C = calibration.p_DH_D;
  const atc::kinematics::XyzStage model(stage);
  // Hand: comes down from 5 mm above, then a back-and-forth raster at 30 mm/s
  // (continuous, period 16 s) pressing 1 mm into the surface, 10 Hz tremor.
  auto home_at = [](double t) {
    const double u = std::fmod(30.0 * t, 80.0);
    const double x = u < 40 ? -20 + u : 60 - u;
    const double v = std::fmod(t, 16.0);
    const double y = (v < 8 ? -16 + 4 * v : 48 - 4 * v) + 0.2 * std::sin(2 * M_PI * 10 * t);
    const double press = t < 0.3 ? 5.0 - 20.0 * t : -1.0;
    return Vector3d(x, y, Surface(x, y) + 2.5 + press);
  };
  atc::pipeline::FakeTracker tracker([&](atc::pipeline::TrackedBody body, double t) {
    if (body == atc::pipeline::TrackedBody::kBone) return atc::geometry::RigidTransform();
    return atc::geometry::RigidTransform::Translation(home_at(t) - calibration.p_DH_D);
  });
  atc::pipeline::FakeMotorBus motors;
  atc::pipeline::PipelineOptions options;
  options.recover_hold_s = 0.0;
  atc::pipeline::AtcPipeline pipeline(&world, &model, &motors, &tracker, calibration, options);
  std::vector<double> us;
  us.reserve(1 << 16);
  double t = 0;
  long operating = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto& r = pipeline.Tick(t);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(r.spindle_rpm);
    operating += r.safe_cause == atc::pipeline::SafeCause::kNone;
    us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    t += 1e-3;
  }
  std::sort(us.begin(), us.end());
  state.counters["median_us"] = us[us.size() / 2];
  state.counters["p99_us"] =
      us[std::min(us.size() - 1, static_cast<std::size_t>(0.99 * us.size()))];
  state.counters["operating_fraction"] = static_cast<double>(operating) / us.size();
  state.counters["triangles"] = static_cast<double>(mesh.num_triangles());
}
BENCHMARK(BM_PipelineTick)->Arg(100000)->Unit(benchmark::kMicrosecond);

}  // namespace
