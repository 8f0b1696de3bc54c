// Real-time queries of the kinematic controller (one call each per 1 ms tick)
// and the calibration fits (offline, for scale).
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <benchmark/benchmark.h>

#include "atc/calibration/pivot.h"
#include "atc/calibration/registration.h"
#include "atc/control/modes.h"
#include "atc/control/speed_law.h"
#include "atc/kinematics/handheld_2r1p.h"
#include "atc/kinematics/xyz_stage.h"

namespace {

std::vector<Eigen::Vector3d> Targets(const Eigen::Vector3d& centre, double half) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-half, half);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < 1024; ++i) out.push_back(centre + Eigen::Vector3d{u(rng), u(rng), u(rng)});
  return out;
}

template <typename Model>
void BM_Inverse(benchmark::State& state) {
  const Model model;
  const auto targets = Targets(model.HomePosition(), 20.0);  // inside and outside
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.Inverse(targets[i++ & 1023]));
  }
}
BENCHMARK_TEMPLATE(BM_Inverse, atc::kinematics::XyzStage);
BENCHMARK_TEMPLATE(BM_Inverse, atc::kinematics::Handheld2R1P);

template <typename Model>
void BM_ReachabilityMargin(benchmark::State& state) {
  const Model model;
  const auto targets = Targets(model.HomePosition(), 20.0);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.ReachabilityMargin(targets[i++ & 1023]));
  }
}
BENCHMARK_TEMPLATE(BM_ReachabilityMargin, atc::kinematics::XyzStage);
BENCHMARK_TEMPLATE(BM_ReachabilityMargin, atc::kinematics::Handheld2R1P);

void BM_Handheld2R1PForward(benchmark::State& state) {
  const atc::kinematics::Handheld2R1P model;
  Eigen::Vector3d q(0.1, -0.05, 3.0);
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.Forward(q));
    q[0] = -q[0];
  }
}
BENCHMARK(BM_Handheld2R1PForward);

void BM_SpeedLawAndOscillator(benchmark::State& state) {
  const atc::control::SpeedLaw law;
  const atc::control::SmoothingOscillator osc;
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(law.Rpm(2.0 + 0.001 * (t - 1.0)));
    benchmark::DoNotOptimize(osc.Offset(t, Eigen::Vector3d(0.05, 0.0, 1.0)));
    t += 1e-3;
  }
}
BENCHMARK(BM_SpeedLawAndOscillator);

void BM_RegisterPointPairs(benchmark::State& state) {
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-12.5, 12.5);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(1.0, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  std::vector<Eigen::Vector3d> a, c;
  for (int i = 0; i < state.range(0); ++i) {
    a.push_back(Eigen::Vector3d{u(rng), u(rng), u(rng)});
    c.push_back(R * a.back() + Eigen::Vector3d(100, 200, 300));
  }
  for (auto _ : state) benchmark::DoNotOptimize(atc::calibration::RegisterPointPairs(a, c));
}
BENCHMARK(BM_RegisterPointPairs)->Arg(8)->Arg(64)->Arg(512);

void BM_PivotCalibration(benchmark::State& state) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::vector<atc::geometry::RigidTransform> poses;
  const Eigen::Vector3d tip(3, -5, 150), pivot(100, 200, 1500);
  for (int i = 0; i < state.range(0); ++i) {
    const double about_x = u(rng);
    const double about_y = u(rng);
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(about_x, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(about_y, Eigen::Vector3d::UnitY()))
                                  .toRotationMatrix();
    poses.emplace_back(R, pivot - R * tip);
  }
  for (auto _ : state) benchmark::DoNotOptimize(atc::calibration::PivotCalibration(poses));
}
BENCHMARK(BM_PivotCalibration)->Arg(100)->Arg(1000);

}  // namespace
