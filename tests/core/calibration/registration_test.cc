#include "atc/calibration/registration.h"

#include <cmath>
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

geometry::RigidTransform RandomPose(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> angle(-3.1, 3.1);
  std::uniform_real_distribution<double> t(-1500.0, 1500.0);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd{angle(rng), atc::testing::RandomUnitVector(rng)}.toRotationMatrix();
  return geometry::RigidTransform(R, Eigen::Vector3d{t(rng), t(rng), t(rng)});
}

// Points spread over the 25 mm working cube of the stage, in the device-marker frame D (the paper's
// tracker coordinates A).
std::vector<Eigen::Vector3d> RandomPoints(int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-12.5, 12.5);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < n; ++i)
    out.push_back(Eigen::Vector3d{u(rng) + 400.0, u(rng) - 100.0, u(rng) + 2000.0});
  return out;
}

double RotationAngle(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

std::string ErrorOf(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& c,
                    const RegistrationOptions& options = {}) {
  return ::atc::testing::ErrorOf([&] { RegisterPointPairs(a, c, options); });
}

TEST(Registration, ExactWithoutNoise) {
  auto rng = atc::testing::MakeRng(51);
  for (int trial = 0; trial < 50; ++trial) {
    const geometry::RigidTransform X_CD = RandomPose(rng);
    const int n = 3 + trial % 10;
    const std::vector<Eigen::Vector3d> p_D = RandomPoints(n, rng);
    std::vector<Eigen::Vector3d> p_C;
    for (const auto& p : p_D) p_C.push_back(X_CD * p);
    const RegistrationResult r = RegisterPointPairs(p_D, p_C);
    ASSERT_TRUE(CompareMatrices(r.X_CD.rotation(), X_CD.rotation(), 1e-9));
    ASSERT_TRUE(CompareMatrices(r.X_CD.translation(), X_CD.translation(), 1e-9));
    ASSERT_NEAR(r.X_CD.rotation().determinant(), 1.0, 1e-12);
    ASSERT_LT(r.rms_mm, 1e-9);
    ASSERT_EQ(r.residuals_mm.size(), static_cast<std::size_t>(n));
    ASSERT_LT(r.max_residual_mm, 1e-9);
  }
}

TEST(Registration, CoplanarPointsAreEnough) {
  auto rng = atc::testing::MakeRng(52);
  const geometry::RigidTransform X_CD = RandomPose(rng);
  const std::vector<Eigen::Vector3d> p_D = {
      {0, 0, 0}, {20, 0, 0}, {0, 20, 0}, {20, 20, 0}, {10, 5, 0}};
  std::vector<Eigen::Vector3d> p_C;
  for (const auto& p : p_D) p_C.push_back(X_CD * p);
  const RegistrationResult r = RegisterPointPairs(p_D, p_C);
  EXPECT_TRUE(CompareMatrices(r.X_CD.matrix(), X_CD.matrix(), 1e-9));
}

TEST(Registration, NoisyPairsGiveTheExpectedAccuracy) {
  auto rng = atc::testing::MakeRng(53);
  std::normal_distribution<double> noise(0.0, 0.15);  // tracker noise per axis, mm
  double mean_rms = 0.0;
  const int trials = 40;
  const int n = 60;
  for (int trial = 0; trial < trials; ++trial) {
    const geometry::RigidTransform X_CD = RandomPose(rng);
    const std::vector<Eigen::Vector3d> p_D = RandomPoints(n, rng);
    std::vector<Eigen::Vector3d> p_A_noisy;
    std::vector<Eigen::Vector3d> p_C;
    for (const auto& p : p_D) {
      p_C.push_back(X_CD * p);
      p_A_noisy.push_back(p + Eigen::Vector3d{noise(rng), noise(rng), noise(rng)});
    }
    const RegistrationResult r = RegisterPointPairs(p_A_noisy, p_C);
    // Rotation error ~ sigma / (sqrt(n) * spread ~ 7 mm) ~ 0.003 rad.
    ASSERT_LT(RotationAngle(r.X_CD.rotation().transpose() * X_CD.rotation()), 0.015);
    // Error of the mapped centre of the working volume.
    const Eigen::Vector3d centre(400.0, -100.0, 2000.0);
    ASSERT_LT((r.X_CD * centre - X_CD * centre).norm(), 0.15);
    double sum_sq = 0.0;
    for (double e : r.residuals_mm) sum_sq += e * e;
    ASSERT_NEAR(r.rms_mm, std::sqrt(sum_sq / n), 1e-12);
    mean_rms += r.rms_mm / trials;
  }
  // E[rms^2] = 3 sigma^2 (n - 6) / n for 6 fitted parameters.
  EXPECT_NEAR(mean_rms, 0.15 * std::sqrt(3.0 * (n - 6.0) / n), 0.01);
}

TEST(Registration, ReflectedDataStillGivesAProperRotation) {
  auto rng = atc::testing::MakeRng(54);
  const std::vector<Eigen::Vector3d> p_D = RandomPoints(10, rng);
  std::vector<Eigen::Vector3d> p_C;
  for (const auto& p : p_D) p_C.emplace_back(-p.x(), p.y(), p.z());  // a mirror image
  const RegistrationResult r = RegisterPointPairs(p_D, p_C);
  EXPECT_TRUE(r.X_CD.IsRigid(1e-12));
  EXPECT_NEAR(r.X_CD.rotation().determinant(), 1.0, 1e-12);
  EXPECT_GT(r.rms_mm, 1.0);
}

TEST(Registration, DegenerateInputIsRejectedWithTheReason) {
  auto rng = atc::testing::MakeRng(55);
  std::vector<Eigen::Vector3d> p = RandomPoints(6, rng);
  EXPECT_THAT(ErrorOf(p, {p.begin(), p.end() - 1}), HasSubstr("6 points in p_D but 5 in p_C"));
  EXPECT_THAT(ErrorOf({p[0], p[1]}, {p[0], p[1]}), HasSubstr("2 point pairs, at least 3"));
  EXPECT_THAT(ErrorOf({}, {}), HasSubstr("0 point pairs"));

  std::vector<Eigen::Vector3d> bad = p;
  bad[4].y() = std::nan("");
  EXPECT_THAT(ErrorOf(bad, p), HasSubstr("p_D[4]"));
  EXPECT_THAT(ErrorOf(p, bad), HasSubstr("p_C[4]"));
  EXPECT_THAT(ErrorOf(p, bad), HasSubstr("not finite"));

  bad = p;
  bad[5] = bad[2] + Eigen::Vector3d(0.001, 0.0, 0.0);
  EXPECT_THAT(ErrorOf(p, bad), HasSubstr("p_C[2] and p_C[5] are duplicates"));
  EXPECT_THAT(ErrorOf(bad, p), HasSubstr("p_D[2] and p_D[5] are duplicates"));

  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 8; ++i) line.emplace_back(3.0 * i, -2.0 * i + 0.01 * (i % 2), 1.0 * i);
  EXPECT_THAT(ErrorOf(line, RandomPoints(8, rng)), HasSubstr("p_D are collinear"));
  EXPECT_THAT(ErrorOf(RandomPoints(8, rng), line), HasSubstr("p_C are collinear"));
  // The threshold is configurable.
  EXPECT_THAT(ErrorOf(line, line, {.min_line_deviation_mm = 0.001}), "no error");

  EXPECT_THAT(ErrorOf(p, p, {.min_point_separation_mm = -1.0}),
              HasSubstr("min_point_separation_mm = -1"));
  EXPECT_THAT(ErrorOf(p, p, {.min_line_deviation_mm = 0.0}),
              HasSubstr("min_line_deviation_mm = 0"));
}

// Oracle: the corners of an a x b rectangle (a > b) lie b/2 from its long
// midline, the best-fit line; a pose changes nothing.
TEST(Registration, LineRmsIsTheDistanceFromTheBestFitLine) {
  auto rng = atc::testing::MakeRng(52);
  for (int trial = 0; trial < 20; ++trial) {
    const geometry::RigidTransform X = RandomPose(rng);
    const double a = 20.0 + trial, b = 1.0 + 0.5 * trial;
    const std::vector<Eigen::Vector3d> corners{
        X * Eigen::Vector3d{0, 0, 0}, X * Eigen::Vector3d{a, 0, 0}, X * Eigen::Vector3d{0, b, 0},
        X * Eigen::Vector3d{a, b, 0}};
    EXPECT_NEAR(LineRmsMm(corners), b / 2, 1e-9 * a) << trial;
    std::vector<Eigen::Vector3d> on_a_line;
    for (int i = 0; i < 5; ++i) on_a_line.push_back(X * Eigen::Vector3d{3.0 * i, 0, 0});
    EXPECT_LT(LineRmsMm(on_a_line), 1e-6) << trial;
  }
  EXPECT_THAT(::atc::testing::ErrorOf([] { LineRmsMm({}); }), HasSubstr("no points"));
}

}  // namespace
}  // namespace atc::calibration
