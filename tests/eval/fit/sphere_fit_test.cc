#include "atc/eval/fit/sphere_fit.h"

#include <cmath>
#include <numbers>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "eval/fit/synthetic_clouds.h"
#include "utils/test_meshes.h"

namespace atc::eval {
namespace {

using ::testing::HasSubstr;
using testing::MakeSphereCapCloud;
using testing::RandomPose;

constexpr double kSigma = 0.15;
constexpr double kRadius = 15.0;  // The paper's CAD half sphere.

Eigen::Vector3d Offset(std::mt19937_64& rng, double mm) {
  return mm * atc::testing::RandomUnitVector(rng);
}

// Gradient of 0.5 sum (|p - c| - R)^2 over (c, R), in long double about a
// reference point: an optimality certificate independent of both solvers.
Eigen::Vector4d Gradient(const Eigen::Matrix3Xd& p, const Sphere& s, const Eigen::Vector3d& ref) {
  using Vec = Eigen::Matrix<long double, 3, 1>;
  const Vec c = (s.center_mm - ref).cast<long double>();
  Eigen::Matrix<long double, 4, 1> g = Eigen::Matrix<long double, 4, 1>::Zero();
  for (int i = 0; i < p.cols(); ++i) {
    const Vec v = (p.col(i) - ref).cast<long double>() - c;
    const long double d = v.norm();
    const long double r = d - static_cast<long double>(s.radius_mm);
    g.head<3>() -= v / d * r;
    g(3) -= r;
  }
  return g.cast<double>();
}

TEST(SphereFit, NoiseFreeIsExactAtAnyPoseAndOffset) {
  auto rng = atc::testing::MakeRng(21);
  for (int trial = 0; trial < 20; ++trial) {
    const auto X_WF = RandomPose(rng, 1000.0);
    const Eigen::Matrix3Xd p = MakeSphereCapCloud(rng, 600, kRadius, 0.0, X_WF);
    const Eigen::Vector3d c_true = X_WF.translation();
    SphereFitOptions options;
    options.initial_center_mm = c_true + Offset(rng, 1.0);  // Ceres must iterate.
    options.initial_radius_mm = kRadius + 0.5;

    const SphereFitResult fixed = FitSphereGivenRadius(p, kRadius, options);
    ASSERT_TRUE(fixed.summary.IsUsable()) << fixed.summary.message;
    EXPECT_GT(fixed.summary.iterations, 0);
    EXPECT_LT((fixed.sphere.center_mm - c_true).norm(), 1e-9) << trial;
    EXPECT_LT(fixed.stats.rms, 1e-9);
    EXPECT_LT(std::max(fixed.stats.max, -fixed.stats.min), 1e-9);
    ASSERT_TRUE(fixed.min_zone.has_value());
    EXPECT_LT(fixed.min_zone->pv_mm, 1e-9);

    const SphereFitResult free = FitSphereFreeRadius(p, options);
    ASSERT_TRUE(free.summary.IsUsable()) << free.summary.message;
    EXPECT_LT((free.sphere.center_mm - c_true).norm(), 1e-9) << trial;
    EXPECT_NEAR(free.sphere.radius_mm, kRadius, 1e-9);

    // Own Gauss-Newton from the same start, and the algebraic fit (exact on
    // noise-free data).
    const Sphere gn = FitSphereGaussNewton(p, Sphere{*options.initial_center_mm, kRadius}, true);
    EXPECT_LT((gn.center_mm - c_true).norm(), 1e-9);
    const Sphere alg = FitSphereAlgebraic(p);
    EXPECT_LT((alg.center_mm - c_true).norm(), 1e-9);
    EXPECT_NEAR(alg.radius_mm, kRadius, 1e-9);
  }
}

TEST(SphereFit, CeresAgreesWithGaussNewtonOnNoisyData) {
  auto rng = atc::testing::MakeRng(22);
  for (int trial = 0; trial < 10; ++trial) {
    const auto X_WF = RandomPose(rng, 1000.0);
    const Eigen::Matrix3Xd p = MakeSphereCapCloud(rng, 2000, kRadius, kSigma, X_WF);
    const Eigen::Vector3d start = X_WF.translation() + Offset(rng, 0.5);
    SphereFitOptions options;
    options.initial_center_mm = start;
    const SphereFitResult fixed = FitSphereGivenRadius(p, kRadius, options);
    ASSERT_TRUE(fixed.summary.IsUsable());
    const Sphere gn_fixed = FitSphereGaussNewton(p, Sphere{start, kRadius}, true);
    EXPECT_LT((fixed.sphere.center_mm - gn_fixed.center_mm).norm(), 1e-9) << trial;
    // The Hessian is about n / 3 per axis, so |gradient| < 1e-8 puts the
    // centre within about 1e-11 mm of the minimum.
    const Eigen::Vector3d ref = X_WF.translation();
    EXPECT_LT(Gradient(p, fixed.sphere, ref).head<3>().norm(), 1e-8) << trial;
    EXPECT_LT(Gradient(p, gn_fixed, ref).head<3>().norm(), 1e-8) << trial;

    const SphereFitResult free = FitSphereFreeRadius(p, options);
    ASSERT_TRUE(free.summary.IsUsable());
    const Sphere gn_free = FitSphereGaussNewton(p, Sphere{start, kRadius + 0.3}, false);
    EXPECT_LT((free.sphere.center_mm - gn_free.center_mm).norm(), 1e-9) << trial;
    EXPECT_NEAR(free.sphere.radius_mm, gn_free.radius_mm, 1e-9);
    EXPECT_LT(Gradient(p, free.sphere, ref).norm(), 1e-8) << trial;
    // The default (algebraic) start reaches the same minimum.
    const SphereFitResult dflt = FitSphereGivenRadius(p, kRadius);
    EXPECT_LT((dflt.sphere.center_mm - gn_fixed.center_mm).norm(), 1e-9);
  }
}

TEST(SphereFit, NoisyHemisphereStatistics) {
  auto rng = atc::testing::MakeRng(23);
  for (int n : {1200, 2000, 3500}) {
    const auto X_WF = RandomPose(rng, 1000.0);
    const Eigen::Matrix3Xd p = MakeSphereCapCloud(rng, n, kRadius, kSigma, X_WF);
    const SphereFitResult fit = FitSphereGivenRadius(p, kRadius);
    ASSERT_TRUE(fit.summary.IsUsable());
    const DeviationStats& s = fit.stats;
    EXPECT_EQ(s.n, static_cast<std::size_t>(n));
    // Centre error about 0.01 mm (anchors 7.3); within 5 predicted sigma.
    const Eigen::Vector3d err = fit.sphere.center_mm - X_WF.translation();
    EXPECT_LT(err.norm(), 0.05);
    for (int k = 0; k < 3; ++k) EXPECT_LT(std::abs(err(k)), 5 * fit.center_sigma_mm(k));
    const double expected = kSigma * std::sqrt((n - 3.0) / n);
    EXPECT_NEAR(s.rms, expected, 4 * kSigma / std::sqrt(2.0 * n) + 0.002) << n;
    EXPECT_NEAR(s.var, s.rms * s.rms - s.mean * s.mean, 1e-14);
    EXPECT_LT(std::abs(s.mean), 0.02);
    EXPECT_DOUBLE_EQ(s.pv, s.max - s.min);
    EXPECT_EQ(fit.radius_sigma_mm, 0.0);
    EXPECT_TRUE(fit.radius_fixed);
    for (int i = 0; i < n; i += 101) {
      EXPECT_NEAR(fit.deviations_mm[i], fit.sphere.SignedDistance(p.col(i)), 1e-9);
    }
    // Sign convention: a point pushed outwards has a positive deviation. The
    // refit centre follows the point by its leverage h = u0' (sum u u')^-1 u0
    // (u: unit directions from the centre, the Jacobian rows of a fixed-radius
    // fit), so the push of 2 mm shows as 2 (1 - h) beside the old deviation.
    Eigen::Matrix3Xd q = p;
    const Eigen::Vector3d out = (q.col(0) - fit.sphere.center_mm).normalized();
    Eigen::Matrix3d normal_matrix = Eigen::Matrix3d::Zero();
    for (Eigen::Index i = 0; i < p.cols(); ++i) {
      const Eigen::Vector3d u = (p.col(i) - fit.sphere.center_mm).normalized();
      normal_matrix += u * u.transpose();
    }
    const double leverage = out.dot(normal_matrix.ldlt().solve(out));
    q.col(0) += 2.0 * out;
    const SphereFitResult fit2 = FitSphereGivenRadius(q, kRadius);
    EXPECT_GT(fit2.deviations_mm[0], 0.0);
    EXPECT_NEAR(fit2.deviations_mm[0], fit.deviations_mm[0] + 2.0 * (1.0 - leverage), 0.01)
        << "leverage " << leverage;
    EXPECT_NEAR(fit2.stats.max, fit2.deviations_mm[0], 1e-12);
  }
}

// eval-anchors.md 7.3: with R_CAD = R_true + dR on a uniform hemisphere the
// LS centre moves by -1.5 dR along the axis and the RMS gains 0.5 |dR|; the
// mean residual is -(dR + s / 2) = -dR / 4.
TEST(SphereFit, WrongGivenRadiusShiftsCentreAlongAxis) {
  auto rng = atc::testing::MakeRng(24);
  constexpr double kDr = -0.1;
  double shift_sum = 0;
  double rms_sum = 0;
  constexpr int kTrials = 8;
  for (int trial = 0; trial < kTrials; ++trial) {
    const auto X_WF = RandomPose(rng, 1000.0);
    const Eigen::Matrix3Xd p = MakeSphereCapCloud(rng, 3500, kRadius, kSigma, X_WF);
    const SphereFitResult fit = FitSphereGivenRadius(p, kRadius + kDr);
    ASSERT_TRUE(fit.summary.IsUsable());
    const Eigen::Vector3d axis = X_WF.rotation().col(2);
    const Eigen::Vector3d err = fit.sphere.center_mm - X_WF.translation();
    const double along = err.dot(axis);
    const double across = (err - along * axis).norm();
    EXPECT_NEAR(along, -1.5 * kDr, 0.03) << trial;
    EXPECT_LT(across, 0.04) << trial;
    EXPECT_NEAR(fit.stats.mean, -kDr / 4, 0.01) << trial;
    EXPECT_NEAR(fit.stats.rms, std::hypot(kSigma, 0.5 * kDr), 0.006) << trial;
    shift_sum += along / kTrials;
    rms_sum += fit.stats.rms / kTrials;
  }
  EXPECT_NEAR(shift_sum, 0.15, 0.01);
  EXPECT_NEAR(rms_sum, 0.158, 0.003);
  // With the right radius the same data give no shift and RMS ~ sigma.
}

TEST(SphereFit, CovarianceMatchesMonteCarloSpread) {
  auto rng = atc::testing::MakeRng(25);
  const auto X_WF = RandomPose(rng, 500.0);
  constexpr int kTrials = 250;
  Eigen::MatrixXd fixed_c(kTrials, 3), free_c(kTrials, 4);
  Eigen::Vector3d pred_fixed = Eigen::Vector3d::Zero();
  Eigen::Vector4d pred_free = Eigen::Vector4d::Zero();
  SphereFitOptions options;
  options.solver.compute_min_zone = false;
  for (int k = 0; k < kTrials; ++k) {
    const Eigen::Matrix3Xd p = MakeSphereCapCloud(rng, 500, kRadius, kSigma, X_WF);
    const SphereFitResult a = FitSphereGivenRadius(p, kRadius, options);
    const SphereFitResult b = FitSphereFreeRadius(p, options);
    ASSERT_TRUE(a.summary.IsUsable() && b.summary.IsUsable());
    fixed_c.row(k) = a.sphere.center_mm.transpose();
    free_c.row(k).head<3>() = b.sphere.center_mm.transpose();
    free_c(k, 3) = b.sphere.radius_mm;
    pred_fixed += a.center_sigma_mm / kTrials;
    pred_free.head<3>() += b.center_sigma_mm / kTrials;
    pred_free(3) += b.radius_sigma_mm / kTrials;
  }
  const auto sd = [](const Eigen::VectorXd& v) {
    return std::sqrt((v.array() - v.mean()).square().sum() / (v.size() - 1));
  };
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(sd(fixed_c.col(j)) / pred_fixed(j), 1.0, 0.15) << j;
    EXPECT_NEAR(sd(free_c.col(j)) / pred_free(j), 1.0, 0.15) << j;
  }
  EXPECT_NEAR(sd(free_c.col(3)) / pred_free(3), 1.0, 0.15);
  // A free radius makes the centre much less certain along the axis.
  const Eigen::Vector3d axis = X_WF.rotation().col(2);
  const auto along_sd = [&](const Eigen::MatrixXd& m) { return sd(m.leftCols<3>() * axis); };
  EXPECT_GT(along_sd(free_c), 2 * along_sd(fixed_c));
}

TEST(SphereFit, CovarianceFromNormalMatrixEqualsFullJacobian) {
  auto rng = atc::testing::MakeRng(28);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Matrix3Xd p = MakeSphereCapCloud(rng, 3500, kRadius, kSigma, RandomPose(rng, 1e3));
    SphereFitOptions fast, full;
    fast.solver.compute_min_zone = full.solver.compute_min_zone = false;
    full.solver.covariance_from_full_jacobian = true;
    for (const bool free : {false, true}) {
      const SphereFitResult a =
          free ? FitSphereFreeRadius(p, fast) : FitSphereGivenRadius(p, 15, fast);
      const SphereFitResult b =
          free ? FitSphereFreeRadius(p, full) : FitSphereGivenRadius(p, 15, full);
      ASSERT_TRUE(a.covariance.allFinite() && b.covariance.allFinite());
      const double scale = b.covariance.cwiseAbs().maxCoeff();
      EXPECT_TRUE(atc::testing::CompareMatrices(a.covariance, b.covariance, 1e-9 * scale));
      if (!free) {
        EXPECT_EQ(a.covariance.row(3).norm(), 0.0);
      }
    }
  }
}

TEST(SphereFit, MinZoneIsNotAboveLeastSquaresPeakToValley) {
  auto rng = atc::testing::MakeRng(26);
  for (int trial = 0; trial < 15; ++trial) {
    const int n = 300 + 250 * trial;
    const auto X_WF = RandomPose(rng, 1000.0);
    const Eigen::Matrix3Xd p =
        MakeSphereCapCloud(rng, n, kRadius, kSigma, X_WF, 85.0 * std::numbers::pi / 180);
    for (const bool free : {false, true}) {
      const SphereFitResult fit =
          free ? FitSphereFreeRadius(p) : FitSphereGivenRadius(p, kRadius + 0.05);
      ASSERT_TRUE(fit.min_zone.has_value());
      const SphereMinZone& mz = *fit.min_zone;
      EXPECT_TRUE(mz.converged);
      EXPECT_LE(mz.pv_mm, fit.stats.pv) << trial;
      EXPECT_GT(mz.pv_mm, 0.5 * fit.stats.pv);
      const Eigen::RowVectorXd r = (p.colwise() - mz.center_mm).colwise().norm();
      EXPECT_NEAR(r.maxCoeff() - r.minCoeff(), mz.pv_mm, 1e-9);
      EXPECT_NEAR(mz.inner_radius_mm, r.minCoeff(), 1e-9);
    }
  }
}

TEST(SphereFit, BadCloudsThrowClearErrors) {
  Eigen::Matrix3Xd two(3, 2);
  two << 0, 1, 0, 0, 0, 0;
  EXPECT_THAT([&] { FitSphereGivenRadius(two, kRadius); },
              ::testing::ThrowsMessage<Error>(HasSubstr("at least 3 points, got 2")));
  Eigen::Matrix3Xd three = Eigen::Matrix3Xd::Identity(3, 3);
  EXPECT_THAT([&] { FitSphereFreeRadius(three); },
              ::testing::ThrowsMessage<Error>(HasSubstr("at least 4 points, got 3")));
  // Points on a circle: coplanar, two mirror centres.
  Eigen::Matrix3Xd circle(3, 40);
  for (int i = 0; i < 40; ++i) {
    const double a = 2 * std::numbers::pi * i / 40;
    circle.col(i) = Eigen::Vector3d(1000 + 10 * std::cos(a), 10 * std::sin(a), 5);
  }
  EXPECT_THAT([&] { FitSphereGivenRadius(circle, kRadius); },
              ::testing::ThrowsMessage<Error>(HasSubstr("coplanar")));
  EXPECT_THROW(FitSphereFreeRadius(circle), Error);
  EXPECT_THROW(FitSphereAlgebraic(circle), Error);
  // Exactly coplanar small integers (plane x + y + z = 3).
  Eigen::Matrix3Xd grid(3, 9);
  for (int i = 0; i < 9; ++i) grid.col(i) = Eigen::Vector3d(i / 3, i % 3, 3 - i / 3 - i % 3);
  EXPECT_THAT([&] { FitSphereFreeRadius(grid); },
              ::testing::ThrowsMessage<Error>(HasSubstr("coplanar")));
  Eigen::Matrix3Xd nan = testing::FibonacciCap(20, kRadius, 1.0);
  nan(0, 7) = std::numeric_limits<double>::infinity();
  EXPECT_THAT([&] { FitSphereGivenRadius(nan, kRadius); },
              ::testing::ThrowsMessage<Error>(HasSubstr("point 7 has a non-finite")));
  const Eigen::Matrix3Xd ok = testing::FibonacciCap(20, kRadius, 1.0);
  EXPECT_THAT([&] { FitSphereGivenRadius(ok, -1.0); },
              ::testing::ThrowsMessage<Error>(HasSubstr("radius -1")));
  EXPECT_THROW(FitSphereGivenRadius(ok, std::numeric_limits<double>::quiet_NaN()), Error);
  SphereFitOptions bad;
  bad.initial_radius_mm = 0.0;
  EXPECT_THAT([&] { FitSphereFreeRadius(ok, bad); },
              ::testing::ThrowsMessage<Error>(HasSubstr("initial_radius_mm")));
}

TEST(SphereFit, RobustLossResistsOutliers) {
  auto rng = atc::testing::MakeRng(27);
  Eigen::Matrix3Xd p = MakeSphereCapCloud(rng, 1500, kRadius, kSigma, geometry::RigidTransform());
  for (int i = 0; i < 75; ++i) p.col(i) *= (kRadius + 3.0) / kRadius;  // Outside the cavity.
  SphereFitOptions l2, cauchy;
  cauchy.solver.loss = RobustLoss::kCauchy;
  cauchy.solver.loss_scale_mm = 0.3;
  const SphereFitResult a = FitSphereGivenRadius(p, kRadius, l2);
  const SphereFitResult b = FitSphereGivenRadius(p, kRadius, cauchy);
  ASSERT_TRUE(b.summary.IsUsable()) << b.summary.message;
  EXPECT_GT(a.sphere.center_mm.norm(), 0.1);
  EXPECT_LT(b.sphere.center_mm.norm(), 0.05);
  EXPECT_LT(b.stats.max, 3.5);
  EXPECT_GT(b.stats.max, 2.5);  // The outliers remain in the (L2) statistics.
}

}  // namespace
}  // namespace atc::eval
