// The brute-force oracle's culls and pruned searches (utils/brute_force.cc)
// against the plain minimum over its triangles: pruning may only skip work,
// never change an answer the property tests compare with.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "atc/geometry/primitives.h"

#include "utils/brute_force.h"
#include "utils/test_meshes.h"

namespace atc::geometry {
namespace {

using Eigen::Vector3d;

std::vector<Triangle> Terrain() {
  return atc::testing::TrianglesOf(MakeHeightField(-8, 8, -8, 8, 16, [](double x, double y) {
    return 1.5 * std::sin(0.4 * x) * std::cos(0.3 * y) + 0.2 * std::sin(2.3 * x + 1.1 * y);
  }));
}

// Segments from just above the terrain (touching distance r within +-20 um),
// 1 um to 4 mm long, in random directions: the sliding moves of the
// controller's property tests, where many triangles are nearly as close as
// the nearest.
struct Segment {
  Vector3d l, p;
  double r;
};

std::vector<Segment> SlidingSegments(int n, std::uint64_t seed) {
  auto rng = atc::testing::MakeRng(seed);
  std::uniform_real_distribution<double> u(-5, 5), unit(0, 1);
  std::vector<Segment> out;
  for (int i = 0; i < n; ++i) {
    const double r = 0.5 + 2.0 * unit(rng);
    const double x = u(rng);
    const double y = u(rng);
    const double lift = 0.02 * (2.0 * unit(rng) - 1.0);
    const Vector3d l(x, y, 1.5 * std::sin(0.4 * x) * std::cos(0.3 * y) + r + lift);
    const double length = std::pow(10.0, -3.0 + 3.6 * unit(rng));
    const Vector3d dir = atc::testing::RandomUnitVector(rng);
    out.push_back({l, l + length * dir, r});
  }
  return out;
}

TEST(BruteForceOracle, SegmentDistanceIsThePlainMinimumOverTriangles) {
  const std::vector<Triangle> tris = Terrain();
  const atc::testing::BruteForce brute(tris);
  int touching = 0;
  for (const Segment& s : SlidingSegments(40, 5)) {
    double plain = std::numeric_limits<double>::infinity();
    for (const Triangle& t : tris) {
      plain = std::min(plain, atc::testing::SegmentTriangleDistance(s.l, s.p, t));
    }
    EXPECT_EQ(brute.SegmentDistance(s.l, s.p), plain);
    // The property tests' cap: the answer is the minimum, or the cap.
    const double cap = s.r + 0.01;
    EXPECT_EQ(brute.SegmentDistance(s.l, s.p, cap), std::min(plain, cap));
    touching += plain < cap;
  }
  EXPECT_GT(touching, 20);  // The segments exercise the pruning near contact.
}

TEST(BruteForceOracle, FirstContactIsThePlainMinimumOverTriangles) {
  const std::vector<Triangle> tris = Terrain();
  const atc::testing::BruteForce brute(tris);
  int hits = 0;
  int i = 0;
  for (Segment s : SlidingSegments(40, 6)) {
    // From a clear start: half the segments aim down into the terrain, half
    // graze it (the nearest triangle's minimum just below r).
    s.l.z() += i++ % 2 == 0 ? 0.5 : 0.021;
    s.p = s.l + Vector3d(s.p.x() - s.l.x(), s.p.y() - s.l.y(), i % 2 == 0 ? -0.03 : -3.0);
    double plain = 2.0;
    for (const Triangle& t : tris) {
      const double s_t = atc::testing::FirstContact(s.l, s.p, s.r, t);
      // The per-triangle search's own pruning: no contact exactly when the
      // segment stays farther than r.
      EXPECT_EQ(s_t == 2.0, atc::testing::SegmentTriangleDistance(s.l, s.p, t) > s.r);
      plain = std::min(plain, s_t);
    }
    EXPECT_EQ(brute.FirstContact(s.l, s.p, s.r), plain);
    hits += plain > 0.0 && plain < 2.0;
  }
  EXPECT_GT(hits, 15);
}

}  // namespace
}  // namespace atc::geometry
