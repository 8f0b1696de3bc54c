// The recorded surface of a plan ("type": "surface"): points sampled on a
// known sphere cap and plane are triangulated into a patch whose vertices
// are the points, whose area is the analytic one and whose triangles all
// face the declared side; degenerate points give errors naming the surface.
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/file_io.h"
#include "atc/datasets/plan.h"

#include "utils/cli_runner.h"
#include "utils/error_of.h"
#include "utils/points_csv.h"

namespace atc::datasets {
namespace {

namespace fs = std::filesystem;
using ::atc::testing::ErrorOf;
using ::atc::testing::PointsCsv;
using ::testing::HasSubstr;
using Points = std::vector<Eigen::Vector3d>;

// Rings of points on the cap of the sphere (centre c, radius r) about +z up
// to polar angle `polar_deg`, the last ring on the rim, about `spacing_mm`
// apart along and across the rings, each ring turned by a random phase.
Points OnCap(const Eigen::Vector3d& c, double r, double polar_deg, double spacing_mm) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> phase(0, 2 * M_PI);
  const double a = polar_deg * M_PI / 180;
  const int rings = static_cast<int>(std::ceil(r * a / spacing_mm));
  Points pts{c + Eigen::Vector3d(0, 0, r)};
  for (int i = 1; i <= rings; ++i) {
    const double polar = a * i / rings;
    const int n = static_cast<int>(std::ceil(2 * M_PI * r * std::sin(polar) / spacing_mm));
    const double p0 = phase(rng);
    for (int j = 0; j < n; ++j) {
      const double az = p0 + 2 * M_PI * j / n;
      pts.push_back(c + r * Eigen::Vector3d(std::sin(polar) * std::cos(az),
                                            std::sin(polar) * std::sin(az), std::cos(polar)));
    }
  }
  return pts;
}

// A jittered grid over [0, w] x [0, h] at z = z0 + noise; the border points
// stay on the rectangle's edges (jittered along them only).
Points OnRectangle(double w, double h, double z0, double spacing_mm, double sigma) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> jitter(-0.3 * spacing_mm, 0.3 * spacing_mm);
  std::normal_distribution<double> noise(0, sigma);
  const int nx = static_cast<int>(std::round(w / spacing_mm));
  const int ny = static_cast<int>(std::round(h / spacing_mm));
  Points pts;
  for (int i = 0; i <= nx; ++i) {
    for (int j = 0; j <= ny; ++j) {
      const bool corner = (i == 0 || i == nx) && (j == 0 || j == ny);
      const double dx = (i == 0 || i == nx || corner) ? 0.0 : jitter(rng);
      const double dy = (j == 0 || j == ny || corner) ? 0.0 : jitter(rng);
      pts.emplace_back(w * i / nx + dx, h * j / ny + dy, z0 + noise(rng));
    }
  }
  return pts;
}

class PlanSurfaceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = atc::testing::MakeTestScratchDir("atc-plan-surface");
    fs::create_directories(dir_ / "pts");
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A plan of one surface (extra JSON fields `fields`) fitted to `pts`.
  Plan Load(const Points& pts, const std::string& fields) {
    WriteFileAtomically(dir_ / "pts" / "patch.csv", PointsCsv(pts));
    WriteFileAtomically(dir_ / "plan.json",
                        R"({"name": "s", "title": "S", "frame": "K", "protected": "-",
          "meshes": {"constraint": "c"}, "primitives": [
          {"type": "surface", "name": "patch", "fit": {"points_csv": "pts/patch.csv"})" +
                            fields + "}]}");
    return LoadPlan(dir_ / "plan.json");
  }
  std::string ErrorOfLoad(const Points& pts, const std::string& fields) {
    return ErrorOf([&] { Load(pts, fields); });
  }

  fs::path dir_;
};

// Every vertex is one of the points (the reconstruction interpolates).
void ExpectVerticesArePoints(const geometry::TriangleMesh& mesh, const Points& pts) {
  for (const auto& v : mesh.vertices) {
    double nearest = 1e9;
    for (const auto& p : pts) nearest = std::min(nearest, (v - p).norm());
    ASSERT_EQ(nearest, 0.0) << v.transpose();
  }
}

TEST_F(PlanSurfaceTest, SphereCapIsCoveredAndFacesTheDeclaredSide) {
  const Eigen::Vector3d c(5, -3, 2);
  const double r = 30, polar_deg = 40;
  const Points pts = OnCap(c, r, polar_deg, 2.0);
  const double cap_area = 2 * M_PI * r * r * (1 - std::cos(polar_deg * M_PI / 180));
  for (double sign : {1.0, -1.0}) {
    const Plan plan = Load(pts, sign > 0 ? R"(, "normal": "+z")" : R"(, "normal": "-z")");
    const auto& mesh = plan.meshes[0].mesh;
    ExpectVerticesArePoints(mesh, pts);
    ASSERT_GT(mesh.faces.size(), pts.size());
    double area = 0;
    for (const auto& f : mesh.faces) {
      const Eigen::Vector3d a = mesh.vertices[f[0]], b = mesh.vertices[f[1]],
                            d = mesh.vertices[f[2]];
      const Eigen::Vector3d n = (b - a).cross(d - a);
      area += 0.5 * n.norm();
      // Outward (away from the centre) for +z, towards it for -z: every triangle.
      ASSERT_GT(sign * n.dot((a + b + d) / 3 - c), 0);
    }
    // Chords of a 30 mm sphere 2 mm long lose well under 1 % of the area.
    EXPECT_NEAR(area, cap_area, 0.03 * cap_area);
    ASSERT_EQ(plan.fits.size(), 1u);
    const PlanFit& fit = plan.fits[0];
    EXPECT_EQ(fit.type, "surface");
    EXPECT_EQ(fit.points, pts.size());
    EXPECT_EQ(fit.triangles, mesh.faces.size());
    EXPECT_NEAR(fit.area_mm2, area, 1e-6 * area);
    EXPECT_EQ(fit.unused_points, 0u);
    EXPECT_LT(fit.max_mm, 1e-9);
    EXPECT_GT(fit.boundary_edges, 0u);
    EXPECT_GT(fit.longest_edge_mm, 1.0);
    EXPECT_LT(fit.longest_edge_mm, 6.0);
    EXPECT_EQ(fit.points_mm.size(), pts.size());
    EXPECT_THAT(DescribeFit(fit), HasSubstr("surface 'patch' | `pts/patch.csv` | "));
  }
}

// "away_from": every triangle of the cap faces away from its centre, or,
// from a point far above the cap, down into it.
TEST_F(PlanSurfaceTest, AwayFromAPointOrientsEveryTriangle) {
  const Eigen::Vector3d c(5, -3, 2);
  const Points pts = OnCap(c, 30, 60, 3.0);
  for (const auto& [away, sign] : {std::pair{"[5, -3, 2]", 1.0}, std::pair{"[5, -3, 200]", -1.0},
                                   std::pair{"[5, -3, 2]", 1.0}, std::pair{"[5, -3, 200]", -1.0}}) {
    const Plan plan = Load(pts, R"(, "away_from": )" + std::string(away));
    const auto& mesh = plan.meshes[0].mesh;
    ASSERT_FALSE(mesh.faces.empty());
    for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
      const geometry::Triangle t = mesh.triangle(i);
      ASSERT_GT(sign * (t.b - t.a).cross(t.c - t.a).dot((t.a + t.b + t.c) / 3 - c), 0) << away;
    }
    EXPECT_GT(sign * plan.fits[0].direction.z(), 0.99);  // The mean normal.
  }
}

TEST_F(PlanSurfaceTest, NoisyPlaneIsCoveredAndFacesTheDeclaredSide) {
  // CGAL's own orientation of the facets is arbitrary (it varies with the
  // heap's layout), so both sides are asked for, twice.
  const Points pts = OnRectangle(40, 30, 4, 2.0, 0.05);
  for (double sign : {1.0, -1.0, 1.0, -1.0}) {
    const Plan plan =
        Load(pts, sign > 0 ? R"(, "normal": [0.2, 0.1, 1])" : R"(, "normal": [0.2, 0.1, -1])");
    const auto& mesh = plan.meshes[0].mesh;
    ExpectVerticesArePoints(mesh, pts);
    double area = 0;
    for (const auto& f : mesh.faces) {
      const Eigen::Vector3d n = (mesh.vertices[f[1]] - mesh.vertices[f[0]])
                                    .cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]);
      area += 0.5 * n.norm();
      ASSERT_GT(sign * n.z(), 0);
    }
    EXPECT_NEAR(area, 40.0 * 30.0, 0.03 * 40.0 * 30.0);
    EXPECT_EQ(plan.fits[0].unused_points, 0u);
  }
}

TEST_F(PlanSurfaceTest, TheTransformMovesThePatchAndItsPoints) {
  const Points pts = OnRectangle(10, 10, 0, 2.0, 0.0);
  const Plan plan = Load(pts, R"(, "normal": "+z", "transform": {"translation_mm": [0, 0, 5]})");
  for (const auto& v : plan.meshes[0].mesh.vertices) EXPECT_DOUBLE_EQ(v.z(), 5.0);
  for (const auto& q : plan.fits[0].points_mm) EXPECT_DOUBLE_EQ(q.z(), 5.0);
}

TEST_F(PlanSurfaceTest, MaxEdgeStopsThePatchAtAGap) {
  // Two 10 x 10 mm patches 8 mm apart: bridged without a bound, two
  // components with max_edge_mm = 4.
  Points pts = OnRectangle(10, 10, 0, 2.0, 0.0);
  for (const auto& p : OnRectangle(10, 10, 0, 2.0, 0.0))
    pts.push_back(p + Eigen::Vector3d(18, 0, 0));
  const Plan free = Load(pts, R"(, "normal": "+z")");
  EXPECT_EQ(geometry::AnalyzeMesh(free.meshes[0].mesh).components, 1u);
  EXPECT_GT(free.fits[0].longest_edge_mm, 8.0);
  const Plan bounded = Load(pts, R"(, "normal": "+z", "max_edge_mm": 4)");
  EXPECT_EQ(geometry::AnalyzeMesh(bounded.meshes[0].mesh).components, 2u);
  EXPECT_LE(bounded.fits[0].longest_edge_mm, 4.0);
  EXPECT_NEAR(bounded.fits[0].area_mm2, 200.0, 1e-6);
}

// The points the patch leaves out (a repeated reading, an outlier beyond
// max_edge_mm) are no vertex; the residuals are their distances to it.
TEST_F(PlanSurfaceTest, PointsLeftOutAreCountedAndTheirDistanceReported) {
  Points pts = OnRectangle(10, 10, 0, 2.0, 0.0);
  const std::size_t n = pts.size();
  pts.push_back(pts[7]);             // Read twice.
  pts.emplace_back(5.0, 5.0, 20.0);  // 20 mm above the patch's middle.
  const Plan plan = Load(pts, R"(, "normal": "+z", "max_edge_mm": 4)");
  const PlanFit& fit = plan.fits[0];
  EXPECT_EQ(plan.meshes[0].mesh.vertices.size(), n);
  EXPECT_EQ(fit.unused_points, 2u);
  EXPECT_NEAR(fit.max_mm, 20.0, 1e-9);
  EXPECT_NEAR(fit.rms_mm, 20.0 / std::sqrt(static_cast<double>(n + 2)), 1e-9);
  EXPECT_THAT(DescribeFit(fit), HasSubstr("2 point(s) off the patch"));
}

TEST_F(PlanSurfaceTest, DegenerateInputsNameTheSurfaceAndTheFile) {
  const auto expect = [&](const Points& pts, const std::string& fields, const std::string& what) {
    const std::string e = ErrorOfLoad(pts, fields);
    EXPECT_THAT(e, HasSubstr("plan.json: field 'primitives[0]")) << e;
    EXPECT_THAT(e, HasSubstr("(surface 'patch')")) << e;
    EXPECT_THAT(e, HasSubstr(what)) << e;
  };
  expect({{0, 0, 0}, {1, 0, 0}}, R"(, "normal": "+z")",
         "patch.csv: 2 point(s), a surface needs at least 3");
  expect({{0, 0, 0}, {1, 1, 1}, {3, 3, 3}, {-2, -2, -2}}, R"(, "normal": "+z")",
         "patch.csv: the points are collinear");
  expect({{1, 1, 1}, {1, 1, 1}, {1, 1, 1}}, R"(, "normal": "+z")", "the points coincide");
  const Points plane = OnRectangle(10, 10, 0, 2.0, 0.0);
  expect(plane, R"(, "normal": "+z", "max_edge_mm": 0.5)",
         "points produced no triangles (too sparse for max_edge_mm = 0.5)");
  expect(plane, R"(, "normal": [1, 0, 0.05])", "which side is free is ambiguous");
  expect(plane, "",
         "give exactly one of 'normal' (a direction into the free side) and 'away_from'");
  expect(plane, R"(, "normal": "+z", "away_from": [0, 0, -1])", "give exactly one of 'normal'");
  expect(plane, R"(, "away_from": [5, 5, 0.1])", "which side is free is ambiguous");
  const std::string e = ErrorOf([&] {
    WriteFileAtomically(dir_ / "plan.json", R"({"name": "s", "title": "S", "frame": "K",
        "protected": "-", "meshes": {"c": "c"}, "primitives": [
        {"type": "surface", "normal": "+z"}]})");
    LoadPlan(dir_ / "plan.json");
  });
  EXPECT_THAT(e, HasSubstr("missing field 'primitives[0].fit' (a surface is recorded"));
}

TEST_F(PlanSurfaceTest, TheReadmeSaysWhatTheResidualsOfASurfaceAre) {
  const Plan plan = Load(OnRectangle(10, 10, 0, 2.0, 0.0), R"(, "normal": "+z")");
  const std::string readme = PlanReadme(plan, "plan.json");
  EXPECT_THAT(readme, HasSubstr("A recorded surface interpolates its points"));
  EXPECT_THAT(readme, HasSubstr(" triangles, area 100.0 mm^2, longest edge "));
  EXPECT_THAT(readme, HasSubstr("0 point(s) off the patch, facing 0.000000, 0.000000, 1.000000"));
}

}  // namespace
}  // namespace atc::datasets
