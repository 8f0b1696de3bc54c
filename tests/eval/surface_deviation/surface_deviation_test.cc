// Signed point-to-mesh deviation against analytic oracles: the shipped
// cuboid pocket (the signed distance of an open box, exact) and half sphere
// (R - |p|, up to the tessellation's chord sag), plus the region rule,
// outliers, boxes and the summary statistics.
#include "atc/eval/surface_deviation.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/geometry/triangle_mesh.h"

#include "utils/error_of.h"

namespace atc::eval {
namespace {

using ::testing::HasSubstr;

const char* kCuboid = "datasets/geometries/cuboid_pocket/cad.ply";
const char* kCuboidConstraint = "datasets/geometries/cuboid_pocket/constraint.ply";
const char* kSphere = "datasets/geometries/half_sphere/cad.ply";

SignedSurfaceDistance Load(const char* path) {
  return SignedSurfaceDistance(geometry::LoadMesh(path).mesh, path);
}

// Signed distance to the pocket [-15, 15]^2 x [-15, 0] without its top, for
// z <= 0: inside the pocket (free) the nearest face plane, outside (material)
// minus the distance to the solid box.
double CuboidOracle(const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = p - Eigen::Vector3d(0, 0, -7.5);
  const Eigen::Vector3d h(15, 15, 7.5);
  const Eigen::Vector3d e = q.cwiseAbs() - h;
  if ((e.array() < 0).all()) {
    return std::min({p.z() + 15, 15 - std::abs(p.x()), 15 - std::abs(p.y())});
  }
  return -e.cwiseMax(0.0).norm();
}

TEST(SurfaceDeviation, CuboidMatchesTheAnalyticSignedDistanceEverywhere) {
  const SignedSurfaceDistance s = Load(kCuboid);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uxy(-22, 22), uz(-22, 0);
  int inside = 0, edge_or_corner = 0;
  for (int i = 0; i < 4000; ++i) {
    const Eigen::Vector3d p{uxy(rng), uxy(rng), uz(rng)};
    const double want = CuboidOracle(p);
    const SurfaceQuery q = s.Query(p);
    ASSERT_NEAR(q.signed_distance_mm, want, 1e-9) << p.transpose();
    EXPECT_NEAR((p - q.closest_K).norm(), std::abs(want), 1e-9);
    inside += want > 0 ? 1 : 0;
    // Outside beyond two faces at once: the closest point is an edge or corner.
    const Eigen::Vector3d e =
        (p - Eigen::Vector3d(0, 0, -7.5)).cwiseAbs() - Eigen::Vector3d(15, 15, 7.5);
    edge_or_corner += (e.array() > 0).count() >= 2 ? 1 : 0;
  }
  EXPECT_GT(inside, 500);
  EXPECT_GT(edge_or_corner, 500);  // The pseudo-normals are exercised.
}

TEST(SurfaceDeviation, ShippedMeshesPointToTheFreeSide) {
  for (const char* path : {kCuboid, kCuboidConstraint}) {
    const SignedSurfaceDistance s = Load(path);
    EXPECT_GT(s.Query({0, 0, -10}).signed_distance_mm, 0) << path;  // In the pocket.
    EXPECT_LT(s.Query({0, 0, -16}).signed_distance_mm, 0) << path;  // Below the floor.
    EXPECT_LT(s.Query({16, 0, -5}).signed_distance_mm, 0) << path;  // Behind a wall.
  }
  const SignedSurfaceDistance c = Load(kCuboidConstraint);
  EXPECT_NEAR(c.Query({25, 25, 1}).signed_distance_mm, 1, 1e-12);    // Above the block top.
  EXPECT_NEAR(c.Query({25, 25, -1}).signed_distance_mm, -1, 1e-12);  // In the block.
}

// Chord sag of a facet whose corners lie on the sphere: its plane is at
// sqrt(R^2 - rc^2) from the centre (rc the circumradius), the deepest a facet
// point can be below the sphere.
double MaxSag(const geometry::TriangleMesh& mesh, double R) {
  double sag = 0;
  for (std::size_t f = 0; f < mesh.num_triangles(); ++f) {
    const geometry::Triangle t = mesh.triangle(f);
    const double a = (t.b - t.c).norm(), b = (t.a - t.c).norm(), c = (t.a - t.b).norm();
    const double rc = a * b * c / (2 * (t.b - t.a).cross(t.c - t.a).norm());
    sag = std::max(sag, R - std::sqrt(std::max(0.0, R * R - rc * rc)));
  }
  return sag;
}

TEST(SurfaceDeviation, HalfSphereMatchesRMinusRadiusUpToTheChordSag) {
  const geometry::TriangleMesh mesh = geometry::LoadMesh(kSphere).mesh;
  for (const auto& v : mesh.vertices) ASSERT_NEAR(v.norm(), 15, 1e-9);
  const double sag = MaxSag(mesh, 15);
  ASSERT_LT(sag, 0.05);
  const SignedSurfaceDistance s(mesh, kSphere);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> ur(13, 17);
  for (int i = 0; i < 2000; ++i) {
    Eigen::Vector3d u{g(rng), g(rng), -std::abs(g(rng))};
    u.normalize();
    if (u.z() > -0.2) continue;  // Away from the rim.
    const double r = ur(rng);
    const Eigen::Vector3d p = r * u;
    // Facets lie inside the sphere by at most the sag.
    ASSERT_NEAR(s.Query(p).signed_distance_mm, 15 - r, sag + 1e-9) << p.transpose();
    if (std::abs(15 - r) > sag) {
      EXPECT_EQ(s.Query(p).signed_distance_mm > 0, r < 15);
    }
  }
}

TEST(SurfaceDeviation, RegionsFromFaceNormals) {
  const auto names = [](const char* path) {
    const FaceRegions r = ClassifyFaceRegions(geometry::LoadMesh(path).mesh);
    std::vector<std::string> n = r.names;
    std::sort(n.begin(), n.end());
    return n;
  };
  EXPECT_EQ(names(kCuboid), (std::vector<std::string>{"floor", "walls"}));
  EXPECT_EQ(names(kCuboidConstraint), (std::vector<std::string>{"floor", "top", "walls"}));
  const geometry::TriangleMesh sphere = geometry::LoadMesh(kSphere).mesh;
  const FaceRegions r = ClassifyFaceRegions(sphere);
  std::size_t bowl = 0;
  for (int label : r.face_region) bowl += r.names[static_cast<std::size_t>(label)] == "bowl";
  EXPECT_GT(static_cast<double>(bowl), 0.95 * static_cast<double>(sphere.num_triangles()));
  // The floor of the cuboid is exactly the faces at z = -15.
  const geometry::TriangleMesh cuboid = geometry::LoadMesh(kCuboid).mesh;
  const FaceRegions c = ClassifyFaceRegions(cuboid);
  for (std::size_t f = 0; f < cuboid.num_triangles(); ++f) {
    const geometry::Triangle t = cuboid.triangle(f);
    const bool at_floor = t.a.z() == -15 && t.b.z() == -15 && t.c.z() == -15;
    EXPECT_EQ(c.names[static_cast<std::size_t>(c.face_region[f])] == "floor", at_floor) << f;
  }
}

TEST(SurfaceDeviation, SummaryStatisticsOfAKnownSet) {
  std::vector<double> d;
  for (int i = 0; i <= 100; ++i) d.push_back(i - 30.0);  // -30 .. 70.
  const DeviationSummary s = SummarizeDeviations(d);
  EXPECT_EQ(s.n, 101u);
  EXPECT_DOUBLE_EQ(s.mean_mm, 20.0);
  EXPECT_DOUBLE_EQ(s.min_mm, -30.0);
  EXPECT_DOUBLE_EQ(s.max_mm, 70.0);
  EXPECT_DOUBLE_EQ(s.p05_mm, -25.0);
  EXPECT_DOUBLE_EQ(s.p95_mm, 65.0);
  EXPECT_DOUBLE_EQ(s.overcut_max_mm, 30.0);
  EXPECT_DOUBLE_EQ(s.undercut_max_mm, 70.0);
  EXPECT_DOUBLE_EQ(s.overcut_fraction, 30.0 / 101.0);
  double sum2 = 0;
  for (double x : d) sum2 += x * x;
  EXPECT_DOUBLE_EQ(s.rms_mm, std::sqrt(sum2 / 101.0));
  // No overcut: the overcut depth is 0, not a negative number.
  const std::vector<double> pos{0.1, 0.2};
  EXPECT_EQ(SummarizeDeviations(pos).overcut_max_mm, 0.0);
  EXPECT_THROW(SummarizeDeviations(std::vector<double>{}), Error);
  EXPECT_THROW(SummarizeDeviations(std::vector<double>{1, NAN}), Error);
}

// Floor points at known offsets, a few far outliers, and a box region.
TEST(SurfaceDeviation, OutliersAreCountedAndExcludedAndRegionsSplit) {
  const geometry::TriangleMesh mesh = geometry::LoadMesh(kCuboid).mesh;
  const FaceRegions regions = ClassifyFaceRegions(mesh);
  const SignedSurfaceDistance s(mesh, kCuboid);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 10; ++i) pts.emplace_back(-10 + i, 0, -15 - 0.3);   // Overcut on the floor.
  for (int i = 0; i < 10; ++i) pts.emplace_back(-15 + 0.2, -10 + i, -7);  // Undercut at a wall.
  for (int i = 0; i < 3; ++i) pts.emplace_back(0, i, -15 + 5.0);          // Outliers (5 mm).
  Eigen::Matrix3Xd p(3, static_cast<Eigen::Index>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) p.col(static_cast<Eigen::Index>(i)) = pts[i];
  SurfaceDeviationOptions o;
  o.boxes.push_back({"left", Eigen::Vector3d(-20, -20, -20), Eigen::Vector3d(-12, 20, 0)});
  o.boxes.push_back({"nowhere", Eigen::Vector3d(50, 50, 50), Eigen::Vector3d(60, 60, 60)});
  const SurfaceDeviationResult r = ComputeSurfaceDeviation(s, regions, p, o, "scan.csv");
  EXPECT_EQ(r.outliers, 3u);
  EXPECT_EQ(r.overall.n, 20u);
  EXPECT_NEAR(r.overall.min_mm, -0.3, 1e-12);
  EXPECT_NEAR(r.overall.max_mm, 0.2, 1e-12);
  EXPECT_DOUBLE_EQ(r.overall.overcut_fraction, 0.5);
  ASSERT_EQ(r.regions.count("floor"), 1u);
  ASSERT_EQ(r.regions.count("walls"), 1u);
  EXPECT_EQ(r.regions.at("floor").n, 10u);
  EXPECT_NEAR(r.regions.at("floor").mean_mm, -0.3, 1e-12);
  EXPECT_NEAR(r.regions.at("walls").mean_mm, 0.2, 1e-12);
  EXPECT_EQ(r.regions.at("left").n, 10u);  // The wall points only (floor points have x >= -10).
  EXPECT_THAT(r.empty_regions, ::testing::ElementsAre("nowhere"));
  // A box may not reuse a plan region's name.
  SurfaceDeviationOptions clash;
  clash.boxes.push_back({"floor", Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 1)});
  EXPECT_THROW(ComputeSurfaceDeviation(s, regions, p, clash, "scan.csv"), Error);
  // Every point an outlier is an error naming the cloud.
  o.max_distance_mm = 0.1;
  EXPECT_THAT(
      ::atc::testing::ErrorOf([&] { ComputeSurfaceDeviation(s, regions, p, o, "scan.csv"); }),
      HasSubstr("scan.csv"));
}

}  // namespace
}  // namespace atc::eval
