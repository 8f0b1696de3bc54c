// One sign for Tables 1 and 2 and the maps: on synthetic milled blocks with
// a known overcut (material removed beyond the plan) the cuboid and the half
// sphere both report negative deviations there, in the digitized points (the
// tables' statistics) and in the deviation map; material left standing is
// positive.

#include "atc/experiment/trial_evaluation.h"

#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "atc/eval/digitize/digitizer.h"
#include "atc/eval/milling/dexel_block.h"
#include "atc/eval/milling/nominal_surface.h"

namespace atc::experiment {
namespace {

using Eigen::Vector3d;

constexpr double kBurr = 2.5;

eval::DexelBlock MakeBlock() {
  eval::DexelBlockOptions o;
  o.resolution = 0.2;
  return eval::DexelBlock(o);
}

struct MapCell {
  double x, y, d;
};

std::vector<MapCell> ParseMap(const std::string& csv) {
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "x_mm,y_mm,d_mm");
  std::vector<MapCell> cells;
  while (std::getline(in, line)) {
    MapCell c{};
    EXPECT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf", &c.x, &c.y, &c.d), 3) << line;
    cells.push_back(c);
  }
  return cells;
}

Eigen::Matrix3Xd Columns(const std::vector<Vector3d>& p) {
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(p.size()));
  for (std::size_t i = 0; i < p.size(); ++i) m.col(static_cast<Eigen::Index>(i)) = p[i];
  return m;
}

eval::DigitizedCloud Digitize(const eval::DexelBlock& block, const eval::NominalSurface& s) {
  eval::DigitizerOptions d;
  d.min_points = d.max_points = 4000;
  d.noise_sigma = 0.0;  // The sign, not the noise, is under test.
  std::mt19937_64 rng(5);
  return eval::Digitize(block, s, d, rng);
}

// The pocket floor at z = -15 milled by a raster of ball passes, except
// (a) a groove 0.5 mm too deep at y = 0, x in [-3, 3] when `overcut`, and
// (b) a patch |x|, |y| < 3 left 0.5 mm high when `left` (its passes run
// 0.5 mm higher; the neighbouring passes end 3.5 mm away, out of its reach).
// With `overhang` the two top layers skip the lines within 3.5 mm of
// y = -8: a slab of material about 3 mm thick stays under the block top there,
// over a milled floor (the burr reached under it from the side).
void MillPocket(eval::DexelBlock* block, bool overcut, bool left, bool overhang = false) {
  // Layers from the top down to the floor layer (ball centres 2.5 mm above
  // the floor), lines 0.5 mm apart (scallops of 0.013 mm).
  for (double z : {1.5, -2.0, -5.5, -9.0, -12.5}) {
    for (double y = -12.5; y <= 12.5 + 1e-9; y += 0.5) {
      if (overhang && z > -3.0 && std::abs(y + 8.0) <= 3.5) continue;
      if (left && z == -12.5 && std::abs(y) <= 3.0) {
        block->Cut({-12.5, y, z}, {-3.5, y, z}, kBurr, true);
        block->Cut({-3.5, y, z + 0.5}, {3.5, y, z + 0.5}, kBurr, true);
        block->Cut({3.5, y, z}, {12.5, y, z}, kBurr, true);
      } else {
        block->Cut({-12.5, y, z}, {12.5, y, z}, kBurr, true);
      }
    }
  }
  if (overcut) block->Cut({-3.0, 8.0, -13.0}, {3.0, 8.0, -13.0}, kBurr, true);
}

TEST(TrialEvaluation, CuboidOvercutIsNegativeAndMaterialLeftPositive) {
  eval::DexelBlock block = MakeBlock();
  MillPocket(&block, /*overcut=*/true, /*left=*/true);
  const eval::PocketFloor floor{eval::PocketFloorOptions{}};
  const eval::DigitizedCloud cloud = Digitize(block, floor);
  const CloudEvaluation e = EvaluateCloud("cuboid", Columns(cloud.points_K));
  ASSERT_TRUE(e.fit.converged) << e.fit.message;
  EXPECT_EQ(e.fit.termination, "converged");
  int in_groove = 0, on_patch = 0;
  for (std::size_t i = 0; i < e.d_mm.size(); ++i) {
    const Vector3d& p = cloud.nominal[i].p_K;
    if (std::abs(p.x()) < 2.5 && std::abs(p.y() - 8.0) < 0.8) {
      EXPECT_LT(e.d_mm[i], -0.2) << p.transpose();
      ++in_groove;
    } else if (std::abs(p.x()) < 0.5 && std::abs(p.y()) < 0.5) {
      EXPECT_GT(e.d_mm[i], 0.4) << p.transpose();
      ++on_patch;
    }
  }
  EXPECT_GT(in_groove, 10);
  EXPECT_GT(on_patch, 2);
  // Table 1's columns: min is the groove, max the patch.
  EXPECT_LT(e.stats.min, -0.4);
  EXPECT_GT(e.stats.max, 0.4);
  // The map (nominal floor z = -15): the same signs at the same places.
  int groove_cells = 0, patch_cells = 0;
  for (const MapCell& c : ParseMap(DeviationMapCsv(block, floor))) {
    if (std::abs(c.x) < 2.5 && std::abs(c.y - 8.0) < 0.8) {
      EXPECT_LT(c.d, -0.2) << c.x << " " << c.y;
      ++groove_cells;
    } else if (std::abs(c.x) < 0.5 && std::abs(c.y) < 0.5) {
      EXPECT_GT(c.d, 0.4) << c.x << " " << c.y;
      ++patch_cells;
    }
  }
  EXPECT_GT(groove_cells, 20);
  EXPECT_GT(patch_cells, 4);
}

// The trial's volumes against the plan: an unmilled block leaves the whole
// pocket (30 x 30 x 15 mm, whose walls fall on column boundaries) as
// undercut; the groove milled 0.5 mm below the floor is the only overcut,
// the capsule's part below z = -15: a circular segment (r 2.5, height 0.5)
// along 6 mm plus a spherical cap (the two half caps at the ends).
TEST(TrialEvaluation, PlanVolumesOfThePocket) {
  const eval::PocketFloor floor{eval::PocketFloorOptions{}};
  const eval::DexelBlock fresh = MakeBlock();
  const eval::PlanVolumes none = TrialPlanVolumes(fresh, floor);
  EXPECT_DOUBLE_EQ(none.undercut_volume_mm3, 30.0 * 30.0 * 15.0);
  EXPECT_EQ(none.overcut_volume_mm3, 0.0);
  eval::DexelBlock plain = MakeBlock(), grooved = MakeBlock();
  MillPocket(&plain, /*overcut=*/false, /*left=*/false);
  MillPocket(&grooved, /*overcut=*/true, /*left=*/false);
  const eval::PlanVolumes p = TrialPlanVolumes(plain, floor);
  const eval::PlanVolumes g = TrialPlanVolumes(grooved, floor);
  const double r = kBurr, h = 0.5;
  const double segment = r * r * std::acos((r - h) / r) - (r - h) * std::sqrt(2 * r * h - h * h);
  const double groove = 6.0 * segment + M_PI * h * h * (3 * r - h) / 3.0;
  // The raster's balls touch the floor and walls exactly: no overcut of their own.
  EXPECT_LT(p.overcut_volume_mm3, 1e-3);
  // Column sampling at 0.2 mm across the groove's 21 mm outline: 2 %.
  EXPECT_NEAR(g.overcut_volume_mm3 - p.overcut_volume_mm3, groove, 0.02 * groove);
  EXPECT_GT(p.undercut_volume_mm3, 0.0);  // The scallops and the corners the ball cannot reach.
  EXPECT_LT(p.undercut_volume_mm3, 0.05 * none.undercut_volume_mm3);
}

TEST(TrialEvaluation, PlanVolumesOfTheHalfSphere) {
  const eval::Hemisphere bowl{eval::HemisphereOptions{}};
  const eval::PlanVolumes v = TrialPlanVolumes(MakeBlock(), bowl);
  const double half_ball = 2.0 / 3.0 * M_PI * 15.0 * 15.0 * 15.0;
  EXPECT_NEAR(v.planned_volume_mm3, half_ball, 0.005 * half_ball);
  EXPECT_EQ(v.undercut_volume_mm3, v.planned_volume_mm3);
  EXPECT_EQ(v.overcut_volume_mm3, 0.0);
}

TEST(TrialEvaluation, CuboidMapSeesTheFloorUnderAnOverhang) {
  eval::DexelBlock block = MakeBlock();
  MillPocket(&block, /*overcut=*/false, /*left=*/false, /*overhang=*/true);
  // Seen from above, the overhang hides the floor (a map of top heights
  // would read it as 12 mm of material left).
  ASSERT_GT(*block.TopHeight(0.0, -8.0, eval::ProbeMode::kDexel), -5.0);
  const eval::PocketFloor floor{eval::PocketFloorOptions{}};
  const eval::DigitizedCloud cloud = Digitize(block, floor);
  const CloudEvaluation e = EvaluateCloud("cuboid", Columns(cloud.points_K));
  EXPECT_LT(e.stats.max, 0.05);  // The pointer touches the floor ...
  int under = 0;
  for (const MapCell& c : ParseMap(DeviationMapCsv(block, floor))) {
    EXPECT_LT(std::abs(c.d), 0.05) << c.x << " " << c.y;  // ... and so does the map.
    if (std::abs(c.y + 8.0) < 1.0) ++under;
  }
  EXPECT_GT(under, 500);
}

TEST(TrialEvaluation, HalfSphereOvercutIsNegativeInPointsAndMap) {
  eval::DexelBlock block = MakeBlock();
  // The planned bowl: R 15 about the origin (block top z = 0) ...
  block.Cut({0, 0, 0}, {0, 0, 0}, kHalfSphereRadiusMm, true);
  // ... overcut at the bottom by a ball reaching 0.5 mm beyond it (within
  // 6.2 deg of the axis).
  block.Cut({0, 0, -13.0}, {0, 0, -13.0}, kBurr, true);
  const eval::Hemisphere bowl{eval::HemisphereOptions{}};
  const eval::DigitizedCloud cloud = Digitize(block, bowl);
  const CloudEvaluation e = EvaluateCloud("half_sphere", Columns(cloud.points_K));
  ASSERT_TRUE(e.fit.converged) << e.fit.message;
  int in_overcut = 0, elsewhere = 0;
  for (std::size_t i = 0; i < e.d_mm.size(); ++i) {
    const Vector3d u = cloud.nominal[i].p_K.normalized();
    const double polar_deg = std::acos(-u.z()) * 180.0 / M_PI;
    if (polar_deg < 4.0) {  // At least 0.3 mm deep there.
      EXPECT_LT(e.d_mm[i], -0.2) << cloud.points_K[i].transpose();
      ++in_overcut;
    } else if (polar_deg > 15.0) {
      EXPECT_LT(std::abs(e.d_mm[i]), 0.05) << cloud.points_K[i].transpose();
      ++elsewhere;
    }
  }
  EXPECT_GE(in_overcut, 4);
  EXPECT_GT(elsewhere, 3000);
  // Table 2's min column holds the overcut; nothing stands proud.
  EXPECT_LT(e.stats.min, -0.4);
  EXPECT_LT(e.stats.max, 0.05);
  // The map against the nominal bowl: negative at the overcut too.
  int checked = 0;
  for (const MapCell& c : ParseMap(DeviationMapCsv(block, bowl))) {
    if (c.x * c.x + c.y * c.y < 0.7 * 0.7) {
      EXPECT_LT(c.d, -0.2) << c.x << " " << c.y;
      ++checked;
    } else if (c.x * c.x + c.y * c.y > 5.0 * 5.0) {
      EXPECT_LT(std::abs(c.d), 0.12) << c.x << " " << c.y;  // Dexel staircase < 0.1 mm.
    }
  }
  EXPECT_GT(checked, 10);
}

TEST(TrialEvaluation, HalfSphereDeviationIsRadiusMinusDistance) {
  // Pairs of points along one direction at R + e and R - e about a known
  // centre: the true centre is the least-squares minimum (the residuals +-e
  // cancel along each direction), and d must be R - |p - c|, so the point
  // beyond the sphere (into the material) is negative.
  std::vector<Vector3d> p;
  std::vector<double> expected;
  const Vector3d c(0.3, -0.2, 0.1);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 1000; ++i) {
    const Vector3d dir = Vector3d{u(rng), u(rng), -std::abs(u(rng)) - 0.2}.normalized();
    const double e = 0.01 * (1 + i % 7);
    p.push_back(c + (kHalfSphereRadiusMm + e) * dir);
    expected.push_back(-e);
    p.push_back(c + (kHalfSphereRadiusMm - e) * dir);
    expected.push_back(e);
  }
  const CloudEvaluation ev = EvaluateCloud("half_sphere", Columns(p));
  ASSERT_TRUE(ev.fit.converged);
  double max_err = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    max_err = std::max(max_err, std::abs(ev.d_mm[i] - expected[i]));
  }
  EXPECT_LT(max_err, 1e-9);
  EXPECT_NEAR(ev.stats.min, -0.07, 1e-9);
  EXPECT_NEAR(ev.stats.max, 0.07, 1e-9);
}

// The oracle is the contract's field order (reports/README.md) written out.
TEST(TrialEvaluation, DigitizedTrialJsonHoldsTheContractFieldsInOrder) {
  eval::DeviationStats s;
  s.n = 3;
  s.rms = 0.5;
  s.var = 0.25;
  s.mean = -0.125;
  s.min = -1;
  s.max = 0.75;
  s.pv = 1.75;
  const auto j = DigitizedTrialJson("cuboid", 2, "PCM", "u1", s, nullptr, {{"a", 1}});
  EXPECT_EQ(j.dump(),
            R"({"geometry":"cuboid","trial":2,"mode":"PCM","operator":"u1","seed":0,"n":3,)"
            R"("rms_mm":0.5,"var_mm2":0.25,"min_mm":-1.0,"max_mm":0.75,"mean_mm":-0.125,)"
            R"("pv_mm":1.75,"pv_minzone_mm":null,"model":{"a":1},"milling_time_s":null})");
}

TEST(TrialEvaluation, UnknownGeometryIsAnError) {
  EXPECT_THROW(EvaluateCloud("cone", Eigen::Matrix3Xd::Random(3, 10)), std::exception);
}

}  // namespace
}  // namespace atc::experiment
