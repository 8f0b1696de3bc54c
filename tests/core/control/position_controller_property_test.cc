// Property tests of the position controller: random meshes and random hand
// motions; the invariants are checked on every iteration by independent brute
// force (tests/utils/brute_force.h).
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "atc/control/position_controller.h"
#include "atc/geometry/primitives.h"

#include "utils/brute_force.h"
#include "utils/test_meshes.h"

namespace atc::control {
namespace {

using Eigen::Vector3d;
using geometry::TriangleMesh;

#if defined(__SANITIZE_ADDRESS__)
constexpr int kScale = 10;  // Sanitizer builds run a tenth; the release run keeps >= 1e5.
#else
constexpr int kScale = 1;
#endif

struct Stats {
  long iterations = 0, contacts = 0, free = 0, specials = 0, stuck = 0;
  long sweeps = 0, cached_sweeps = 0, gathers = 0;
};

// Runs `iterations` controller steps with a random hand: a random walk with
// slow drift, pushes toward `attractor` (into the constraints), occasional
// jumps of several mm; checks every invariant on every step.
void RunRandomHand(const TriangleMesh& mesh, double radius, const Vector3d& start,
                   const Vector3d& attractor, double box, int iterations, std::uint64_t seed,
                   Stats* stats) {
  const geometry::CollisionWorld world(mesh);
  const atc::testing::BruteForce brute(mesh);
  PositionControllerOptions options;
  options.radius_mm = radius;
  PositionController ctrl(&world, options);
  auto rng = atc::testing::MakeRng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  ASSERT_EQ(ctrl.Step(start).status, ControlStatus::kFree);
  Vector3d home = start;
  Vector3d velocity = Vector3d::Zero();
  const double r = radius;
  const double cap = r + 0.01;
  for (int i = 0; i < iterations; ++i) {
    // Hand model: Ornstein-Uhlenbeck velocity (mm per step) plus pull toward
    // the attractor, jumps of 1-6 mm with probability 2 %, kept in the box.
    velocity = 0.9 * velocity + 0.05 * Vector3d{gauss(rng), gauss(rng), gauss(rng)} +
               0.02 * (attractor - home).normalized();
    home += velocity;
    if (uni(rng) < 0.02) {
      const double jump = 1.0 + 5.0 * uni(rng);
      home += jump * atc::testing::RandomUnitVector(rng);
    }
    home = home.cwiseMax(Vector3d::Constant(-box)).cwiseMin(Vector3d::Constant(box));

    const Vector3d l = ctrl.last_valid();
    const ControlOutput& o = ctrl.Step(home);
    ++stats->iterations;
    ASSERT_NE(o.status, ControlStatus::kPenetrating) << "iteration " << i;
    ASSERT_NE(o.status, ControlStatus::kInvalidInput);
    // 1. The sphere at the target is at least r - 1e-6 from every triangle.
    const double d_target = brute.Distance(o.target, cap);
    ASSERT_GE(d_target, r - 1e-6) << "iteration " << i << " target " << o.target.transpose();
    // 2. The segment l -> target is collision-free.
    ASSERT_GE(brute.SegmentDistance(l, o.target, cap), r - 1e-6)
        << "iteration " << i << " " << l.transpose() << " -> " << o.target.transpose();
    // 3. When the direct sweep l -> home is clearly free, the target is home.
    const double d_direct = brute.SegmentDistance(l, home, cap);
    if (d_direct >= r + 1e-6) {
      ASSERT_EQ(o.target, home) << "iteration " << i;
      ++stats->free;
    } else {
      ++stats->contacts;
    }
    // 4. Moving away from every touched constraint never sticks.
    const Vector3d m = home - l;
    if (m.norm() > 1e-6) {
      bool away = true;
      for (const auto& eta : brute.TouchNormals(l, r + 1e-6)) away = away && m.dot(eta) > 1e-6;
      if (away) {
        ASSERT_GT((o.target - l).norm(), 0.0) << "iteration " << i;
      }
    }
    stats->specials += o.special_case;
    stats->stuck += o.status == ControlStatus::kStuck;
    stats->sweeps += o.sweeps;
    stats->cached_sweeps += o.cached_sweeps;
    stats->gathers += o.gathered;
  }
}

TEST(PositionControllerProperty, RandomTriangleSoups) {
  Stats stats;
  for (int scene = 0; scene < 4; ++scene) {
    auto rng = atc::testing::MakeRng(100 + scene);
    std::uniform_real_distribution<double> u(-12, 12), small(-4, 4);
    TriangleMesh mesh;
    for (int i = 0; i < 120; ++i) {
      const Vector3d c{u(rng), u(rng), u(rng)};
      if (c.norm() < 5) continue;  // Leave room to start at the origin.
      const auto base = static_cast<std::int32_t>(mesh.vertices.size());
      for (int k = 0; k < 3; ++k)
        mesh.vertices.push_back(c + Vector3d{small(rng), small(rng), small(rng)});
      mesh.faces.push_back({base, base + 1, base + 2});
    }
    RunRandomHand(mesh, 1.5, Vector3d::Zero(), Vector3d(6, 3, -2), 14, 7000 / kScale, 200 + scene,
                  &stats);
  }
  EXPECT_GT(stats.contacts, stats.iterations / 10);
}

TEST(PositionControllerProperty, TerrainsSlidingAndJumping) {
  Stats stats;
  for (int scene = 0; scene < 3; ++scene) {
    auto rng = atc::testing::MakeRng(300 + scene);
    std::uniform_real_distribution<double> ph(0, 6.28);
    const double p1 = ph(rng), p2 = ph(rng), amp = 1.0 + scene;
    const TriangleMesh mesh =
        geometry::MakeHeightField(-15, 15, -15, 15, 24, [&](double x, double y) {
          return amp * std::sin(0.4 * x + p1) * std::cos(0.3 * y + p2) +
                 0.3 * std::sin(1.7 * x * y / 15);
        });
    RunRandomHand(mesh, 2.5, Vector3d(0, 0, 8), Vector3d(0, 0, -10), 14, 12000 / kScale,
                  400 + scene, &stats);
  }
  EXPECT_GT(stats.contacts, stats.iterations / 3);
  // The invariants above held for sweeps answered from the cache as well as
  // for its gathers and fall-backs.
  EXPECT_GT(stats.cached_sweeps, stats.sweeps / 2);
  EXPECT_GT(stats.sweeps - stats.cached_sweeps, 100);
  EXPECT_GT(stats.gathers, 100);
}

// The sweep cache changes only the speed: from the same l and home, an
// iteration with the cache and one without it give the same output. Each step
// re-seeds the cache-free controller at the cached one's l, so that the two
// never drift apart by the order in which equal contacts were found.
TEST(PositionControllerProperty, SweepCacheDoesNotChangeTheIteration) {
  const TriangleMesh mesh = geometry::MakeHeightField(-15, 15, -15, 15, 90, [](double x, double y) {
    return 2.0 * std::sin(0.4 * x) * std::cos(0.3 * y) + 0.15 * std::sin(3.1 * x + 2.7 * y);
  });
  const geometry::CollisionWorld world(mesh);
  PositionControllerOptions uncached_options;
  uncached_options.cache_margin_mm = 0.0;
  PositionController cached(&world, {});
  PositionController uncached(&world, uncached_options);
  auto rng = atc::testing::MakeRng(700);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Vector3d home(-10, 0, 8);
  ASSERT_EQ(cached.Step(home).status, ControlStatus::kFree);
  long compared = 0, contacts = 0, from_cache = 0, far = 0;
  for (int i = 0; i < 20000 / kScale; ++i) {
    // A hand rastering along x at 15 um per step, pressing 0..1.5 mm into the
    // terrain, with tremor and occasional jumps of up to 6 mm.
    const double x = -10 + std::fmod(0.015 * i, 20.0);
    const double y = 6.0 * std::sin(0.0007 * i) + 0.1 * gauss(rng);
    const double z = 2.0 * std::sin(0.4 * x) * std::cos(0.3 * y) + 2.5 - 1.5 * uni(rng);
    home = Vector3d(x, y, z);
    if (uni(rng) < 0.02) {
      const double jump = 6.0 * uni(rng);
      home += jump * atc::testing::RandomUnitVector(rng);
    }
    uncached.Reset();
    ASSERT_TRUE(uncached.ResetAt(cached.last_valid())) << i;
    const ControlOutput a = cached.Step(home);
    const ControlOutput& b = uncached.Step(home);
    ASSERT_EQ(a.status, b.status) << i;
    EXPECT_EQ(a.phases, b.phases) << i;
    EXPECT_EQ(a.sweeps, b.sweeps) << i;
    EXPECT_EQ(a.num_normals, b.num_normals) << i;
    EXPECT_EQ(b.cached_sweeps, 0) << i;
    // Equal contacts may come in another order (hence other rounding in the SVD).
    const double diff = (a.target - b.target).norm();
    EXPECT_LE(diff, 1e-12) << i;
    far += diff > 0.0;
    ++compared;
    contacts += a.status != ControlStatus::kFree;
    from_cache += a.cached_sweeps;
  }
  EXPECT_GT(contacts, compared / 2);
  EXPECT_GT(from_cache, compared / 2);
  RecordProperty("targets_not_bitwise_equal", static_cast<int>(far));
}

TEST(PositionControllerProperty, ConcavePocketCornersAndWalls) {
  // The cuboid pocket seen from inside (floor and four walls, open top), with
  // fine tessellation: concave edges and three-plane corners everywhere.
  Stats stats;
  const TriangleMesh mesh = geometry::MakeBox({-15, -15, -15}, {15, 15, 5}, 6, /*open_top=*/true);
  const Vector3d corners[] = {{14, 14, -14}, {-14, 14, -14}, {14, -14, -14}, {-14, -14, -14}};
  for (int k = 0; k < 4; ++k) {
    RunRandomHand(mesh, 2.5, Vector3d(0, 0, 0), corners[k], 17, 12000 / kScale, 500 + k, &stats);
  }
  EXPECT_GT(stats.contacts, stats.iterations / 3);
  EXPECT_GT(stats.stuck + stats.specials, 0);
}

TEST(PositionControllerProperty, SpheresInsideAndOutside) {
  Stats stats;
  const TriangleMesh ball = geometry::MakeIcosphere({0, 0, 0}, 10, 3);
  RunRandomHand(ball, 2.5, Vector3d(0, 0, 0), Vector3d(20, 0, 0), 9, 15000 / kScale, 600, &stats);
  RunRandomHand(ball, 2.5, Vector3d(0, 0, 15), Vector3d(0, 0, 0), 16, 15000 / kScale, 601, &stats);
  const TriangleMesh bowl = geometry::MakeSphereCap({0, 0, 0}, 15, M_PI / 2, 24, 48);
  RunRandomHand(bowl, 2.5, Vector3d(0, 0, 0), Vector3d(0, 0, -30), 16, 12000 / kScale, 602, &stats);
  EXPECT_GT(stats.contacts, stats.iterations / 3);
}

}  // namespace
}  // namespace atc::control
