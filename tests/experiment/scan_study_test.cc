#include "atc/experiment/scan_study.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"

#include "utils/error_of.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;
using json = nlohmann::json;

class ScanStudyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("atc_scan_study_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void Write(const std::string& name, const std::string& text) {
    WriteFileAtomically(dir_ / name, text);
  }
  std::string ManifestError(const std::string& body) {
    Write("m.csv", body);
    return ::atc::testing::ErrorOf([&] { ReadScanManifest(dir_ / "m.csv"); });
  }
  fs::path dir_;
};

std::string Csv(const std::vector<Eigen::Vector3d>& p) {
  std::string s = "x_mm,y_mm,z_mm\n";
  char buf[128];
  for (const auto& q : p) {
    std::snprintf(buf, sizeof(buf), "%.12g,%.12g,%.12g\n", q.x(), q.y(), q.z());
    s += buf;
  }
  return s;
}

// Brute-force oracle of the cuboid's statistics: the least-squares plane of
// the patch points from the covariance's smallest eigenvector, d = n.(p - c)
// with n toward +z, population RMS.
double PlaneRms(const std::vector<Eigen::Vector3d>& p) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& q : p) c += q;
  c /= static_cast<double>(p.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& q : p) cov += (q - c) * (q - c).transpose();
  const Eigen::Vector3d n =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
  double s = 0;
  for (const auto& q : p) s += std::pow(n.dot(q - c), 2);
  return std::sqrt(s / static_cast<double>(p.size()));
}

TEST_F(ScanStudyTest, RegisteredCuboidScanGivesTheLeastSquaresPlaneStatistics) {
  // A tilted, wavy floor in K; walls and top points around it; then the whole
  // scan moved into a scanner frame S by a known pose.
  std::vector<Eigen::Vector3d> floor_K;
  std::vector<Eigen::Vector3d> scan_K;
  for (int i = 0; i < 30; ++i) {
    for (int j = 0; j < 30; ++j) {
      const double x = -14.5 + i * 1.0;
      const double y = -14.5 + j * 1.0;
      const Eigen::Vector3d p(x, y, -15.0 + 0.01 * x + 0.1 * std::sin(x) * std::cos(0.7 * y));
      scan_K.push_back(p);
      // Inside the 3 mm margin: |x|, |y| <= 12.
      if (std::abs(x) <= 12 && std::abs(y) <= 12) floor_K.push_back(p);
    }
  }
  for (int k = 0; k < 40; ++k) {
    scan_K.emplace_back(15.0, -14 + 0.7 * k, -7.0);  // A wall.
    scan_K.emplace_back(-25 + 1.2 * k, 25.0, 0.0);   // The block top.
  }
  scan_K.emplace_back(0.0, 0.0, -10.0);  // A stray point 5 mm above the floor.
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(120, -40, 350);
  std::vector<Eigen::Vector3d> scan_S;
  for (const auto& p : scan_K) scan_S.push_back(R * p + t);
  const std::vector<Eigen::Vector3d> fid_K = {
      {25, 25, 0}, {-25, 25, 0}, {-25, -25, 0}, {25, -20, 0}};
  std::vector<Eigen::Vector3d> fid_S;
  for (const auto& p : fid_K) fid_S.push_back(R * p + t);
  Write("scan.csv", Csv(scan_S));
  Write("nominal.csv", Csv(fid_K));
  Write("scan_fiducials.csv", Csv(fid_S));
  Write("manifest.csv",
        "user,mode,geometry,trial,cloud,fiducials\n"
        "alice,em,cuboid,1,scan.csv,nominal.csv:scan_fiducials.csv\n");
  ASSERT_EQ(RunScanStudy(dir_ / "manifest.csv", dir_ / "out"), 1);
  const json r = json::parse(ReadFileToString(dir_ / "out" / "results.json"));
  const json& trial = r.at("trials").at(0);
  EXPECT_EQ(trial.at("mode"), "EM");
  EXPECT_EQ(trial.at("operator"), "alice");
  EXPECT_EQ(trial.at("n").get<std::size_t>(), floor_K.size());
  EXPECT_NEAR(trial.at("rms_mm").get<double>(), PlaneRms(floor_K), 1e-7);
  EXPECT_NEAR(trial.at("registration").at("fre_mm").get<double>(), 0.0, 1e-9);
  EXPECT_EQ(trial.at("selection").at("points_read").get<std::size_t>(), scan_S.size());
  EXPECT_TRUE(fs::exists(dir_ / "out" / trial.at("files").at("deviations_csv").get<std::string>()));
  EXPECT_TRUE(
      fs::exists(dir_ / "out" / trial.at("files").at("deviation_map_csv").get<std::string>()));
}

TEST_F(ScanStudyTest, ExampleStudyPairsUsersTrialsAndOrdersTheModes) {
  ExampleStudyOptions ex;
  ex.points = 300;
  WriteExampleStudy(dir_ / "example", ex);
  ASSERT_EQ(RunScanStudy(dir_ / "example" / "manifest.csv", dir_ / "out"), 36);
  const json r = json::parse(ReadFileToString(dir_ / "out" / "results.json"));
  std::map<std::pair<std::string, int>, int> number;  // (user, user_trial) -> trial.
  std::map<std::string, double> rms_sum;
  for (const json& t : r.at("trials")) {
    const auto key = std::make_pair(t.at("user").get<std::string>(), t.at("user_trial").get<int>());
    const auto [it, fresh] = number.emplace(key, t.at("trial").get<int>());
    EXPECT_EQ(it->second, t.at("trial").get<int>()) << "one number per (user, trial)";
    EXPECT_TRUE(t.at("fit").at("converged").get<bool>());
    // Walls, top and strays are not on the patch.
    EXPECT_LT(t.at("n").get<int>(), t.at("selection").at("points_read").get<int>());
    rms_sum[t.at("geometry").get<std::string>() + t.at("mode").get<std::string>()] +=
        t.at("rms_mm").get<double>();
  }
  EXPECT_EQ(number.size(), 6u);  // 3 users x 2 trials.
  EXPECT_EQ(number.at({"u1", 1}), 1);
  EXPECT_EQ(number.at({"u1", 2}), 2);
  EXPECT_EQ(number.at({"u2", 1}), 3);
  // The generator's waviness: PCM > EM > SM for both geometries.
  for (const std::string g : {"cuboid", "half_sphere"}) {
    EXPECT_GT(rms_sum[g + "PCM"], rms_sum[g + "EM"]) << g;
    EXPECT_GT(rms_sum[g + "EM"], rms_sum[g + "SM"]) << g;
  }
}

TEST_F(ScanStudyTest, ExampleIsDeterministic) {
  WriteExampleStudy(dir_ / "a");
  WriteExampleStudy(dir_ / "b");
  for (const char* f : {"manifest.csv", "fiducials_cuboid.csv", "clouds/half_sphere_u3_SM_2.csv",
                        "clouds/cuboid_u2_PCM_1_fiducials.csv"}) {
    EXPECT_EQ(ReadFileToString(dir_ / "a" / f), ReadFileToString(dir_ / "b" / f)) << f;
  }
}

TEST_F(ScanStudyTest, ShippedExampleMatchesTheGenerator) {
  // datasets/studies/example was written by `atc eval study --write-example`
  // with the defaults; the tests run in the source root.
  const fs::path shipped = "datasets/studies/example";
  ASSERT_TRUE(fs::exists(shipped / "manifest.csv"));
  WriteExampleStudy(dir_ / "gen");
  for (const auto& e : fs::recursive_directory_iterator(dir_ / "gen")) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), dir_ / "gen");
    ASSERT_TRUE(fs::exists(shipped / rel)) << rel;
    EXPECT_EQ(ReadFileToString(shipped / rel), ReadFileToString(e.path())) << rel;
  }
}

TEST_F(ScanStudyTest, ManifestErrorsNameFileLineAndField) {
  const std::string h = "user,mode,geometry,trial,cloud,fiducials\n";
  EXPECT_THAT(ManifestError("user,mode,geometry,trial,cloud\n"),
              HasSubstr("m.csv:1: header lacks column 'fiducials'"));
  EXPECT_THAT(ManifestError(h + "a,XM,cuboid,1,c.csv,\n"), HasSubstr("m.csv:2: mode 'XM'"));
  EXPECT_THAT(ManifestError(h + "a,EM,cube,1,c.csv,\n"), HasSubstr("m.csv:2: geometry 'cube'"));
  EXPECT_THAT(ManifestError(h + "a,EM,cuboid,0,c.csv,\n"), HasSubstr("m.csv:2: trial '0'"));
  EXPECT_THAT(ManifestError(h + "a,EM,cuboid,1.5,c.csv,\n"), HasSubstr("m.csv:2: trial '1.5'"));
  EXPECT_THAT(ManifestError(h + ",EM,cuboid,1,c.csv,\n"), HasSubstr("m.csv:2: user is empty"));
  EXPECT_THAT(ManifestError(h + "a,EM,cuboid,1,c.csv,f.csv\n"),
              HasSubstr("m.csv:2: fiducials 'f.csv'"));
  EXPECT_THAT(ManifestError(h + "a,EM,cuboid,1,c.csv\n"), HasSubstr("m.csv:2: 5 fields"));
  EXPECT_THAT(ManifestError(h + "# note\na,EM,cuboid,1,c.csv,\na,em,cuboid,1,d.csv,\n"),
              HasSubstr("m.csv:4: user a, mode EM, cuboid, trial 1 was given already on line 3"));
  EXPECT_THAT(ManifestError(h), HasSubstr("no rows"));
}

TEST_F(ScanStudyTest, UnregisteredScanFailsNamingTheLineAndCloud) {
  std::vector<Eigen::Vector3d> far;
  for (int i = 0; i < 100; ++i) far.emplace_back(100 + i, 200, 300);
  Write("far.csv", Csv(far));
  Write("manifest.csv", "user,mode,geometry,trial,cloud,fiducials\nbob,SM,cuboid,2,far.csv,\n");
  EXPECT_THAT([&] { RunScanStudy(dir_ / "manifest.csv", dir_ / "out"); },
              ThrowsMessage<Error>(HasSubstr("manifest.csv:2: " + (dir_ / "far.csv").string() +
                                             ": only 0 of 100 points")));
  EXPECT_FALSE(fs::exists(dir_ / "out" / "results.json"));
}

}  // namespace
}  // namespace atc::experiment
