// Fits of Tables 1 and 2 at the paper's largest cloud (3500 points), with
// the closed-form / Gauss-Newton peers and the parts of a full fit in the
// same run. Goal: BM_FitPlane/3500 and BM_FitSphere/3500 under 1 ms each.
//
// Allocator note: a fit allocates ~1 MB (mostly inside Ceres) and frees it
// again. With glibc's default trim threshold the heap is returned to the
// system after each iteration and re-faulted in the next one, which in this
// VM costs ~4 ms per 3500-point iteration, 10x the fit itself. To measure
// the fit, run with MALLOC_TRIM_THRESHOLD_=1000000000; the fastest
// repetition is reported as "_min" (--benchmark_repetitions=5).
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <benchmark/benchmark.h>

#include "atc/eval/fit/min_zone.h"
#include "atc/eval/fit/plane_fit.h"
#include "atc/eval/fit/sphere_fit.h"

namespace atc::eval {
namespace {

constexpr double kSigma = 0.15;

// The machine is shared: with --benchmark_repetitions=N the fastest
// repetition is the best estimate of the intrinsic cost.
double MinOf(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }
constexpr double kRadius = 15.0;

Eigen::Matrix3d Tilt() {
  return Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, -2, 0.7).normalized()).toRotationMatrix();
}

// Pocket floor, 24 x 24 mm, tilted, 1000 mm from the origin.
Eigen::Matrix3Xd PlaneCloud(int n) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-12, 12);
  std::normal_distribution<double> g(0, kSigma);
  const Eigen::Matrix3d R = Tilt();
  const Eigen::Vector3d t(700, -500, 500);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d on_plane{u(rng), u(rng), 0.0};
    const Eigen::Vector3d noise{g(rng), g(rng), g(rng)};
    p.col(i) = R * (on_plane + noise) + t;
  }
  return p;
}

// Uniform-area hemisphere of R = 15 mm, 1000 mm from the origin.
Eigen::Matrix3Xd SphereCloud(int n) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> uz(0, 1), uphi(0, 2 * std::numbers::pi);
  std::normal_distribution<double> g(0, kSigma);
  const Eigen::Matrix3d R = Tilt();
  const Eigen::Vector3d t(700, -500, 500);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) {
    const double z = uz(rng), phi = uphi(rng), rho = std::sqrt(1 - z * z);
    const Eigen::Vector3d s =
        kRadius * Eigen::Vector3d(rho * std::cos(phi), rho * std::sin(phi), z) +
        Eigen::Vector3d{g(rng), g(rng), g(rng)};
    p.col(i) = R * s + t;
  }
  return p;
}

// Full fit: Ceres solve, statistics, covariance and minimum zone.
void BM_FitPlane(benchmark::State& state) {
  const Eigen::Matrix3Xd p = PlaneCloud(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    PlaneFitResult r = FitPlane(p);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_FitPlane)
    ->Arg(1200)
    ->Arg(3500)
    ->Unit(benchmark::kMicrosecond)
    ->ComputeStatistics("min", MinOf);

// Ceres solve and statistics only (no covariance, no minimum zone).
void BM_FitPlaneSolveOnly(benchmark::State& state) {
  const Eigen::Matrix3Xd p = PlaneCloud(static_cast<int>(state.range(0)));
  PlaneFitOptions options;
  options.solver.compute_covariance = false;
  options.solver.compute_min_zone = false;
  for (auto _ : state) {
    PlaneFitResult r = FitPlane(p, options);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_FitPlaneSolveOnly)
    ->Arg(3500)
    ->Unit(benchmark::kMicrosecond)
    ->ComputeStatistics("min", MinOf);

// Peer: centroid + eigenvector of the centred covariance.
void BM_FitPlaneClosedForm(benchmark::State& state) {
  const Eigen::Matrix3Xd p = PlaneCloud(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    Plane r = FitPlaneClosedForm(p);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_FitPlaneClosedForm)
    ->Arg(3500)
    ->Unit(benchmark::kMicrosecond)
    ->ComputeStatistics("min", MinOf);

void BM_PlaneMinZone(benchmark::State& state) {
  const Eigen::Matrix3Xd p = PlaneCloud(static_cast<int>(state.range(0)));
  const Plane ls = FitPlaneClosedForm(p);
  for (auto _ : state) {
    PlaneMinZone r = ComputePlaneMinZone(p, ls.normal);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_PlaneMinZone)
    ->Arg(3500)
    ->Unit(benchmark::kMicrosecond)
    ->ComputeStatistics("min", MinOf);

// Full fit with the given radius (Table 2).
void BM_FitSphere(benchmark::State& state) {
  const Eigen::Matrix3Xd p = SphereCloud(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    SphereFitResult r = FitSphereGivenRadius(p, kRadius);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_FitSphere)
    ->Arg(1200)
    ->Arg(3500)
    ->Unit(benchmark::kMicrosecond)
    ->ComputeStatistics("min", MinOf);

void BM_FitSphereSolveOnly(benchmark::State& state) {
  const Eigen::Matrix3Xd p = SphereCloud(static_cast<int>(state.range(0)));
  SphereFitOptions options;
  options.solver.compute_covariance = false;
  options.solver.compute_min_zone = false;
  for (auto _ : state) {
    SphereFitResult r = FitSphereGivenRadius(p, kRadius, options);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_FitSphereSolveOnly)
    ->Arg(3500)
    ->Unit(benchmark::kMicrosecond)
    ->ComputeStatistics("min", MinOf);

void BM_FitSphereFreeRadius(benchmark::State& state) {
  const Eigen::Matrix3Xd p = SphereCloud(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    SphereFitResult r = FitSphereFreeRadius(p);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_FitSphereFreeRadius)
    ->Arg(3500)
    ->Unit(benchmark::kMicrosecond)
    ->ComputeStatistics("min", MinOf);

// Peer: own Gauss-Newton from the algebraic start (no Ceres).
void BM_FitSphereGaussNewton(benchmark::State& state) {
  const Eigen::Matrix3Xd p = SphereCloud(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    const Sphere start = FitSphereAlgebraic(p);
    Sphere r = FitSphereGaussNewton(p, Sphere{start.center_mm, kRadius}, true);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_FitSphereGaussNewton)
    ->Arg(3500)
    ->Unit(benchmark::kMicrosecond)
    ->ComputeStatistics("min", MinOf);

void BM_SphereMinZone(benchmark::State& state) {
  const Eigen::Matrix3Xd p = SphereCloud(static_cast<int>(state.range(0)));
  const SphereFitResult ls = FitSphereGivenRadius(p, kRadius);
  for (auto _ : state) {
    SphereMinZone r = ComputeSphereMinZone(p, ls.sphere.center_mm);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_SphereMinZone)
    ->Arg(3500)
    ->Unit(benchmark::kMicrosecond)
    ->ComputeStatistics("min", MinOf);

}  // namespace
}  // namespace atc::eval
