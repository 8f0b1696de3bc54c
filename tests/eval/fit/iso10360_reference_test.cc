// Reference data sets with known least-squares solutions, built the way ISO
// 10360-6 builds its test data: points are placed on a chosen model and moved
// off it by residuals projected orthogonal to the columns of the model's
// Jacobian, so that the chosen model satisfies the normal equations J^T r = 0
// exactly (and, with residuals small against the spread of the points, is the
// minimum). Our fits must reproduce it within 1e-9 mm / 1e-9 rad at several
// scales, offsets from the origin and residual sizes. These data sets are
// self-made in the standard's manner, not certified reference data.
#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "atc/eval/fit/plane_fit.h"
#include "atc/eval/fit/sphere_fit.h"

namespace atc::eval {
namespace {

// r0 minus its projection on the column space of A (Householder QR).
Eigen::VectorXd OrthogonalToColumns(const Eigen::MatrixXd& A, const Eigen::VectorXd& r0) {
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
  const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(A.rows(), A.cols());
  Eigen::VectorXd r = r0 - Q * (Q.transpose() * r0);
  r -= Q * (Q.transpose() * r);  // A second pass removes the rounding of the first.
  return r;
}

struct Case {
  double scale_mm;   // Half-width of the plane patch, or the sphere radius.
  double offset_mm;  // Distance of the model from the origin.
  double noise_mm;   // Standard deviation of the residuals before projection.
};

std::string Name(const Case& c) {
  return "scale " + std::to_string(c.scale_mm) + " offset " + std::to_string(c.offset_mm) +
         " noise " + std::to_string(c.noise_mm);
}

std::vector<Case> Cases() {
  std::vector<Case> cases;
  for (double scale : {1.0, 15.0, 300.0}) {
    for (double offset : {0.0, 1000.0}) {
      for (double noise : {0.0, 0.001, 0.15}) cases.push_back({scale, offset, noise});
    }
  }
  return cases;
}

Eigen::Vector3d RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  return Eigen::Vector3d{g(rng), g(rng), g(rng)}.normalized();
}

TEST(Iso10360Reference, PlaneFitReproducesTheKnownSolution) {
  std::mt19937_64 rng(10360);
  for (const Case& c : Cases()) {
    const Eigen::Vector3d n = RandomUnit(rng);
    const Eigen::Vector3d e1 = n.unitOrthogonal();
    const Eigen::Vector3d e2 = n.cross(e1);
    const Eigen::Vector3d origin = c.offset_mm * RandomUnit(rng);
    const int count = 200;
    std::uniform_real_distribution<double> u(-c.scale_mm, c.scale_mm);
    std::normal_distribution<double> g(0, 1);
    Eigen::MatrixXd A(count, 3);
    Eigen::VectorXd r0(count);
    for (int i = 0; i < count; ++i) {
      A.row(i) << 1.0, u(rng), u(rng);
      r0[i] = c.noise_mm * g(rng);
    }
    // d_i = n.p_i - offset: d/d(offset) = -1, d/d(tilt along e1, e2) = a_i, b_i.
    const Eigen::VectorXd r = OrthogonalToColumns(A, r0);
    Eigen::Matrix3Xd p(3, count);
    for (int i = 0; i < count; ++i) p.col(i) = origin + A(i, 1) * e1 + A(i, 2) * e2 + r[i] * n;
    PlaneFitOptions o;
    o.outward_hint = n;
    o.solver.compute_min_zone = false;
    const PlaneFitResult fit = FitPlane(p, o);
    ASSERT_TRUE(fit.summary.IsUsable()) << Name(c);
    const Eigen::Vector3d centroid = origin + A.col(1).mean() * e1 + A.col(2).mean() * e2;
    EXPECT_LT(std::atan2(fit.plane.normal.cross(n).norm(), fit.plane.normal.dot(n)), 1e-9)
        << Name(c);
    EXPECT_LT(std::abs(fit.plane.SignedDistance(centroid)), 1e-9) << Name(c);
    for (int i = 0; i < count; ++i) {
      ASSERT_NEAR(fit.deviations_mm[static_cast<std::size_t>(i)], r[i], 1e-9) << Name(c);
    }
  }
}

// Points on the lower hemisphere (a milled bowl) of the chosen sphere.
void SphereCase(const Case& c, bool free_radius, std::mt19937_64& rng) {
  const Eigen::Vector3d center = c.offset_mm * RandomUnit(rng);
  const double R = c.scale_mm;
  const int count = 200;
  std::normal_distribution<double> g(0, 1);
  Eigen::Matrix3Xd u(3, count);
  for (int i = 0; i < count; ++i) {
    Eigen::Vector3d v = RandomUnit(rng);
    v.z() = -std::abs(v.z());
    u.col(i) = v;
  }
  // d_i = |p_i - c| - R: d/dc = -u_i^T, d/dR = -1 (free radius only).
  Eigen::MatrixXd A(count, free_radius ? 4 : 3);
  Eigen::VectorXd r0(count);
  for (int i = 0; i < count; ++i) {
    A.row(i).head<3>() = u.col(i).transpose();
    if (free_radius) A(i, 3) = 1.0;
    r0[i] = c.noise_mm * g(rng);
  }
  const Eigen::VectorXd r = OrthogonalToColumns(A, r0);
  Eigen::Matrix3Xd p(3, count);
  for (int i = 0; i < count; ++i) p.col(i) = center + (R + r[i]) * u.col(i);
  SphereFitOptions o;
  o.solver.compute_min_zone = false;
  const SphereFitResult fit =
      free_radius ? FitSphereFreeRadius(p, o) : FitSphereGivenRadius(p, R, o);
  const std::string name = Name(c) + (free_radius ? " free radius" : " given radius");
  ASSERT_TRUE(fit.summary.IsUsable()) << name;
  EXPECT_LT((fit.sphere.center_mm - center).norm(), 1e-9) << name;
  EXPECT_LT(std::abs(fit.sphere.radius_mm - R), 1e-9) << name;
  for (int i = 0; i < count; ++i) {
    ASSERT_NEAR(fit.deviations_mm[static_cast<std::size_t>(i)], r[i], 1e-9) << name;
  }
}

TEST(Iso10360Reference, SphereFitGivenRadiusReproducesTheKnownSolution) {
  std::mt19937_64 rng(103606);
  for (const Case& c : Cases()) SphereCase(c, false, rng);
}

TEST(Iso10360Reference, SphereFitFreeRadiusReproducesTheKnownSolution) {
  std::mt19937_64 rng(103607);
  for (const Case& c : Cases()) SphereCase(c, true, rng);
}

}  // namespace
}  // namespace atc::eval
