#include "atc/reports/deviations.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/csv.h"
#include "atc/common/file_io.h"

#include "synthetic_results.h"
#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc::reports {
namespace {

using ::atc::testing::ErrorOf;
using ::testing::HasSubstr;

TEST(DeviationsTest, StatisticsFollowTheirDefinitions) {
  auto rng = testing::MakeRng(11);
  for (int round = 0; round < 50; ++round) {
    std::uniform_int_distribution<int> count(1, 400);
    std::normal_distribution<double> noise(std::uniform_real_distribution<double>(-2, 2)(rng),
                                           std::uniform_real_distribution<double>(0.01, 1)(rng));
    std::vector<double> d(count(rng));
    for (double& v : d) v = noise(rng);
    const DeviationStats s = ComputeDeviationStats(d);
    // Brute force in long double.
    long double sum = 0, sq = 0;
    for (double v : d) {
      sum += v;
      sq += static_cast<long double>(v) * v;
    }
    const long double mean = sum / d.size();
    long double var = 0;
    for (double v : d) var += (v - mean) * (v - mean);
    var /= d.size();
    EXPECT_EQ(s.n, d.size());
    EXPECT_NEAR(s.mean_mm, static_cast<double>(mean), 1e-12);
    EXPECT_NEAR(s.rms_mm, static_cast<double>(std::sqrt(sq / d.size())), 1e-12);
    EXPECT_NEAR(s.var_mm2, static_cast<double>(var), 1e-12);
    // Identity: rms^2 = var + mean^2.
    EXPECT_NEAR(s.rms_mm * s.rms_mm, s.var_mm2 + s.mean_mm * s.mean_mm, 1e-10);
    EXPECT_EQ(s.min_mm, *std::min_element(d.begin(), d.end()));
    EXPECT_EQ(s.max_mm, *std::max_element(d.begin(), d.end()));
  }
  EXPECT_THROW(ComputeDeviationStats(std::vector<double>{}), std::exception);
  EXPECT_THROW(ComputeDeviationStats(std::vector<double>{1.0, NAN}), std::exception);
}

TEST(DeviationsTest, RegularGridIsReproducedExactlyWithHoles) {
  auto rng = testing::MakeRng(5);
  for (int round = 0; round < 20; ++round) {
    std::uniform_int_distribution<int> size(2, 40);
    const int nx = size(rng), ny = size(rng);
    const double x0 = std::uniform_real_distribution<double>(-50, 50)(rng);
    const double y0 = std::uniform_real_distribution<double>(-50, 50)(rng);
    const double dx = std::uniform_real_distribution<double>(0.1, 2)(rng);
    const double dy = std::uniform_real_distribution<double>(0.1, 2)(rng);
    std::vector<double> x, y, d, truth(nx * ny, NAN);
    for (int iy = 0; iy < ny; ++iy) {
      for (int ix = 0; ix < nx; ++ix) {
        // Keep the corners so the grid extent is known; drop 30 % elsewhere.
        const bool corner = (ix == 0 || ix == nx - 1) && (iy == 0 || iy == ny - 1);
        if (!corner && std::uniform_real_distribution<double>(0, 1)(rng) < 0.3) continue;
        const double v = std::normal_distribution<double>(0, 0.3)(rng);
        x.push_back(x0 + ix * dx);
        y.push_back(y0 + iy * dy);
        d.push_back(v);
        truth[iy * nx + ix] = v;
      }
    }
    // Shuffled order: the grid must not depend on row order.
    std::vector<std::size_t> order(x.size());
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<double> sx, sy, sd;
    for (auto i : order) {
      sx.push_back(x[i]);
      sy.push_back(y[i]);
      sd.push_back(d[i]);
    }
    const DeviationMap m = GridDeviations(sx, sy, sd);
    ASSERT_EQ(m.nx, nx);
    ASSERT_EQ(m.ny, ny);
    EXPECT_NEAR(m.dx_mm, dx, 1e-9);
    EXPECT_NEAR(m.dy_mm, dy, 1e-9);
    EXPECT_EQ(m.points, x.size());
    for (int iy = 0; iy < ny; ++iy) {
      for (int ix = 0; ix < nx; ++ix) {
        const double want = truth[iy * nx + ix];
        if (std::isnan(want)) {
          EXPECT_TRUE(std::isnan(m.at(ix, iy)));
        } else {
          EXPECT_EQ(m.at(ix, iy), want);
        }
      }
    }
  }
}

TEST(DeviationsTest, ScatteredPointsAreBinnedAndAveraged) {
  auto rng = testing::MakeRng(8);
  std::uniform_real_distribution<double> u(-10, 10);
  std::vector<double> x, y, d;
  for (int i = 0; i < 5000; ++i) {
    x.push_back(u(rng));
    y.push_back(u(rng));
    d.push_back(0.1 * x.back() - 0.05 * y.back());  // A plane: cell means stay on it.
  }
  const DeviationMap m = GridDeviations(x, y, d);
  EXPECT_GT(m.nx, 20);
  EXPECT_GT(m.ny, 20);
  EXPECT_EQ(m.points, 5000u);
  int filled = 0;
  for (int iy = 0; iy < m.ny; ++iy) {
    for (int ix = 0; ix < m.nx; ++ix) {
      const double v = m.at(ix, iy);
      if (std::isnan(v)) continue;
      ++filled;
      const double cx = m.x0_mm + ix * m.dx_mm, cy = m.y0_mm + iy * m.dy_mm;
      // A cell mean of a linear field lies within half a cell of the centre value.
      EXPECT_NEAR(v, 0.1 * cx - 0.05 * cy, 0.15 * 0.5 * m.dx_mm + 1e-12);
    }
  }
  EXPECT_GT(filled, m.nx * m.ny / 2);
}

TEST(DeviationsTest, ReadsFilesAndNamesErrors) {
  const auto dir = testing::MakeTempDir("atc-deviations-test");
  WriteFileAtomically(dir / "dev.csv", "x_mm,y_mm,z_mm,d_mm\n0,0,0,0.5\n1,0,0,-0.25\n");
  EXPECT_EQ(ReadDeviations(dir / "dev.csv"), (std::vector<double>{0.5, -0.25}));
  WriteFileAtomically(dir / "nod.csv", "x_mm,y_mm,z_mm\n0,0,0\n");
  const std::string no_d = ErrorOf([&] { ReadDeviations(dir / "nod.csv"); });
  EXPECT_THAT(no_d, HasSubstr("nod.csv"));
  EXPECT_THAT(no_d, HasSubstr("d_mm"));
  WriteFileAtomically(dir / "bad.csv", "x_mm,y_mm,z_mm,d_mm\n0,0,0,0.5\n1,0,zero,1\n");
  EXPECT_THAT(ErrorOf([&] { ReadDeviations(dir / "bad.csv"); }), HasSubstr("bad.csv:3"));
  WriteFileAtomically(dir / "map.csv", "x_mm,y_mm,d_mm\n0,0,1\n1,0,nan\n0,1,2\n1,1,3\n");
  const DeviationMap m = ReadDeviationMap(dir / "map.csv");
  EXPECT_EQ(m.nx, 2);
  EXPECT_EQ(m.ny, 2);
  EXPECT_EQ(m.points, 3u);
  EXPECT_TRUE(std::isnan(m.at(1, 0)));
  EXPECT_EQ(m.at(1, 1), 3.0);
  WriteFileAtomically(dir / "empty_map.csv", "x_mm,y_mm,d_mm\n0,0,nan\n");
  EXPECT_THROW(ReadDeviationMap(dir / "empty_map.csv"), std::exception);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace atc::reports
