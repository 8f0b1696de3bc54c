// Clouds written by PCL's own writers (float PointXYZ, all three PCD
// encodings) read back through ReadPointCloud.
#include <filesystem>

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "atc/eval/cloud_io.h"

#include "utils/test_meshes.h"

namespace atc::eval {
namespace {

namespace fs = std::filesystem;

TEST(PclInterop, ReadsPcdWrittenByPclInEveryEncoding) {
  const fs::path dir =
      fs::temp_directory_path() / ("atc_pcl_interop_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  pcl::PointCloud<pcl::PointXYZ> cloud;
  auto rng = atc::testing::MakeRng(71);
  std::uniform_real_distribution<float> u(-30, 30);
  for (int i = 0; i < 500; ++i) cloud.push_back(pcl::PointXYZ{u(rng), u(rng), 100 + u(rng)});
  ASSERT_EQ(pcl::io::savePCDFileASCII((dir / "a.pcd").string(), cloud), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinary((dir / "b.pcd").string(), cloud), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed((dir / "c.pcd").string(), cloud), 0);
  for (const char* name : {"a.pcd", "b.pcd", "c.pcd"}) {
    const PointCloud c = ReadPointCloud(dir / name);
    ASSERT_EQ(c.points_mm.cols(), 500) << name;
    // ASCII is written with 8 significant digits, binary is exact.
    const double tol = std::string(name) == "a.pcd" ? 1e-5 : 0.0;
    for (int i = 0; i < 500; ++i) {
      EXPECT_NEAR(c.points_mm(0, i), cloud[i].x, tol);
      EXPECT_NEAR(c.points_mm(2, i), cloud[i].z, tol);
    }
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace atc::eval
