// Fiducial and ICP registration of a synthetic scan of the shipped cuboid
// pocket: the surface sampled with known overcut/undercut patches, moved into
// a scanner frame by a known X_SK, with noise. The oracles are that pose and
// the offsets that were put in.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/eval/registration/fiducial_registration.h"
#include "atc/eval/registration/icp_registration.h"
#include "atc/eval/surface_deviation.h"
#include "atc/geometry/triangle_mesh.h"

#include "utils/error_of.h"
#include <unistd.h>

namespace atc::eval::registration {
namespace {

using ::atc::testing::ErrorOf;
using ::testing::HasSubstr;
const char* kCuboid = "datasets/geometries/cuboid_pocket/cad.ply";

const geometry::RigidTransform kX_KS(
    Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -1, 0.4).normalized()).toRotationMatrix(),
    Eigen::Vector3d(120, -45, 300));

// Offset of the scanned surface from the plan at a floor point: an overcut
// patch (-0.3 mm) and an undercut patch (+0.4 mm); 0 elsewhere.
double FloorOffset(double x, double y) {
  if (x > -10 && x < -2 && y > -10 && y < -2) return -0.3;
  if (x > 2 && x < 10 && y > 2 && y < 10) return 0.4;
  return 0.0;
}

struct Scan {
  Eigen::Matrix3Xd p_S;
  std::vector<double> offset;  // Truth per point.
};

// n points on the floor and the four walls (in K), offset along the normal,
// with N(0, sigma) noise per axis, expressed in S.
Scan MakeScan(int n, double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-14.5, 14.5), uz(-14.5, -0.5);
  std::uniform_int_distribution<int> face(0, 4);
  std::normal_distribution<double> g(0, 1);
  Scan s;
  s.p_S.resize(3, n);
  const geometry::RigidTransform X_SK = kX_KS.inverse();
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d p;
    double off = 0;
    const int f = face(rng);
    if (f == 0) {
      p = Eigen::Vector3d{u(rng), u(rng), -15};
      off = FloorOffset(p.x(), p.y());
      p.z() += off;
    } else {
      const double sgn = f % 2 ? 1 : -1;
      const double a = u(rng), z = uz(rng);
      p = f < 3 ? Eigen::Vector3d(sgn * 15, a, z) : Eigen::Vector3d(a, sgn * 15, z);
    }
    if (sigma > 0) p += sigma * Eigen::Vector3d{g(rng), g(rng), g(rng)};
    s.p_S.col(i) = X_SK * p;
    s.offset.push_back(off);
  }
  return s;
}

std::vector<Eigen::Vector3d> FiducialsK() {
  return {{-25, -25, 0}, {25, -25, 0}, {25, 25, 0}, {-25, 25, 0}, {0, 0, -15}};
}

std::vector<Eigen::Vector3d> ToS(const std::vector<Eigen::Vector3d>& p_K, double sigma,
                                 std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::vector<Eigen::Vector3d> p_S;
  for (const auto& p : p_K) {
    p_S.push_back(kX_KS.inverse() * p + sigma * Eigen::Vector3d{g(rng), g(rng), g(rng)});
  }
  return p_S;
}

double RotationError(const geometry::RigidTransform& a, const geometry::RigidTransform& b) {
  return Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle();
}

TEST(FiducialRegistration, ExactFiducialsRecoverThePoseAndTheDeviations) {
  const auto fid = RegisterFiducials(FiducialsK(), ToS(FiducialsK(), 0, 1), "plan.csv", "scan.csv");
  EXPECT_LT(fid.fre_mm, 1e-9);
  EXPECT_LT(RotationError(fid.X_KS, kX_KS), 1e-11);
  EXPECT_LT((fid.X_KS.translation() - kX_KS.translation()).norm(), 1e-9);
  // The deviations are the offsets put in, to rounding.
  const geometry::TriangleMesh mesh = geometry::LoadMesh(kCuboid).mesh;
  const SignedSurfaceDistance surface(mesh, kCuboid);
  const Scan scan = MakeScan(3000, 0, 2);
  Eigen::Matrix3Xd p_K(3, scan.p_S.cols());
  for (Eigen::Index i = 0; i < p_K.cols(); ++i)
    p_K.col(i) = fid.X_KS * Eigen::Vector3d(scan.p_S.col(i));
  const auto r = ComputeSurfaceDeviation(surface, ClassifyFaceRegions(mesh), p_K, {}, "scan.csv");
  for (std::size_t i = 0; i < scan.offset.size(); ++i) {
    ASSERT_NEAR(r.deviations_mm[i], scan.offset[i], 1e-9) << i;
  }
  EXPECT_NEAR(r.overall.min_mm, -0.3, 1e-9);
  EXPECT_NEAR(r.overall.max_mm, 0.4, 1e-9);
  EXPECT_NEAR(r.regions.at("walls").rms_mm, 0, 1e-9);
}

TEST(FiducialRegistration, NoisyFiducialsGiveTheirFre) {
  const auto fid =
      RegisterFiducials(FiducialsK(), ToS(FiducialsK(), 0.05, 3), "plan.csv", "scan.csv");
  EXPECT_GT(fid.fre_mm, 0.005);
  EXPECT_LT(fid.fre_mm, 0.2);
  EXPECT_LT((fid.X_KS.translation() - kX_KS.translation()).norm(), 0.5);
}

TEST(FiducialRegistration, BadFiducialsNameTheFiles) {
  auto expect_error = [](const std::vector<Eigen::Vector3d>& k,
                         const std::vector<Eigen::Vector3d>& s, const std::string& what,
                         const std::string& file) {
    const std::string e = ErrorOf([&] { RegisterFiducials(k, s, "plan.csv", "scan.csv"); });
    EXPECT_THAT(e, HasSubstr(what));
    EXPECT_THAT(e, HasSubstr(file));
  };
  auto k = FiducialsK();
  auto s = ToS(k, 0, 1);
  expect_error(k, {s.begin(), s.end() - 1}, "has 5 points but scan.csv has 4", "plan.csv");
  expect_error({k.begin(), k.begin() + 2}, {s.begin(), s.begin() + 2}, "at least 3", "scan.csv");
  const std::vector<Eigen::Vector3d> line{{0, 0, 0}, {10, 0, 0}, {20, 0, 0}, {30, 0, 0}};
  expect_error(line, {s.begin(), s.begin() + 4}, "collinear", "plan.csv");
  expect_error({k.begin(), k.begin() + 4}, ToS(line, 0, 1), "collinear", "scan.csv");
}

// x_mm,y_mm,z_mm with round-trip precision.
std::string FiducialCsv(const std::vector<Eigen::Vector3d>& p) {
  std::string text = "x_mm,y_mm,z_mm\n";
  char buf[128];
  for (const auto& q : p) {
    std::snprintf(buf, sizeof(buf), "%.17g,%.17g,%.17g\n", q.x(), q.y(), q.z());
    text += buf;
  }
  return text;
}

TEST(FiducialRegistration, FilesAreReadPlanFirstAndRegistered) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("atc_fiducial_files_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const fs::path plan = dir / "plan.csv", scan = dir / "scan.csv";
  WriteFileAtomically(plan, FiducialCsv(FiducialsK()));
  WriteFileAtomically(scan, FiducialCsv(ToS(FiducialsK(), 0, 1)));
  const auto fid = RegisterFiducialFiles(plan, scan);
  EXPECT_LT(fid.fre_mm, 1e-9);
  EXPECT_LT(RotationError(fid.X_KS, kX_KS), 1e-11);
  EXPECT_LT((fid.X_KS.translation() - kX_KS.translation()).norm(), 1e-9);
  EXPECT_EQ(fid.residuals_mm.size(), FiducialsK().size());
  // Both files missing: the plan's is read first, so its name is the error's.
  EXPECT_THAT(ErrorOf([&] { RegisterFiducialFiles(dir / "no_plan.csv", dir / "no_scan.csv"); }),
              HasSubstr("no_plan.csv"));
  // Counts differ: the message names both files.
  const std::vector<Eigen::Vector3d> p_S = ToS(FiducialsK(), 0, 1);
  WriteFileAtomically(scan, FiducialCsv({p_S.begin(), p_S.end() - 1}));
  const std::string e = ErrorOf([&] { RegisterFiducialFiles(plan, scan); });
  EXPECT_THAT(e, HasSubstr(plan.string()));
  EXPECT_THAT(e, HasSubstr(scan.string()));
  fs::remove_all(dir);
}

TEST(FiducialRegistration, TransformJsonIsTheMatrixRowMajor) {
  const Eigen::Matrix3d R = kX_KS.rotation();
  const Eigen::Vector3d p = kX_KS.translation();
  const auto a = TransformJson(kX_KS);
  auto at = [&](int k) { return a.at(static_cast<std::size_t>(k)).get<double>(); };
  ASSERT_TRUE(a.is_array());
  ASSERT_EQ(a.size(), 16u);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) EXPECT_EQ(at(4 * i + j), R(i, j)) << i << j;
    EXPECT_EQ(at(4 * i + 3), p(i)) << i;
  }
  for (int j = 0; j < 4; ++j) EXPECT_EQ(at(12 + j), j == 3 ? 1.0 : 0.0) << j;
}

TEST(IcpRegistration, RefinesAPerturbedPoseOnAnUnbiasedScan) {
  const geometry::TriangleMesh mesh = geometry::LoadMesh(kCuboid).mesh;
  const SignedSurfaceDistance surface(mesh, kCuboid);
  // The points of the offset patches are left out: ICP would (rightly) fit them too.
  Scan scan = MakeScan(4000, 0.01, 5);
  std::vector<bool> used;  // Every face.
  Eigen::Matrix3Xd clean(3, 0);
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < scan.p_S.cols(); ++i) {
    if (scan.offset[static_cast<std::size_t>(i)] == 0) keep.push_back(i);
  }
  clean.resize(3, static_cast<Eigen::Index>(keep.size()));
  for (std::size_t k = 0; k < keep.size(); ++k)
    clean.col(static_cast<Eigen::Index>(k)) = scan.p_S.col(keep[k]);
  const geometry::RigidTransform perturb(
      Eigen::AngleAxisd(0.01, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
      Eigen::Vector3d(0.3, -0.2, 0.25));
  const IcpResult r = RefineByIcp(surface, clean, perturb * kX_KS, used, {}, "scan.csv");
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_LT(RotationError(r.X_KS, kX_KS), 2e-4);
  // The pocket centre, mapped from S into K by the refined pose.
  const Eigen::Vector3d c_K(0, 0, -7.5);
  EXPECT_LT((r.X_KS * (kX_KS.inverse() * c_K) - c_K).norm(), 5e-3);
  // The RMS is the noise's normal component (sigma per axis, 0.01 mm).
  EXPECT_NEAR(r.rms_mm, 0.01, 0.002);
  EXPECT_EQ(r.points_used, keep.size());
}

TEST(IcpRegistration, AFloorAloneIsIllConditionedAndFewIterationsDoNotConverge) {
  const geometry::TriangleMesh mesh = geometry::LoadMesh(kCuboid).mesh;
  const FaceRegions regions = ClassifyFaceRegions(mesh);
  const SignedSurfaceDistance surface(mesh, kCuboid);
  const Scan scan = MakeScan(2000, 0.01, 6);
  std::vector<bool> floor(mesh.num_triangles());
  for (std::size_t f = 0; f < floor.size(); ++f) {
    floor[f] = regions.names[static_cast<std::size_t>(regions.face_region[f])] == "floor";
  }
  const IcpResult r = RefineByIcp(surface, scan.p_S, kX_KS, floor, {}, "scan.csv");
  EXPECT_FALSE(r.converged);
  EXPECT_THAT(r.message, HasSubstr("scan.csv"));
  EXPECT_THAT(r.message, HasSubstr("ill-conditioned"));
  IcpOptions one;
  one.max_iterations = 1;
  const geometry::RigidTransform off = geometry::RigidTransform::Translation({0.5, 0.5, 0.5});
  const IcpResult s = RefineByIcp(surface, scan.p_S, off * kX_KS, {}, one, "scan.csv");
  EXPECT_FALSE(s.converged);
  EXPECT_THAT(s.message, HasSubstr("did not converge"));
  // Far off: too few points within the distance.
  const geometry::RigidTransform far = geometry::RigidTransform::Translation({0, 0, 100});
  const IcpResult t = RefineByIcp(surface, scan.p_S, far * kX_KS, {}, {}, "scan.csv");
  EXPECT_FALSE(t.converged);
  EXPECT_THAT(t.message, HasSubstr("too far off"));
}

}  // namespace
}  // namespace atc::eval::registration
