// Principal axes of a point set: against points placed on known axes, against
// a brute-force search of the directions of least and largest spread over a
// grid of the sphere, weights against replicated points, the scatter about a
// given point, and the refused inputs.
#include "atc/geometry/principal_axes.h"

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "utils/error_of.h"

namespace atc::geometry {
namespace {

using ::atc::testing::ErrorOf;
using ::testing::HasSubstr;
using Points = std::vector<Eigen::Vector3d>;

// sum_i w_i (n . (p_i - c))^2, the quantity the axes extremise.
double Along(const Points& p, const std::vector<double>& w, const Eigen::Vector3d& c,
             const Eigen::Vector3d& n) {
  double s = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double d = n.dot(p[i] - c);
    s += (w.empty() ? 1.0 : w[i]) * d * d;
  }
  return s;
}

TEST(PrincipalAxesTest, PointsOnKnownAxesGiveThoseAxesAndSpreads) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d c(4, -1, 9), half(1, 3, 8);  // Ascending half-extents.
  Points p;
  for (int k = 0; k < 3; ++k) {
    for (double s : {-1.0, 1.0}) p.push_back(c + s * half(k) * R.col(k));
  }
  const PrincipalAxes pa = PrincipalAxesOf(p);
  EXPECT_LT((pa.centre - c).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(pa.weight_sum, 6.0);
  for (int k = 0; k < 3; ++k) {
    EXPECT_GT(std::abs(pa.axes.col(k).dot(R.col(k))), 1 - 1e-12) << k;
    // Two of six points at +-h along the axis: rms extent h / sqrt(3).
    EXPECT_NEAR(pa.spread(k), half(k) / std::sqrt(3.0), 1e-12) << k;
  }
  EXPECT_LT((pa.axes.transpose() * pa.axes - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(PrincipalAxesTest, LeastAndLargestSpreadMatchABruteForceSearchOfDirections) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> uw(0.2, 3.0);
  Points p;
  std::vector<double> w;
  for (int i = 0; i < 40; ++i) {
    p.emplace_back(5 * g(rng), 2 * g(rng), 0.7 * g(rng));
    w.push_back(uw(rng));
  }
  for (const auto& about : {std::optional<Eigen::Vector3d>{},
                            std::optional<Eigen::Vector3d>(Eigen::Vector3d(1, 2, -3))}) {
    const PrincipalAxes pa = PrincipalAxesOf(p, w, about);
    // Independent centre: the weighted mean by a separate sum, or the given point.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    double ws = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      mean += w[i] * p[i];
      ws += w[i];
    }
    const Eigen::Vector3d c = about ? *about : Eigen::Vector3d(mean / ws);
    EXPECT_LT((pa.centre - c).norm(), 1e-12);
    double lo = 1e300, hi = 0;
    const int n = 600;
    for (int a = 0; a <= n; ++a) {
      const double polar = M_PI * a / n;
      for (int b = 0; b < 2 * n; ++b) {
        const double az = M_PI * b / n;
        const Eigen::Vector3d d(std::sin(polar) * std::cos(az), std::sin(polar) * std::sin(az),
                                std::cos(polar));
        const double s = Along(p, w, c, d);
        lo = std::min(lo, s);
        hi = std::max(hi, s);
      }
    }
    const double smallest = Along(p, w, c, pa.axes.col(0));
    const double largest = Along(p, w, c, pa.axes.col(2));
    // The eigenvectors are the exact extrema: never beaten by the grid, and the
    // grid (steps of 0.3 deg) comes within its resolution of them.
    EXPECT_LE(smallest, lo * (1 + 1e-12));
    EXPECT_GE(largest, hi * (1 - 1e-12));
    EXPECT_NEAR(smallest, lo, 1e-3 * hi);
    EXPECT_NEAR(largest, hi, 1e-3 * hi);
    EXPECT_NEAR(pa.spread(0), std::sqrt(smallest / ws), 1e-9);
    EXPECT_NEAR(pa.spread(2), std::sqrt(largest / ws), 1e-9);
  }
}

TEST(PrincipalAxesTest, IntegerWeightsEqualReplicatedPoints) {
  const Points p = {{0, 0, 0}, {4, 1, 0}, {1, 3, 1}, {-2, 5, 2}, {3, -1, 4}};
  const std::vector<double> w = {1, 3, 2, 1, 4};
  Points replicated;
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (int k = 0; k < static_cast<int>(w[i]); ++k) replicated.push_back(p[i]);
  }
  const PrincipalAxes a = PrincipalAxesOf(p, w), b = PrincipalAxesOf(replicated);
  EXPECT_LT((a.centre - b.centre).norm(), 1e-12);
  EXPECT_LT((a.scatter - b.scatter).norm(), 1e-11);
  EXPECT_LT((a.spread - b.spread).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(a.weight_sum, 11.0);
}

TEST(PrincipalAxesTest, RefusesNoPointsAndBadWeights) {
  EXPECT_THAT(ErrorOf([] { PrincipalAxesOf({}); }), HasSubstr("no points"));
  const Points p = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_THAT(ErrorOf([&] { PrincipalAxesOf(p, {1.0}); }), HasSubstr("1 weights for 2 points"));
  EXPECT_THAT(ErrorOf([&] {
                PrincipalAxesOf(p, {1.0, 0.0});
              }),
              HasSubstr("weight 1 = 0 must be finite and > 0"));
  EXPECT_THAT(ErrorOf([&] {
                PrincipalAxesOf(p, {NAN, 1.0});
              }),
              HasSubstr("must be finite and > 0"));
}

}  // namespace
}  // namespace atc::geometry
