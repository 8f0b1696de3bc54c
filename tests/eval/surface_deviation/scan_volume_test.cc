// Overcut and undercut volumes of scan meshes against the shipped plan
// meshes, with closed-form oracles: a pocket floor milled 0.2 mm too deep
// (area x 0.2 mm), a tilted floor (an affine integral), a spherical-cap dent
// in a plane, and a bowl milled 0.2 mm too wide (a spherical shell, to the
// documented first-order accuracy over a curved nominal).
#include "atc/eval/scan_volume.h"

#include <cmath>
#include <numbers>
#include <string>
#include <utility>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/geometry/primitives.h"
#include "atc/geometry/rigid_transform.h"
#include "atc/geometry/triangle_mesh.h"

#include "utils/error_of.h"

namespace atc::eval {
namespace {

using ::testing::HasSubstr;

const char* kCuboid = "datasets/geometries/cuboid_pocket/cad.ply";

SignedSurfaceDistance Load(const char* path) {
  return SignedSurfaceDistance(geometry::LoadMesh(path).mesh, path);
}

// The scan of a floor: a height field over [x0, x1] x [y0, y1] in cells that
// do not line up with the plan's faces (so triangles straddle them).
geometry::TriangleMesh Floor(double x0, double x1, double y0, double y1, int n,
                             const std::function<double(double, double)>& z) {
  return geometry::MakeHeightField(x0, x1, y0, y1, n, z);
}

void Flip(geometry::TriangleMesh* m) {
  for (auto& f : m->faces) std::swap(f[1], f[2]);
}

using ::atc::testing::ErrorOf;

TEST(ScanVolumeTest, FloorMilledTooDeepGivesAreaTimesDepth) {
  const SignedSurfaceDistance plan = Load(kCuboid);
  // 24 x 24 mm of the floor (z = -15), scanned 0.2 mm too deep, 3 mm from the walls.
  const auto scan = Floor(-12, 12, -12, 12, 37, [](double, double) { return -15.2; });
  const ScanVolumeResult v = ComputeScanVolumes(plan, scan, {}, "deep.ply");
  EXPECT_NEAR(v.overcut_volume_mm3, 24.0 * 24.0 * 0.2, 1e-9);
  EXPECT_EQ(v.undercut_volume_mm3, 0.0);
  EXPECT_NEAR(v.area_mm2, 576.0, 1e-9);
  EXPECT_NEAR(v.projected_area_mm2, 576.0, 1e-9);
  EXPECT_EQ(v.approximated_area_mm2, 0.0);  // Every triangle over the floor plane: exact.
  // The scan's orientation does not matter, only the plan's.
  geometry::TriangleMesh flipped = scan;
  Flip(&flipped);
  EXPECT_NEAR(ComputeScanVolumes(plan, flipped, {}, "deep.ply").overcut_volume_mm3, 115.2, 1e-9);
}

TEST(ScanVolumeTest, TiltedFloorSplitsAtItsZeroLine) {
  const SignedSurfaceDistance plan = Load(kCuboid);
  // d = 0.02 x over [-10, 10] x [-5, 5]: 10 mm^3 each side of x = 0, whose
  // zero line crosses the scan's triangles (odd cell count).
  const auto scan = Floor(-10, 10, -5, 5, 7, [](double x, double) { return -15 + 0.02 * x; });
  const ScanVolumeResult v = ComputeScanVolumes(plan, scan, {}, "tilted.ply");
  EXPECT_NEAR(v.undercut_volume_mm3, 10.0, 1e-9);
  EXPECT_NEAR(v.overcut_volume_mm3, 10.0, 1e-9);
  // The scan is longer than its projection by 1 / cos: the volume is per plan area.
  EXPECT_NEAR(v.area_mm2, 200.0 * std::sqrt(1 + 0.02 * 0.02), 1e-9);
  EXPECT_NEAR(v.projected_area_mm2, 200.0, 1e-9);
  // Wholly above: d = 0.1 + 0.01 x > 0 gives 0.1 x 200 mm^2.
  const auto raised =
      Floor(-10, 10, -5, 5, 7, [](double x, double) { return -15 + 0.1 + 0.01 * x; });
  const ScanVolumeResult r = ComputeScanVolumes(plan, raised, {}, "raised.ply");
  EXPECT_NEAR(r.undercut_volume_mm3, 20.0, 1e-9);
  EXPECT_EQ(r.overcut_volume_mm3, 0.0);
}

TEST(ScanVolumeTest, SphericalDentInTheFloorGivesTheCapVolume) {
  const SignedSurfaceDistance plan = Load(kCuboid);
  // A ball of radius rho = 5 pressed h = 0.5 mm into the floor: cap radius
  // a = sqrt(2 rho h - h^2) = 2.18 mm, volume pi h^2 (3 rho - h) / 3.
  const double rho = 5.0, h = 0.5, a = std::sqrt(2 * rho * h - h * h);
  const auto dent = [&](double x, double y) {
    const double r2 = x * x + y * y;
    return r2 < a * a ? -15.0 + (rho - h) - std::sqrt(rho * rho - r2) : -15.0;
  };
  const auto scan = Floor(-4, 4, -4, 4, 400, dent);
  const ScanVolumeResult v = ComputeScanVolumes(plan, scan, {}, "dent.ply");
  const double cap = std::numbers::pi * h * h * (3 * rho - h) / 3.0;
  // The scan is the dent's piecewise-linear interpolant on 0.02 mm cells:
  // inside the cap |z''| <= rho^2 / (rho^2 - a^2)^1.5 = 0.27 / mm, an
  // interpolation error <= 0.27 x 0.02^2 / 2 mm over 15 mm^2 (8e-4 mm^3); the
  // ~690 cells on the rim's kink err by at most slope 0.48 x 0.02 mm over
  // 4e-4 mm^2 each (2.7e-3 mm^3).
  EXPECT_NEAR(v.overcut_volume_mm3, cap, 3.5e-3);
  EXPECT_EQ(v.undercut_volume_mm3, 0.0);
}

TEST(ScanVolumeTest, BowlMilledTooWideGivesTheShellToFirstOrder) {
  const double R = 15.0, delta = 0.2, theta = 60.0 * std::numbers::pi / 180.0;
  // A finely tessellated plan bowl, normals toward the centre (the free side).
  geometry::TriangleMesh bowl =
      geometry::MakeSphereCap({0, 0, 0}, R, std::numbers::pi / 2, 96, 384, true);
  if (SignedSurfaceDistance(bowl, "bowl").Query({0, 0, -R + 1}).signed_distance_mm < 0) {
    Flip(&bowl);
  }
  // Its faces lie inside the sphere by up to `sag` (chord sag), which the
  // volumes measured against the mesh include.
  double sag = 0.0;
  for (std::size_t f = 0; f < bowl.num_triangles(); ++f) {
    const geometry::Triangle t = bowl.triangle(f);
    const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a).normalized();
    sag = std::max(sag, R - std::abs(n.dot(t.a)));
  }
  ASSERT_LT(sag, 0.002);
  const SignedSurfaceDistance plan(bowl, "bowl");
  // Scans of the bowl up to 60 degrees from the pole, 0.2 mm outside (overcut)
  // and 0.2 mm inside (undercut) the plan's sphere.
  const auto shell = [&](double r) {
    return 2.0 / 3.0 * std::numbers::pi * (1 - std::cos(theta)) * std::abs(r * r * r - R * R * R);
  };
  const auto wide = geometry::MakeSphereCap({0, 0, 0}, R + delta, theta, 48, 192, true);
  const auto narrow = geometry::MakeSphereCap({0, 0, 0}, R - delta, theta, 48, 192, true);
  ScanVolumeOptions o;
  o.max_subdivision = 2;  // Most scan triangles straddle creases of the finer plan.
  const ScanVolumeResult w = ComputeScanVolumes(plan, wide, o, "wide.ply");
  const ScanVolumeResult n = ComputeScanVolumes(plan, narrow, o, "narrow.ply");
  EXPECT_EQ(w.undercut_volume_mm3, 0.0);
  EXPECT_EQ(n.overcut_volume_mm3, 0.0);
  // The file comment's limit over a curved nominal: a relative error of order
  // delta / R (1.3 %; 1.2 times that allowed), plus the chord sag over the
  // area, plus the scan's own chord sag (its cells are 1.25 x 1.875 degrees,
  // so no point of a triangle is farther than half the 2.25 degree diagonal
  // from a corner).
  const double scan_sag = (R + delta) * (1 - std::cos(1.125 * std::numbers::pi / 180.0));
  for (const auto& [v, r] :
       {std::pair{w.overcut_volume_mm3, R + delta}, std::pair{n.undercut_volume_mm3, R - delta}}) {
    SCOPED_TRACE(r);
    EXPECT_NEAR(v, shell(r), 1.2 * delta / R * shell(r) + (sag + scan_sag) * w.projected_area_mm2);
  }
}

TEST(ScanVolumeTest, OutlierTrianglesAreExcludedAndReported) {
  const SignedSurfaceDistance plan = Load(kCuboid);
  geometry::TriangleMesh scan = Floor(-12, 12, -12, 12, 12, [](double, double) { return -15.2; });
  // A patch of fixture 5 mm above the floor.
  scan.Append(Floor(-2, 2, -2, 2, 2, [](double, double) { return -10.0; }));
  const ScanVolumeResult v = ComputeScanVolumes(plan, scan, {}, "fixture.ply");
  EXPECT_NEAR(v.overcut_volume_mm3, 115.2, 1e-9);
  EXPECT_EQ(v.excluded_triangles, 8u);
  EXPECT_NEAR(v.excluded_area_mm2, 16.0, 1e-9);
}

TEST(ScanVolumeTest, BadScansAreErrorsNamingTheFile) {
  const SignedSurfaceDistance plan = Load(kCuboid);
  EXPECT_THAT(ErrorOf([&] { ComputeScanVolumes(plan, {}, {}, "empty.ply"); }),
              HasSubstr("empty.ply: the scan mesh has no triangles"));
  geometry::TriangleMesh fin;  // Three triangles on one edge.
  fin.vertices = {{0, 0, -15}, {1, 0, -15}, {0, 1, -15}, {0, -1, -15}, {0, 0, -14}};
  fin.faces = {{0, 1, 2}, {0, 3, 1}, {0, 1, 4}};
  EXPECT_THAT(ErrorOf([&] { ComputeScanVolumes(plan, fin, {}, "fin.ply"); }),
              AllOf(HasSubstr("fin.ply"), HasSubstr("non-manifold")));
  // A scan in metres read as millimetres: every triangle is far from the plan.
  geometry::TriangleMesh metres =
      Floor(-0.012, 0.012, -0.012, 0.012, 4, [](double, double) { return -0.0152; });
  EXPECT_THAT(ErrorOf([&] { ComputeScanVolumes(plan, metres, {}, "metres.ply"); }),
              AllOf(HasSubstr("metres.ply"), HasSubstr("units")));
  ScanVolumeOptions o;
  o.max_distance_mm = 0.0;
  EXPECT_THAT(ErrorOf([&] { o.Validate(); }), HasSubstr("max_distance_mm"));
}

TEST(ScanVolumeTest, ScanMeshUnitsOffBy1000AreAnErrorNamingBothFiles) {
  const geometry::TriangleMesh plan = geometry::LoadMesh(kCuboid).mesh;  // Diagonal 45 mm.
  const auto floor_mm = Floor(-12, 12, -12, 12, 4, [](double, double) { return -15.2; });
  geometry::TriangleMesh floor_m = floor_mm, floor_um = floor_mm;
  for (auto& v : floor_m.vertices) v *= 1e-3;  // Metres read as mm.
  for (auto& v : floor_um.vertices) v *= 1e3;  // Millimetres read as metres (scaled by 1000).
  // A scan of part of the plan (diagonal 34 / 45) passes, in either frame.
  EXPECT_EQ(ErrorOf([&] { CheckScanMeshUnits(floor_mm, "mm.ply", plan, "plan.ply"); }), "no error");
  geometry::TriangleMesh moved = floor_mm;
  moved.Transform(geometry::RigidTransform::Translation({0, 0, 300}));
  EXPECT_EQ(ErrorOf([&] { CheckScanMeshUnits(moved, "mm.ply", plan, "plan.ply"); }), "no error");
  for (const auto& scan_and_name : {std::pair{floor_m, "m.ply"}, std::pair{floor_um, "um.ply"}}) {
    // Named copies: clang 14 cannot capture structured bindings in a lambda.
    const geometry::TriangleMesh& scan = scan_and_name.first;
    const std::string name = scan_and_name.second;
    SCOPED_TRACE(name);
    EXPECT_THAT(ErrorOf([&] { CheckScanMeshUnits(scan, name, plan, "plan.ply"); }),
                AllOf(HasSubstr(name + ": the scan mesh spans"), HasSubstr("but plan.ply spans"),
                      HasSubstr("units off by 1000?"), HasSubstr("--unit says the scan's unit")));
  }
  // The bound: the plan itself scaled by 99 or 1/99 passes, by 101 or 1/101 is refused.
  const auto scaled = [&](double k) {
    geometry::TriangleMesh m = plan;
    for (auto& v : m.vertices) v *= k;
    return ErrorOf([&] { CheckScanMeshUnits(m, "scaled.ply", plan, "plan.ply"); });
  };
  EXPECT_EQ(scaled(99.0), "no error");
  EXPECT_EQ(scaled(1.0 / 99.0), "no error");
  EXPECT_THAT(scaled(101.0), HasSubstr("(ratio 101)"));
  EXPECT_THAT(scaled(1.0 / 101.0), HasSubstr("units off by 1000?"));
}

}  // namespace
}  // namespace atc::eval
