// Runs the built `atc eval` on generated clouds and checks the JSON against
// the library, the files written by --out, and the exit codes (0 ok, 1
// failed work with one line on stderr, 2 bad usage).
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "atc/common/file_io.h"
#include "atc/eval/cloud_io.h"
#include "atc/eval/fit/plane_fit.h"
#include "atc/eval/fit/sphere_fit.h"
#include "atc/geometry/rigid_transform.h"

#include "utils/cli_runner.h"
#include "utils/test_meshes.h"
#include <unistd.h>

namespace atc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::Not;

using RunResult = ::atc::testing::CliResult;

class EvalCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("atc_eval_cli_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs `atc <args>` with stdout and stderr captured in files.
  // Runs `atc <args>` (a command-line fragment, single-quoted paths).
  RunResult Run(const std::string& args) {
    return ::atc::testing::RunCommandLine(ATC_BINARY, args);
  }

  std::string Path(const std::string& name) const { return "'" + (dir_ / name).string() + "'"; }

  fs::path dir_;
};

// A tilted plane far from the origin with per-axis noise.
Eigen::Matrix3Xd PlanePoints(int n, double sigma, std::uint64_t seed) {
  auto rng = testing::MakeRng(seed);
  std::uniform_real_distribution<double> u(-12, 12);
  std::normal_distribution<double> g(0, sigma);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
  const geometry::RigidTransform X_WF(R, Eigen::Vector3d(800, -600, 250));
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d on_plane{u(rng), u(rng), 0.0};
    const Eigen::Vector3d noise{g(rng), g(rng), g(rng)};
    p.col(i) = X_WF * (on_plane + noise);
  }
  return p;
}

Eigen::Matrix3Xd HemispherePoints(int n, double radius, double sigma, std::uint64_t seed,
                                  const Eigen::Vector3d& center) {
  auto rng = testing::MakeRng(seed);
  std::uniform_real_distribution<double> uz(0, 1), uphi(0, 2 * std::numbers::pi);
  std::normal_distribution<double> g(0, sigma);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) {
    const double z = uz(rng), phi = uphi(rng), rho = std::sqrt(1 - z * z);
    p.col(i) = center + radius * Eigen::Vector3d(rho * std::cos(phi), rho * std::sin(phi), z) +
               Eigen::Vector3d{g(rng), g(rng), g(rng)};
  }
  return p;
}

Eigen::Vector3d Vec(const json& j) { return Eigen::Vector3d(j[0], j[1], j[2]); }

// --json prints an array whatever the number of clouds; the one element.
json Single(const std::string& out) {
  const json j = json::parse(out);
  EXPECT_TRUE(j.is_array()) << out;
  EXPECT_EQ(j.size(), 1u) << out;
  return j.is_array() && j.size() == 1 ? j[0] : json::object();
}

TEST_F(EvalCliTest, PlaneJsonFieldsMatchTheLibrary) {
  const Eigen::Matrix3Xd p = PlanePoints(1500, 0.15, 1);
  eval::WriteCloudCsv(dir_ / "floor.csv", p);
  const RunResult r = Run("eval plane " + Path("floor.csv") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  // One cloud is an array of one object too: one shape for scripts.
  const json j = Single(r.out);
  ASSERT_TRUE(j.is_object());
  for (const char* key :
       {"n", "rms_mm", "var_mm2", "min_mm", "max_mm", "mean_mm", "pv_mm", "pv_minzone_mm", "normal",
        "normal_sigma", "offset_mm", "offset_sigma_mm", "tilt_sigma_rad", "conventions"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  // The CSV holds 17 significant digits, so the CLI sees the same doubles.
  const eval::PointCloud cloud = eval::ReadPointCloud(dir_ / "floor.csv");
  const eval::PlaneFitResult fit = eval::FitPlane(cloud.points_mm);
  EXPECT_EQ(j["n"].get<int>(), 1500);
  EXPECT_DOUBLE_EQ(j["rms_mm"].get<double>(), fit.stats.rms);
  EXPECT_DOUBLE_EQ(j["var_mm2"].get<double>(), fit.stats.var);
  EXPECT_DOUBLE_EQ(j["min_mm"].get<double>(), fit.stats.min);
  EXPECT_DOUBLE_EQ(j["max_mm"].get<double>(), fit.stats.max);
  EXPECT_DOUBLE_EQ(j["pv_mm"].get<double>(), fit.stats.pv);
  EXPECT_DOUBLE_EQ(j["pv_minzone_mm"].get<double>(), fit.min_zone->pv_mm);
  EXPECT_DOUBLE_EQ(j["offset_mm"].get<double>(), fit.plane.offset_mm);
  EXPECT_DOUBLE_EQ(j["offset_sigma_mm"].get<double>(), fit.offset_sigma_mm);
  EXPECT_TRUE(testing::CompareMatrices(Vec(j["normal"]), fit.plane.normal, 0));
  EXPECT_TRUE(testing::CompareMatrices(Vec(j["normal_sigma"]), fit.normal_sigma, 0));
  // And the values are what the data say.
  EXPECT_NEAR(j["rms_mm"].get<double>(), 0.15, 0.012);
  EXPECT_NEAR(j["mean_mm"].get<double>(), 0.0, 1e-12);
  EXPECT_LE(j["pv_minzone_mm"].get<double>(), j["pv_mm"].get<double>());
}

TEST_F(EvalCliTest, NoiseFreePlaneIsExact) {
  const Eigen::Matrix3Xd p = PlanePoints(400, 0.0, 2);
  eval::WritePcdBinary(dir_ / "exact.pcd", p);
  const RunResult r = Run("eval plane " + Path("exact.pcd") + " --json --outward 0 0 -1");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = Single(r.out);
  const Eigen::Vector3d n_true =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix().col(2);
  const Eigen::Vector3d n = Vec(j["normal"]);
  EXPECT_LT(n.z(), 0);  // --outward orients the normal.
  EXPECT_LT((n + n_true).norm(), 1e-10);
  EXPECT_NEAR(j["offset_mm"].get<double>(), -n_true.dot(Eigen::Vector3d(800, -600, 250)), 1e-9);
  EXPECT_LT(j["rms_mm"].get<double>(), 1e-9);
}

TEST_F(EvalCliTest, SphereJsonGivenAndFreeRadius) {
  const Eigen::Vector3d c(-300, 1200, 40);
  const Eigen::Matrix3Xd p = HemispherePoints(2000, 15.0, 0.15, 3, c);
  eval::WritePcdBinary(dir_ / "cup.pcd", p);
  const RunResult r = Run("eval sphere " + Path("cup.pcd") + " --radius-mm 15 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = Single(r.out);
  for (const char* key :
       {"n", "rms_mm", "var_mm2", "min_mm", "max_mm", "mean_mm", "pv_mm", "pv_minzone_mm",
        "center_mm", "center_sigma_mm", "radius_mm", "radius_sigma_mm", "radius_fixed"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["radius_mm"].get<double>(), 15.0);
  EXPECT_TRUE(j["radius_fixed"].get<bool>());
  EXPECT_LT((Vec(j["center_mm"]) - c).norm(), 0.05);
  const eval::SphereFitResult fit = eval::FitSphereGivenRadius(p, 15.0);
  EXPECT_TRUE(testing::CompareMatrices(Vec(j["center_mm"]), fit.sphere.center_mm, 1e-12));
  EXPECT_DOUBLE_EQ(j["rms_mm"].get<double>(), fit.stats.rms);
  EXPECT_NEAR(j["var_mm2"].get<double>(),
              std::pow(j["rms_mm"].get<double>(), 2) - std::pow(j["mean_mm"].get<double>(), 2),
              1e-15);
  EXPECT_TRUE(testing::CompareMatrices(Vec(j["center_sigma_mm"]), fit.center_sigma_mm, 1e-15));

  const RunResult f =
      Run("eval sphere " + Path("cup.pcd") + " --radius-mm 14 --free-radius --json");
  ASSERT_EQ(f.code, 0) << f.err;
  const json jf = Single(f.out);
  EXPECT_FALSE(jf["radius_fixed"].get<bool>());
  EXPECT_NEAR(jf["radius_mm"].get<double>(), 15.0, 0.05);
  EXPECT_EQ(jf["radius_cad_mm"].get<double>(), 14.0);
  EXPECT_GT(jf["radius_sigma_mm"].get<double>(), 0.0);
}

TEST_F(EvalCliTest, SeveralCloudsGiveOneArrayOrOneTable) {
  eval::WriteCloudCsv(dir_ / "a.csv", PlanePoints(300, 0.15, 4));
  eval::WriteCloudCsv(dir_ / "b.csv", PlanePoints(500, 0.15, 5));
  const RunResult r = Run("eval plane " + Path("a.csv") + " " + Path("b.csv") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["n"].get<int>(), 300);
  EXPECT_EQ(j[1]["n"].get<int>(), 500);
  const RunResult t = Run("eval plane " + Path("a.csv") + " " + Path("b.csv"));
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_THAT(t.out, HasSubstr("rms_mm"));
  EXPECT_THAT(t.out, HasSubstr("divisor n"));
  // One header line for both rows.
  std::size_t headers = 0;
  for (std::size_t pos = 0; (pos = t.out.find("pv_mz_mm", pos)) != std::string::npos; ++pos) {
    ++headers;
  }
  EXPECT_EQ(headers, 1u);
  EXPECT_THAT(t.out, HasSubstr("a.csv"));
  EXPECT_THAT(t.out, HasSubstr("b.csv"));
}

TEST_F(EvalCliTest, OutDirWritesResidualsAndSummary) {
  const Eigen::Matrix3Xd p = PlanePoints(250, 0.15, 6);
  eval::WriteCloudCsv(dir_ / "floor.csv", p);
  const RunResult r = Run("eval plane " + Path("floor.csv") + " --out " + Path("res"));
  ASSERT_EQ(r.code, 0) << r.err;
  const json summary = json::parse(ReadFileToString(dir_ / "res" / "summary.json"));
  ASSERT_TRUE(summary.is_array());
  ASSERT_EQ(summary.size(), 1u);
  EXPECT_EQ(summary[0]["residuals_csv"].get<std::string>(), "floor_residuals.csv");
  const eval::PointCloud back = eval::ReadPointCloud(dir_ / "res" / "floor_residuals.csv");
  EXPECT_TRUE(testing::CompareMatrices(back.points_mm, p, 0));
  const std::string csv = ReadFileToString(dir_ / "res" / "floor_residuals.csv");
  // The deviations contract of reports/README.md (was "x,y,z,d": atc report
  // could not read it).
  EXPECT_EQ(csv.substr(0, 20), "x_mm,y_mm,z_mm,d_mm\n");
  // d is the signed distance to the reported plane.
  const Eigen::Vector3d n = Vec(summary[0]["normal"]);
  const double offset = summary[0]["offset_mm"].get<double>();
  std::istringstream lines(csv);
  std::string line;
  std::getline(lines, line);
  int rows = 0;
  double sum_sq = 0;
  while (std::getline(lines, line)) {
    double x, y, z, d;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &x, &y, &z, &d), 4);
    EXPECT_NEAR(d, n.dot(Eigen::Vector3d(x, y, z)) - offset, 1e-9);
    sum_sq += d * d;
    ++rows;
  }
  EXPECT_EQ(rows, 250);
  EXPECT_NEAR(std::sqrt(sum_sq / rows), summary[0]["rms_mm"].get<double>(), 1e-12);
}

TEST_F(EvalCliTest, MalformedLineFailsWithFileAndLine) {
  std::ofstream(dir_ / "bad.csv") << "x,y,z\n1,2,3\n4,five,6\n7,8,9\n";
  const RunResult r = Run("eval plane " + Path("bad.csv"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("bad.csv:3"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_TRUE(r.out.empty());
}

TEST_F(EvalCliTest, NanRowsNeedSkipNan) {
  Eigen::Matrix3Xd p = PlanePoints(50, 0.15, 7);
  eval::WriteCloudCsv(dir_ / "n.csv", p);
  std::ofstream(dir_ / "n.csv", std::ios::app) << "nan,1,2\n";
  const RunResult r = Run("eval plane " + Path("n.csv") + " --json");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("n.csv:52: non-finite"));
  EXPECT_THAT(r.err, HasSubstr("--skip-nan"));
  const RunResult s = Run("eval plane " + Path("n.csv") + " --json --skip-nan");
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_THAT(s.err, HasSubstr("skipped 1 non-finite points (line 52)"));
  const json j = Single(s.out);
  EXPECT_EQ(j["n"].get<int>(), 50);
  EXPECT_EQ(j["skipped_non_finite"].get<int>(), 1);
}

TEST_F(EvalCliTest, UnitMetresScalesToMillimetres) {
  const Eigen::Matrix3Xd p = HemispherePoints(800, 15.0, 0.0, 8, Eigen::Vector3d(100, 0, 0));
  eval::WriteCloudCsv(dir_ / "m.xyz", p / 1000.0);
  const RunResult r = Run("eval sphere " + Path("m.xyz") + " --radius-mm 15 --unit m --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = Single(r.out);
  EXPECT_LT((Vec(j["center_mm"]) - Eigen::Vector3d(100, 0, 0)).norm(), 1e-9);
  EXPECT_LT(j["rms_mm"].get<double>(), 1e-9);
}

TEST_F(EvalCliTest, BadUsageExitsTwoAndFailedWorkExitsOne) {
  eval::WriteCloudCsv(dir_ / "s.csv", HemispherePoints(100, 15.0, 0.1, 9, Eigen::Vector3d::Zero()));
  const RunResult no_radius = Run("eval sphere " + Path("s.csv") + " --json");
  EXPECT_EQ(no_radius.code, 2);
  EXPECT_THAT(no_radius.err, HasSubstr("--radius-mm"));
  EXPECT_EQ(Run("eval sphere " + Path("s.csv") + " --radius-mm -3").code, 2);
  EXPECT_EQ(Run("eval plane " + Path("s.csv") + " --unit inch").code, 2);
  EXPECT_EQ(Run("eval plane").code, 2);
  EXPECT_EQ(Run("eval").code, 2);
  const RunResult missing = Run("eval plane " + Path("nope.csv"));
  EXPECT_EQ(missing.code, 1);
  EXPECT_THAT(missing.err, HasSubstr("nope.csv"));
  // Degenerate data: points on a line.
  std::ofstream(dir_ / "line.csv") << "0 0 0\n1 1 1\n2 2 2\n3 3 3\n";
  const RunResult line = Run("eval plane " + Path("line.csv"));
  EXPECT_EQ(line.code, 1);
  EXPECT_THAT(line.err, HasSubstr("collinear"));
}

TEST_F(EvalCliTest, RobustFitIsReportedSeparately) {
  Eigen::Matrix3Xd p = PlanePoints(600, 0.15, 10);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
  for (int i = 0; i < 30; ++i) p.col(i) += 4.0 * R.col(2);
  eval::WriteCloudCsv(dir_ / "chips.csv", p);
  const RunResult r = Run("eval plane " + Path("chips.csv") +
                          " --json --robust huber "
                          "--robust-scale-mm 0.3");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = Single(r.out);
  ASSERT_TRUE(j.contains("robust"));
  EXPECT_EQ(j["robust"]["loss"].get<std::string>(), "huber");
  // Main numbers stay the plain L2 fit.
  const eval::PlaneFitResult l2 =
      eval::FitPlane(eval::ReadPointCloud(dir_ / "chips.csv").points_mm);
  EXPECT_DOUBLE_EQ(j["rms_mm"].get<double>(), l2.stats.rms);
  EXPECT_LT(j["robust"]["max_mm"].get<double>(), 4.8);
  EXPECT_GT(j["robust"]["max_mm"].get<double>(), j["max_mm"].get<double>());
}

// Writes "x<u>,y<u>,z<u>" and the points, 17 digits.
void WriteCsvWithHeader(const fs::path& path, const std::string& header,
                        const Eigen::Matrix3Xd& p) {
  std::string out = header + "\n";
  for (Eigen::Index i = 0; i < p.cols(); ++i) {
    char line[128];
    std::snprintf(line, sizeof(line), "%.17g,%.17g,%.17g\n", p(0, i), p(1, i), p(2, i));
    out += line;
  }
  WriteFileAtomically(path, out);
}

TEST_F(EvalCliTest, UnitsComeFromTheHeader) {
  const Eigen::Vector3d c(100, -20, 5);
  const Eigen::Matrix3Xd p = HemispherePoints(600, 15.0, 0.0, 20, c);
  WriteCsvWithHeader(dir_ / "m.csv", "x_m,y_m,z_m", p / 1000.0);
  const RunResult r = Run("eval sphere " + Path("m.csv") + " --radius-mm 15 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = Single(r.out);
  EXPECT_EQ(j["unit"], "m");
  EXPECT_EQ(j["unit_source"], "header 'x_m'");
  EXPECT_LT((Vec(j["center_mm"]) - c).norm(), 1e-9);
  // A --unit that contradicts the header is an error naming file and header.
  WriteCsvWithHeader(dir_ / "mm.csv", "x_mm,y_mm,z_mm", p);
  const RunResult conflict = Run("eval sphere " + Path("mm.csv") + " --radius-mm 15 --unit m");
  EXPECT_EQ(conflict.code, 1);
  EXPECT_THAT(conflict.err, HasSubstr("mm.csv: --unit m conflicts with the header 'x_mm'"));
  EXPECT_TRUE(conflict.out.empty());
  // The same unit twice is fine.
  EXPECT_EQ(Run("eval sphere " + Path("mm.csv") + " --radius-mm 15 --unit mm").code, 0);
  // A unit that cannot be converted is refused, not read as mm.
  WriteCsvWithHeader(dir_ / "cm.csv", "x_cm,y_cm,z_cm", p / 10.0);
  const RunResult cm = Run("eval sphere " + Path("cm.csv") + " --radius-mm 15");
  EXPECT_EQ(cm.code, 1);
  EXPECT_THAT(cm.err, HasSubstr("cm.csv: header 'x_cm' gives the unit 'cm'"));
}

TEST_F(EvalCliTest, ImplausibleScaleWarnsWithTheFix) {
  // A plane in metres under a bare x,y,z header: read as mm it spans 0.024 mm.
  WriteCsvWithHeader(dir_ / "floor_m.csv", "x,y,z", PlanePoints(300, 0.15, 21) / 1000.0);
  const RunResult r = Run("eval plane " + Path("floor_m.csv") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("floor_m.csv: the cloud spans only"));
  EXPECT_THAT(r.err, HasSubstr("pass --unit m or name the columns x_m, y_m, z_m"));
  EXPECT_EQ(Single(r.out)["warnings"].size(), 1u);
  // With --unit m it is quiet.
  const RunResult m = Run("eval plane " + Path("floor_m.csv") + " --unit m");
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_THAT(m.err, Not(HasSubstr("warning")));
  // A radius 1000 times the cloud's size.
  eval::WriteCloudCsv(dir_ / "cup.csv",
                      HemispherePoints(400, 15.0, 0.05, 22, Eigen::Vector3d(0, 0, 0)));
  const RunResult s = Run("eval sphere " + Path("cup.csv") + " --radius-mm 15000");
  EXPECT_THAT(s.err, HasSubstr("cup.csv: the cloud spans"));
  EXPECT_THAT(s.err,
              HasSubstr("different units; check --unit and give --radius-mm in millimetres"));
}

TEST_F(EvalCliTest, BatchGoesOnPastABadFileAndNamesIt) {
  eval::WriteCloudCsv(dir_ / "a.csv", PlanePoints(300, 0.15, 23));
  std::ofstream(dir_ / "two.csv") << "x,y,z\n0,0,0\n1,0,0\n";
  eval::WriteCloudCsv(dir_ / "c.csv", PlanePoints(200, 0.15, 24));
  Eigen::Matrix3Xd p = PlanePoints(50, 0.15, 25);
  eval::WriteCloudCsv(dir_ / "n.csv", p);
  std::ofstream(dir_ / "n.csv", std::ios::app) << "nan,1,2\n";
  const std::string files =
      Path("a.csv") + " " + Path("two.csv") + " " + Path("c.csv") + " " + Path("n.csv");
  const RunResult t = Run("eval plane " + files);
  EXPECT_EQ(t.code, 1);
  EXPECT_THAT(t.err, HasSubstr("two.csv: plane fit: needs at least 3 points, got 2"));
  EXPECT_THAT(t.err, HasSubstr("n.csv:52: non-finite value"));
  EXPECT_THAT(t.err, HasSubstr("--skip-nan"));
  EXPECT_THAT(t.err, HasSubstr("2 of 4 clouds failed"));
  // The good clouds' rows are printed.
  EXPECT_THAT(t.out, ::testing::ContainsRegex((dir_ / "a.csv").string() + " +300 "));
  EXPECT_THAT(t.out, ::testing::ContainsRegex((dir_ / "c.csv").string() + " +200 "));
  EXPECT_THAT(t.out, HasSubstr("# failed: 2 of 4 clouds"));
  const RunResult j = Run("eval plane " + files + " --json");
  EXPECT_EQ(j.code, 1);
  const json all = json::parse(j.out);
  ASSERT_EQ(all.size(), 4u);
  EXPECT_EQ(all[0]["n"], 300);
  EXPECT_THAT(all[1]["error"].get<std::string>(), HasSubstr("needs at least 3 points"));
  EXPECT_EQ(all[2]["n"], 200);
  EXPECT_FALSE(all[3].contains("n"));
}

TEST_F(EvalCliTest, CsvOutputMatchesTheJson) {
  eval::WriteCloudCsv(dir_ / "a,b.csv", PlanePoints(300, 0.15, 26));
  eval::WriteCloudCsv(dir_ / "c.csv", PlanePoints(400, 0.15, 27));
  const std::string files = Path("a,b.csv") + " " + Path("c.csv");
  const RunResult r = Run("eval plane " + files + " --csv");
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream lines(r.out);
  std::string header, row;
  std::getline(lines, header);
  EXPECT_EQ(header,
            "file,fit,n,rms_mm,var_mm2,min_mm,max_mm,mean_mm,pv_mm,pv_minzone_mm,normal_x,"
            "normal_y,normal_z,offset_mm,warnings,error");
  const json j = json::parse(Run("eval plane " + files + " --json").out);
  // The file name with a comma is quoted; the numbers round-trip.
  std::getline(lines, row);
  EXPECT_EQ(row.substr(0, (dir_ / "a,b.csv").string().size() + 2),
            "\"" + (dir_ / "a,b.csv").string() + "\"");
  std::getline(lines, row);
  std::vector<std::string> f;
  std::stringstream fields(row);
  for (std::string x; std::getline(fields, x, ',');) f.push_back(x);
  ASSERT_GE(f.size(), 14u) << row;
  EXPECT_EQ(f[1], "plane");
  EXPECT_EQ(std::stoi(f[2]), 400);
  EXPECT_EQ(std::stod(f[3]), j[1]["rms_mm"].get<double>());
  EXPECT_EQ(std::stod(f[5]), j[1]["min_mm"].get<double>());
  EXPECT_EQ(std::stod(f[6]), j[1]["max_mm"].get<double>());
  EXPECT_EQ(std::stod(f[13]), j[1]["offset_mm"].get<double>());
  EXPECT_EQ(Run("eval plane " + files + " --csv --json").code, 2);
}

TEST_F(EvalCliTest, ByteOrderMarkAndDecimalComma) {
  const Eigen::Matrix3Xd p = PlanePoints(100, 0.15, 28);
  eval::WriteCloudCsv(dir_ / "plain.csv", p);
  WriteFileAtomically(dir_ / "bom.csv", "\xEF\xBB\xBF" + ReadFileToString(dir_ / "plain.csv"));
  const RunResult bom = Run("eval plane " + Path("bom.csv") + " --json");
  ASSERT_EQ(bom.code, 0) << bom.err;
  EXPECT_EQ(Single(bom.out)["rms_mm"],
            Single(Run("eval plane " + Path("plain.csv") + " --json").out)["rms_mm"]);
  std::ofstream(dir_ / "excel.csv") << "x;y;z\n1,5;2;3\n4;5,25;6\n7;8;9,5\n";
  const RunResult comma = Run("eval plane " + Path("excel.csv"));
  EXPECT_EQ(comma.code, 1);
  EXPECT_THAT(comma.err, HasSubstr("excel.csv:2: field 1 (x) '1,5' has a decimal comma"));
  EXPECT_THAT(comma.err, HasSubstr("'.' as the decimal separator"));
}

TEST_F(EvalCliTest, SameNamedInputsGetDistinctResidualFiles) {
  fs::create_directories(dir_ / "a");
  fs::create_directories(dir_ / "b");
  eval::WriteCloudCsv(dir_ / "a" / "floor.csv", PlanePoints(100, 0.15, 29));
  eval::WriteCloudCsv(dir_ / "b" / "floor.csv", PlanePoints(120, 0.15, 30));
  eval::WriteCloudCsv(dir_ / "wall.csv", PlanePoints(90, 0.15, 31));
  const RunResult r = Run("eval plane " + Path("a/floor.csv") + " " + Path("b/floor.csv") + " " +
                          Path("wall.csv") + " --out " + Path("res"));
  ASSERT_EQ(r.code, 0) << r.err;
  const json summary = json::parse(ReadFileToString(dir_ / "res" / "summary.json"));
  EXPECT_EQ(summary[0]["residuals_csv"], "a_floor_csv_residuals.csv");
  EXPECT_EQ(summary[1]["residuals_csv"], "b_floor_csv_residuals.csv");
  EXPECT_EQ(summary[2]["residuals_csv"], "wall_residuals.csv");
  EXPECT_EQ(eval::ReadPointCloud(dir_ / "res" / "b_floor_csv_residuals.csv").points_mm.cols(), 120);
  const RunResult twice =
      Run("eval plane " + Path("wall.csv") + " " + Path("./wall.csv") + " --out " + Path("r2"));
  EXPECT_EQ(twice.code, 1);
  EXPECT_THAT(twice.err, HasSubstr("wall.csv: given twice"));
}

// A pocket floor z = 0 with a wall x = 30 (z from 2 to 15) still in the cloud.
Eigen::Matrix3Xd FloorWithWall(int floor, int wall, std::uint64_t seed) {
  auto rng = testing::MakeRng(seed);
  std::uniform_real_distribution<double> u(-30, 29), uz(2, 15);
  std::normal_distribution<double> g(0, 0.05);
  Eigen::Matrix3Xd p(3, floor + wall);
  for (int i = 0; i < floor; ++i) p.col(i) = Eigen::Vector3d{u(rng), u(rng), g(rng)};
  for (int i = 0; i < wall; ++i) p.col(floor + i) = Eigen::Vector3d{30 + g(rng), u(rng), uz(rng)};
  return p;
}

TEST_F(EvalCliTest, WallPointsWarnAndCroppingRemovesThem) {
  eval::WriteCloudCsv(dir_ / "pocket.csv", FloorWithWall(1500, 300, 38));
  const RunResult plain = Run("eval plane " + Path("pocket.csv") + " --json");
  ASSERT_EQ(plain.code, 0) << plain.err;
  EXPECT_THAT(plain.err, HasSubstr("may hold a second surface"));
  EXPECT_THAT(plain.err, HasSubstr("crop with --box or --max-distance"));
  EXPECT_GT(Single(plain.out)["rms_mm"].get<double>(), 1.0);

  const RunResult box =
      Run("eval plane " + Path("pocket.csv") + " --json --box -31,-31,-2,29.5,31,2");
  ASSERT_EQ(box.code, 0) << box.err;
  const json jb = Single(box.out);
  EXPECT_EQ(jb["crop"]["points_read"], 1800);
  EXPECT_EQ(jb["crop"]["points_in_box"], 1500);
  EXPECT_EQ(jb["n"], 1500);
  EXPECT_NEAR(jb["rms_mm"].get<double>(), 0.05, 0.005);
  EXPECT_THAT(box.err, Not(HasSubstr("second surface")));

  // From a robust first fit, the wall is more than 1 mm away.
  const RunResult md = Run("eval plane " + Path("pocket.csv") +
                           " --json --max-distance 1 --robust cauchy --robust-scale-mm 0.1");
  ASSERT_EQ(md.code, 0) << md.err;
  const json jm = Single(md.out);
  EXPECT_EQ(jm["crop"]["points_within_max_distance"], 1500);
  EXPECT_NEAR(jm["rms_mm"].get<double>(), 0.05, 0.005);
  EXPECT_EQ(Run("eval plane " + Path("pocket.csv") + " --box 1,0,0,0,1,1").code, 1);
  EXPECT_EQ(Run("eval plane " + Path("pocket.csv") + " --box 1,2,3").code, 2);
}

TEST_F(EvalCliTest, RobustFitReportsInliersAndOutliers) {
  Eigen::Matrix3Xd p = PlanePoints(600, 0.15, 33);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
  for (int i = 0; i < 30; ++i) p.col(i) += 4.0 * R.col(2);
  eval::WriteCloudCsv(dir_ / "chips.csv", p);
  const RunResult r = Run("eval plane " + Path("chips.csv") + " --json --robust huber");
  ASSERT_EQ(r.code, 0) << r.err;
  const json rob = Single(r.out)["robust"];
  // The 30 chips and at most a few 3-sigma points of the noise.
  EXPECT_GE(rob["outliers"].get<int>(), 30);
  EXPECT_LE(rob["outliers"].get<int>(), 40);
  EXPECT_EQ(rob["inliers"].get<int>() + rob["outliers"].get<int>(), 600);
  EXPECT_NEAR(rob["inlier_threshold_mm"].get<double>(), 0.45, 0.06);
  const RunResult t = Run("eval plane " + Path("chips.csv") + " --robust huber");
  EXPECT_THAT(t.out, HasSubstr("; inliers "));
}

TEST_F(EvalCliTest, EvalOutFeedsReport) {
  eval::WriteCloudCsv(dir_ / "t1.csv", PlanePoints(400, 0.15, 34));
  eval::WriteCloudCsv(dir_ / "t2.csv", PlanePoints(300, 0.2, 35));
  const RunResult r = Run("eval plane " + Path("t1.csv") + " " + Path("t2.csv") +
                          " --mode SM --out " + Path("run"));
  ASSERT_EQ(r.code, 0) << r.err;
  const json doc = json::parse(ReadFileToString(dir_ / "run" / "results.json"));
  ASSERT_EQ(doc["trials"].size(), 2u);
  EXPECT_EQ(doc["trials"][1]["geometry"], "cuboid");
  EXPECT_EQ(doc["trials"][1]["trial"], 2);
  EXPECT_EQ(doc["trials"][1]["mode"], "SM");
  EXPECT_EQ(doc["trials"][1]["files"]["deviations_csv"], "t2_residuals.csv");
  const RunResult rep = Run("report " + Path("run"));
  ASSERT_EQ(rep.code, 0) << rep.err;
  // The report re-checks n, rms, min, max against the deviation files: no warning.
  EXPECT_THAT(rep.out, HasSubstr("0 warnings"));
  EXPECT_TRUE(fs::is_regular_file(dir_ / "run" / "report.html"));
}

// --mode takes every control mode (SAM too) and nothing else.
TEST_F(EvalCliTest, ModeTakesEveryControlMode) {
  eval::WriteCloudCsv(dir_ / "t1.csv", PlanePoints(200, 0.15, 36));
  const RunResult r = Run("eval plane " + Path("t1.csv") + " --mode SAM --out " + Path("run"));
  ASSERT_EQ(r.code, 0) << r.err;
  const json doc = json::parse(ReadFileToString(dir_ / "run" / "results.json"));
  EXPECT_EQ(doc["trials"][0]["mode"], "SAM");
  const RunResult bad = Run("eval plane " + Path("t1.csv") + " --mode XM --out " + Path("bad"));
  EXPECT_NE(bad.code, 0);
  EXPECT_THAT(bad.err, HasSubstr("--mode"));
}

// A geometry of the user's own (not the paper's cuboid or half sphere): the
// report lays it out with its own table and generic figure names, next to the
// paper's two tables (which then have paper columns only).
TEST_F(EvalCliTest, EvalOutWithAnyGeometryFeedsReport) {
  eval::WriteCloudCsv(dir_ / "t1.csv", PlanePoints(400, 0.15, 37));
  eval::WriteCloudCsv(dir_ / "t2.csv", PlanePoints(300, 0.2, 38));
  const RunResult r = Run("eval plane " + Path("t1.csv") + " " + Path("t2.csv") +
                          " --geometry floor_plate-2 --out " + Path("run") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json fits = json::parse(r.out);
  const json doc = json::parse(ReadFileToString(dir_ / "run" / "results.json"));
  ASSERT_EQ(doc["trials"].size(), 2u);
  EXPECT_EQ(doc["trials"][0]["geometry"], "floor_plate-2");
  const RunResult rep = Run("report " + Path("run"));
  ASSERT_EQ(rep.code, 0) << rep.err;
  EXPECT_THAT(rep.out, HasSubstr("0 warnings"));
  const fs::path run = dir_ / "run";
  for (const char* f :
       {"figures/boxplot_floor_plate-2.svg", "figures/boxplot_floor_plate-2.png",
        "figures/boxplot_floor_plate-2.pdf", "figures/fig11_floor_plate-2_deviation_maps.svg",
        "figures/gnuplot/boxplot_floor_plate-2.gp"}) {
    EXPECT_TRUE(fs::is_regular_file(run / f)) << f;
  }
  // No trials of the paper's geometries: no paper figures.
  EXPECT_FALSE(fs::exists(run / "figures" / "fig12_cuboid_boxplot.svg"));
  EXPECT_FALSE(fs::exists(run / "figures" / "fig13_half_sphere_boxplot.svg"));
  // tables.csv: the run's rows under its geometry, numbers as eval printed them.
  const std::string csv = ReadFileToString(run / "tables.csv");
  for (int i = 0; i < 2; ++i) {
    const json& s = fits[i];
    std::ostringstream row;
    row << "floor_plate-2," << i + 1 << ",EM," << s["n"].get<int>() << ",";
    EXPECT_THAT(csv, HasSubstr(row.str())) << csv;
  }
  EXPECT_THAT(csv, HasSubstr("\ncuboid,1,PCM,,,,,,,,,"));  // the paper's rows stay
  const std::string md = ReadFileToString(run / "tables.md");
  EXPECT_THAT(md, HasSubstr("### floor_plate-2: deviations of this run's trials (no paper table)"));
  EXPECT_THAT(md, HasSubstr("### Table 1: "));
  EXPECT_THAT(ReadFileToString(run / "tables.tex"), HasSubstr("\\label{tab:atc-floor\\_plate-2}"));
  const std::string html = ReadFileToString(run / "report.html");
  EXPECT_THAT(html, HasSubstr("<figure id=\"boxplot_floor_plate-2\">"));
  EXPECT_THAT(html, HasSubstr("<figure id=\"fig11_floor_plate-2_deviation_maps\">"));
  EXPECT_THAT(html, HasSubstr("Paper (no table for this geometry)"));
  EXPECT_THAT(html, HasSubstr("0 cuboid, 0 half sphere, 2 floor plate-2"));
  // A name that cannot be a file name or a table label is refused up front.
  const RunResult bad =
      Run("eval plane " + Path("t1.csv") + " --geometry 'a/b' --out " + Path("bad"));
  EXPECT_EQ(bad.code, 2) << bad.err;
  EXPECT_THAT(bad.err, HasSubstr("--geometry"));
}

TEST_F(EvalCliTest, FreeRadiusNeedsNoRadius) {
  eval::WriteCloudCsv(dir_ / "cup.csv",
                      HemispherePoints(800, 15.0, 0.1, 36, Eigen::Vector3d(3, 4, 5)));
  const RunResult r = Run("eval sphere " + Path("cup.csv") + " --free-radius --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = Single(r.out);
  EXPECT_NEAR(j["radius_mm"].get<double>(), 15.0, 0.05);
  EXPECT_TRUE(j["radius_cad_mm"].is_null());
  const RunResult none = Run("eval sphere " + Path("cup.csv"));
  EXPECT_EQ(none.code, 2);
  EXPECT_THAT(none.err, HasSubstr("--radius-mm (or --free-radius) is required"));
}

TEST_F(EvalCliTest, TyposAndRangesReadWell) {
  const RunResult planes = Run("eval planes x.csv");
  EXPECT_EQ(planes.code, 2);
  EXPECT_THAT(planes.err,
              HasSubstr("atc eval: unknown subcommand 'planes'; did you mean 'plane'?"));
  const RunResult evla = Run("evla plane x.csv");
  EXPECT_EQ(evla.code, 2);
  EXPECT_THAT(evla.err, HasSubstr("unknown subcommand 'evla'; did you mean 'eval'?"));
  const RunResult far = Run("zzzzzzzz");
  EXPECT_EQ(far.code, 2);
  EXPECT_THAT(far.err, Not(HasSubstr("did you mean")));
  EXPECT_THAT(far.err, HasSubstr("one of:"));
  eval::WriteCloudCsv(dir_ / "a.csv", PlanePoints(100, 0.15, 37));
  const RunResult neg = Run("eval plane " + Path("a.csv") + " --robust huber --robust-scale-mm -1");
  EXPECT_EQ(neg.code, 2);
  EXPECT_THAT(neg.err, HasSubstr("must be > 0, got -1"));
  EXPECT_THAT(neg.err, Not(HasSubstr("1797693")));
  EXPECT_LT(neg.err.size(), 200u) << neg.err;
}

}  // namespace
}  // namespace atc
