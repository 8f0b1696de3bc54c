// Runs the built `atc eval mesh` on a generated scan of the shipped cuboid
// pocket: the JSON contract, registration by fiducials (+ ICP), the sign of
// the deviations, outliers, and the errors that name their file.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"
#include "atc/eval/cloud_io.h"
#include "atc/geometry/rigid_transform.h"

#include "utils/cli_runner.h"

namespace atc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;

// Floor, walls and the block top around the opening: top and walls fix all
// six degrees of freedom for ICP while the floor carries the overcut.
const char* kNominal = "datasets/geometries/cuboid_pocket/constraint.ply";

using RunResult = ::atc::testing::CliResult;

const geometry::RigidTransform kX_KS(
    Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0.2).normalized()).toRotationMatrix(),
    Eigen::Vector3d(-80, 40, 210));

class EvalMeshCliTest : public ::atc::testing::CliScratchTest {
 protected:
  EvalMeshCliTest() : CliScratchTest("atc_eval_mesh_cli", ATC_BINARY) {}

  // A scan in S: floor points (an overcut patch of -0.25 mm at x < -5), wall
  // points, block-top points, and `outliers` points 6 mm above the floor;
  // scale 1 = mm.
  void WriteScan(const std::string& name, int outliers, double scale = 1.0) {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-14, 14), uz(-14, -1), ut(16, 29);
    const geometry::RigidTransform X_SK = kX_KS.inverse();
    Eigen::Matrix3Xd p(3, 1200 + outliers);
    for (int i = 0; i < 1200; ++i) {
      Eigen::Vector3d q;
      const double s = (i % 2 == 0) ? 1 : -1;
      if (i % 3 == 0) {
        q = Eigen::Vector3d{u(rng), u(rng), -15};
        if (q.x() < -5) q.z() -= 0.25;
      } else if (i % 3 == 1) {
        q = (i % 4 < 2) ? Eigen::Vector3d{15 * s, u(rng), uz(rng)}
                        : Eigen::Vector3d{u(rng), 15 * s, uz(rng)};
      } else {
        q = (i % 4 < 2) ? Eigen::Vector3d{s * ut(rng), u(rng), 0}
                        : Eigen::Vector3d{u(rng), s * ut(rng), 0};
      }
      p.col(i) = scale * (X_SK * q);
    }
    for (int i = 0; i < outliers; ++i) p.col(1200 + i) = scale * (X_SK * Eigen::Vector3d(i, 0, -9));
    eval::WriteCloudCsv(P(name), p);
  }
  void WriteFiducials(const std::string& plan, const std::string& scan, int n = 4) {
    const std::vector<Eigen::Vector3d> k{{-25, -25, 0}, {25, -25, 0}, {25, 25, 0}, {-25, 25, 0}};
    std::string a = "x_mm,y_mm,z_mm\n", b = a;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d s = kX_KS.inverse() * k[static_cast<std::size_t>(i)];
      a += std::to_string(k[i].x()) + "," + std::to_string(k[i].y()) + "," +
           std::to_string(k[i].z()) + "\n";
      char buf[128];
      std::snprintf(buf, sizeof(buf), "%.17g,%.17g,%.17g\n", s.x(), s.y(), s.z());
      b += buf;
    }
    WriteFileAtomically(P(plan), a);
    WriteFileAtomically(P(scan), b);
  }
};

TEST_F(EvalMeshCliTest, FiducialsAndIcpGiveTheContractJson) {
  WriteScan("scan.csv", 7);
  WriteFiducials("plan_fid.csv", "scan_fid.csv");
  const RunResult r = Run(std::string("eval mesh ") + kNominal + " " + P("scan.csv") +
                          " --fiducials " + P("plan_fid.csv") + ":" + P("scan_fid.csv") +
                          " --icp --region walls --region top --json --out " + P("out"));
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["n"], 1200);
  EXPECT_EQ(j["outliers"]["count"], 7);
  EXPECT_EQ(j["registration"]["method"], "fiducials+icp");
  EXPECT_LT(j["registration"]["fre_mm"].get<double>(), 1e-6);
  EXPECT_LT(j["registration"]["icp_rms_mm"].get<double>(), 1e-6);
  ASSERT_EQ(j["registration"]["X_KS"].size(), 16u);
  const Eigen::Matrix4d m = kX_KS.matrix();
  for (int i = 0; i < 16; ++i) {
    EXPECT_NEAR(j["registration"]["X_KS"][i].get<double>(), m(i / 4, i % 4), 1e-6) << i;
  }
  const json& d = j["deviation"];
  for (const char* key : {"rms_mm", "mean_mm", "min_mm", "max_mm", "p05_mm", "p95_mm",
                          "overcut_max_mm", "undercut_max_mm", "overcut_fraction"}) {
    EXPECT_TRUE(d.contains(key)) << key;
  }
  EXPECT_NEAR(d["min_mm"].get<double>(), -0.25, 1e-6);
  EXPECT_NEAR(d["overcut_max_mm"].get<double>(), 0.25, 1e-6);
  EXPECT_NEAR(j["regions"]["floor"]["min_mm"].get<double>(), -0.25, 1e-6);
  EXPECT_NEAR(j["regions"]["walls"]["rms_mm"].get<double>(), 0, 1e-6);
  EXPECT_NEAR(j["regions"]["top"]["rms_mm"].get<double>(), 0, 1e-6);
  EXPECT_EQ(j["regions"]["floor"]["n"].get<int>() + j["regions"]["walls"]["n"].get<int>() +
                j["regions"]["top"]["n"].get<int>(),
            1200);
  EXPECT_TRUE(fs::exists(P("out/scan_deviations.csv")));
  EXPECT_TRUE(fs::exists(P("out/summary.json")));
}

TEST_F(EvalMeshCliTest, BadInputIsAnErrorNamingTheFile) {
  WriteScan("scan.csv", 0);
  WriteScan("scan_m.csv", 0, 1e-3);
  WriteFiducials("plan_fid.csv", "scan_fid.csv");
  WriteFiducials("plan3.csv", "scan2.csv", 3);
  WriteFileAtomically(P("scan2.csv"), "x_mm,y_mm,z_mm\n0,0,0\n1,1,1\n");
  const std::string fid = " --fiducials " + P("plan_fid.csv") + ":" + P("scan_fid.csv");
  const std::string base = std::string("eval mesh ") + kNominal + " ";
  // Units off by 1000.
  RunResult r = Run(base + P("scan_m.csv") + fid);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("scan_m.csv"));
  EXPECT_THAT(r.err, HasSubstr("units off by 1000"));
  // Fiducial count mismatch.
  r = Run(base + P("scan.csv") + " --fiducials " + P("plan3.csv") + ":" + P("scan2.csv"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("plan3.csv"));
  EXPECT_THAT(r.err, HasSubstr("scan2.csv"));
  // ICP on the floor alone cannot fix the pose.
  r = Run(base + P("scan.csv") + fid + " --icp --region floor");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("scan.csv"));
  EXPECT_THAT(r.err, HasSubstr("ill-conditioned"));
  // Unknown and empty regions.
  r = Run(base + P("scan.csv") + fid + " --icp --region bowl");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr(kNominal));
  r = Run(base + P("scan.csv") + fid + " --box far:50,50,50,60,60,60 --region far");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("region 'far' holds no point"));
  // Without registration the scan is far from the plan: every point an outlier.
  r = Run(base + P("scan.csv"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("scan.csv"));
  // The same scan given in metres with --unit m works.
  r = Run(base + P("scan_m.csv") + fid + " --unit m --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NEAR(json::parse(r.out)["deviation"]["min_mm"].get<double>(), -0.25, 1e-6);
}

}  // namespace
}  // namespace atc
