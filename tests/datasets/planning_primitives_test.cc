#include "atc/datasets/planning_primitives.h"

#include <cmath>
#include <limits>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/test_meshes.h"

namespace atc::datasets {
namespace {

using geometry::AnalyzeMesh;
using geometry::TriangleMesh;

Eigen::Vector3d FaceNormal(const TriangleMesh& m, std::size_t i) {
  const auto t = m.triangle(i);
  return (t.b - t.a).cross(t.c - t.a);
}

// Signed volume by the divergence theorem: positive when a closed surface faces outward.
double SignedVolume(const TriangleMesh& m) {
  double v = 0;
  for (std::size_t i = 0; i < m.num_triangles(); ++i) {
    const auto t = m.triangle(i);
    v += t.a.dot(t.b.cross(t.c)) / 6.0;
  }
  return v;
}

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

TEST(PlanningPrimitivesTest, AnyPerpendicularIsUnitAndOrthogonal) {
  auto rng = testing::MakeRng(1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d direction = testing::RandomUnitVector(rng);
    const Eigen::Vector3d d = direction * Uniform(rng, 0.01, 100);
    const Eigen::Vector3d u = AnyPerpendicular(d);
    EXPECT_NEAR(u.norm(), 1.0, 1e-12);
    EXPECT_NEAR(u.dot(d.normalized()), 0.0, 1e-12);
  }
  EXPECT_TRUE(testing::CompareMatrices(AnyPerpendicular({0, 0, 1}), Eigen::Vector3d(1, 0, 0), 0));
  EXPECT_TRUE(testing::CompareMatrices(AnyPerpendicular({0, 0, -1}), Eigen::Vector3d(1, 0, 0), 0));
  EXPECT_THROW(AnyPerpendicular(Eigen::Vector3d::Zero()), std::exception);
}

TEST(PlanningPrimitivesTest, BoxSurfacesAreClosedOrientedAndOpenWhereAsked) {
  auto rng = testing::MakeRng(2);
  for (int round = 0; round < 40; ++round) {
    const Eigen::Vector3d lo{Uniform(rng, -20, 0), Uniform(rng, -20, 0), Uniform(rng, -20, 0)};
    const Eigen::Vector3d hi =
        lo + Eigen::Vector3d{Uniform(rng, 0.5, 30), Uniform(rng, 0.5, 30), Uniform(rng, 0.5, 30)};
    const int cells = std::uniform_int_distribution<int>(1, 7)(rng);
    const Eigen::Vector3d size = hi - lo;
    const double area = 2 * (size.x() * size.y() + size.y() * size.z() + size.x() * size.z());
    for (Facing facing : {Facing::kOutward, Facing::kInward}) {
      const TriangleMesh closed = MakeBoxSurface(lo, hi, cells, 0, facing);
      const auto s = AnalyzeMesh(closed);
      EXPECT_EQ(s.triangles, 12u * cells * cells);
      EXPECT_EQ(s.boundary_edges, 0u);
      EXPECT_EQ(s.non_manifold_edges, 0u);
      EXPECT_EQ(s.components, 1u);
      EXPECT_NEAR(s.area_mm2, area, 1e-9 * area);
      const double volume = size.prod();
      EXPECT_NEAR(SignedVolume(closed), facing == Facing::kOutward ? volume : -volume,
                  1e-9 * volume);
    }
    // Open faces: the missing faces' area is gone and each leaves a rim.
    const unsigned open = std::uniform_int_distribution<unsigned>(1, 62)(rng);
    const TriangleMesh box = MakeBoxSurface(lo, hi, cells, open, Facing::kInward);
    double expected = 0;
    const Eigen::Vector3d centre = 0.5 * (lo + hi);
    for (int axis = 0; axis < 3; ++axis) {
      for (int side = 0; side < 2; ++side) {
        if (open & (1u << (2 * axis + side))) continue;
        expected += size.prod() / size[axis];
      }
    }
    EXPECT_NEAR(AnalyzeMesh(box).area_mm2, expected, 1e-9 * area);
    EXPECT_GT(AnalyzeMesh(box).boundary_edges, 0u);
    for (std::size_t i = 0; i < box.num_triangles(); ++i) {
      const auto t = box.triangle(i);
      // Inward: every face normal points towards the box centre.
      EXPECT_LT(FaceNormal(box, i).dot((t.a + t.b + t.c) / 3.0 - centre), 0.0);
    }
  }
  EXPECT_THROW(MakeBoxSurface({0, 0, 0}, {1, 1, 0}, 1, 0, Facing::kOutward), std::exception);
  EXPECT_THROW(MakeBoxSurface({0, 0, 0}, {1, 1, 1}, 0, 0, Facing::kOutward), std::exception);
  EXPECT_THROW(MakeBoxSurface({0, 0, 0}, {1, 1, 1}, 1, 63, Facing::kOutward), std::exception);
}

// Area of the polygon a circle is sampled into.
double PolygonCircleArea(double r, int n) { return 0.5 * n * r * r * std::sin(2 * M_PI / n); }

TEST(PlanningPrimitivesTest, PlanarRegionsMatchTheirAnalyticShape) {
  auto rng = testing::MakeRng(3);
  for (int round = 0; round < 60; ++round) {
    PlanarRegion region;
    region.point_mm =
        Eigen::Vector3d{Uniform(rng, -50, 50), Uniform(rng, -50, 50), Uniform(rng, -50, 50)};
    region.normal = testing::RandomUnitVector(rng);
    region.normal *= Uniform(rng, 0.5, 3);
    const int kind = round % 4;  // rect, rect + rect hole, rect + circle hole, disk + circle hole
    double outer_area, hole_area = 0;
    std::size_t outer_samples = 0, hole_samples = 0;
    region.max_edge_mm = Uniform(rng, 1, 4);
    if (kind == 3) {
      region.outline.kind = PlanarShape::Kind::kCircle;
      region.outline.radius_mm = Uniform(rng, 10, 30);
      region.outline.segments = std::uniform_int_distribution<int>(12, 96)(rng);
      outer_area = PolygonCircleArea(region.outline.radius_mm, region.outline.segments);
      outer_samples = region.outline.segments;
    } else {
      region.outline.size_mm = Eigen::Vector2d{Uniform(rng, 20, 60), Uniform(rng, 20, 60)};
      outer_area = region.outline.size_mm.prod();
      outer_samples = 2 * (static_cast<std::size_t>(
                               std::ceil(region.outline.size_mm.x() / region.max_edge_mm - 1e-9)) +
                           static_cast<std::size_t>(
                               std::ceil(region.outline.size_mm.y() / region.max_edge_mm - 1e-9)));
    }
    if (kind == 1) {
      PlanarShape hole;
      hole.size_mm = Eigen::Vector2d{Uniform(rng, 2, 8), Uniform(rng, 2, 8)};
      hole.centre_mm = Eigen::Vector2d{Uniform(rng, -5, 5), Uniform(rng, -5, 5)};
      region.hole = hole;
      hole_area = hole.size_mm.prod();
      hole_samples =
          2 * (static_cast<std::size_t>(std::ceil(hole.size_mm.x() / region.max_edge_mm - 1e-9)) +
               static_cast<std::size_t>(std::ceil(hole.size_mm.y() / region.max_edge_mm - 1e-9)));
    } else if (kind >= 2) {
      PlanarShape hole;
      hole.kind = PlanarShape::Kind::kCircle;
      hole.radius_mm = Uniform(rng, 2, 6);
      hole.segments = std::uniform_int_distribution<int>(8, 64)(rng);
      hole.centre_mm = Eigen::Vector2d{Uniform(rng, -3, 3), Uniform(rng, -3, 3)};
      region.hole = hole;
      hole_area = PolygonCircleArea(hole.radius_mm, hole.segments);
      hole_samples = hole.segments;
    }
    const TriangleMesh mesh = MakePlanarRegion(region);
    const auto s = AnalyzeMesh(mesh);
    const Eigen::Vector3d n = region.normal.normalized();
    EXPECT_NEAR(s.area_mm2, outer_area - hole_area, 1e-9 * outer_area) << "kind " << kind;
    EXPECT_EQ(s.components, 1u);
    EXPECT_EQ(s.non_manifold_edges, 0u);
    EXPECT_EQ(s.degenerate_faces, 0u);
    if (kind == 0) {
      EXPECT_EQ(s.boundary_edges, outer_samples);
    } else {
      EXPECT_EQ(s.boundary_edges, outer_samples + hole_samples) << "kind " << kind;
    }
    for (const auto& v : mesh.vertices) EXPECT_NEAR(n.dot(v - region.point_mm), 0.0, 1e-9);
    for (std::size_t i = 0; i < mesh.num_triangles(); ++i) {
      EXPECT_GT(FaceNormal(mesh, i).dot(n), 0.0) << "triangle " << i << " faces away";
    }
  }
}

TEST(PlanningPrimitivesTest, PlanarRegionRejectsBadInput) {
  PlanarRegion region;
  region.outline.size_mm = {10, 10};
  PlanarShape hole;
  hole.size_mm = {12, 2};
  region.hole = hole;
  EXPECT_THROW(MakePlanarRegion(region), std::exception);  // Hole sticks out.
  region.hole.reset();
  region.outline.size_mm = {10, 0};
  EXPECT_THROW(MakePlanarRegion(region), std::exception);
  region.outline.size_mm = {10, 10};
  region.max_edge_mm = 0;
  EXPECT_THROW(MakePlanarRegion(region), std::exception);
  region.max_edge_mm = 1e-6;  // Bounded work: would be 1e14 lattice points.
  EXPECT_THROW(MakePlanarRegion(region), std::exception);
  region.max_edge_mm = 1;
  region.u_axis = region.normal;
  EXPECT_THROW(MakePlanarRegion(region), std::exception);
}

TEST(PlanningPrimitivesTest, SphereCapsLieOnTheSphereAndFaceTheRightWay) {
  auto rng = testing::MakeRng(4);
  for (int round = 0; round < 40; ++round) {
    const Eigen::Vector3d c{Uniform(rng, -10, 10), Uniform(rng, -10, 10), Uniform(rng, -10, 10)};
    const double r = Uniform(rng, 1, 30);
    const Eigen::Vector3d axis = testing::RandomUnitVector(rng);
    const bool closed = round % 5 == 0;
    const double angle = closed ? M_PI : Uniform(rng, 0.2, 3.0);
    const int rings = std::uniform_int_distribution<int>(2, 30)(rng);
    const int segments = std::uniform_int_distribution<int>(3, 80)(rng);
    const Facing facing = round % 2 ? Facing::kInward : Facing::kOutward;
    const TriangleMesh cap = MakeSphereCapAbout(c, r, axis, angle, rings, segments, facing);
    for (const auto& v : cap.vertices) EXPECT_NEAR((v - c).norm(), r, 1e-9 * r);
    for (const auto& v : cap.vertices) {
      EXPECT_GE((v - c).normalized().dot(axis), std::cos(angle) - 1e-9);
    }
    for (std::size_t i = 0; i < cap.num_triangles(); ++i) {
      const auto t = cap.triangle(i);
      const double out = FaceNormal(cap, i).dot((t.a + t.b + t.c) / 3.0 - c);
      EXPECT_TRUE(facing == Facing::kOutward ? out > 0 : out < 0);
    }
    const auto s = AnalyzeMesh(cap);
    EXPECT_EQ(s.boundary_edges, closed ? 0u : static_cast<std::size_t>(segments));
    EXPECT_EQ(s.non_manifold_edges, 0u);
    // The polygonal area is below the exact cap area and approaches it.
    const double exact = 2 * M_PI * r * r * (1 - std::cos(angle));
    EXPECT_LT(s.area_mm2, exact);
    if (segments >= 40 && rings >= 20) {
      EXPECT_GT(s.area_mm2, 0.97 * exact);
    }
  }
  // The right-angle rim lies exactly in the equator plane.
  const TriangleMesh bowl =
      MakeSphereCapAbout({0, 0, 0}, 15, {0, 0, -1}, M_PI / 2, 8, 32, Facing::kInward);
  int rim = 0;
  for (const auto& v : bowl.vertices) rim += v.z() == 0.0;
  EXPECT_EQ(rim, 32);
}

TEST(PlanningPrimitivesTest, FrustaHaveTheirRadiiAndFaceOutward) {
  auto rng = testing::MakeRng(5);
  for (int round = 0; round < 40; ++round) {
    const Eigen::Vector3d base{Uniform(rng, -10, 10), Uniform(rng, -10, 10), Uniform(rng, -10, 10)};
    const Eigen::Vector3d axis = testing::RandomUnitVector(rng);
    const double r0 = round % 7 == 0 ? 0.0 : Uniform(rng, 0.5, 20);
    const double r1 = (round % 3 == 0 && r0 > 0) ? r0 : Uniform(rng, 0.5, 20);
    const double h = Uniform(rng, 1, 40);
    const int segments = std::uniform_int_distribution<int>(3, 64)(rng);
    const int rings = std::uniform_int_distribution<int>(1, 10)(rng);
    const TriangleMesh m = MakeFrustum(base, axis, r0, r1, h, segments, rings, Facing::kOutward);
    for (const auto& v : m.vertices) {
      const double s = (v - base).dot(axis);
      EXPECT_GE(s, -1e-9);
      EXPECT_LE(s, h + 1e-9);
      const double radial = (v - base - s * axis).norm();
      EXPECT_NEAR(radial, r0 + (r1 - r0) * s / h, 1e-9);
    }
    for (std::size_t i = 0; i < m.num_triangles(); ++i) {
      const auto t = m.triangle(i);
      const Eigen::Vector3d p = (t.a + t.b + t.c) / 3.0;
      const Eigen::Vector3d radial = p - base - (p - base).dot(axis) * axis;
      EXPECT_GT(FaceNormal(m, i).dot(radial), 0.0);
    }
    EXPECT_EQ(AnalyzeMesh(m).boundary_edges,
              static_cast<std::size_t>(segments) * ((r0 > 0) + (r1 > 0)));
  }
}

TEST(PlanningPrimitivesTest, SmoothMaximumIsAnUpperC1Envelope) {
  const RevolutionProfile p({{ProfilePiece::Kind::kSphere, 30, 22, 0, 0, 0, 0},
                             {ProfilePiece::Kind::kCone, 0, 0, -35, 18, 30, 13}},
                            6.0);
  const RevolutionProfile hard({{ProfilePiece::Kind::kSphere, 30, 22, 0, 0, 0, 0},
                                {ProfilePiece::Kind::kCone, 0, 0, -35, 18, 30, 13}},
                               0.0);
  EXPECT_EQ(p.s_min(), -35);
  EXPECT_EQ(p.s_max(), 52);
  double previous_slope = NAN;
  for (double s = -34.9; s < 51.9; s += 0.01) {
    const double r = p.RadiusAt(s), r_hard = hard.RadiusAt(s);
    EXPECT_GE(r, r_hard - 1e-12);
    EXPECT_LE(r, r_hard + 6.0 / 4.0 + 1e-12);  // The blend adds at most k/4.
    const double cone = 18 + (13 - 18) * (s + 35) / 65;
    const double sphere = std::abs(s - 30) <= 22 ? std::sqrt(484 - (s - 30) * (s - 30)) : -1e9;
    if (std::abs(cone - sphere) > 6.0 && s < 30) {
      EXPECT_DOUBLE_EQ(r, std::max(cone, sphere));
    }
    // C1: the slope changes by little between neighbouring steps (away from the pole).
    const double slope = (p.RadiusAt(s + 1e-4) - p.RadiusAt(s - 1e-4)) / 2e-4;
    if (!std::isnan(previous_slope) && s < 50) {
      EXPECT_NEAR(slope, previous_slope, 0.05) << s;
    }
    previous_slope = slope;
  }
  EXPECT_TRUE(std::isnan(p.RadiusAt(-40)));
  EXPECT_THROW(RevolutionProfile({}, 1), std::exception);
  EXPECT_THROW(RevolutionProfile({{ProfilePiece::Kind::kCone, 0, 0, 5, 1, 5, 1}}, 1),
               std::exception);
}

TEST(PlanningPrimitivesTest, RevolutionVerticesLieOnTheProfileOutsideExclusions) {
  auto rng = testing::MakeRng(6);
  const RevolutionProfile profile({{ProfilePiece::Kind::kSphere, 30, 22, 0, 0, 0, 0},
                                   {ProfilePiece::Kind::kCone, 0, 0, -35, 18, 30, 13}},
                                  6.0);
  for (int round = 0; round < 10; ++round) {
    Revolution rev;
    rev.base_mm = Eigen::Vector3d{Uniform(rng, -10, 10), Uniform(rng, -10, 10), 0};
    rev.axis = testing::RandomUnitVector(rng);
    rev.s_from_mm = -35;
    rev.s_to_mm = 52;
    const double a = Uniform(rng, -30, 0), b = a + Uniform(rng, 2, 20);
    rev.exclude_s_mm = {{a, b}};
    rev.segments = std::uniform_int_distribution<int>(8, 80)(rng);
    rev.max_edge_mm = Uniform(rng, 0.8, 4);
    const TriangleMesh m = MakeRevolution(rev, profile);
    const Eigen::Vector3d axis = rev.axis.normalized();
    int on_a = 0, on_b = 0;
    for (const auto& v : m.vertices) {
      const double s = (v - rev.base_mm).dot(axis);
      EXPECT_FALSE(s > a + 1e-9 && s < b - 1e-9) << "vertex inside the excluded interval";
      const double radial = (v - rev.base_mm - s * axis).norm();
      // The radius is sqrt-steep at the sphere's pole: a roundoff of 1e-14 mm in s moves it
      // by about 1e-6 mm there. So the vertex is on the profile if its radius is, within
      // 1e-7 mm, that of some s' within 1e-9 mm of its s (r is monotone on so short a span).
      double r_lo = std::numeric_limits<double>::infinity(), r_hi = -r_lo;
      for (const double ds : {-1e-9, 0.0, 1e-9}) {
        const double r = profile.RadiusAt(std::clamp(s + ds, -35.0, 52.0));
        r_lo = std::min(r_lo, r);
        r_hi = std::max(r_hi, r);
      }
      EXPECT_TRUE(radial > r_lo - 1e-7 && radial < r_hi + 1e-7)
          << "radius " << radial << " at s = " << s << ", profile [" << r_lo << ", " << r_hi << "]";
      on_a += std::abs(s - a) < 1e-9;
      on_b += std::abs(s - b) < 1e-9;
    }
    EXPECT_EQ(on_a, rev.segments);
    EXPECT_EQ(on_b, rev.segments);
    const auto st = AnalyzeMesh(m);
    // Open: the distal end and both cut rims; the head pole closes its end.
    EXPECT_EQ(st.boundary_edges, 3u * rev.segments);
    EXPECT_EQ(st.components, 2u);
    EXPECT_EQ(st.non_manifold_edges, 0u);
    for (std::size_t i = 0; i < m.num_triangles(); ++i) {
      const auto t = m.triangle(i);
      const Eigen::Vector3d p = (t.a + t.b + t.c) / 3.0;
      const Eigen::Vector3d radial = p - rev.base_mm - (p - rev.base_mm).dot(axis) * axis;
      EXPECT_GT(FaceNormal(m, i).dot(radial), 0.0);
    }
  }
  Revolution bad;
  bad.s_from_mm = -35;
  bad.s_to_mm = 52;
  bad.exclude_s_mm = {{-40, 0}};
  EXPECT_THROW(MakeRevolution(bad, profile), std::exception);
  bad.exclude_s_mm = {};
  bad.s_from_mm = -50;  // The profile is undefined below -35.
  EXPECT_THROW(MakeRevolution(bad, profile), std::exception);
  // The ring count is checked before its cast to int (1e-300 overflowed it).
  bad.s_from_mm = -35;
  bad.max_edge_mm = 1e-300;
  EXPECT_THAT(
      [&] { MakeRevolution(bad, profile); },
      ::testing::ThrowsMessage<Error>(::testing::HasSubstr("max_edge_mm 1e-300 is too small")));
}

TEST(PlanningPrimitivesTest, WeldMergesOnlyWithinTolerance) {
  auto rng = testing::MakeRng(7);
  TriangleMesh base = MakeBoxSurface({0, 0, 0}, {10, 10, 10}, 3, 0, Facing::kOutward);
  const std::size_t unique = base.vertices.size();
  // Split every triangle's corners into private, jittered copies.
  TriangleMesh soup;
  for (std::size_t i = 0; i < base.num_triangles(); ++i) {
    const auto t = base.triangle(i);
    const auto k = static_cast<std::int32_t>(soup.vertices.size());
    for (const auto* p : {&t.a, &t.b, &t.c}) {
      soup.vertices.push_back(*p + Eigen::Vector3d{Uniform(rng, -4e-7, 4e-7),
                                                   Uniform(rng, -4e-7, 4e-7),
                                                   Uniform(rng, -4e-7, 4e-7)});
    }
    soup.faces.push_back({k, k + 1, k + 2});
  }
  TriangleMesh welded = soup;
  EXPECT_EQ(WeldVertices(&welded, 1e-6), soup.vertices.size() - unique);
  EXPECT_EQ(welded.vertices.size(), unique);
  EXPECT_EQ(welded.faces.size(), base.faces.size());
  EXPECT_EQ(AnalyzeMesh(welded).boundary_edges, 0u);
  TriangleMesh tight = soup;
  EXPECT_EQ(WeldVertices(&tight, 1e-9), 0u);  // Jitter exceeds the tolerance: nothing merges.
  // A triangle that collapses is dropped.
  TriangleMesh sliver;
  sliver.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1e-8, 0}, {0, 1, 0}};
  sliver.faces = {{0, 1, 2}, {0, 1, 3}};
  WeldVertices(&sliver, 1e-6);
  EXPECT_EQ(sliver.faces.size(), 1u);
  EXPECT_EQ(sliver.vertices.size(), 3u);
  EXPECT_THROW(WeldVertices(&sliver, -1), std::exception);
}

}  // namespace
}  // namespace atc::datasets
