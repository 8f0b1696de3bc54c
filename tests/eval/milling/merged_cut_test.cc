// MergedCut against cutting every step: bit for bit at tolerance 0, and
// within the tolerance of the steps' exact swept volume otherwise (an
// independent oracle: the distance to the path's segments).
#include "atc/eval/milling/merged_cut.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "utils/error_of.h"

namespace atc::eval {
namespace {

using Eigen::Vector3d;

constexpr double kR = 2.5;

DexelBlockOptions SmallBlock() {
  DexelBlockOptions o;
  o.size = {20.0, 20.0, 10.0};
  o.X_KB = geometry::RigidTransform::Translation({-10.0, -10.0, -10.0});
  o.resolution = 0.05;
  return o;
}

// A hand's 1 kHz path at 15 mm/s through the block with tremor across and
// along it (0.1 and 0.05 mm at 9 and 13 Hz), dipping down into the block.
std::vector<Vector3d> TremorPath(int steps) {
  std::vector<Vector3d> p;
  for (int k = 0; k <= steps; ++k) {
    const double t = 1e-3 * k;
    p.emplace_back(-7.0 + 15.0 * t + 0.05 * std::sin(2 * std::numbers::pi * 13 * t),
                   0.1 * std::sin(2 * std::numbers::pi * 9 * t) + 3.0 * std::sin(0.7 * t),
                   -1.0 - 0.8 * t + 0.03 * std::sin(2 * std::numbers::pi * 11 * t));
  }
  return p;
}

double SquaredDistanceToSegment(const Vector3d& p, const Vector3d& a, const Vector3d& b) {
  const Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
  return (a + t * ab - p).squaredNorm();
}

// Signed distance of p (K) from the surface of the steps' swept volume.
double SweptDistance(const std::vector<Vector3d>& path, const Vector3d& p) {
  double best = INFINITY;
  for (std::size_t k = 1; k < path.size(); ++k) {
    best = std::min(best, SquaredDistanceToSegment(p, path[k - 1], path[k]));
  }
  return std::sqrt(best) - kR;
}

bool Inside(const float* z, int n, double zz) {
  for (int k = 0; k < n; ++k) {
    if (zz >= z[2 * k] && zz <= z[2 * k + 1]) return true;
  }
  return false;
}

TEST(MergedCut, ToleranceZeroCutsEveryStepAsGiven) {
  const std::vector<Vector3d> path = TremorPath(1500);
  DexelBlock direct(SmallBlock());
  DexelBlock merged(SmallBlock());
  MergedCut cut(&merged, {});
  for (std::size_t k = 1; k < path.size(); ++k) {
    const bool cutting = k % 400 < 350;  // with pauses
    direct.Cut(path[k - 1], path[k], kR, cutting);
    cut.Step(path[k - 1], path[k], kR, cutting);
  }
  cut.Flush();
  EXPECT_EQ(cut.capsules(), cut.cutting_steps());
  for (int j = 0; j < direct.ny(); ++j) {
    for (int i = 0; i < direct.nx(); ++i) {
      float za[64], zb[64];
      const int na = direct.ColumnIntervals(i, j, za);
      ASSERT_EQ(merged.ColumnIntervals(i, j, zb), na);
      for (int k = 0; k < 2 * na; ++k) {
        ASSERT_EQ(std::bit_cast<std::uint32_t>(za[k]), std::bit_cast<std::uint32_t>(zb[k]));
      }
    }
  }
}

// Where the merged block and the exact cut disagree, the point is within the
// tolerance of the steps' swept surface; and the merge saves capsules.
TEST(MergedCut, SurfaceStaysWithinTheToleranceOfTheSteps) {
  const std::vector<Vector3d> path = TremorPath(1500);
  for (const double tol : {0.001, 0.005}) {
    DexelBlock direct(SmallBlock());
    DexelBlock merged(SmallBlock());
    MergedCut cut(&merged, {.tolerance_mm = tol, .max_steps = 64});
    for (std::size_t k = 1; k < path.size(); ++k) {
      direct.Cut(path[k - 1], path[k], kR, true);
      cut.Step(path[k - 1], path[k], kR, true);
    }
    cut.Flush();
    EXPECT_LT(cut.capsules(), cut.cutting_steps() / 2) << "tolerance " << tol;
    const Vector3d origin_K = SmallBlock().X_KB.translation();
    int differing = 0;
    double worst = 0.0;
    for (int j = 0; j < direct.ny(); ++j) {
      for (int i = 0; i < direct.nx(); ++i) {
        float za[64], zb[64];
        const int na = direct.ColumnIntervals(i, j, za);
        const int nb = merged.ColumnIntervals(i, j, zb);
        // Every interval end of either block where membership differs just
        // beside it: sample both sides of each end.
        std::vector<double> ends(za, za + 2 * na);
        ends.insert(ends.end(), zb, zb + 2 * nb);
        const Eigen::Vector2d c = direct.ColumnCentre_B(i, j);
        for (const double e : ends) {
          for (const double zz : {e - 2e-4, e + 2e-4}) {
            if (Inside(za, na, zz) == Inside(zb, nb, zz)) continue;
            ++differing;
            const double d = SweptDistance(path, origin_K + Vector3d(c.x(), c.y(), zz));
            worst = std::max(worst, std::abs(d));
          }
        }
      }
    }
    EXPECT_GT(differing, 0) << "the merge changed nothing: the test tests nothing";
    // 2e-4 mm from the sampled interval end, plus float rounding at z ~ 10.
    EXPECT_LE(worst, tol + 2e-4 + 1e-5) << "tolerance " << tol;
  }
}

TEST(MergedCut, StraightStepsMergeUpToMaxSteps) {
  DexelBlock block(SmallBlock());
  MergedCut cut(&block, {.tolerance_mm = 0.001, .max_steps = 64});
  for (int k = 0; k < 200; ++k) {
    cut.Step(Vector3d(-5.0 + 0.02 * k, 0, -1), Vector3d(-5.0 + 0.02 * (k + 1), 0, -1), kR, true);
  }
  cut.Flush();
  EXPECT_EQ(cut.cutting_steps(), 200);
  EXPECT_EQ(cut.capsules(), 4);  // 64 + 64 + 64 + 8
  EXPECT_EQ(block.stats().cutting_steps, 4);
}

// A step that does not cut, a new radius or a jump in the path first cuts
// what is pending, so the block is current where the hand then feels it.
TEST(MergedCut, AnyBreakInThePathCutsWhatIsPending) {
  DexelBlock block(SmallBlock());
  MergedCut cut(&block, {.tolerance_mm = 0.001, .max_steps = 64});
  const Vector3d a(-2, 0, -1), b(-1.98, 0, -1), c(-1.96, 0, -1);
  cut.Step(a, b, kR, true);
  cut.Step(b, c, kR, true);
  EXPECT_EQ(block.stats().cutting_steps, 0);  // pending
  EXPECT_TRUE(block.IsMaterial(Vector3d(-1.97, 0, -1)));
  cut.Step(c, c, kR, false);
  EXPECT_EQ(block.stats().cutting_steps, 1);
  EXPECT_FALSE(block.IsMaterial(Vector3d(-1.97, 0, -1)));
  cut.Step(c, a, kR, true);
  cut.Step(a, b, 2.0, true);  // new radius
  EXPECT_EQ(block.stats().cutting_steps, 2);
  cut.Step(c, b, 2.0, true);  // does not start where the last step ended
  EXPECT_EQ(block.stats().cutting_steps, 3);
  cut.Flush();
  EXPECT_EQ(block.stats().cutting_steps, 4);
  EXPECT_EQ(cut.capsules(), 4);
  EXPECT_EQ(cut.cutting_steps(), 5);
}

TEST(MergedCut, OptionsAreValidatedByName) {
  DexelBlock block(SmallBlock());
  EXPECT_NE(testing::ErrorOf([&] {
              MergedCut(&block, {.tolerance_mm = -1e-3});
            }).find("field 'tolerance_mm'"),
            std::string::npos);
  EXPECT_NE(testing::ErrorOf([&] {
              MergedCut(&block, {.tolerance_mm = NAN});
            }).find("field 'tolerance_mm'"),
            std::string::npos);
  EXPECT_NE(testing::ErrorOf([&] {
              MergedCut(&block, {.tolerance_mm = 0.02});
            }).find("field 'tolerance_mm'"),
            std::string::npos);
  EXPECT_NE(testing::ErrorOf([&] {
              MergedCut(&block, {.tolerance_mm = 1e-3, .max_steps = 0});
            }).find("field 'max_steps'"),
            std::string::npos);
}

}  // namespace
}  // namespace atc::eval
