#include "atc/eval/fit/plane_fit.h"

#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "eval/fit/synthetic_clouds.h"
#include "utils/test_meshes.h"

namespace atc::eval {
namespace {

using ::testing::HasSubstr;
using testing::MakePlaneCloud;
using testing::RandomPose;

constexpr double kSigma = 0.15;

// Reference: eigenvector of the centred covariance in long double.
struct LongDoublePlane {
  Eigen::Vector3d normal;
  double offset;
};
LongDoublePlane LongDoubleFit(const Eigen::Matrix3Xd& p) {
  using Vec = Eigen::Matrix<long double, 3, 1>;
  using Mat = Eigen::Matrix<long double, 3, 3>;
  Vec mean = Vec::Zero();
  for (int i = 0; i < p.cols(); ++i) mean += p.col(i).cast<long double>();
  mean /= static_cast<long double>(p.cols());
  Mat cov = Mat::Zero();
  for (int i = 0; i < p.cols(); ++i) {
    const Vec q = p.col(i).cast<long double>() - mean;
    cov += q * q.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Mat> eig(cov);
  const Vec n = eig.eigenvectors().col(0).normalized();
  return {n.cast<double>(), static_cast<double>(n.dot(mean))};
}

// Aligns the sign of (n, offset) with a reference normal.
Plane Aligned(Plane plane, const Eigen::Vector3d& reference) {
  if (plane.normal.dot(reference) < 0) {
    plane.normal = -plane.normal;
    plane.offset_mm = -plane.offset_mm;
  }
  return plane;
}

// A start 0.2 rad and 1 mm away from the truth, so that Ceres has to iterate.
Plane TiltedStart(const Eigen::Vector3d& n, double offset, std::mt19937_64& rng) {
  const Eigen::Vector3d axis = n.cross(atc::testing::RandomUnitVector(rng)).normalized();
  Plane start;
  start.normal = Eigen::AngleAxisd(0.2, axis) * n;
  start.offset_mm = offset + 1.0;
  return start;
}

TEST(PlaneFit, NoiseFreeIsExactAtAnyPoseAndOffset) {
  auto rng = atc::testing::MakeRng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const auto X_WF = RandomPose(rng, 1000.0);
    const Eigen::Matrix3Xd p = MakePlaneCloud(rng, 500, 0.0, X_WF);
    const Eigen::Vector3d n_true = X_WF.rotation().col(2);
    const double d_true = n_true.dot(X_WF.translation());
    const LongDoublePlane ref = LongDoubleFit(p);

    PlaneFitOptions options;
    options.initial_guess = TiltedStart(n_true, d_true, rng);
    const PlaneFitResult fit = FitPlane(p, options);
    ASSERT_TRUE(fit.summary.IsUsable()) << fit.summary.message;
    EXPECT_GT(fit.summary.iterations, 0);
    const Plane got = Aligned(fit.plane, n_true);
    const Plane closed = Aligned(FitPlaneClosedForm(p), n_true);
    const Plane ld = Aligned(Plane{ref.normal, ref.offset}, n_true);

    // Normal to 1e-10 rad, offset and every residual to 1e-9 mm.
    EXPECT_LT((got.normal - n_true).norm(), 1e-10) << trial;
    EXPECT_LT((got.normal - ld.normal).norm(), 1e-10) << trial;
    EXPECT_LT((closed.normal - ld.normal).norm(), 1e-10) << trial;
    EXPECT_NEAR(got.offset_mm, d_true, 1e-9) << trial;
    EXPECT_NEAR(got.offset_mm, ld.offset_mm, 1e-9) << trial;
    EXPECT_NEAR(closed.offset_mm, ld.offset_mm, 1e-9) << trial;
    EXPECT_LT(fit.stats.rms, 1e-9);
    EXPECT_LT(fit.stats.max, 1e-9);
    EXPECT_GT(fit.stats.min, -1e-9);
    ASSERT_TRUE(fit.min_zone.has_value());
    EXPECT_LT(fit.min_zone->pv_mm, 1e-9);
  }
}

TEST(PlaneFit, CeresAgreesWithClosedFormOnNoisyDataFarFromTheOrigin) {
  auto rng = atc::testing::MakeRng(12);
  for (int trial = 0; trial < 10; ++trial) {
    const auto X_WF = RandomPose(rng, 1000.0);
    const Eigen::Matrix3Xd p = MakePlaneCloud(rng, 2000, kSigma, X_WF);
    const Eigen::Vector3d n_true = X_WF.rotation().col(2);
    PlaneFitOptions options;
    options.initial_guess = TiltedStart(n_true, n_true.dot(X_WF.translation()), rng);
    const PlaneFitResult fit = FitPlane(p, options);
    ASSERT_TRUE(fit.summary.IsUsable()) << fit.summary.message;
    const LongDoublePlane ref = LongDoubleFit(p);
    const Plane got = Aligned(fit.plane, ref.normal);
    const Plane closed = Aligned(FitPlaneClosedForm(p), ref.normal);
    EXPECT_LT((got.normal - ref.normal).norm(), 1e-10);
    EXPECT_NEAR(got.offset_mm, ref.offset, 1e-9);
    EXPECT_LT((closed.normal - ref.normal).norm(), 1e-10);
    EXPECT_NEAR(closed.offset_mm, ref.offset, 1e-9);
  }
}

TEST(PlaneFit, NoiseGivesExpectedStatistics) {
  auto rng = atc::testing::MakeRng(13);
  for (int n : {1200, 2000, 3500}) {
    const auto X_WF = RandomPose(rng, 1000.0);
    const Eigen::Matrix3Xd p = MakePlaneCloud(rng, n, kSigma, X_WF);
    const PlaneFitResult fit = FitPlane(p);
    ASSERT_TRUE(fit.summary.IsUsable());
    const DeviationStats& s = fit.stats;
    EXPECT_EQ(s.n, static_cast<std::size_t>(n));
    // E[rms] = sigma sqrt((n - 3) / n), sd about sigma / sqrt(2n): 4 sd.
    const double expected = kSigma * std::sqrt((n - 3.0) / n);
    EXPECT_NEAR(s.rms, expected, 4 * kSigma / std::sqrt(2.0 * n)) << n;
    // The LS plane has a zero mean residual, so var = rms^2 (divisor n).
    EXPECT_NEAR(s.mean, 0.0, 1e-12);
    EXPECT_NEAR(s.var, s.rms * s.rms - s.mean * s.mean, 1e-15);
    EXPECT_NEAR(s.var, kSigma * kSigma, 0.003);
    // Extremes of n Gaussian samples: about +-3.2..3.6 sigma.
    EXPECT_GT(s.max, 2.4 * kSigma);
    EXPECT_LT(s.max, 4.8 * kSigma);
    EXPECT_LT(s.min, -2.4 * kSigma);
    EXPECT_GT(s.min, -4.8 * kSigma);
    EXPECT_DOUBLE_EQ(s.pv, s.max - s.min);
    EXPECT_NEAR(fit.sigma_hat_mm, kSigma, 4 * kSigma / std::sqrt(2.0 * n));
    // Deviations are the signed distances in input order.
    for (int i = 0; i < n; i += 97) {
      EXPECT_NEAR(fit.deviations_mm[i], fit.plane.SignedDistance(p.col(i)), 1e-9);
    }
    // Table columns: the paper's truth is within the noise.
    const Eigen::Vector3d n_true = X_WF.rotation().col(2);
    EXPECT_LT(std::acos(std::min(1.0, std::abs(fit.plane.normal.dot(n_true)))),
              5 * fit.tilt_sigma_rad);
  }
}

TEST(PlaneFit, MinZoneIsNotAboveLeastSquaresPeakToValley) {
  auto rng = atc::testing::MakeRng(14);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 200 + 300 * trial;
    const Eigen::Matrix3Xd p = MakePlaneCloud(rng, n, kSigma, RandomPose(rng, 1000.0));
    const PlaneFitResult fit = FitPlane(p);
    ASSERT_TRUE(fit.min_zone.has_value());
    const PlaneMinZone& mz = *fit.min_zone;
    EXPECT_LE(mz.pv_mm, fit.stats.pv);
    EXPECT_GT(mz.pv_mm, 0.5 * fit.stats.pv);  // Gaussian data: close, not equal.
    // The zone holds every point.
    const Eigen::RowVectorXd h = mz.normal.transpose() * p;
    EXPECT_GE(h.minCoeff(), mz.lower_offset_mm - 1e-9);
    EXPECT_LE(h.maxCoeff(), mz.upper_offset_mm + 1e-9);
    EXPECT_NEAR(mz.upper_offset_mm - mz.lower_offset_mm, mz.pv_mm, 1e-9);
    EXPECT_NEAR(mz.normal.norm(), 1.0, 1e-12);
  }
}

TEST(PlaneFit, CovarianceMatchesMonteCarloSpread) {
  auto rng = atc::testing::MakeRng(15);
  const auto X_WF = RandomPose(rng, 300.0);
  const Eigen::Vector3d n_true = X_WF.rotation().col(2);
  const Eigen::Vector3d e1 = X_WF.rotation().col(0);
  const Eigen::Vector3d e2 = X_WF.rotation().col(1);
  constexpr int kTrials = 300;
  std::vector<double> t1, t2, off, off_c;
  double pred_t1 = 0, pred_t2 = 0, pred_off = 0, pred_off_c = 0;
  PlaneFitOptions options;
  options.outward_hint = n_true;
  options.solver.compute_min_zone = false;
  for (int k = 0; k < kTrials; ++k) {
    const Eigen::Matrix3Xd p = MakePlaneCloud(rng, 400, kSigma, X_WF);
    const PlaneFitResult fit = FitPlane(p, options);
    ASSERT_TRUE(fit.summary.IsUsable());
    t1.push_back(fit.plane.normal.dot(e1));
    t2.push_back(fit.plane.normal.dot(e2));
    off.push_back(fit.plane.offset_mm);
    off_c.push_back(fit.plane.normal.dot(fit.centroid_mm - X_WF.translation()));
    const Eigen::Matrix3d cn = fit.covariance.topLeftCorner<3, 3>();
    pred_t1 += std::sqrt(e1.dot(cn * e1)) / kTrials;
    pred_t2 += std::sqrt(e2.dot(cn * e2)) / kTrials;
    pred_off += fit.offset_sigma_mm / kTrials;
    pred_off_c += fit.offset_at_centroid_sigma_mm / kTrials;
    // The normal's covariance has no component along the normal.
    EXPECT_LT(std::abs(n_true.dot(cn * n_true)), 1e-3 * e1.dot(cn * e1));
  }
  const auto sd = [](const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m += x / v.size();
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / (v.size() - 1));
  };
  EXPECT_NEAR(sd(t1) / pred_t1, 1.0, 0.15);
  EXPECT_NEAR(sd(t2) / pred_t2, 1.0, 0.15);
  EXPECT_NEAR(sd(off) / pred_off, 1.0, 0.15);
  EXPECT_NEAR(sd(off_c) / pred_off_c, 1.0, 0.15);
  // sigma / sqrt(n) for the position at the centroid.
  EXPECT_NEAR(pred_off_c, kSigma / std::sqrt(400.0), 0.1 * kSigma / std::sqrt(400.0));
}

// The default hands Ceres a 4-row square root of J^T J; the full 3500-row
// Jacobian must give the same covariance.
TEST(PlaneFit, CovarianceFromNormalMatrixEqualsFullJacobian) {
  auto rng = atc::testing::MakeRng(18);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Matrix3Xd p = MakePlaneCloud(rng, 3500, kSigma, RandomPose(rng, 1000.0));
    PlaneFitOptions fast, full;
    fast.solver.compute_min_zone = full.solver.compute_min_zone = false;
    full.solver.covariance_from_full_jacobian = true;
    const PlaneFitResult a = FitPlane(p, fast);
    const PlaneFitResult b = FitPlane(p, full);
    ASSERT_TRUE(a.covariance.allFinite() && b.covariance.allFinite());
    const double scale = b.covariance.cwiseAbs().maxCoeff();
    EXPECT_TRUE(atc::testing::CompareMatrices(a.covariance, b.covariance, 1e-9 * scale));
    EXPECT_NEAR(a.tilt_sigma_rad, b.tilt_sigma_rad, 1e-9 * b.tilt_sigma_rad);
    EXPECT_NEAR(a.offset_at_centroid_sigma_mm, b.offset_at_centroid_sigma_mm,
                1e-9 * b.offset_at_centroid_sigma_mm);
  }
}

TEST(PlaneFit, OrientationFollowsHintAndFlipsDeviations) {
  auto rng = atc::testing::MakeRng(16);
  const auto X_WF = RandomPose(rng, 50.0);
  const Eigen::Matrix3Xd p = MakePlaneCloud(rng, 300, kSigma, X_WF);
  const Eigen::Vector3d n_true = X_WF.rotation().col(2);
  PlaneFitOptions up, down;
  up.outward_hint = n_true;
  down.outward_hint = -n_true;
  const PlaneFitResult a = FitPlane(p, up);
  const PlaneFitResult b = FitPlane(p, down);
  EXPECT_GT(a.plane.normal.dot(n_true), 0.99);
  EXPECT_LT(b.plane.normal.dot(n_true), -0.99);
  EXPECT_NEAR(a.plane.offset_mm, -b.plane.offset_mm, 1e-9);
  EXPECT_NEAR(a.stats.max, -b.stats.min, 1e-12);
  EXPECT_NEAR(a.stats.rms, b.stats.rms, 1e-15);
  EXPECT_TRUE(atc::testing::CompareMatrices(a.covariance, b.covariance, 1e-15));
  // Without a hint: largest component positive.
  const PlaneFitResult c = FitPlane(p);
  Eigen::Index k = 0;
  c.plane.normal.cwiseAbs().maxCoeff(&k);
  EXPECT_GT(c.plane.normal(k), 0);
}

TEST(PlaneFit, RobustLossResistsOutliersAndStatsStayL2) {
  auto rng = atc::testing::MakeRng(17);
  Eigen::Matrix3Xd p = MakePlaneCloud(rng, 1000, kSigma, geometry::RigidTransform());
  for (int i = 0; i < 50; ++i) p(2, i) += 4.0;  // Chips standing on the floor.
  PlaneFitOptions l2, huber;
  l2.outward_hint = huber.outward_hint = Eigen::Vector3d::UnitZ();
  huber.solver.loss = RobustLoss::kHuber;
  huber.solver.loss_scale_mm = 0.3;
  const PlaneFitResult a = FitPlane(p, l2);
  const PlaneFitResult b = FitPlane(p, huber);
  ASSERT_TRUE(b.summary.IsUsable()) << b.summary.message;
  EXPECT_NEAR(a.plane.offset_mm, 0.2, 0.03);  // 5 % of 4 mm drags the L2 plane.
  EXPECT_LT(std::abs(b.plane.offset_mm), 0.05);
  // Stats are plain deviations from the robust plane, not loss values.
  double ss = 0;
  for (int i = 0; i < p.cols(); ++i) ss += std::pow(b.plane.SignedDistance(p.col(i)), 2);
  EXPECT_NEAR(b.stats.rms, std::sqrt(ss / p.cols()), 1e-12);
}

TEST(PlaneFit, BadCloudsThrowClearErrors) {
  Eigen::Matrix3Xd two(3, 2);
  two << 0, 1, 0, 0, 0, 0;
  EXPECT_THAT([&] { FitPlane(two); },
              ::testing::ThrowsMessage<Error>(HasSubstr("at least 3 points, got 2")));
  Eigen::Matrix3Xd line(3, 5);
  for (int i = 0; i < 5; ++i) line.col(i) = Eigen::Vector3d(1000 + i, 2 * i, -i);
  EXPECT_THAT([&] { FitPlane(line); }, ::testing::ThrowsMessage<Error>(HasSubstr("collinear")));
  // Exactly collinear: eigenvalue rounding (~eps * lambda_max) must not pass
  // for a second direction.
  Eigen::Matrix3Xd diagonal(3, 4);
  diagonal << 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3;
  EXPECT_THAT([&] { FitPlane(diagonal); }, ::testing::ThrowsMessage<Error>(HasSubstr("collinear")));
  const Eigen::Matrix3Xd same = Eigen::Matrix3Xd::Constant(3, 4, 7.0);
  EXPECT_THAT([&] { FitPlane(same); }, ::testing::ThrowsMessage<Error>(HasSubstr("coincide")));
  Eigen::Matrix3Xd nan = Eigen::Matrix3Xd::Identity(3, 4);
  nan(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT([&] { FitPlane(nan); },
              ::testing::ThrowsMessage<Error>(HasSubstr("point 2 has a non-finite")));
  EXPECT_THROW(FitPlaneClosedForm(line), Error);
  PlaneFitOptions bad;
  bad.solver.loss_scale_mm = -1;
  EXPECT_THAT([&] { FitPlane(Eigen::Matrix3Xd::Identity(3, 4), bad); },
              ::testing::ThrowsMessage<Error>(HasSubstr("loss_scale_mm")));
  PlaneFitOptions zero_hint;
  zero_hint.outward_hint = Eigen::Vector3d::Zero();
  EXPECT_THROW(FitPlane(Eigen::Matrix3Xd::Identity(3, 4), zero_hint), Error);
}

TEST(PlaneFit, ThreePointsFitExactlyWithoutUncertainty) {
  Eigen::Matrix3Xd p(3, 3);
  p << 0, 10, 0, 0, 0, 10, 5, 5, 5;
  const PlaneFitResult fit = FitPlane(p);
  ASSERT_TRUE(fit.summary.IsUsable());
  EXPECT_NEAR(fit.plane.normal.z(), 1.0, 1e-15);
  EXPECT_NEAR(fit.plane.offset_mm, 5.0, 1e-12);
  EXPECT_TRUE(std::isnan(fit.sigma_hat_mm));  // n - p = 0.
  EXPECT_TRUE(std::isnan(fit.offset_sigma_mm));
}

}  // namespace
}  // namespace atc::eval

namespace atc::eval {
namespace {

// A floor with a wall still in the cloud: the residuals are large (mm), the
// closed-form start is already the minimum, and every step Ceres tries
// predicts a decrease at the rounding level. The fit must still report a
// converged minimum, the closed-form plane, not a failure.
TEST(PlaneFit, LargeResidualsAtTheOptimumStillConverge) {
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    auto rng = atc::testing::MakeRng(seed);
    std::uniform_real_distribution<double> u(-15.0, 15.0), h(0.0, 15.0);
    std::normal_distribution<double> g(0.0, 0.02);
    Eigen::Matrix3Xd p(3, 1800);
    for (int i = 0; i < 1500; ++i) p.col(i) = Eigen::Vector3d{u(rng), u(rng), g(rng)};
    for (int i = 1500; i < 1800; ++i) p.col(i) = Eigen::Vector3d{15.0 + g(rng), u(rng), h(rng)};
    const PlaneFitResult fit = FitPlane(p);
    ASSERT_TRUE(fit.summary.IsUsable()) << "seed " << seed << ": " << fit.summary.message;
    const Plane closed = FitPlaneClosedForm(p);
    EXPECT_NEAR(std::abs(fit.plane.normal.dot(closed.normal)), 1.0, 1e-12) << seed;
  }
}

}  // namespace
}  // namespace atc::eval
