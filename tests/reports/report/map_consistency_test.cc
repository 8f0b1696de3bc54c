// A deviation map against its digitized points (map_consistency.h), on a
// synthetic grid with an independent expectation.

#include "atc/reports/map_consistency.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace atc::reports {
namespace {

// A 0.25 mm grid over [-12, 12]^2 with d = 0.1 x (mm).
DeviationMap Ramp() {
  DeviationMap m;
  m.x0_mm = m.y0_mm = -11.875;
  m.dx_mm = m.dy_mm = 0.25;
  m.nx = m.ny = 96;
  for (int j = 0; j < m.ny; ++j) {
    for (int i = 0; i < m.nx; ++i) m.d_mm.push_back(0.1 * (m.x0_mm + i * m.dx_mm));
  }
  return m;
}

TEST(MapConsistency, AgreeingPointsAreConsistentUpToAnOffset) {
  const DeviationMap map = Ramp();
  std::vector<double> x, y, d;
  for (int k = 0; k < 400; ++k) {
    x.push_back(-11.9 + 0.0597 * k);
    y.push_back(std::fmod(0.37 * k, 23.8) - 11.9);
    // The map cell's value + a reference offset of 0.2 mm + +-0.05 mm noise.
    const double cell_x = map.x0_mm + std::floor((x.back() - map.x0_mm) / 0.25 + 0.5) * 0.25;
    d.push_back(0.1 * cell_x + 0.2 + (k % 2 ? 0.05 : -0.05));
  }
  const MapPointConsistency c = CheckMapAgainstPoints(map, x, y, d);
  EXPECT_EQ(c.points, 400u);
  EXPECT_EQ(c.compared, 400u);
  EXPECT_NEAR(c.offset_mm, 0.2, 0.05 + 1e-12);
  EXPECT_LE(c.p95_abs_mm, 0.1 + 1e-12);
  EXPECT_EQ(c.outliers, 0u);
  EXPECT_TRUE(c.Consistent());
}

TEST(MapConsistency, AMapThatShowsOtherMaterialIsFlaggedAtItsWorstPoint) {
  DeviationMap map = Ramp();
  // 5 % of the cells read 12 mm of material (an overhang seen as floor).
  for (std::size_t k = 0; k < map.d_mm.size(); k += 20) map.d_mm[k] = 12.0;
  std::vector<double> x, y, d;
  for (int j = 0; j < map.ny; ++j) {
    for (int i = 0; i < map.nx; ++i) {
      x.push_back(map.x0_mm + i * 0.25 + 0.05);
      y.push_back(map.y0_mm + j * 0.25 - 0.05);
      d.push_back(0.1 * (map.x0_mm + i * 0.25));
    }
  }
  const MapPointConsistency c = CheckMapAgainstPoints(map, x, y, d);
  EXPECT_EQ(c.compared, x.size());
  EXPECT_EQ(c.outliers, (map.d_mm.size() + 19) / 20);
  EXPECT_FALSE(c.Consistent());
  EXPECT_NEAR(c.worst_map_d_mm, 12.0, 1e-12);
}

TEST(MapConsistency, PointsOffTheMapAreNotCompared) {
  const DeviationMap map = Ramp();
  const std::vector<double> x = {30.0, -30.0, 0.0}, y = {0.0, 0.0, 40.0}, d = {0, 0, 0};
  const MapPointConsistency c = CheckMapAgainstPoints(map, x, y, d);
  EXPECT_EQ(c.compared, 0u);
  EXPECT_FALSE(c.Consistent());  // Not even half of the points lie on the map.
  EXPECT_THROW(CheckMapAgainstPoints(map, x, y, std::vector<double>{0.0}), std::exception);
}

}  // namespace
}  // namespace atc::reports
