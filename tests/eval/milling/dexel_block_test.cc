#include "atc/eval/milling/dexel_block.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "eval/milling/capsule_oracle.h"
#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc::eval {
namespace {

using testing::OracleCapsule;

// A 20 x 20 x 10 mm block whose top face is z = 0 of K, centred on the origin.
DexelBlockOptions SmallBlock(double resolution = 0.05) {
  DexelBlockOptions o;
  o.size = {20.0, 20.0, 10.0};
  o.X_KB = geometry::RigidTransform::Translation({-10.0, -10.0, -10.0});
  o.resolution = resolution;
  return o;
}

// The oracle's top of the column through (x, y) of K for an axis-aligned
// block: first material point coming down from above.
std::optional<double> OracleTop(const DexelBlock& block, const std::vector<OracleCapsule>& caps_B,
                                double x_K, double y_K) {
  const Eigen::Vector3d p_B = block.options().X_KB.inverse() * Eigen::Vector3d(x_K, y_K, 5.0);
  const auto s =
      testing::OracleFirstHit(p_B, -Eigen::Vector3d::UnitZ(), 100.0, block.options().size, caps_B);
  if (!s) return std::nullopt;
  return 5.0 - *s;
}

std::vector<OracleCapsule> OracleCapsulesB(const DexelBlock& block) {
  std::vector<OracleCapsule> out;
  for (const Capsule& c : block.capsules_B()) out.push_back({c.p_start, c.p_end, c.radius});
  return out;
}

TEST(DexelBlockTest, OptionsValidateNamesTheField) {
  DexelBlockOptions o;
  o.resolution = 0.0;
  EXPECT_THAT(::atc::testing::ErrorOf([&] { o.Validate(); }), ::testing::HasSubstr("resolution"));
  o = DexelBlockOptions{};
  o.size.x() = 50.03;
  EXPECT_THROW(o.Validate(), Error);
  o = DexelBlockOptions{};
  o.max_intervals = 0;
  EXPECT_THROW(o.Validate(), Error);
  o = DexelBlockOptions{};
  o.max_intervals = 33;
  EXPECT_THROW(o.Validate(), Error);
  o = DexelBlockOptions{};
  o.probe_subsample_stride = 0;
  EXPECT_THROW(o.Validate(), Error);
  EXPECT_NO_THROW(DexelBlockOptions{}.Validate());
}

TEST(DexelBlockTest, DefaultBlockCoversBothGeometriesAndFitsMemory) {
  const DexelBlock block;
  EXPECT_EQ(block.nx(), 1000);
  EXPECT_EQ(block.ny(), 1000);
  EXPECT_NEAR(block.InitialVolume(), 50.0 * 50.0 * 30.0, 1e-6);
  EXPECT_EQ(block.RemovedVolume(), 0.0);
  EXPECT_LT(block.MemoryBytes(), 512u << 20);
  // Top face at z = 0 over the pocket and the half sphere (|x|, |y| <= 25).
  for (const double x : {-24.9, -15.0, 0.0, 15.0, 24.9}) {
    const auto top = block.TopHeight(x, 0.3 * x);
    ASSERT_TRUE(top.has_value());
    EXPECT_NEAR(*top, 0.0, 1e-6);
  }
  EXPECT_FALSE(block.TopHeight(25.1, 0.0).has_value());
  EXPECT_TRUE(block.IsMaterial({0.0, 0.0, -29.9}));
  EXPECT_FALSE(block.IsMaterial({0.0, 0.0, 0.1}));
}

TEST(DexelBlockTest, CutStatusReportsEveryCase) {
  DexelBlock block(SmallBlock(0.1));
  EXPECT_EQ(block.Cut({0, 0, 0}, {1, 0, 0}, 2.5, false), CutStatus::kNotCutting);
  EXPECT_EQ(block.Cut({0, 0, NAN}, {1, 0, 0}, 2.5, true), CutStatus::kInvalidInput);
  EXPECT_EQ(block.Cut({0, 0, 0}, {1, 0, 0}, 0.0, true), CutStatus::kInvalidInput);
  EXPECT_EQ(block.Cut({0, 0, 10}, {1, 0, 10}, 2.5, true), CutStatus::kOutside);
  EXPECT_EQ(block.RemovedVolume(), 0.0);
  EXPECT_EQ(block.Cut({0, 0, 0}, {1, 0, 0}, 2.5, true), CutStatus::kCut);
  EXPECT_GT(block.RemovedVolume(), 0.0);
  EXPECT_EQ(block.stats().steps, 5);
  EXPECT_EQ(block.stats().cutting_steps, 1);
  EXPECT_EQ(block.num_capsules(), 1u);
}

// One straight oblique capsule into the top face: the column tops must equal
// the analytic (oracle) surface, and exact probes anywhere too.
TEST(DexelBlockTest, SingleStraightCapsuleLeavesTheAnalyticSurface) {
  DexelBlock block(SmallBlock(0.05));
  const Eigen::Vector3d a_K(-6.0, -3.0, -0.5);
  const Eigen::Vector3d b_K(5.0, 4.0, -2.5);
  ASSERT_EQ(block.Cut(a_K, b_K, 2.5, true), CutStatus::kCut);
  const std::vector<OracleCapsule> caps = OracleCapsulesB(block);
  double worst_column = 0.0;
  for (int j = 0; j < block.ny(); j += 3) {
    for (int i = 0; i < block.nx(); i += 3) {
      const Eigen::Vector2d c_B = block.ColumnCentre_B(i, j);
      const double x_K = c_B.x() - 10.0;
      const double y_K = c_B.y() - 10.0;
      float z[64];
      const int n = block.ColumnIntervals(i, j, z);
      ASSERT_GE(n, 1);
      const double top_K = z[2 * n - 1] - 10.0;
      const auto ref = OracleTop(block, caps, x_K, y_K);
      ASSERT_TRUE(ref.has_value());
      worst_column = std::max(worst_column, std::abs(top_K - *ref));
    }
  }
  EXPECT_LT(worst_column, 1e-4) << "column tops vs analytic capsule";
  auto rng = testing::MakeRng(3);
  std::uniform_real_distribution<double> u(-9.0, 9.0);
  double worst_exact = 0.0;
  for (int k = 0; k < 400; ++k) {
    const double x = u(rng);
    const double y = u(rng);
    const auto top = block.TopHeight(x, y);
    const auto ref = OracleTop(block, caps, x, y);
    ASSERT_EQ(top.has_value(), ref.has_value());
    worst_exact = std::max(worst_exact, std::abs(*top - *ref));
  }
  EXPECT_LT(worst_exact, 1e-6) << "exact TopHeight vs analytic capsule";
}

// The degenerate branches of the column kernel: pure plunge (a = 0), a
// horizontal step, a zero-length step and a nearly vertical one, each buried
// or breaking the surface; every column against the oracle.
TEST(DexelBlockTest, DegenerateStepsMatchTheOracleInEveryColumn) {
  struct Step {
    Eigen::Vector3d a, b;
    double r;
  };
  const std::vector<Step> steps = {
      {{-5.0, -5.0, 3.0}, {-5.0, -5.0, -4.0}, 2.5},   // plunge through the top
      {{4.0, -4.0, -5.0}, {4.0, -4.0, -3.0}, 2.0},    // buried upward plunge
      {{-5.0, 4.0, -1.0}, {-4.985, 4.0, -1.0}, 2.5},  // horizontal 15 um step
      {{3.0, 4.0, -6.0}, {3.0, 4.0, -6.0}, 1.5},      // sphere (zero length)
      {{0.0, 0.0, -4.0}, {1e-10, 0.0, -2.0}, 1.0},    // almost vertical
      {{-2.0, 0.5, -7.0}, {2.5, -0.5, -7.0}, 1.2},    // buried horizontal
  };
  for (const double h : {0.05, 0.1}) {
    DexelBlock block(SmallBlock(h));
    for (const Step& s : steps) ASSERT_EQ(block.Cut(s.a, s.b, s.r, true), CutStatus::kCut);
    const std::vector<OracleCapsule> caps = OracleCapsulesB(block);
    double worst = 0.0;
    int multi = 0;
    for (int j = 0; j < block.ny(); j += 2) {
      for (int i = 0; i < block.nx(); i += 2) {
        // Compare the full interval structure of the column: walk the
        // oracle's union downward and upward through every boundary.
        const Eigen::Vector2d c = block.ColumnCentre_B(i, j);
        std::vector<std::pair<double, double>> ivs;
        for (const OracleCapsule& cap : caps) {
          const auto iv = testing::OracleLineCapsule(Eigen::Vector3d(c.x(), c.y(), 0.0),
                                                     Eigen::Vector3d::UnitZ(), cap);
          if (iv) ivs.push_back(*iv);
        }
        std::sort(ivs.begin(), ivs.end());
        // Material = [0, 10] minus the union.
        std::vector<double> ref;  // z0, z1, ...
        double cursor = 0.0;
        for (const auto& iv : ivs) {
          if (iv.second <= cursor) continue;
          if (iv.first > cursor) {
            ref.push_back(cursor);
            ref.push_back(std::min(iv.first, 10.0));
          }
          cursor = std::max(cursor, iv.second);
          if (cursor >= 10.0) break;
        }
        if (cursor < 10.0) {
          ref.push_back(cursor);
          ref.push_back(10.0);
        }
        // Drop slivers below float resolution that the float kernel may merge.
        std::vector<double> clean;
        for (std::size_t k = 0; k + 1 < ref.size(); k += 2) {
          if (ref[k + 1] - ref[k] > 1e-5) {
            clean.push_back(ref[k]);
            clean.push_back(ref[k + 1]);
          }
        }
        float z[64];
        const int n = block.ColumnIntervals(i, j, z);
        ASSERT_EQ(2 * n, static_cast<int>(clean.size())) << "column " << i << "," << j;
        if (n > 1) ++multi;
        for (int k = 0; k < 2 * n; ++k) worst = std::max(worst, std::abs(z[k] - clean[k]));
      }
    }
    EXPECT_LT(worst, 1e-4) << "h = " << h;
    EXPECT_GT(multi, 100) << "the buried steps must leave columns with several intervals";
  }
}

TEST(DexelBlockTest, RemovedVolumeOfBuriedCapsuleMatchesAnalytic) {
  DexelBlock block(SmallBlock(0.05));
  const double r = 2.5;
  const Eigen::Vector3d a(-3.0, -1.0, -5.0);
  const Eigen::Vector3d b(3.0, 2.0, -4.0);
  ASSERT_EQ(block.Cut(a, b, r, true), CutStatus::kCut);
  const double exact =
      std::numbers::pi * r * r * (b - a).norm() + 4.0 / 3.0 * std::numbers::pi * r * r * r;
  // Midpoint rule over the columns: the error is set by the rim, O(h^1.5).
  EXPECT_NEAR(block.RemovedVolume(), exact, 2e-4 * exact);
  EXPECT_EQ(block.stats().overflows, 0);
}

// Removal is a union, so the order of the steps must not matter. In order the
// chained-step culling skips most of each shadow; shuffled, nothing is
// chained. Both must leave the same columns.
TEST(DexelBlockTest, OrderIndependentSoChainedCullingIsExact) {
  auto rng = testing::MakeRng(21);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<Eigen::Vector3d> path = {{-6.0, -6.0, 1.0}};
  Eigen::Vector3d v(0.015, 0.004, -0.002);
  for (int k = 0; k < 4000; ++k) {
    v += Eigen::Vector3d{n(rng), n(rng), n(rng)} * 0.002;
    v = v.normalized() * 0.015;
    Eigen::Vector3d p = path.back() + v;
    p = p.cwiseMax(Eigen::Vector3d(-8, -8, -6)).cwiseMin(Eigen::Vector3d(8, 8, 1));
    path.push_back(p);
  }
  DexelBlock in_order(SmallBlock(0.05));
  for (std::size_t k = 1; k < path.size(); ++k) in_order.Cut(path[k - 1], path[k], 2.0, true);
  std::vector<std::size_t> order(path.size() - 1);
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k + 1;
  std::shuffle(order.begin(), order.end(), rng);
  DexelBlock shuffled(SmallBlock(0.05));
  for (std::size_t k : order) shuffled.Cut(path[k - 1], path[k], 2.0, true);
  // The columns the chained culling leaves are evaluated or, in rows whose
  // material lies below the capsule, skipped; both count here.
  const auto considered = [](const DexelBlock& b) {
    return b.stats().column_evaluations + b.stats().skipped_columns;
  };
  EXPECT_LT(considered(in_order), considered(shuffled) * 0.8)
      << "chained culling must skip work in order";
  // Shuffled, most capsules fall where earlier ones milled: the row skip fires.
  EXPECT_GT(shuffled.stats().skipped_columns, shuffled.stats().column_evaluations / 10);
  double worst = 0.0;
  int differing_counts = 0;
  for (int j = 0; j < in_order.ny(); ++j) {
    for (int i = 0; i < in_order.nx(); ++i) {
      float za[64];
      float zb[64];
      const int na = in_order.ColumnIntervals(i, j, za);
      const int nb = shuffled.ColumnIntervals(i, j, zb);
      if (na != nb) {
        ++differing_counts;
        continue;
      }
      for (int k = 0; k < 2 * na; ++k) worst = std::max(worst, double{std::abs(za[k] - zb[k])});
    }
  }
  EXPECT_EQ(differing_counts, 0);
  EXPECT_LT(worst, 1e-5);
  EXPECT_NEAR(in_order.RemovedVolume(), shuffled.RemovedVolume(), 1e-6 * in_order.RemovedVolume());
}

TEST(DexelBlockTest, OverflowsAreCountedNotHidden) {
  DexelBlockOptions o = SmallBlock(0.1);
  o.max_intervals = 2;
  DexelBlock block(o);
  // Three buried spheres stacked on one vertical line need four intervals.
  for (const double z : {-2.0, -5.0, -8.0}) {
    block.Cut({0.0, 0.0, z}, {0.0, 0.0, z}, 1.0, true);
  }
  EXPECT_GT(block.stats().overflows, 0);
  EXPECT_GT(block.stats().overflow_volume, 0.0);
  EXPECT_LE(block.stats().max_intervals_used, 2);
  // With K = 4 the same cuts fit.
  o.max_intervals = 4;
  DexelBlock roomy(o);
  for (const double z : {-2.0, -5.0, -8.0}) {
    roomy.Cut({0.0, 0.0, z}, {0.0, 0.0, z}, 1.0, true);
  }
  EXPECT_EQ(roomy.stats().overflows, 0);
  EXPECT_EQ(roomy.stats().max_intervals_used, 4);
  // K = 1 is a height field: a buried cavity cannot be kept.
  o.max_intervals = 1;
  DexelBlock height_field(o);
  height_field.Cut({0.0, 0.0, -5.0}, {0.0, 0.0, -5.0}, 1.0, true);
  EXPECT_GT(height_field.stats().overflows, 0);
  EXPECT_EQ(height_field.stats().max_intervals_used, 1);
  EXPECT_GT(height_field.RemovedVolume(), -1e-9);
}

TEST(DexelBlockTest, RotatedBlockPoseIsHonoured) {
  DexelBlockOptions o = SmallBlock(0.05);
  Eigen::Matrix3d R;
  R = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
      Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX());
  o.X_KB = geometry::RigidTransform(R, Eigen::Vector3d(1.0, -2.0, -9.0));
  DexelBlock block(o);
  const Eigen::Vector3d a_K(-3.0, -2.0, -1.0);
  const Eigen::Vector3d b_K(4.0, 1.0, -2.0);
  ASSERT_EQ(block.Cut(a_K, b_K, 2.0, true), CutStatus::kCut);
  // Oracle in K: block box in B, capsules in B, ray transformed.
  const geometry::RigidTransform X_BK = o.X_KB.inverse();
  const std::vector<OracleCapsule> caps = {{X_BK * a_K, X_BK * b_K, 2.0}};
  auto rng = testing::MakeRng(5);
  std::uniform_real_distribution<double> u(-6.0, 6.0);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d p_K{u(rng), u(rng), 8.0};
    const Eigen::Vector3d d_K = (Eigen::Vector3d{0.2 * u(rng), 0.2 * u(rng), -6.0}).normalized();
    const ProbeHit hit = block.FirstHit(p_K, d_K, 30.0);
    const auto ref = testing::OracleFirstHit(X_BK * p_K, X_BK.rotation() * d_K, 30.0, o.size, caps);
    ASSERT_EQ(hit.hit, ref.has_value());
    if (hit.hit) {
      EXPECT_NEAR(hit.distance, *ref, 1e-6);
      EXPECT_TRUE(hit.exact);
      EXPECT_LT((hit.p_K - (p_K + *ref * d_K)).norm(), 1e-6);
    }
  }
}

TEST(DexelBlockTest, ProbeBasics) {
  DexelBlock block(SmallBlock(0.1));
  // From outside along +x onto the side face x = -10 at z = -5.
  ProbeHit hit = block.FirstHit({-15.0, 0.0, -5.0}, {2.0, 0.0, 0.0}, 100.0);
  ASSERT_TRUE(hit.hit);
  EXPECT_NEAR(hit.distance, 5.0, 1e-9);
  // Starting inside material: hit at 0.
  hit = block.FirstHit({0.0, 0.0, -5.0}, {0.0, 0.0, 1.0}, 100.0);
  ASSERT_TRUE(hit.hit);
  EXPECT_NEAR(hit.distance, 0.0, 1e-12);
  // Too short, pointing away, zero direction: no hit.
  EXPECT_FALSE(block.FirstHit({-15.0, 0.0, -5.0}, {1.0, 0.0, 0.0}, 4.9).hit);
  EXPECT_FALSE(block.FirstHit({-15.0, 0.0, -5.0}, {-1.0, 0.0, 0.0}, 100.0).hit);
  EXPECT_FALSE(block.FirstHit({-15.0, 0.0, -5.0}, {0.0, 0.0, 0.0}, 100.0).hit);
  // Dexel mode agrees on flat faces.
  hit = block.FirstHit({-15.0, 0.3, -5.0}, {1.0, 0.0, 0.0}, 100.0, ProbeMode::kDexel);
  ASSERT_TRUE(hit.hit);
  EXPECT_FALSE(hit.exact);
  EXPECT_NEAR(hit.distance, 5.0, 1e-9);
  // A hole drilled through: the probe along the hole axis exits the block.
  block.Cut({0.0, 0.0, 2.0}, {0.0, 0.0, -12.0}, 1.0, true);
  EXPECT_FALSE(block.FirstHit({0.0, 0.0, 5.0}, {0.0, 0.0, -1.0}, 100.0).hit);
  hit = block.FirstHit({0.0, 0.0, -5.0}, {1.0, 0.0, 0.0}, 100.0);
  ASSERT_TRUE(hit.hit);
  EXPECT_NEAR(hit.distance, 1.0, 1e-9);
}

}  // namespace
}  // namespace atc::eval
