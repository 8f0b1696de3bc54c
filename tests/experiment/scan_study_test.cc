#include "atc/experiment/scan_study.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/geometry/primitives.h"
#include "atc/geometry/triangle_mesh.h"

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

// A binary PLY of one triangle with a NaN coordinate.
std::string NanPly() {
  std::string s =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\n"
      "property double y\nproperty double z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  const double v[9] = {0, 0, 0, 1, 0, 0, std::nan(""), 1, 0};
  s.append(reinterpret_cast<const char*>(v), sizeof(v));
  const unsigned char n = 3;
  const std::int32_t f[3] = {0, 1, 2};
  s.append(reinterpret_cast<const char*>(&n), 1);
  s.append(reinterpret_cast<const char*>(f), sizeof(f));
  return s;
}

// A cuboid study row whose cloud and fiducials are in a scanner frame S at a
// known pose X_SK: the cloud a flat floor at z = -15 (the plan), enough for
// the patch; meshes given in K are moved into S by the same pose.
class ScanMeshStudyTest : public ScanStudyTest {
 protected:
  void SetUp() override {
    ScanStudyTest::SetUp();
    R_ = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    t_ = Eigen::Vector3d(120, -40, 350);
    std::vector<Eigen::Vector3d> cloud_S;
    for (int i = 0; i < 10; ++i) {
      for (int j = 0; j < 10; ++j) cloud_S.push_back(ToS({-9.0 + 2 * i, -9.0 + 2 * j, -15.0}));
    }
    const std::vector<Eigen::Vector3d> fid_K = {
        {25, 25, 0}, {-25, 25, 0}, {-25, -25, 0}, {25, -20, 0}};
    std::vector<Eigen::Vector3d> fid_S;
    for (const auto& p : fid_K) fid_S.push_back(ToS(p));
    Write("cloud.csv", Csv(cloud_S));
    Write("nominal.csv", Csv(fid_K));
    Write("cloud_fiducials.csv", Csv(fid_S));
  }
  Eigen::Vector3d ToS(const Eigen::Vector3d& p_K) const { return R_ * p_K + t_; }
  // Saves the height field z = f(x, y) over [-14, 14]^2 (inside the pocket's
  // walls), given in K, in the frame S.
  void SaveFloorInS(const std::string& name, const std::function<double(double, double)>& f) {
    geometry::TriangleMesh m = geometry::MakeHeightField(-14, 14, -14, 14, 28, f);
    for (auto& v : m.vertices) v = ToS(v);
    geometry::SaveMesh(m, dir_ / name);
  }
  json Run(const std::string& rows) {
    Write("manifest.csv", "user,mode,scan_mesh,geometry,trial,cloud,fiducials\n" + rows);
    RunScanStudy(dir_ / "manifest.csv", dir_ / "out");
    return json::parse(ReadFileToString(dir_ / "out" / "results.json"));
  }
  std::string RunError(const std::string& mesh) {
    try {
      Run("bob,SM," + mesh + ",cuboid,1,cloud.csv,nominal.csv:cloud_fiducials.csv\n");
    } catch (const Error& e) {
      return e.what();
    }
    return "(no error)";
  }
  Eigen::Matrix3d R_;
  Eigen::Vector3d t_;
};

TEST_F(ScanMeshStudyTest, VolumesOfScannedFloorsAgainstThePlan) {
  // Milled 0.5 mm too deep over 28 x 28 mm: overcut = area * depth. A floor
  // tilted by 0.02 through the plan: overcut = undercut = the integral of
  // 0.02 |x| over x < 0 (resp. x > 0) = 0.02 * 14^2 / 2 * 28 mm^3.
  SaveFloorInS("deep.ply", [](double, double) { return -15.5; });
  SaveFloorInS("tilted.obj", [](double x, double) { return -15.0 + 0.02 * x; });
  const std::string reg = ",cuboid,1,cloud.csv,nominal.csv:cloud_fiducials.csv\n";
  const json r = Run("alice,EM,deep.ply" + reg + "alice,PCM,tilted.obj" + reg + "alice,SM," + reg);
  const json& deep = r.at("trials").at(0);
  const json& tilted = r.at("trials").at(1);
  const json& none = r.at("trials").at(2);
  ASSERT_EQ(deep.at("mode"), "EM");
  EXPECT_NEAR(deep.at("overcut_volume_mm3").get<double>(), 28.0 * 28.0 * 0.5, 1e-6);
  EXPECT_NEAR(deep.at("undercut_volume_mm3").get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(deep.at("scan_volume").at("projected_area_mm2").get<double>(), 28.0 * 28.0, 1e-6);
  EXPECT_EQ(deep.at("scan_volume").at("excluded").at("triangles").get<int>(), 0);
  EXPECT_EQ(deep.at("scan_volume").at("scan").get<std::string>(), (dir_ / "deep.ply").string());
  const double wedge = 0.02 * 14.0 * 14.0 / 2.0 * 28.0;
  EXPECT_NEAR(tilted.at("overcut_volume_mm3").get<double>(), wedge, 1e-6);
  EXPECT_NEAR(tilted.at("undercut_volume_mm3").get<double>(), wedge, 1e-6);
  // No mesh: no volume (missing, not 0).
  ASSERT_EQ(none.at("mode"), "SM");
  EXPECT_FALSE(none.contains("overcut_volume_mm3"));
  EXPECT_FALSE(none.contains("undercut_volume_mm3"));
  EXPECT_FALSE(none.contains("scan_volume"));
}

TEST_F(ScanMeshStudyTest, TheMeshIsRegisteredByTheRowsFiducials) {
  // The same deep floor given in K instead of S: the cloud's X_KS moves it far
  // off the plan, so it is reported as not registered.
  geometry::TriangleMesh m =
      geometry::MakeHeightField(-14, 14, -14, 14, 28, [](double, double) { return -15.5; });
  geometry::SaveMesh(m, dir_ / "in_k.ply");
  EXPECT_THAT(RunError("in_k.ply"),
              HasSubstr("manifest.csv:2: " + (dir_ / "in_k.ply").string() + ": every one of its"));
  EXPECT_FALSE(fs::exists(dir_ / "out" / "results.json"));
}

TEST_F(ScanMeshStudyTest, BadMeshesFailNamingTheManifestLineAndMesh) {
  const std::string line = "manifest.csv:2: ";
  EXPECT_THAT(RunError("missing.ply"), HasSubstr(line));
  EXPECT_THAT(RunError("missing.ply"), HasSubstr((dir_ / "missing.ply").string()));
  Write("nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n");  // Malformed text.
  EXPECT_THAT(RunError("nan.obj"), HasSubstr(line + (dir_ / "nan.obj").string()));
  // A NaN stored as a binary double (SaveMesh refuses to write one).
  Write("nan.ply", NanPly());
  EXPECT_THAT(RunError("nan.ply"), HasSubstr(line + (dir_ / "nan.ply").string()));
  EXPECT_THAT(RunError("nan.ply"), HasSubstr("NaN or Inf"));
  // Three triangles on one edge: not one scanned surface.
  geometry::TriangleMesh fan;
  fan.vertices = {ToS({0, 0, -15}), ToS({1, 0, -15}), ToS({0, 1, -15}), ToS({0, -1, -15}),
                  ToS({0, 0, -14})};
  fan.faces = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  geometry::SaveMesh(fan, dir_ / "fan.ply");
  EXPECT_THAT(RunError("fan.ply"), HasSubstr(line + (dir_ / "fan.ply").string()));
  EXPECT_THAT(RunError("fan.ply"), HasSubstr("non-manifold"));
  Write("garbage.stl", "not a mesh");
  EXPECT_THAT(RunError("garbage.stl"), HasSubstr(line + (dir_ / "garbage.stl").string()));
  EXPECT_FALSE(fs::exists(dir_ / "out" / "results.json"));
}

TEST_F(ScanMeshStudyTest, AScanMeshInTheWrongUnitFailsNamingTheLineAndMesh) {
  // The deep floor of VolumesOfScannedFloorsAgainstThePlan saved in metres:
  // read as mm it spans 0.04 mm against the plan's 45 mm (and the reverse,
  // a mm mesh read as m, 40 m), refused before it gives a volume 1e9 off.
  SaveFloorInS("deep_mm.ply", [](double, double) { return -15.5; });
  geometry::TriangleMesh m = geometry::LoadMesh(dir_ / "deep_mm.ply").mesh;
  for (auto& v : m.vertices) v *= 1e-3;
  geometry::SaveMesh(m, dir_ / "deep_m.ply");
  const std::string plan = "the cuboid plan surface (ScanStudyPlanMesh)";
  EXPECT_THAT(RunError("deep_m.ply"),
              AllOf(HasSubstr("manifest.csv:2: " + (dir_ / "deep_m.ply").string() +
                              ": the scan mesh spans"),
                    HasSubstr("but " + plan + " spans"), HasSubstr("units off by 1000?")));
  EXPECT_FALSE(fs::exists(dir_ / "out" / "results.json"));
  // With the study's unit m (the cloud in metres too; the fiducial CSVs say
  // x_mm) the metre mesh gives the mm mesh's volume, and the mm mesh is refused.
  std::vector<Eigen::Vector3d> cloud_m;
  for (int i = 0; i < 10; ++i) {
    for (int j = 0; j < 10; ++j) cloud_m.push_back(1e-3 * ToS({-9.0 + 2 * i, -9.0 + 2 * j, -15}));
  }
  std::string csv = Csv(cloud_m);
  csv.replace(0, csv.find('\n'), "x_m,y_m,z_m");
  Write("cloud_m.csv", csv);
  Write("manifest.csv",
        "user,mode,scan_mesh,geometry,trial,cloud,fiducials\n"
        "bob,SM,deep_m.ply,cuboid,1,cloud_m.csv,nominal.csv:cloud_fiducials.csv\n");
  ScanStudyOptions metres;
  metres.unit = "m";
  RunScanStudy(dir_ / "manifest.csv", dir_ / "out", metres);
  const json r = json::parse(ReadFileToString(dir_ / "out" / "results.json"));
  // The mesh's coordinates went through 1e-3 and back (a few ulps of 350 mm).
  EXPECT_NEAR(r.at("trials").at(0).at("overcut_volume_mm3").get<double>(), 28.0 * 28.0 * 0.5, 1e-6);
  fs::remove_all(dir_ / "out");
  Write("manifest.csv",
        "user,mode,scan_mesh,geometry,trial,cloud,fiducials\n"
        "bob,SM,deep_mm.ply,cuboid,1,cloud_m.csv,nominal.csv:cloud_fiducials.csv\n");
  EXPECT_THAT(
      ::atc::testing::ErrorOf([&] { RunScanStudy(dir_ / "manifest.csv", dir_ / "out", metres); }),
      AllOf(
          HasSubstr("manifest.csv:2: " + (dir_ / "deep_mm.ply").string() + ": the scan mesh spans"),
          HasSubstr("units off by 1000?")));
  EXPECT_FALSE(fs::exists(dir_ / "out" / "results.json"));
}

TEST_F(ScanStudyTest, ManifestWithoutScanMeshesWritesTheSameResults) {
  // The shipped example (no scan_mesh column), then the same manifest with an
  // empty scan_mesh column: results.json byte for byte the same.
  fs::copy("datasets/studies/example", dir_ / "ex", fs::copy_options::recursive);
  const fs::path manifest = dir_ / "ex" / "manifest.csv";
  const std::string text = ReadFileToString(manifest);
  ASSERT_EQ(RunScanStudy(manifest, dir_ / "a"), 36);
  std::string with_column;
  std::stringstream ss(text);
  for (std::string l; std::getline(ss, l);) {
    const bool header = l.rfind("user,", 0) == 0;
    with_column += l.empty() || l[0] == '#' ? l : l + (header ? ",scan_mesh" : ",");
    with_column += "\n";
  }
  ASSERT_NE(with_column, text);
  WriteFileAtomically(manifest, with_column);
  ASSERT_EQ(ReadScanManifest(manifest).at(0).scan_mesh, fs::path());
  ASSERT_EQ(RunScanStudy(manifest, dir_ / "b"), 36);
  EXPECT_EQ(ReadFileToString(dir_ / "a" / "results.json"),
            ReadFileToString(dir_ / "b" / "results.json"));
}

// Volume of the cone from the origin to the triangles of `m` whose centroid
// lies within `polar` of -z and below z = 0 (|sum of signed tetrahedra|).
double ConeVolume(const geometry::TriangleMesh& m, double polar) {
  double v = 0;
  for (const auto& f : m.faces) {
    const Eigen::Vector3d &a = m.vertices[f[0]], &b = m.vertices[f[1]], &c = m.vertices[f[2]];
    const Eigen::Vector3d g = (a + b + c) / 3;
    if (g.z() >= 0 || std::acos(-g.z() / g.norm()) > polar) continue;
    v += a.dot(b.cross(c)) / 6;
  }
  return std::abs(v);
}

TEST_F(ScanStudyTest, BowlMilledTooWideIsAnOvercut) {
  // Cloud and mesh in K (no fiducials): the bowl milled at R + 0.3 mm up to a
  // polar angle of 67.5 deg (a ring of the plan's 24 x 96 bowl). Oracle: the
  // volume between the scan and the plan's own facets of that cap, as the
  // difference of their cones from the centre. The projected-prism integral
  // (scan_volume.h) takes d over the scan's area, (R + d)^2 / R^2 times the
  // plan's, where the shell holds (R^2 + R d + d^2 / 3) / R^2 times: it is
  // larger by the factor 1 + d / R (2 % here), up to (d / R)^2 terms.
  const double R = 15.0, d = 0.3, polar = 67.5 * M_PI / 180.0;
  std::vector<Eigen::Vector3d> cloud;
  for (int i = 1; i <= 8; ++i) {
    for (int j = 0; j < 12; ++j) {
      const double a = polar * i / 8.0, b = 2 * M_PI * j / 12.0;
      cloud.emplace_back(R * std::sin(a) * std::cos(b), R * std::sin(a) * std::sin(b),
                         -R * std::cos(a));
    }
  }
  Write("bowl.csv", Csv(cloud));
  const geometry::TriangleMesh scan =
      geometry::MakeSphereCap(Eigen::Vector3d::Zero(), R + d, polar, 36, 96, true);
  geometry::SaveMesh(scan, dir_ / "bowl.ply");
  Write("manifest.csv",
        "user,mode,geometry,trial,cloud,fiducials,scan_mesh\nu,EM,half_sphere,1,bowl.csv,,"
        "bowl.ply\n");
  ASSERT_EQ(RunScanStudy(dir_ / "manifest.csv", dir_ / "out"), 1);
  const json t = json::parse(ReadFileToString(dir_ / "out" / "results.json")).at("trials").at(0);
  const double between =
      ConeVolume(scan, polar + 1e-9) - ConeVolume(ScanStudyPlanMesh("half_sphere"), polar + 1e-9);
  const double overcut = t.at("overcut_volume_mm3").get<double>();
  EXPECT_NEAR(overcut, between * (1 + d / R), 2 * (d / R) * (d / R) * between);
  EXPECT_LT(t.at("undercut_volume_mm3").get<double>(), 1e-3 * between);
  EXPECT_EQ(t.at("scan_volume").at("excluded").at("triangles").get<int>(), 0);
}

TEST_F(ScanStudyTest, PlanMeshesAreTheShippedConstraintSurfaces) {
  for (const auto& [g, dir] : {std::pair<std::string, std::string>{"cuboid", "cuboid_pocket"},
                               {"half_sphere", "half_sphere"}}) {
    const geometry::MeshStats built = geometry::AnalyzeMesh(ScanStudyPlanMesh(g));
    const geometry::MeshStats shipped = geometry::AnalyzeMesh(
        geometry::LoadMesh("datasets/geometries/" + dir + "/constraint.ply").mesh);
    EXPECT_NEAR(built.area_mm2, shipped.area_mm2, 1e-6) << g;
    EXPECT_EQ(built.triangles, shipped.triangles) << g;
  }
  EXPECT_THROW(ScanStudyPlanMesh("cube"), Error);
}

}  // namespace
}  // namespace atc::experiment
