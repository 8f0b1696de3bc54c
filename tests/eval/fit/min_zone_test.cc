#include "atc/eval/fit/min_zone.h"

#include <cmath>
#include <numbers>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/eval/fit/plane_fit.h"
#include "atc/eval/fit/sphere_fit.h"

#include "eval/fit/synthetic_clouds.h"
#include "utils/test_meshes.h"

namespace atc::eval {
namespace {

using testing::RandomPose;

double SlabWidth(const Eigen::Matrix3Xd& p, const Eigen::Vector3d& n) {
  const Eigen::RowVectorXd h = n.normalized().transpose() * p;
  return h.maxCoeff() - h.minCoeff();
}

double ShellWidth(const Eigen::Matrix3Xd& p, const Eigen::Vector3d& c) {
  const Eigen::RowVectorXd r = (p.colwise() - c).colwise().norm();
  return r.maxCoeff() - r.minCoeff();
}

// Known answer: a grid alternating +-eps about a tilted plane has minimum
// zone exactly 2 eps at the true normal (both signs reach every corner).
TEST(MinZone, PlaneAlternatingGridHasKnownZone) {
  auto rng = atc::testing::MakeRng(31);
  constexpr double kEps = 0.07;
  for (int trial = 0; trial < 10; ++trial) {
    const auto X_WF = RandomPose(rng, 1000.0);
    Eigen::Matrix3Xd p(3, 21 * 21);
    int k = 0;
    for (int i = 0; i < 21; ++i) {
      for (int j = 0; j < 21; ++j, ++k) {
        const double z = ((i + j) % 2 == 0 ? 1 : -1) * kEps;
        p.col(k) = X_WF * Eigen::Vector3d(i - 10.0, j - 10.0, z);
      }
    }
    // Start 0.05 rad off the truth.
    const Eigen::Vector3d n_true = X_WF.rotation().col(2);
    const Eigen::Vector3d start = Eigen::AngleAxisd(0.05, X_WF.rotation().col(0)) * n_true;
    const PlaneMinZone mz = ComputePlaneMinZone(p, start);
    EXPECT_NEAR(mz.pv_mm, 2 * kEps, 1e-10) << trial;
    EXPECT_LT((mz.normal - n_true).norm(), 1e-9);
  }
}

// On points from a rotated slab where four points touch the zone planes the
// minimum zone is found from a poor start, and no nearby normal is thinner.
TEST(MinZone, PlaneIsLocallyOptimal) {
  auto rng = atc::testing::MakeRng(32);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Matrix3Xd p = testing::MakePlaneCloud(rng, 800, 0.15, RandomPose(rng, 1000.0));
    const Plane ls = FitPlaneClosedForm(p);
    const PlaneMinZone mz = ComputePlaneMinZone(p, ls.normal);
    EXPECT_NEAR(SlabWidth(p, mz.normal), mz.pv_mm, 1e-10);
    EXPECT_LE(mz.pv_mm, SlabWidth(p, ls.normal));
    for (int k = 0; k < 200; ++k) {
      const Eigen::Vector3d axis = mz.normal.cross(atc::testing::RandomUnitVector(rng));
      const double angle = std::pow(10.0, -6 + 4 * (k % 5) / 4.0);  // 1e-6 .. 1e-2 rad.
      const Eigen::Vector3d n = Eigen::AngleAxisd(angle, axis.normalized()) * mz.normal;
      EXPECT_GE(SlabWidth(p, n), mz.pv_mm - 1e-12) << trial << " " << angle;
    }
  }
}

// Known answer: radii alternating R +- eps over an evenly spread cap: both
// signs cover the cap, so the true centre is optimal with zone 2 eps.
TEST(MinZone, SphereAlternatingCapHasKnownZone) {
  auto rng = atc::testing::MakeRng(33);
  constexpr double kEps = 0.05;
  for (int trial = 0; trial < 10; ++trial) {
    const auto X_WF = RandomPose(rng, 1000.0);
    Eigen::Matrix3Xd cap = testing::FibonacciCap(1500, 15.0, 80.0 * std::numbers::pi / 180);
    for (int i = 0; i < cap.cols(); ++i) cap.col(i) *= (15.0 + (i % 2 ? kEps : -kEps)) / 15.0;
    Eigen::Matrix3Xd p(3, cap.cols());
    for (int i = 0; i < cap.cols(); ++i) p.col(i) = X_WF * Eigen::Vector3d(cap.col(i));
    const Eigen::Vector3d start = X_WF.translation() + 0.3 * atc::testing::RandomUnitVector(rng);
    const SphereMinZone mz = ComputeSphereMinZone(p, start);
    EXPECT_TRUE(mz.converged);
    EXPECT_NEAR(mz.pv_mm, 2 * kEps, 1e-9) << trial;
    EXPECT_LT((mz.center_mm - X_WF.translation()).norm(), 1e-6) << trial;
  }
}

TEST(MinZone, SphereIsLocallyOptimal) {
  auto rng = atc::testing::MakeRng(34);
  for (int trial = 0; trial < 10; ++trial) {
    const auto X_WF = RandomPose(rng, 1000.0);
    const Eigen::Matrix3Xd p = testing::MakeSphereCapCloud(rng, 1000, 15.0, 0.15, X_WF);
    const Sphere ls = FitSphereGaussNewton(p, Sphere{X_WF.translation(), 15.0}, false);
    const SphereMinZone mz = ComputeSphereMinZone(p, ls.center_mm);
    ASSERT_TRUE(mz.converged);
    EXPECT_NEAR(ShellWidth(p, mz.center_mm), mz.pv_mm, 1e-10);
    EXPECT_LE(mz.pv_mm, ShellWidth(p, ls.center_mm));
    for (int k = 0; k < 200; ++k) {
      const double step = std::pow(10.0, -6 + 4 * (k % 5) / 4.0);  // 1 nm .. 10 um.
      const Eigen::Vector3d c = mz.center_mm + step * atc::testing::RandomUnitVector(rng);
      EXPECT_GE(ShellWidth(p, c), mz.pv_mm - 1e-12) << trial << " " << step;
    }
  }
}

TEST(MinZone, BadInputThrows) {
  const Eigen::Matrix3Xd two = Eigen::Matrix3Xd::Zero(3, 2);
  EXPECT_THROW(ComputePlaneMinZone(two, Eigen::Vector3d::UnitZ()), Error);
  EXPECT_THROW(ComputePlaneMinZone(Eigen::Matrix3Xd::Identity(3, 3), Eigen::Vector3d::Zero()),
               Error);
  EXPECT_THROW(ComputeSphereMinZone(Eigen::Matrix3Xd::Identity(3, 3), Eigen::Vector3d::Zero()),
               Error);
}

}  // namespace
}  // namespace atc::eval
