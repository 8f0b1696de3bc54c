#include "atc/geometry/collision_world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "atc/geometry/primitives.h"

#include "utils/alloc_counter.h"
#include "utils/brute_force.h"
#include "utils/test_meshes.h"

namespace atc::geometry {
namespace {

using Eigen::Vector3d;
constexpr double kR = 2.5;

// A smooth terrain with a short ripple (the sliding scenes of the property tests).
double Terrain(double x, double y) {
  return 1.5 * std::sin(0.4 * x) * std::cos(0.3 * y) + 0.2 * std::sin(2.3 * x + 1.1 * y);
}

TEST(SweepSphere, FaceContactIsExactWithFaceNormal) {
  const CollisionWorld world(MakeQuadPatch({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}, 4, 4));
  SweepResult r;
  world.SweepSphere({0.3, 0.2, 5}, {0.3, 0.2, 1}, kR, &r);
  ASSERT_EQ(r.status, SweepStatus::kHit);
  EXPECT_NEAR(r.s, 2.5 / 4.0, 1e-15);
  ASSERT_GE(r.num_contacts, 1);
  EXPECT_TRUE(atc::testing::CompareMatrices(r.contacts[0].eta, Vector3d(0, 0, 1), 1e-15));
  EXPECT_EQ(r.contacts[0].feature, ContactFeature::kFace);
  EXPECT_NEAR(r.contacts[0].point.z(), 0.0, 1e-15);
}

TEST(SweepSphere, BackSideOfAnOpenPatchIsAlsoAConstraint) {
  const CollisionWorld world(MakeQuadPatch({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}));
  SweepResult r;
  world.SweepSphere({0, 0, -5}, {0, 0, 5}, kR, &r);
  ASSERT_EQ(r.status, SweepStatus::kHit);
  EXPECT_NEAR(r.s, 0.25, 1e-15);
  EXPECT_TRUE(atc::testing::CompareMatrices(r.contacts[0].eta, Vector3d(0, 0, -1), 1e-15));
}

TEST(SweepSphere, EdgeContactNormalPointsFromEdgeToCentre) {
  // Triangle in z = 0 with an edge on the y axis; the sphere comes down beside it.
  const CollisionWorld world(std::vector<Triangle>{{{0, -5, 0}, {0, 5, 0}, {-5, 0, 0}}});
  SweepResult r;
  world.SweepSphere({1.5, 0, 5}, {1.5, 0, -5}, kR, &r);
  ASSERT_EQ(r.status, SweepStatus::kHit);
  // Contact when the centre is at distance 2.5 from (0, 0, 0): z = 2.
  EXPECT_NEAR(r.s, 3.0 / 10.0, 1e-14);
  EXPECT_EQ(r.contacts[0].feature, ContactFeature::kEdge);
  EXPECT_TRUE(atc::testing::CompareMatrices(r.contacts[0].eta, Vector3d(0.6, 0, 0.8), 1e-14));
}

TEST(SweepSphere, VertexContact) {
  const CollisionWorld world(std::vector<Triangle>{{{0, 0, 0}, {-5, 1, 0}, {-5, -1, 0}}});
  SweepResult r;
  world.SweepSphere({2, 0, 5}, {2, 0, -5}, kR, &r);
  ASSERT_EQ(r.status, SweepStatus::kHit);
  EXPECT_NEAR(r.s, (5.0 - 1.5) / 10.0, 1e-14);
  EXPECT_EQ(r.contacts[0].feature, ContactFeature::kVertex);
  EXPECT_TRUE(atc::testing::CompareMatrices(r.contacts[0].eta, Vector3d(0.8, 0, 0.6), 1e-14));
}

TEST(SweepSphere, StartInContactReportsOnlyInwardMoves) {
  const CollisionWorld world(MakeQuadPatch({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}, 3, 3));
  SweepResult r;
  const Vector3d l(0.1, 0.2, kR);
  world.SweepSphere(l, l + Vector3d(1, 0, -1), kR, &r);
  ASSERT_EQ(r.status, SweepStatus::kHit);
  EXPECT_EQ(r.s, 0.0);
  for (int i = 0; i < r.num_contacts; ++i) {
    EXPECT_TRUE(atc::testing::CompareMatrices(r.contacts[i].eta, Vector3d(0, 0, 1), 1e-15));
  }
  world.SweepSphere(l, l + Vector3d(1, 0, 0), kR, &r);  // Grazing.
  EXPECT_EQ(r.status, SweepStatus::kFree);
  world.SweepSphere(l, l + Vector3d(1, 0, 1), kR, &r);  // Leaving.
  EXPECT_EQ(r.status, SweepStatus::kFree);
  // Within the documented tolerance still counts as touching.
  world.SweepSphere(l - Vector3d(0, 0, 5e-7), l + Vector3d(0, 0, -1), kR, &r);
  EXPECT_EQ(r.status, SweepStatus::kHit);
  EXPECT_EQ(r.s, 0.0);
}

TEST(SweepSphere, PenetratingStartIsItsOwnStatus) {
  const CollisionWorld world(MakeQuadPatch({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}));
  SweepResult r;
  world.SweepSphere({0, 0, 2.0}, {0, 0, 10}, kR, &r);
  EXPECT_EQ(r.status, SweepStatus::kPenetrating);
  EXPECT_NEAR(r.penetration_mm, 0.5, 1e-12);
  world.SweepSphere({0, 0, kR - 2e-6}, {0, 0, 10}, kR, &r);
  EXPECT_EQ(r.status, SweepStatus::kPenetrating);
}

// The report names the deepest penetration whatever the triangle order, for the
// hierarchy, the cache and the brute force alike.
TEST(SweepSphere, PenetrationIsTheDeepest) {
  const std::vector<Triangle> shallow =
      atc::testing::TrianglesOf(MakeQuadPatch({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}));
  const std::vector<Triangle> deep =
      atc::testing::TrianglesOf(MakeQuadPatch({-10, -10, 3}, {20, 0, 0}, {0, 20, 0}));
  const Vector3d l(0.3, 0.2, 2.0);  // 2.0 above one plane (0.5 deep), 1.0 below the other (1.5).
  for (const bool deep_first : {false, true}) {
    std::vector<Triangle> tris = deep_first ? deep : shallow;
    const std::vector<Triangle>& second = deep_first ? shallow : deep;
    tris.insert(tris.end(), second.begin(), second.end());
    const CollisionWorld world(tris);
    SweepCache cache;
    ASSERT_TRUE(world.Gather(l, kR + 0.5, &cache));
    SweepResult plain, cached, brute;
    world.SweepSphere(l, l + Vector3d(1, 0, 0), kR, &plain);
    world.SweepSphere(l, l + Vector3d(1, 0, 0), kR, &cache, &cached);
    world.SweepSphereBruteForce(l, l + Vector3d(1, 0, 0), kR, &brute);
    for (const SweepResult* r : {&plain, &cached, &brute}) {
      ASSERT_EQ(r->status, SweepStatus::kPenetrating) << deep_first;
      EXPECT_NEAR(r->penetration_mm, 1.5, 1e-12) << deep_first;
      ASSERT_GE(r->penetrating_triangle, 0);
      EXPECT_NEAR(world.triangle(static_cast<std::size_t>(r->penetrating_triangle)).a.z(), 3.0, 0)
          << deep_first;
    }
  }
}

TEST(SweepSphere, InvalidInput) {
  const CollisionWorld world(MakeQuadPatch({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}));
  SweepResult r;
  world.SweepSphere({0, 0, NAN}, {0, 0, 10}, kR, &r);
  EXPECT_EQ(r.status, SweepStatus::kInvalidInput);
  world.SweepSphere({0, 0, 5}, {0, 0, 10}, 0.0, &r);
  EXPECT_EQ(r.status, SweepStatus::kInvalidInput);
}

TEST(SweepSphere, TiesCollectEveryTriangleAtTheSameS) {
  // Coming down exactly onto a shared vertex of a fan: every triangle touches.
  const CollisionWorld world(MakeQuadPatch({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}, 2, 2));
  SweepResult r;
  world.SweepSphere({0, 0, 5}, {0, 0, 0}, kR, &r);
  ASSERT_EQ(r.status, SweepStatus::kHit);
  EXPECT_GE(r.num_contacts, 4);
  for (int i = 0; i < r.num_contacts; ++i) {
    EXPECT_NEAR(r.contacts[i].s, 0.5, 1e-12);
    EXPECT_NEAR(r.contacts[i].eta.z(), 1.0, 1e-12);
  }
}

TEST(SweepSphere, LargerRadiusNeverMissesWithTheSameWorld) {
  const CollisionWorld world(MakeIcosphere({0, 0, 0}, 10, 3));
  SweepResult r;
  for (double radius : {0.1, 1.0, 5.0, 20.0}) {
    world.SweepSphere({0, 0, 50}, {0, 0, 10 + radius - 0.5}, radius, &r);
    EXPECT_EQ(r.status, SweepStatus::kHit) << radius;
  }
}

// Property: the BVH sweep agrees with an independent brute force (ternary
// search + bisection on the convex distance) on random soups and motions.
TEST(SweepSphereProperty, MatchesBruteForceOnRandomSoups) {
  auto rng = atc::testing::MakeRng(7);
  std::uniform_real_distribution<double> u(-10, 10);
  std::uniform_real_distribution<double> small(-3, 3);
  for (int scene = 0; scene < 6; ++scene) {
    std::vector<Triangle> tris;
    for (int i = 0; i < 300; ++i) {
      const Vector3d c{u(rng), u(rng), u(rng)};
      tris.push_back({c + Vector3d{small(rng), small(rng), small(rng)},
                      c + Vector3d{small(rng), small(rng), small(rng)},
                      c + Vector3d{small(rng), small(rng), small(rng)}});
    }
    const CollisionWorld world(tris);
    const atc::testing::BruteForce brute(tris);
    SweepResult r;
    int hits = 0;
    for (int q = 0; q < 150; ++q) {
      const double radius = 0.2 + 2.0 * std::abs(small(rng)) / 3.0;
      const Vector3d l{1.5 * u(rng), 1.5 * u(rng), 1.5 * u(rng)};
      if (brute.Distance(l) <= radius + 1e-6) continue;  // Start-in-contact is tested elsewhere.
      const Vector3d p = l + Vector3d{small(rng), small(rng), small(rng)} * (q % 3 == 0 ? 4 : 1);
      world.SweepSphere(l, p, radius, &r);
      SweepResult all;
      world.SweepSphereBruteForce(l, p, radius, &all);
      EXPECT_EQ(all.status, r.status);
      EXPECT_EQ(all.s, r.s);  // The hierarchy must not change the answer.
      const double s_ref = brute.FirstContact(l, p, radius);
      if (s_ref > 1.0) {
        EXPECT_EQ(r.status, SweepStatus::kFree) << "scene " << scene << " query " << q;
        continue;
      }
      ++hits;
      ASSERT_EQ(r.status, SweepStatus::kHit) << "scene " << scene << " query " << q;
      EXPECT_NEAR(r.s * (p - l).norm(), s_ref * (p - l).norm(), 1e-9);
      // The reported eta is the unit vector from the contact point to the centre.
      const Vector3d centre = l + r.s * (p - l);
      for (int i = 0; i < r.num_contacts; ++i) {
        const auto& c = r.contacts[i];
        EXPECT_NEAR((centre - c.point).norm(), radius, 1e-9);
        EXPECT_TRUE(atc::testing::CompareMatrices(c.eta, (centre - c.point).normalized(), 1e-9));
        EXPECT_NEAR(atc::testing::PointTriangleDistance(centre, tris[c.triangle]), radius, 1e-9);
      }
    }
    EXPECT_GT(hits, 20);
  }
}

// Property: the capsule culls of the hierarchy (bounding spheres of leaves and
// triangles, the plane test) never change the answer where they work hardest:
// a burr sliding over a finely tessellated terrain, starting in contact or a
// hair above it, with moves from 1 um to 8 mm. Compared with the same narrow
// phase without the hierarchy (status, s and the set of contacts), and with the
// independent brute force for the first contact.
TEST(SweepSphereProperty, CapsuleCullsKeepEveryContactWhenSliding) {
  const TriangleMesh mesh = MakeHeightField(-10, 10, -10, 10, 70, Terrain);
  const std::vector<Triangle> tris = atc::testing::TrianglesOf(mesh);
  const CollisionWorld world(tris);
  const atc::testing::BruteForce brute(tris);
  auto rng = atc::testing::MakeRng(11);
  std::uniform_real_distribution<double> u(-6, 6);
  std::uniform_real_distribution<double> unit(0, 1);
  SweepResult r, all;
  int hits = 0, checked = 0, starts_in_contact = 0;
  for (int q = 0; q < 1000; ++q) {
    const double radius = q % 2 == 0 ? 2.5 : 0.5 + 2.0 * unit(rng);
    const double x = u(rng), y = u(rng);
    // Drop the sphere from above onto the terrain, then lift it by 0..2 um.
    Vector3d l(x, y, Terrain(x, y) + radius + 3.0);
    world.SweepSphere(l, l - Vector3d(0, 0, 10), radius, &r);
    if (r.status != SweepStatus::kHit) continue;
    l = l + r.s * Vector3d(0, 0, -10) + Vector3d(0, 0, q % 3 == 0 ? 0.0 : 2e-3 * unit(rng));
    const double length = std::pow(10.0, -3.0 + 3.9 * unit(rng));  // 1 um .. 8 mm.
    const Vector3d dir = Vector3d{u(rng), u(rng), 0.5 * u(rng)}.normalized();
    const Vector3d p = l + length * dir;
    world.SweepSphere(l, p, radius, &r);
    world.SweepSphereBruteForce(l, p, radius, &all);
    ASSERT_EQ(r.status, all.status) << q;
    ASSERT_EQ(r.s, all.s) << q;
    ASSERT_EQ(r.num_contacts, all.num_contacts) << q;
    std::vector<int> ids, ids_all;
    for (int i = 0; i < r.num_contacts; ++i) {
      ids.push_back(r.contacts[i].triangle);
      ids_all.push_back(all.contacts[i].triangle);
    }
    std::sort(ids.begin(), ids.end());
    std::sort(ids_all.begin(), ids_all.end());
    EXPECT_EQ(ids, ids_all) << q;
    if (r.status == SweepStatus::kHit && r.s == 0.0) ++starts_in_contact;
    if (r.status != SweepStatus::kHit || r.s == 0.0) continue;
    ++hits;
    // The independent first contact is defined from a start clear of contact.
    if (q % 4 != 1 || brute.Distance(l) <= radius + 1e-6) continue;
    ++checked;
    EXPECT_NEAR(r.s * length, brute.FirstContact(l, p, radius) * length, 1e-9) << q;
  }
  EXPECT_GT(hits, 100);
  EXPECT_GT(checked, 20);
  EXPECT_GT(starts_in_contact, 50);
}

// Property: the casts run four at a time (where the processor has AVX2) give
// exactly what one at a time gives, through the hierarchy and through the cache:
// status, s to the bit and the same contacts with the same points and normals.
// Where the processor lacks AVX2 both runs are scalar and the test is trivial.
TEST(SweepSphereProperty, VectorCastsChangeNothing) {
  TriangleMesh mesh = MakeHeightField(-10, 10, -10, 10, 80, Terrain);
  mesh.Append(MakeIcosphere({2, -3, 4}, 1.5, 2));
  const CollisionWorld world(mesh);
  auto rng = atc::testing::MakeRng(31);
  std::uniform_real_distribution<double> u(-6, 6);
  std::uniform_real_distribution<double> unit(0, 1);
  SweepOptions scalar;
  scalar.vector_casts = false;
  SweepCache cache(4096);
  SweepResult vec, one, drop;
  int hits = 0, compared = 0;
  for (int q = 0; q < 2000; ++q) {
    const double radius = 0.3 + 2.5 * unit(rng);
    const double x = u(rng), y = u(rng);
    Vector3d l(x, y, Terrain(x, y) + radius + 3.0);
    world.SweepSphere(l, l - Vector3d(0, 0, 10), radius, &drop);
    if (drop.status != SweepStatus::kHit) continue;
    // On the terrain, a hair above it, or 0.5 mm above it.
    const double lift = q % 3 == 0 ? 0.0 : (q % 3 == 1 ? 2e-3 * unit(rng) : 0.5);
    l = l + drop.s * Vector3d(0, 0, -10) + Vector3d(0, 0, lift);
    const double length = std::pow(10.0, -3.0 + 3.9 * unit(rng));  // 1 um .. 8 mm.
    const Vector3d p = l + length * Vector3d{u(rng), u(rng), 0.7 * u(rng)}.normalized();
    const bool cached = q % 2 == 0 && world.Gather(l, radius + 0.25, &cache);
    world.SweepSphere(l, p, radius, cached ? &cache : nullptr, &vec);
    world.SweepSphere(l, p, radius, cached ? &cache : nullptr, &one, scalar);
    ASSERT_EQ(vec.status, one.status) << q;
    ASSERT_EQ(vec.s, one.s) << q;
    ASSERT_EQ(vec.num_contacts, one.num_contacts) << q;
    EXPECT_EQ(vec.contacts_truncated, one.contacts_truncated) << q;
    auto key = [](const SweepContact& c) { return std::make_pair(c.triangle, c.s); };
    std::vector<SweepContact> a(vec.contacts.begin(), vec.contacts.begin() + vec.num_contacts);
    std::vector<SweepContact> b(one.contacts.begin(), one.contacts.begin() + one.num_contacts);
    auto by_key = [&](const SweepContact& x, const SweepContact& y) { return key(x) < key(y); };
    std::sort(a.begin(), a.end(), by_key);
    std::sort(b.begin(), b.end(), by_key);
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].triangle, b[i].triangle) << q;
      EXPECT_EQ(a[i].feature, b[i].feature) << q;
      EXPECT_EQ(a[i].point, b[i].point) << q;
      EXPECT_EQ(a[i].eta, b[i].eta) << q;
    }
    hits += vec.status == SweepStatus::kHit && vec.s > 0.0;
    ++compared;
  }
  EXPECT_GT(compared, 1500);
  EXPECT_GT(hits, 300);
}

TEST(Distance, MatchesBruteForce) {
  auto rng = atc::testing::MakeRng(11);
  std::uniform_real_distribution<double> u(-10, 10);
  const TriangleMesh mesh = MakeIcosphere({1, 2, 3}, 6, 3);
  const CollisionWorld world(mesh);
  const atc::testing::BruteForce brute(mesh);
  for (int i = 0; i < 300; ++i) {
    const Vector3d q{u(rng), u(rng), u(rng)};
    EXPECT_NEAR(world.Distance(q, 1e9), brute.Distance(q), 1e-12);
  }
}

TEST(SweepSphere, NoAllocPerQuery) {
  const CollisionWorld world(MakeIcosphere({0, 0, 0}, 10, 4));
  SweepResult r;
  atc::testing::AllocationCounter counter;
  for (int i = 0; i < 100; ++i) {
    world.SweepSphere({0, 0, 20.0 - 0.1 * i}, {0.3, 0.1, 0}, kR, &r);
    world.Distance({0, 1, 2}, 100);
  }
  EXPECT_EQ(counter.count(), 0u);
}

// --- SweepCache ---------------------------------------------------------------

std::vector<std::pair<int, int>> ContactSet(const SweepResult& r) {
  std::vector<std::pair<int, int>> set;
  for (int i = 0; i < r.num_contacts; ++i) {
    set.emplace_back(r.contacts[i].triangle, static_cast<int>(r.contacts[i].feature));
  }
  std::sort(set.begin(), set.end());
  return set;
}

// The gather holds every triangle within its radius (checked against the
// independent point-triangle distance), whatever the centre and radius.
TEST(SweepCache, GatherHoldsEveryTriangleWithinItsRadius) {
  const TriangleMesh mesh = MakeHeightField(
      -10, 10, -10, 10, 60, [](double x, double y) { return std::sin(0.5 * x) + 0.3 * y; });
  const std::vector<Triangle> tris = atc::testing::TrianglesOf(mesh);
  const CollisionWorld world(tris);
  auto rng = atc::testing::MakeRng(21);
  std::uniform_real_distribution<double> u(-8, 8);
  std::uniform_real_distribution<double> radius(0.05, 4.0);
  SweepCache cache(4096);
  for (int q = 0; q < 200; ++q) {
    const Vector3d c{u(rng), u(rng), u(rng)};
    const double rad = radius(rng);
    ASSERT_TRUE(world.Gather(c, rad, &cache)) << q;
    ASSERT_TRUE(cache.valid());
    std::vector<int> held;
    for (int k = 0; k < cache.size(); ++k) held.push_back(cache.triangle(k));
    std::sort(held.begin(), held.end());
    for (std::size_t i = 0; i < tris.size(); ++i) {
      if (atc::testing::PointTriangleDistance(c, tris[i]) > rad) continue;
      EXPECT_TRUE(std::binary_search(held.begin(), held.end(), static_cast<int>(i)))
          << "query " << q << " triangle " << i;
    }
  }
}

// Property: a sweep answered from a cache equals the hierarchy's sweep (status,
// s to the bit, the set of contacts and their features; a penetrating start),
// for burrs starting in contact, above or inside the terrain, anywhere in or
// out of the gathered ball, with moves from 1 um to 8 mm. Both the cached
// answers and the fall-backs to the hierarchy must occur.
TEST(SweepCacheProperty, CachedSweepEqualsTheHierarchysSweep) {
  TriangleMesh mesh = MakeHeightField(-10, 10, -10, 10, 80, Terrain);
  mesh.Append(MakeIcosphere({2, -3, 4}, 1.5, 2));  // A second, closed component above.
  const CollisionWorld world(mesh);
  auto rng = atc::testing::MakeRng(23);
  std::uniform_real_distribution<double> u(-6, 6);
  std::uniform_real_distribution<double> unit(0, 1);
  SweepCache cache(2048);
  SweepResult cached, plain;
  int from_cache = 0, fell_back = 0, in_contact = 0, penetrating = 0;
  for (int q = 0; q < 3000; ++q) {
    const double radius = q % 2 == 0 ? 2.5 : 0.3 + 2.5 * unit(rng);
    const double x = u(rng), y = u(rng);
    Vector3d l(x, y, Terrain(x, y) + radius + 3.0);
    world.SweepSphere(l, l - Vector3d(0, 0, 10), radius, &plain);
    if (plain.status != SweepStatus::kHit) continue;
    // On the terrain, a hair above it, or (rarely) 1 um inside it.
    const int kind = q % 7;
    const double lift = kind < 3 ? 0.0 : (kind < 6 ? 2e-3 * unit(rng) : -1e-3);
    l = l + plain.s * Vector3d(0, 0, -10) + Vector3d(0, 0, lift);
    const double margin = std::pow(10.0, -2.0 + 2.2 * unit(rng));  // 0.01 .. 1.6 mm.
    const Vector3d direction = atc::testing::RandomUnitVector(rng);
    const Vector3d centre = l + 0.6 * margin * direction * unit(rng);
    if (!world.Gather(centre, radius + margin, &cache)) continue;
    const double length = std::pow(10.0, -3.0 + 3.9 * unit(rng));  // 1 um .. 8 mm.
    const Vector3d dir = Vector3d{u(rng), u(rng), 0.7 * u(rng)}.normalized();
    const Vector3d p = l + length * dir;
    world.SweepSphere(l, p, radius, &cache, &cached);
    world.SweepSphere(l, p, radius, &plain);
    ASSERT_EQ(cached.status, plain.status) << q;
    ASSERT_EQ(cached.s, plain.s) << q;
    if (cached.status == SweepStatus::kPenetrating) {
      // Both name the deepest penetration, checked against every triangle.
      double nearest = std::numeric_limits<double>::infinity();
      for (std::size_t t = 0; t < world.num_triangles(); ++t) {
        nearest = std::min(nearest, atc::testing::PointTriangleDistance(l, world.triangle(t)));
      }
      for (const SweepResult* res : {&cached, &plain}) {
        EXPECT_NEAR(res->penetration_mm, radius - nearest, 1e-9) << q;
        EXPECT_NEAR(
            atc::testing::PointTriangleDistance(l, world.triangle(res->penetrating_triangle)),
            nearest, 1e-9)
            << q;
      }
    }
    EXPECT_EQ(cached.contacts_truncated, plain.contacts_truncated) << q;
    EXPECT_EQ(ContactSet(cached), ContactSet(plain)) << q;
    (cached.from_cache ? from_cache : fell_back) += 1;
    in_contact += cached.status == SweepStatus::kHit && cached.s == 0.0;
    penetrating += cached.status == SweepStatus::kPenetrating;
  }
  EXPECT_GT(from_cache, 800);
  EXPECT_GT(fell_back, 200);
  EXPECT_GT(in_contact, 300);
  EXPECT_GT(penetrating, 50);
}

// The hardest case for the cache's bound: the first contact is with a triangle
// just outside the gathered ball while cached neighbours are hit a little
// later. The cached sweep must still find the first one (by falling back).
TEST(SweepCacheProperty, FirstContactJustOutsideTheBallIsNotMissed) {
  const TriangleMesh mesh = MakeHeightField(-10, 10, -10, 10, 80, Terrain);
  const CollisionWorld world(mesh);
  auto rng = atc::testing::MakeRng(29);
  std::uniform_real_distribution<double> u(-6, 6);
  std::uniform_real_distribution<double> unit(0, 1);
  SweepCache cache(4096);
  SweepResult cached, plain;
  int checked = 0;
  for (int q = 0; q < 3000; ++q) {
    const double radius = 0.5 + 2.5 * unit(rng);
    const double x = u(rng), y = u(rng);
    // Above the terrain by 1 um .. 1 mm, moving down and sideways into it.
    const Vector3d l(x, y, Terrain(x, y) + radius + std::pow(10.0, -3.0 + 3.0 * unit(rng)));
    if (world.Distance(l, 10.0) <= radius + 1e-6) continue;
    const Vector3d p = l + Vector3d{2.0 * u(rng) / 6.0, 2.0 * u(rng) / 6.0, -1.5};
    world.SweepSphere(l, p, radius, &plain);
    if (plain.status != SweepStatus::kHit || plain.s == 0.0) continue;
    const double d_first =
        atc::testing::PointTriangleDistance(l, world.triangle(plain.contacts[0].triangle));
    ASSERT_TRUE(world.Gather(l, d_first - 1e-6, &cache));
    world.SweepSphere(l, p, radius, &cache, &cached);
    ASSERT_EQ(cached.status, plain.status) << q;
    ASSERT_EQ(cached.s, plain.s) << q;
    EXPECT_EQ(ContactSet(cached), ContactSet(plain)) << q;
    ++checked;
  }
  EXPECT_GT(checked, 700);
}

TEST(SweepCache, OverflowLeavesItInvalidAndSweepsFallBack) {
  const CollisionWorld world(MakeIcosphere({0, 0, 0}, 10, 4));
  SweepCache cache(8);
  EXPECT_FALSE(world.Gather({0, 0, -7.5}, 3.0, &cache));
  EXPECT_FALSE(cache.valid());
  SweepResult cached, plain;
  world.SweepSphere({0, 0, -7.4}, {0, 0, -9}, 2.5, &cache, &cached);
  world.SweepSphere({0, 0, -7.4}, {0, 0, -9}, 2.5, &plain);
  EXPECT_FALSE(cached.from_cache);
  EXPECT_EQ(cached.status, SweepStatus::kHit);
  EXPECT_EQ(cached.s, plain.s);
}

TEST(SweepCache, AnotherWorldsCacheIsNotUsed) {
  const CollisionWorld a(MakeIcosphere({0, 0, 0}, 10, 3));
  const CollisionWorld b(MakeIcosphere({0, 0, 0}, 10, 4));
  SweepCache cache;
  ASSERT_TRUE(a.Gather({0, 0, -7.5}, 3.0, &cache));
  SweepResult r;
  b.SweepSphere({0, 0, -7.4}, {0, 0, -9}, 2.5, &cache, &r);
  EXPECT_FALSE(r.from_cache);
  a.SweepSphere({0, 0, -7.4}, {0, 0, -9}, 2.5, &cache, &r);
  EXPECT_TRUE(r.from_cache);
}

TEST(SweepCache, RejectsBadInput) {
  EXPECT_THROW(SweepCache(0), std::exception);
  const CollisionWorld world(MakeIcosphere({0, 0, 0}, 10, 2));
  SweepCache cache;
  EXPECT_FALSE(world.Gather({NAN, 0, 0}, 3.0, &cache));
  EXPECT_FALSE(world.Gather({0, 0, 0}, -1.0, &cache));
  EXPECT_FALSE(world.Gather({0, 0, 0}, INFINITY, &cache));
  EXPECT_FALSE(cache.valid());
}

TEST(SweepCache, EmptyBallAnswersFreeMoves) {
  const CollisionWorld world(MakeIcosphere({0, 0, 0}, 10, 3));
  SweepCache cache;
  ASSERT_TRUE(world.Gather({0, 0, 0}, 4.0, &cache));
  EXPECT_EQ(cache.size(), 0);
  SweepResult r;
  world.SweepSphere({0, 0, 0}, {0.5, 0, 0}, 2.5, &cache, &r);
  EXPECT_TRUE(r.from_cache);
  EXPECT_EQ(r.status, SweepStatus::kFree);
}

TEST(SweepCache, GatherAndCachedSweepsNoAlloc) {
  const CollisionWorld world(MakeIcosphere({0, 0, 0}, 10, 5));
  SweepCache cache;
  SweepResult r;
  atc::testing::AllocationCounter counter;
  for (int i = 0; i < 100; ++i) {
    const Vector3d l(0.01 * i, 0, -7.4);
    world.Gather(l, 2.8, &cache);
    world.SweepSphere(l, l + Vector3d(0.05, 0.02, -1.0), kR, &cache, &r);
  }
  EXPECT_EQ(counter.count(), 0u);
}

// TouchesFace against the geometry worked out by hand: the closest point of
// the triangle z = 0, x, y >= 0, x + y <= 10 lies on its face exactly when the
// foot (x, y) of q is inside it, and the distance is then |z|.
TEST(CollisionWorld, TouchesFaceOnlyInTheFaceInteriorWithinTheContactTolerance) {
  const CollisionWorld world(std::vector<Triangle>{
      {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}}, {{20, 0, 0}, {21, 0, 0}, {22, 0, 0}}});  // No area.
  const SweepOptions options;
  EXPECT_TRUE(world.TouchesFace(0, {2, 2, kR}, kR, options));
  EXPECT_TRUE(world.TouchesFace(0, {2, 2, -kR}, kR, options));  // The back side.
  EXPECT_TRUE(world.TouchesFace(0, {2, 2, kR + 0.5 * options.contact_tolerance_mm}, kR, options));
  EXPECT_FALSE(world.TouchesFace(0, {2, 2, kR + 2.0 * options.contact_tolerance_mm}, kR, options));
  // Touching, but at the edge x = 0 (the foot is outside the face).
  EXPECT_FALSE(world.TouchesFace(0, {-0.5, 2, std::sqrt(kR * kR - 0.25)}, kR, options));
  // At the vertex (10, 0, 0).
  EXPECT_FALSE(world.TouchesFace(0, {10.5, -0.5, 2.4}, kR, options));
  EXPECT_FALSE(world.TouchesFace(1, {21, 0, kR}, kR, options));
  EXPECT_FALSE(world.TouchesFace(-1, {2, 2, kR}, kR, options));
  EXPECT_FALSE(world.TouchesFace(2, {2, 2, kR}, kR, options));
  // What a sweep from there reports for a move into the face: a face contact at s = 0.
  SweepResult r;
  world.SweepSphere({2, 2, kR}, {2.1, 2, kR - 1}, kR, &r, options);
  ASSERT_EQ(r.status, SweepStatus::kHit);
  EXPECT_EQ(r.s, 0.0);
  ASSERT_GE(r.num_contacts, 1);
  EXPECT_EQ(r.contacts[0].triangle, 0);
  EXPECT_EQ(r.contacts[0].feature, ContactFeature::kFace);
}

TEST(CollisionWorld, RejectsNonFinite) {
  EXPECT_THROW(CollisionWorld(std::vector<Triangle>{{{0, 0, NAN}, {1, 0, 0}, {0, 1, 0}}}),
               std::exception);
}

}  // namespace
}  // namespace atc::geometry
