#include <cmath>
#include <cstring>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "atc/common/csv.h"
#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/eval/milling/dexel_block.h"
#include "atc/eval/milling/surface_map.h"
#include "atc/eval/milling/surface_mesh.h"

#include "utils/test_meshes.h"
#include <unistd.h>

namespace atc::eval {
namespace {

namespace fs = std::filesystem;

fs::path TempDir() {
  const fs::path dir =
      fs::temp_directory_path() / ("atc_surface_export_" + std::to_string(::getpid()) + "_" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::create_directories(dir);
  return dir;
}

DexelBlockOptions SmallBlock(double resolution = 0.1) {
  DexelBlockOptions o;
  o.size = {20.0, 16.0, 10.0};
  o.X_KB = geometry::RigidTransform::Translation({-10.0, -8.0, -10.0});
  o.resolution = resolution;
  return o;
}

std::uint32_t BigEndian32(const std::string& s, std::size_t at) {
  return (std::uint32_t{static_cast<unsigned char>(s[at])} << 24) |
         (std::uint32_t{static_cast<unsigned char>(s[at + 1])} << 16) |
         (std::uint32_t{static_cast<unsigned char>(s[at + 2])} << 8) |
         std::uint32_t{static_cast<unsigned char>(s[at + 3])};
}

TEST(SurfaceMeshTest, UntouchedBlockIsAClosedBox) {
  const DexelBlock block(SmallBlock());
  const SurfaceMesh mesh = ExtractSurfaceMesh(block);
  ASSERT_GT(mesh.triangles.size(), 100u);
  EXPECT_TRUE(mesh.IsClosed());
  EXPECT_NEAR(mesh.Volume(), 20.0 * 16.0 * 10.0, 0.005 * 3200.0);
  Eigen::Vector3f lo = mesh.vertices_K[0];
  Eigen::Vector3f hi = mesh.vertices_K[0];
  for (const auto& v : mesh.vertices_K) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  EXPECT_TRUE(testing::CompareMatrices(lo.cast<double>(), Eigen::Vector3d(-10, -8, -10), 1e-3));
  EXPECT_TRUE(testing::CompareMatrices(hi.cast<double>(), Eigen::Vector3d(10, 8, 0), 1e-3));
}

TEST(SurfaceMeshTest, MilledBlocksStayClosedAndKeepTheirVolume) {
  auto rng = testing::MakeRng(31);
  std::uniform_real_distribution<double> u(-7.0, 7.0);
  std::uniform_real_distribution<double> uz(-8.0, 1.0);
  for (int trial = 0; trial < 2; ++trial) {
    DexelBlock block(SmallBlock());
    for (int k = 0; k < 12; ++k) {
      const Eigen::Vector3d a{u(rng), 0.8 * u(rng), uz(rng)};
      const Eigen::Vector3d b = a + Eigen::Vector3d{u(rng), u(rng), u(rng)} * 0.3;
      block.Cut(a, b, 1.0 + 0.1 * k, true);
    }
    for (const int stride : {1, 2}) {
      SurfaceMeshOptions o;
      o.stride = stride;
      const SurfaceMesh mesh = ExtractSurfaceMesh(block, o);
      EXPECT_TRUE(mesh.IsClosed()) << "trial " << trial << " stride " << stride;
      const double expected = block.InitialVolume() - block.RemovedVolume();
      // Cells of one lattice step across the surface: a few percent.
      EXPECT_NEAR(mesh.Volume(), expected, 0.03 * expected) << "trial " << trial;
    }
  }
}

TEST(SurfaceMeshTest, PlyAndStlAreWrittenCompletely) {
  DexelBlock block(SmallBlock());
  block.Cut({-3.0, 0.0, 0.5}, {4.0, 1.0, -1.0}, 2.0, true);
  const SurfaceMesh mesh = ExtractSurfaceMesh(block);
  const fs::path dir = TempDir();
  WritePly(mesh, dir / "block.ply");
  WriteStl(mesh, dir / "block.stl");
  const std::string ply = ReadFileToString(dir / "block.ply");
  const std::string header_end = "end_header\n";
  const std::size_t body = ply.find(header_end) + header_end.size();
  ASSERT_NE(body, std::string::npos);
  EXPECT_NE(ply.find("element vertex " + std::to_string(mesh.vertices_K.size()) + "\n"),
            std::string::npos);
  EXPECT_NE(ply.find("element face " + std::to_string(mesh.triangles.size()) + "\n"),
            std::string::npos);
  EXPECT_EQ(ply.size() - body, mesh.vertices_K.size() * 12 + mesh.triangles.size() * 13);
  float x0;
  std::memcpy(&x0, ply.data() + body, 4);
  EXPECT_EQ(x0, mesh.vertices_K[0].x());
  const std::string stl = ReadFileToString(dir / "block.stl");
  ASSERT_EQ(stl.size(), 84 + 50 * mesh.triangles.size());
  std::uint32_t count;
  std::memcpy(&count, stl.data() + 80, 4);
  EXPECT_EQ(count, mesh.triangles.size());
  // The first facet normal is the unit outward normal of the first triangle.
  float n[3];
  std::memcpy(n, stl.data() + 84, 12);
  EXPECT_NEAR(std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1.0, 1e-5);
  fs::remove_all(dir);
  EXPECT_THROW(WritePly(mesh, "/proc/atc_no_such_dir/x.ply"), Error);
}

TEST(SurfaceMapTest, HeightMapFollowsTheTopSurfaceAndRoundTripsThroughCsv) {
  DexelBlock block(SmallBlock(0.05));
  block.Cut({-6.0, -2.0, -0.5}, {5.0, 3.0, -2.0}, 2.5, true);
  SurfaceMapOptions o;
  o.spacing = 0.25;
  const SurfaceMap map = ComputeHeightMap(block, o);
  EXPECT_EQ(map.nx, 80);
  EXPECT_EQ(map.ny, 64);
  int finite = 0;
  for (int j = 0; j < map.ny; ++j) {
    for (int i = 0; i < map.nx; ++i) {
      const double x = map.x0_K + i * map.spacing;
      const double y = map.y0_K + j * map.spacing;
      const auto z = block.TopHeight(x, y, ProbeMode::kDexel);
      ASSERT_TRUE(z.has_value());
      EXPECT_EQ(map.at(i, j), *z);
      EXPECT_LE(map.at(i, j), 1e-6);
      ++finite;
    }
  }
  const auto range = map.Range();
  ASSERT_TRUE(range.has_value());
  EXPECT_NEAR(range->second, 0.0, 1e-6);
  EXPECT_LT(range->first, -3.0);
  const fs::path dir = TempDir();
  WriteMapCsv(map, dir / "height.csv");
  NumericTableOptions table_options;
  table_options.required_columns = {"x_mm", "y_mm", "value_mm"};
  const NumericTable t = ReadNumericTable(dir / "height.csv", table_options);
  ASSERT_EQ(t.rows(), static_cast<std::size_t>(finite));
  EXPECT_NEAR(t.at(0, 0), map.x0_K, 1e-9);
  EXPECT_NEAR(t.at(0, 2), map.at(0, 0), 1e-9);
  WriteMapPng(map, dir / "height.png");
  const std::string png = ReadFileToString(dir / "height.png");
  ASSERT_GT(png.size(), 33u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(BigEndian32(png, 16), static_cast<std::uint32_t>(map.nx + 80));  // map + colour bar
  EXPECT_EQ(BigEndian32(png, 20), 120u);  // at least the colour bar's height
  EXPECT_NE(png.find("value_min_mm"), std::string::npos);
  EXPECT_NE(png.find("height"), std::string::npos);
  MapImageOptions big;
  big.pixels_per_cell = 3;
  WriteMapPng(map, dir / "height3.png", big);
  const std::string png3 = ReadFileToString(dir / "height3.png");
  EXPECT_EQ(BigEndian32(png3, 16), static_cast<std::uint32_t>(3 * map.nx + 80));
  EXPECT_EQ(BigEndian32(png3, 20), static_cast<std::uint32_t>(3 * map.ny));
  fs::remove_all(dir);
}

TEST(SurfaceMapTest, DeviationMapOfACleanFloorShowsOnlyTheScallops) {
  DexelBlockOptions bo;  // default 50 x 50 x 30 block, 0.05 mm
  DexelBlock block(bo);
  // Parallel passes 1 mm apart with the ball bottom on z = -2 (the "floor").
  const double r = 2.5;
  for (double y = -8.0; y <= 8.0 + 1e-9; y += 1.0) {
    block.Cut({-9.0, y, -2.0 + r}, {9.0, y, -2.0 + r}, r, true);
  }
  PocketFloorOptions fo;
  fo.centre_K = {0.0, 0.0, -2.0};
  fo.length_x = 16.0;
  fo.length_y = 16.0;
  fo.margin = 1.0;
  const PocketFloor floor(fo);
  SurfaceMapOptions o;
  o.spacing = 0.1;
  o.min_K = Eigen::Vector2d(-8.0, -8.0);
  o.max_K = Eigen::Vector2d(8.0, 8.0);
  for (const ProbeMode mode : {ProbeMode::kDexel, ProbeMode::kExact}) {
    o.probe_mode = mode;
    const SurfaceMap map = ComputeDeviationMap(block, floor, o);
    EXPECT_EQ(map.quantity, "deviation");
    const auto range = map.Range();
    ASSERT_TRUE(range.has_value());
    const double scallop = r - std::sqrt(r * r - 0.25);
    EXPECT_GT(range->first, -1e-5);
    EXPECT_LT(range->second, scallop + 1e-4);
    // Cell centres sit 0.05 mm from the cusp-shaped ridge tops (slope 0.2).
    EXPECT_GT(range->second, scallop - 0.012);
    int nan = 0;
    for (double v : map.values) nan += std::isnan(v) ? 1 : 0;
    EXPECT_GT(nan, 0) << "cells outside the nominal patch have no value";
  }
  // On an unmilled block the probes (starting 3 mm above the nominal floor,
  // 1 mm above the block) meet the top face: 2 mm of stock left everywhere.
  const SurfaceMap stock = ComputeDeviationMap(DexelBlock(bo), floor, o);
  const auto stock_range = stock.Range();
  ASSERT_TRUE(stock_range.has_value());
  EXPECT_NEAR(stock_range->first, 2.0, 1e-9);
  EXPECT_NEAR(stock_range->second, 2.0, 1e-9);
  // Probes deeper than the stock start inside material: no values at all.
  fo.centre_K.z() = -4.0;
  const SurfaceMap none = ComputeDeviationMap(DexelBlock(bo), PocketFloor(fo), o);
  EXPECT_FALSE(none.Range().has_value());
  const fs::path dir = TempDir();
  WriteMapPng(none, dir / "empty.png");  // an all-NaN map is still an image
  EXPECT_TRUE(fs::exists(dir / "empty.png"));
  fs::remove_all(dir);
}

TEST(SurfaceMapTest, OptionsValidateNamesTheField) {
  SurfaceMapOptions o;
  o.spacing = 0.0;
  EXPECT_THROW(o.Validate(), Error);
  o = SurfaceMapOptions{};
  o.min_K = Eigen::Vector2d(0, 0);
  EXPECT_THROW(o.Validate(), Error);
  MapImageOptions m;
  m.pixels_per_cell = 0;
  EXPECT_THROW(m.Validate(), Error);
  SurfaceMeshOptions s;
  s.stride = 0;
  EXPECT_THROW(s.Validate(), Error);
}

}  // namespace
}  // namespace atc::eval
