#pragma once
// Synthetic point clouds with known truth for the fit tests: a pocket floor
// (plane) and a milled half sphere, with per-axis Gaussian pointer noise
// (the FP6000's 0.15 mm), placed at an arbitrary pose.

#include <cmath>
#include <numbers>
#include <random>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "atc/geometry/rigid_transform.h"

#include "utils/test_meshes.h"

namespace atc::eval::testing {

/// A random rotation (uniform via a normalised Gaussian quaternion) and a
/// translation of `offset_mm` along a random direction.
inline geometry::RigidTransform RandomPose(std::mt19937_64& rng, double offset_mm) {
  std::normal_distribution<double> g(0, 1);
  const Eigen::Quaterniond quat = Eigen::Quaterniond{g(rng), g(rng), g(rng), g(rng)}.normalized();
  return geometry::RigidTransform(quat.toRotationMatrix(),
                                  offset_mm * atc::testing::RandomUnitVector(rng));
}

/// n points uniform on the square [-half, half]^2 of the plane z = 0 of frame
/// F (the fitted feature), with N(0, sigma) noise on each axis, expressed in W via X_WF. The
/// true plane in W: normal R_WF z, offset normal.p_WF.
inline Eigen::Matrix3Xd MakePlaneCloud(std::mt19937_64& rng, int n, double sigma,
                                       const geometry::RigidTransform& X_WF,
                                       double half_mm = 12.0) {
  std::uniform_real_distribution<double> u(-half_mm, half_mm);
  std::normal_distribution<double> g(0, 1);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d p_F{u(rng), u(rng), 0};
    if (sigma > 0) p_F += sigma * Eigen::Vector3d{g(rng), g(rng), g(rng)};
    p.col(i) = X_WF * p_F;
  }
  return p;
}

/// n points uniform in area on the cap of polar angle <= max_polar_rad of
/// the sphere of radius R centred at the origin of frame F (axis +z of F,
/// towards the pole), with N(0, sigma) noise on each axis, in W.
inline Eigen::Matrix3Xd MakeSphereCapCloud(std::mt19937_64& rng, int n, double radius_mm,
                                           double sigma, const geometry::RigidTransform& X_WF,
                                           double max_polar_rad = std::numbers::pi / 2) {
  std::uniform_real_distribution<double> uz(std::cos(max_polar_rad), 1.0);
  std::uniform_real_distribution<double> uphi(0, 2 * std::numbers::pi);
  std::normal_distribution<double> g(0, 1);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) {
    const double z = uz(rng);
    const double rho = std::sqrt(std::max(0.0, 1 - z * z));
    const double phi = uphi(rng);
    Eigen::Vector3d p_F = radius_mm * Eigen::Vector3d(rho * std::cos(phi), rho * std::sin(phi), z);
    if (sigma > 0) p_F += sigma * Eigen::Vector3d{g(rng), g(rng), g(rng)};
    p.col(i) = X_WF * p_F;
  }
  return p;
}

/// Fibonacci points on the cap (deterministic, evenly spread), no noise.
inline Eigen::Matrix3Xd FibonacciCap(int n, double radius_mm, double max_polar_rad) {
  Eigen::Matrix3Xd p(3, n);
  const double golden = std::numbers::pi * (3 - std::sqrt(5.0));
  const double z0 = std::cos(max_polar_rad);
  for (int i = 0; i < n; ++i) {
    const double z = 1 - (1 - z0) * (i + 0.5) / n;
    const double rho = std::sqrt(std::max(0.0, 1 - z * z));
    p.col(i) =
        radius_mm * Eigen::Vector3d(rho * std::cos(golden * i), rho * std::sin(golden * i), z);
  }
  return p;
}

}  // namespace atc::eval::testing
