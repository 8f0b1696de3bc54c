#include "atc/calibration/pivot.h"

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc::calibration {
namespace {

using ::atc::testing::CompareMatrices;
using ::testing::HasSubstr;

constexpr double kDeg = std::numbers::pi / 180.0;

const Eigen::Vector3d kTip_D(3.0, -5.0, 150.0);  // burr centre in the marker frame
const Eigen::Vector3d kPivot_W(100.0, 200.0, 1500.0);

Eigen::Matrix3d Rotation(double angle, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

// A pose of the marker with the burr centre in the pivot.
geometry::RigidTransform PoseAt(const Eigen::Matrix3d& R_WD) {
  return geometry::RigidTransform(R_WD, kPivot_W - R_WD * kTip_D);
}

// The tool pivots about the burr centre: tilted by up to `tilt` from a base
// orientation about random horizontal axes, and spun about the shaft.
std::vector<geometry::RigidTransform> PivotPoses(int n, double tilt_rad, std::mt19937_64& rng,
                                                 double spin_rad = 0.5) {
  const Eigen::Matrix3d R_base =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<geometry::RigidTransform> poses;
  for (int i = 0; i < n; ++i) {
    const double azimuth = 2.0 * std::numbers::pi * u(rng);
    const Eigen::Vector3d axis(std::cos(azimuth), std::sin(azimuth), 0.0);
    const double tilt = tilt_rad * std::sqrt(u(rng));
    const double spin = spin_rad * (u(rng) - 0.5);
    const Eigen::Matrix3d R =
        R_base * Eigen::AngleAxisd(tilt, axis) * Eigen::AngleAxisd(spin, Eigen::Vector3d::UnitZ());
    poses.push_back(PoseAt(R));
  }
  return poses;
}

std::string ErrorOf(const std::vector<geometry::RigidTransform>& poses,
                    const PivotOptions& options = {}) {
  return ::atc::testing::ErrorOf([&] { PivotCalibration(poses, options); });
}

TEST(Pivot, ExactWithoutNoise) {
  auto rng = atc::testing::MakeRng(61);
  for (int n : {3, 4, 5, 10, 200}) {
    // Three poses: the base orientation and tilts about two different axes.
    const auto poses =
        n == 3
            ? std::vector<geometry::RigidTransform>{PoseAt(Eigen::Matrix3d::Identity()),
                                                    PoseAt(Rotation(0.6, Eigen::Vector3d::UnitX())),
                                                    PoseAt(Rotation(0.6, Eigen::Vector3d::UnitY()))}
            : PivotPoses(n, 35.0 * kDeg, rng);
    // Few random poses may rotate little; exactness holds regardless.
    const PivotResult r = PivotCalibration(poses, {.min_rotation_spread_deg = 1.0});
    ASSERT_TRUE(CompareMatrices(r.p_DH_D, kTip_D, 1e-9)) << n;
    ASSERT_TRUE(CompareMatrices(r.p_WP_W, kPivot_W, 1e-9)) << n;
    ASSERT_LT(r.rms_mm, 1e-9);
    ASSERT_LT(r.max_residual_mm, 1e-9);
    ASSERT_EQ(r.residuals_mm.size(), poses.size());
  }
}

TEST(Pivot, NoisyPosesGiveTheExpectedAccuracy) {
  auto rng = atc::testing::MakeRng(62);
  std::normal_distribution<double> noise(0.0, 0.15);
  std::normal_distribution<double> angle_noise(0.0, 0.05 * kDeg);
  double mean_rms = 0.0;
  const int trials = 20;
  for (int trial = 0; trial < trials; ++trial) {
    std::vector<geometry::RigidTransform> poses;
    for (const auto& X : PivotPoses(300, 30.0 * kDeg, rng)) {
      const Eigen::Matrix3d dR =
          Eigen::AngleAxisd{angle_noise(rng), atc::testing::RandomUnitVector(rng)}
              .toRotationMatrix();
      poses.emplace_back(X.rotation() * dR,
                         X.translation() + Eigen::Vector3d{noise(rng), noise(rng), noise(rng)});
    }
    const PivotResult r = PivotCalibration(poses);
    ASSERT_LT((r.p_DH_D - kTip_D).norm(), 0.5);
    ASSERT_LT((r.p_WP_W - kPivot_W).norm(), 0.5);
    mean_rms += r.rms_mm / trials;
  }
  // Marker noise 0.15 mm per axis plus 0.05 deg at 150 mm (0.13 mm per axis
  // perpendicular to the shaft): about sqrt(3 * 0.15^2 + 2 * 0.13^2) = 0.31 mm.
  EXPECT_GT(mean_rms, 0.25);
  EXPECT_LT(mean_rms, 0.35);
}

TEST(Pivot, RotationSpreadMeasure) {
  // Tilts of half-angle a spread evenly around the shaft: every marker
  // direction perpendicular to the shaft has variance 1 - cos^4(a / 2).
  for (double a : {15.0, 30.0}) {
    std::vector<geometry::RigidTransform> rim;
    for (int i = 0; i < 360; ++i) {
      const double azimuth = i * kDeg;
      rim.push_back(
          PoseAt(Rotation(a * kDeg, Eigen::Vector3d(std::cos(azimuth), std::sin(azimuth), 0))));
    }
    const double expected = 2.0 * std::asin(std::sqrt(1.0 - std::pow(std::cos(0.5 * a * kDeg), 4)));
    EXPECT_NEAR(PivotCalibration(rim).rotation_spread_deg, expected / kDeg, 1e-9);
  }
  // Two tilts of 0.6 rad about x and y from a common pose.
  const std::vector<geometry::RigidTransform> three = {
      PoseAt(Eigen::Matrix3d::Identity()), PoseAt(Rotation(0.6, Eigen::Vector3d::UnitX())),
      PoseAt(Rotation(0.6, Eigen::Vector3d::UnitY()))};
  EXPECT_NEAR(PivotCalibration(three).rotation_spread_deg, 2.0 * std::asin(0.2) / kDeg, 0.01);
}

TEST(Pivot, RotationAboutOneAxisIsRejected) {
  std::vector<geometry::RigidTransform> fan;
  for (int i = 0; i < 20; ++i) {
    fan.push_back(PoseAt(Rotation((-40.0 + 4.0 * i) * kDeg, Eigen::Vector3d(0.3, 1.0, 0.0))));
  }
  const std::string message = ErrorOf(fan);
  EXPECT_THAT(message, HasSubstr("do not rotate enough"));
  EXPECT_THAT(message, HasSubstr("two different axes"));
  // The spread is zero up to rounding.
  EXPECT_THAT(ErrorOf(fan, {.min_rotation_spread_deg = 1e-3}), HasSubstr("do not rotate enough"));
}

TEST(Pivot, SmallTiltsAreRejectedAndTheMinimumIsConfigurable) {
  auto rng = atc::testing::MakeRng(64);
  const auto poses = PivotPoses(100, 6.0 * kDeg, rng);
  EXPECT_THAT(ErrorOf(poses), HasSubstr("min_rotation_spread_deg = 20"));
  const PivotResult r = PivotCalibration(poses, {.min_rotation_spread_deg = 2.0});
  EXPECT_GT(r.rotation_spread_deg, 2.0);
  EXPECT_LT(r.rotation_spread_deg, 20.0);
  EXPECT_TRUE(CompareMatrices(r.p_DH_D, kTip_D, 1e-8));
}

TEST(Pivot, InvalidInputIsRejected) {
  auto rng = atc::testing::MakeRng(65);
  auto poses = PivotPoses(10, 30.0 * kDeg, rng);
  EXPECT_THAT(ErrorOf({poses[0], poses[1]}), HasSubstr("2 poses, at least min_poses = 3"));
  EXPECT_THAT(ErrorOf(poses, {.min_poses = 20}), HasSubstr("10 poses"));
  auto bad = poses;
  bad[7] = geometry::RigidTransform(1.1 * Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  EXPECT_THAT(ErrorOf(bad), HasSubstr("pose 7 is not a finite proper rigid transform"));
  bad = poses;
  bad[3] = geometry::RigidTransform(poses[3].rotation(), Eigen::Vector3d(0, std::nan(""), 0));
  EXPECT_THAT(ErrorOf(bad), HasSubstr("pose 3"));
  EXPECT_THAT(ErrorOf(poses, {.min_rotation_spread_deg = 0.0}),
              HasSubstr("min_rotation_spread_deg = 0"));
  EXPECT_THAT(ErrorOf(poses, {.min_poses = 2}), HasSubstr("min_poses = 2"));
}

}  // namespace
}  // namespace atc::calibration
