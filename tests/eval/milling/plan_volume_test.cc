#include "atc/eval/milling/plan_volume.h"

#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "atc/common/error.h"

namespace atc::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A 20 x 20 x 10 mm block whose top face is z = 0 of K, centred on the origin.
DexelBlockOptions SmallBlock(double resolution, bool keep_capsules = true) {
  DexelBlockOptions o;
  o.size = {20.0, 20.0, 10.0};
  o.X_KB = geometry::RigidTransform::Translation({-10.0, -10.0, -10.0});
  o.resolution = resolution;
  o.keep_capsules = keep_capsules;
  return o;
}

// Brute-force oracle: samples every column at its centre (the integration's
// lateral rule) on a fine z grid (midpoints of dz cells) and classifies each
// sample with the block's point query and a direct containment test of the
// cavity (not LineInterval). Also returns the bound on its own error: each
// boundary of a material or cavity interval misplaces at most dz / 2.
struct VoxelCount {
  double over{0}, under{0}, bound{0};
};
VoxelCount CountVoxels(const DexelBlock& block, const std::function<bool(Eigen::Vector3d)>& inside,
                       double dz) {
  const double size_z = block.options().size.z();
  const int nz = static_cast<int>(std::lround(size_z / dz));
  const double area = block.resolution() * block.resolution();
  VoxelCount v;
  std::vector<float> z(2 * static_cast<std::size_t>(block.options().max_intervals));
  for (int j = 0; j < block.ny(); ++j) {
    for (int i = 0; i < block.nx(); ++i) {
      const Eigen::Vector2d c = block.ColumnCentre_B(i, j);
      std::int64_t over = 0, under = 0;
      int flips = 0;
      bool last_material = true, last_inside = false;
      for (int k = 0; k < nz; ++k) {
        const Eigen::Vector3d p_K =
            block.options().X_KB * Eigen::Vector3d(c.x(), c.y(), (k + 0.5) * dz);
        const bool material = block.IsMaterial(p_K);
        const bool in = inside(p_K);
        over += !material && !in;
        under += material && in;
        flips += (k > 0 && material != last_material) + (k > 0 && in != last_inside);
        last_material = material;
        last_inside = in;
      }
      v.over += static_cast<double>(over) * dz * area;
      v.under += static_cast<double>(under) * dz * area;
      v.bound += (flips + 2) * dz * area;  // + 2: boundaries at the block's faces.
    }
  }
  return v;
}

TEST(PlanVolumeTest, UncutBlockLeavesTheWholeCavityAsUndercut) {
  const DexelBlock block(SmallBlock(0.5));
  // 12 x 12 x 6 mm box: its faces fall on column boundaries, so the column sum is exact.
  const BoxCavity box({-6, -6, -6}, {6, 6, kInf});
  const PlanVolumes v = ComputePlanVolumes(block, box);
  EXPECT_DOUBLE_EQ(v.undercut_volume_mm3, 12.0 * 12.0 * 6.0);
  EXPECT_DOUBLE_EQ(v.planned_volume_mm3, 12.0 * 12.0 * 6.0);
  EXPECT_EQ(v.overcut_volume_mm3, 0.0);
  EXPECT_EQ(v.removed_volume_mm3, 0.0);
  EXPECT_EQ(v.column_area_mm2, 0.25);
}

// One sphere cut whose lowest point lies 0.2 mm below the plan's floor: the
// overcut is the spherical cap below the floor, known in closed form, and the
// undercut the pocket volume outside the sphere.
TEST(PlanVolumeTest, SphereBelowTheFloorGivesTheCapVolume) {
  DexelBlock block(SmallBlock(0.05));
  // A sphere of r reaching 0.2 mm below the floor z = -7, wholly inside the block.
  const double r = 3.0, depth = 0.2;
  const Eigen::Vector3d c(0.0, 0.0, -7.0 + r - depth);
  ASSERT_EQ(block.Cut(c, c, r, true), CutStatus::kCut);
  const BoxCavity box({-8, -8, -7}, {8, 8, kInf});
  const PlanVolumes v = ComputePlanVolumes(block, box);
  const double cap = std::numbers::pi * depth * depth * (3 * r - depth) / 3.0;
  const double sphere = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  // Midpoint rule over 0.05 mm columns: the rim of the cap (radius ~1.08 mm)
  // crosses ~140 columns, each off by at most its 0.0025 mm^2 times the
  // depth there (< 0.2 mm): bound 0.07 mm^3; the sphere similarly 0.3 mm^3.
  EXPECT_NEAR(v.overcut_volume_mm3, cap, 0.07);
  EXPECT_NEAR(v.undercut_volume_mm3, 16.0 * 16.0 * 7.0 - (sphere - cap), 0.3);
  EXPECT_NEAR(v.removed_volume_mm3 - v.planned_volume_mm3,
              v.overcut_volume_mm3 - v.undercut_volume_mm3, 1e-6);
}

TEST(PlanVolumeTest, MatchesBruteForceVoxelCountForBoxAndSphereCap) {
  // Dexel-only point queries, so the oracle samples the same material model.
  DexelBlock block(SmallBlock(0.5, /*keep_capsules=*/false));
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> xy(-7.0, 7.0), zz(-6.0, 0.5), rr(0.8, 2.5);
  for (int k = 0; k < 40; ++k) {
    const Eigen::Vector3d a{xy(rng), xy(rng), zz(rng)};
    const Eigen::Vector3d b = a + Eigen::Vector3d{xy(rng), xy(rng), zz(rng) + 3.0} * 0.3;
    block.Cut(a, b, rr(rng), true);
  }
  const BoxCavity box({-5, -4, -4.5}, {5, 6, kInf});
  const SphereCapCavity cap({0.5, -0.5, 0.0}, 6.0, 0.0);
  const auto in_box = [](const Eigen::Vector3d& p) {
    return p.x() >= -5 && p.x() <= 5 && p.y() >= -4 && p.y() <= 6 && p.z() >= -4.5;
  };
  const auto in_cap = [](const Eigen::Vector3d& p) {
    return (p - Eigen::Vector3d(0.5, -0.5, 0.0)).norm() <= 6.0 && p.z() <= 0.0;
  };
  for (int which = 0; which < 2; ++which) {
    const PlanVolumes v =
        which == 0 ? ComputePlanVolumes(block, box) : ComputePlanVolumes(block, cap);
    const VoxelCount o = CountVoxels(block,
                                     which == 0 ? std::function<bool(Eigen::Vector3d)>(in_box)
                                                : std::function<bool(Eigen::Vector3d)>(in_cap),
                                     0.002);
    SCOPED_TRACE(which == 0 ? "box" : "sphere cap");
    EXPECT_GT(v.overcut_volume_mm3, 1.0);   // The cuts reach outside the cavity ...
    EXPECT_GT(v.undercut_volume_mm3, 1.0);  // ... and leave some of it.
    EXPECT_NEAR(v.overcut_volume_mm3, o.over, o.bound);
    EXPECT_NEAR(v.undercut_volume_mm3, o.under, o.bound);
    EXPECT_LT(o.bound, 0.02 * (o.over + o.under));  // The oracle is sharp enough to mean something.
  }
}

TEST(PlanVolumeTest, TiltedBlockColumnsAreIntegratedAlongTheirOwnAxis) {
  DexelBlockOptions o = SmallBlock(0.5, /*keep_capsules=*/false);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 0).normalized()).matrix();
  o.X_KB = geometry::RigidTransform(R, R * Eigen::Vector3d(-10, -10, -10));
  DexelBlock block(o);
  block.Cut({-2, 1, -3}, {3, 0, -2}, 2.0, true);
  block.Cut({0, -4, -1}, {0, 4, -5}, 1.5, true);
  const SphereCapCavity cap({0, 0, 0}, 5.0, 0.0);
  const PlanVolumes v = ComputePlanVolumes(block, cap);
  const VoxelCount c = CountVoxels(
      block, [](const Eigen::Vector3d& p) { return p.norm() <= 5.0 && p.z() <= 0.0; }, 0.002);
  EXPECT_NEAR(v.overcut_volume_mm3, c.over, c.bound);
  EXPECT_NEAR(v.undercut_volume_mm3, c.under, c.bound);
}

TEST(PlanVolumeTest, CavitiesRejectBadShapes) {
  EXPECT_THROW(BoxCavity({0, 0, 0}, {1, 0, 1}), Error);
  EXPECT_THROW(SphereCapCavity({0, 0, 0}, 0.0, 0.0), Error);
  EXPECT_THROW(SphereCapCavity({0, 0, NAN}, 1.0, 0.0), Error);
}

}  // namespace
}  // namespace atc::eval
