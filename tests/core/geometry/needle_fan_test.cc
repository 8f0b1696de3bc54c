// Needle fans on the open boundary of a mesh, swept from contact: a sphere
// touching the fan's long edge and moving into it must never pass through,
// checked against an independent oracle (dense sampling of the distance from
// the swept centre to the fan's edges as segments). Also the weld (against an
// all-pairs weld) and CleanMesh's counts.
#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "atc/geometry/collision_world.h"
#include "atc/geometry/tolerances.h"
#include "atc/geometry/triangle_mesh.h"

#include "utils/brute_force.h"

namespace atc::geometry {
namespace {

using Eigen::Vector3d;

// Distance from q to the segment ab, by clamped projection (degenerate ab is a point).
double PointSegment(const Vector3d& q, const Vector3d& a, const Vector3d& b) {
  const Vector3d e = b - a;
  const double ee = e.squaredNorm();
  const double u = ee > 0.0 ? std::clamp((q - a).dot(e) / ee, 0.0, 1.0) : 0.0;
  return (q - (a + u * e)).norm();
}

// A unit vector perpendicular to e.
Vector3d Perpendicular(const Vector3d& e, std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Vector3d v{g(rng), g(rng), g(rng)};
  v -= v.dot(e) / e.squaredNorm() * e;
  return v.normalized();
}

// A fan of needles from A along the line A -> B: corners Q_1 .. Q_k at
// increasing parameters, each offset from the line by `aspect` times |AB| in a
// random direction, triangles (A, Q_i, Q_i+1). One well-shaped triangle
// (A, Q_1, Z) holds the fan at its first edge; beyond Q_1 only the needles
// cover the line: the fan is the open boundary there.
struct Fan {
  TriangleMesh mesh;
  Vector3d a, b;
};

Fan MakeFan(double aspect, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Fan fan;
  // Away from the origin, as a constraint in a patient frame is.
  fan.a = Vector3d{40 + 20 * u(rng), -30 + 20 * u(rng), 10 + 20 * u(rng)};
  const Vector3d dir = Perpendicular(Vector3d{u(rng), u(rng), 1.0}, rng);
  const double length = 5.0 + 15.0 * u(rng);
  fan.b = fan.a + length * dir;
  const int k = 2 + static_cast<int>(6 * u(rng));
  fan.mesh.vertices.push_back(fan.a);
  std::vector<double> t(k);
  for (double& ti : t) ti = 0.1 + 0.9 * u(rng);
  std::sort(t.begin(), t.end());
  t.back() = 1.0;
  for (int i = 0; i < k; ++i) {
    const double along = 2 * u(rng) - 1;
    const Vector3d off = aspect * length * along * Perpendicular(dir, rng);
    fan.mesh.vertices.push_back(fan.a + t[i] * (fan.b - fan.a) + off);
  }
  for (int i = 1; i < k; ++i) fan.mesh.faces.push_back({0, i, i + 1});
  const Vector3d z = fan.a - 3.0 * dir + 4.0 * Perpendicular(dir, rng);
  fan.mesh.vertices.push_back(z);
  fan.mesh.faces.push_back({0, 1, static_cast<std::int32_t>(fan.mesh.vertices.size() - 1)});
  return fan;
}

// The oracle: distance from q to the fan as drawn (every edge of every needle
// as a segment, the holding triangle exactly). A needle lies within its
// altitude (aspect * |AB|, at most 2e-9 mm here) of its edges.
double OracleDistance(const Vector3d& q, const TriangleMesh& raw) {
  double d = std::numeric_limits<double>::infinity();
  const std::size_t holder = raw.num_triangles() - 1;
  for (std::size_t i = 0; i < raw.num_triangles(); ++i) {
    const Triangle t = raw.triangle(i);
    if (i == holder) {
      d = std::min(d, atc::testing::PointTriangleDistance(q, t));
      continue;
    }
    d = std::min(
        {d, PointSegment(q, t.a, t.b), PointSegment(q, t.b, t.c), PointSegment(q, t.c, t.a)});
  }
  return d;
}

struct Tally {
  int moves{0};
  int passed{0};  // The centre came closer than r - tolerance to the fan.
  int penetrating{0};
};

// Sweeps `moves` spheres that touch the long edge A-Q_i+1 of a random needle
// beyond Q_i (where only the fan covers the line) and move into it (straight,
// or tilted by up to 0.3 rad), 0.2 to 2 mm, against `world`; counts the moves
// whose swept centre comes closer than r - 1e-6 mm to the fan as drawn
// anywhere before the reported stop.
void SweepInto(const Fan& fan, const CollisionWorld& world, int moves, std::mt19937_64& rng,
               Tally* tally) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::size_t needles = fan.mesh.num_triangles() - 1;
  int rejected = 0;
  for (int i = 0; i < moves; ++i) {
    const auto& f =
        fan.mesh.faces[std::min(needles - 1, static_cast<std::size_t>(u(rng) * needles))];
    const Vector3d& q_in = fan.mesh.vertices[f[1]];
    const Vector3d& q_out = fan.mesh.vertices[f[2]];
    const Vector3d e = q_out - fan.a;
    const double w_in = (q_in - fan.a).dot(e) / e.squaredNorm();
    const double w = w_in + (1.0 - w_in) * (0.02 + 0.96 * u(rng));
    const double r = 0.5 + 2.5 * u(rng);
    const Vector3d d = Perpendicular(e, rng);
    const Vector3d l = fan.a + w * e + r * d;
    // From contact with the fan alone: a start that the holding triangle
    // would already stop (or that penetrates it) tests nothing here.
    if (atc::testing::PointTriangleDistance(l, fan.mesh.triangle(needles)) < r + 1e-3) {
      if (++rejected > 100 * moves) break;  // No such start on this fan.
      --i;
      continue;
    }
    Vector3d into = -d;
    if (u(rng) < 0.5) {
      const double tilt = 0.3 * u(rng);
      into = (into + tilt * Perpendicular(d, rng)).normalized();
    }
    const Vector3d p = l + (0.2 + 1.8 * u(rng)) * into;
    SweepResult res;
    world.SweepSphere(l, p, r, &res);
    ++tally->moves;
    if (res.status == SweepStatus::kPenetrating) {
      ++tally->penetrating;
      continue;
    }
    const double s_stop = res.status == SweepStatus::kHit ? res.s : 1.0;
    double closest = std::numeric_limits<double>::infinity();
    constexpr int kSamples = 128;
    for (int j = 0; j <= kSamples; ++j) {
      closest = std::min(closest, OracleDistance(l + (s_stop * j / kSamples) * (p - l), fan.mesh));
    }
    if (closest < r - 1e-6) ++tally->passed;
  }
}

TEST(NeedleFan, FromContactNoPassThroughAfterCleanMesh) {
  std::mt19937_64 rng(20261220);
  // Needles from the rounding level of double to just above the needle
  // threshold (which stay triangles).
  const double aspects[] = {1e-15, 1e-13, 1e-12, 1e-11, 1e-10, 1e-9, 3e-8};
  for (const double aspect : aspects) {
    Tally before, after;
    for (int scene = 0; scene < 40; ++scene) {
      const Fan fan = MakeFan(aspect, rng);
      TriangleMesh clean = fan.mesh;
      const MeshCleanReport report = CleanMesh(&clean, MeshCleanOptions{});
      if (aspect <= 0.1 * tolerances::kNeedleAspect) {
        // Every needle goes; its uncovered edges stay as segments.
        EXPECT_EQ(report.needles_collapsed + report.degenerate_collapsed,
                  fan.mesh.num_triangles() - 1);
        EXPECT_GT(report.segments_kept, 0u);
      }
      std::mt19937_64 moves_rng(rng());
      std::mt19937_64 same_moves = moves_rng;
      SweepInto(fan, CollisionWorld(fan.mesh), 50, moves_rng, &before);
      SweepInto(fan, CollisionWorld(clean), 50, same_moves, &after);
    }
    std::printf("aspect %.0e: %d moves, pass-through %d before CleanMesh, %d after\n", aspect,
                after.moves, before.passed, after.passed);
    EXPECT_EQ(after.passed, 0) << "aspect " << aspect;
    EXPECT_EQ(after.penetrating, 0) << "aspect " << aspect;
  }
}

TEST(CleanMesh, WeldAgreesWithAllPairs) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  std::uniform_real_distribution<double> jitter(-1e-5, 1e-5);
  TriangleMesh mesh;
  // Clusters: points 1e-5 apart per axis around well separated centres.
  for (int c = 0; c < 300; ++c) {
    const Vector3d centre{u(rng), u(rng), u(rng)};
    const int n = 1 + c % 3;
    for (int k = 0; k < n; ++k) {
      mesh.vertices.push_back(centre + Vector3d{jitter(rng), jitter(rng), jitter(rng)});
    }
  }
  const std::int32_t nv = static_cast<std::int32_t>(mesh.vertices.size());
  for (std::int32_t i = 0; i + 2 < nv; i += 3) mesh.faces.push_back({i, i + 1, i + 2});
  const double tol = 1e-4;
  // All-pairs: each vertex goes to the first earlier representative within tol.
  std::vector<std::int32_t> rep(nv);
  int welded = 0;
  for (std::int32_t i = 0; i < nv; ++i) {
    rep[i] = i;
    double best = tol;
    for (std::int32_t j = 0; j < i; ++j) {
      const double d = (mesh.vertices[i] - mesh.vertices[j]).norm();
      if (rep[j] == j && d <= best && (rep[i] == i || d < best)) {
        rep[i] = j;
        best = d;
      }
    }
    welded += rep[i] != i;
  }
  TriangleMesh clean = mesh;
  MeshCleanOptions options;
  options.weld_tolerance_mm = tol;
  const MeshCleanReport report = CleanMesh(&clean, options);
  EXPECT_EQ(report.vertices_welded, static_cast<std::size_t>(welded));
  EXPECT_GT(welded, 100);
  EXPECT_LE(report.max_weld_distance_mm, tol);
  // Every kept corner is its all-pairs representative's position.
  std::size_t kept = 0;
  for (const auto& f : mesh.faces) {
    const std::int32_t r0 = rep[f[0]], r1 = rep[f[1]], r2 = rep[f[2]];
    if (r0 == r1 || r1 == r2 || r0 == r2) continue;
    ASSERT_LT(kept, clean.faces.size());
    const Triangle t = clean.triangle(kept++);
    EXPECT_EQ(t.a, mesh.vertices[r0]);
    EXPECT_EQ(t.b, mesh.vertices[r1]);
    EXPECT_EQ(t.c, mesh.vertices[r2]);
  }
}

TEST(CleanMesh, SharedEdgesGoAndBoundaryEdgesStayAsSegments) {
  // Two triangles sharing 0-1; a cap (0, 4, 1) across 0-1 whose corner 4 lies
  // 1e-12 mm off the edge, and a zero-area triangle (1, 2, 5) with 5 on 1-2 extended.
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {10, 10, 0}, {5, -1e-12, 0}, {20, -10, 0}};
  mesh.faces = {{0, 1, 2}, {1, 3, 2}, {0, 4, 1}, {1, 2, 5}};
  MeshCleanOptions options;
  const MeshCleanReport report = CleanMesh(&mesh, options);
  EXPECT_EQ(report.needles_collapsed, 1u);
  EXPECT_EQ(report.degenerate_collapsed, 1u);
  // Kept: 0-4, 4-1 (the cap's open edges; 0-1 is the first triangle's), and
  // 2-5, 5-1 (1-2 is shared).
  ASSERT_EQ(mesh.num_triangles(), 6u);
  EXPECT_EQ(report.segments_kept, 4u);
  for (std::size_t i = 2; i < 6; ++i) EXPECT_EQ(mesh.faces[i][1], mesh.faces[i][2]);
  const MeshStats stats = AnalyzeMesh(mesh);
  EXPECT_EQ(stats.segments, 4u);
  EXPECT_EQ(stats.degenerate_faces, 0u);
  // The sweep stops at a kept segment: a sphere above the cap's open edge.
  const CollisionWorld world(mesh);
  SweepResult res;
  // A sphere coming down onto the segment 5-1, which only segments cover.
  world.SweepSphere({15, -5, 2}, {15, -5, -2}, 0.5, &res);
  ASSERT_EQ(res.status, SweepStatus::kHit);
  EXPECT_NEAR(res.s, 0.375, 1e-12);
}

}  // namespace
}  // namespace atc::geometry
