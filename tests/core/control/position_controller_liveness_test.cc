// Liveness of the position controller: it deflects whenever a sliding move
// exists, on meshes as CAD tools export them (float32 vertices, coplanar
// tessellations, near-parallel creases). A hand presses 0.3-1 mm into the
// surface and slides at 15-20 mm/s (1 ms iterations), with 2 mm stroke
// reversals in one iteration. Every iteration is compared with an independent
// oracle: the exact sliding target, i.e. the projection of home onto the
// feasible set of burr centres, which for these convex cases is the
// intersection of the triangles' planes offset by the burr radius.
//
// Both settings of PositionControllerOptions::slide_after_contact are run: no
// iteration may be stuck with either. The distance to the exact target is
// checked with sliding on: the paper's rule (off, the default) ends an
// iteration at its first contact with s > 0, so it lags by up to that
// iteration's remaining travel (e.g. 2 mm after a jump onto the surface).
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "atc/control/position_controller.h"
#include "atc/geometry/primitives.h"

#include "utils/test_meshes.h"

namespace atc::control {
namespace {

using Eigen::Vector3d;
using geometry::CollisionWorld;
using geometry::TriangleMesh;
constexpr double kR = 2.5;

#if defined(__SANITIZE_ADDRESS__)
constexpr int kTicks = 300;  // Sanitizer builds run fewer iterations per scene.
#else
constexpr int kTicks = 1200;
#endif

// n . x >= b.
struct HalfSpace {
  Vector3d n;
  double b;
};

// The projection of h onto {x : n_i . x >= b_i} by a primal active-set method
// (Nocedal & Wright, Algorithm 16.3, Hessian I) from the feasible point x0.
// Written independently of the controller: it solves the global problem over
// every half-space with an SVD null space and least-squares multipliers.
Vector3d ProjectOntoPolytope(const Vector3d& h, const std::vector<HalfSpace>& hs, Vector3d x) {
  std::vector<int> work;
  for (int iter = 0; iter < 500; ++iter) {
    const Vector3d g = h - x;
    Vector3d p = g;
    Eigen::MatrixXd a(work.size(), 3);
    for (std::size_t k = 0; k < work.size(); ++k) a.row(k) = hs[work[k]].n.transpose();
    if (!work.empty()) {
      Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
      const auto& sv = svd.singularValues();
      int rank = 0;
      for (int k = 0; k < sv.size(); ++k) rank += sv[k] > 1e-13 * sv[0] ? 1 : 0;
      const Eigen::MatrixXd null = svd.matrixV().rightCols(3 - rank);
      p = null * (null.transpose() * g);
    }
    // Zero up to the rounding of coordinates of this magnitude.
    if (p.norm() <= 1e-14 * (1.0 + x.cwiseAbs().maxCoeff() + h.cwiseAbs().maxCoeff())) {
      if (work.empty()) return x;
      const Eigen::VectorXd lambda = a.transpose().colPivHouseholderQr().solve(x - h);
      Eigen::Index j = 0;
      if (lambda.minCoeff(&j) >= -1e-12) return x;
      work.erase(work.begin() + j);
      continue;
    }
    double alpha = 1.0;
    int blocking = -1;
    for (int i = 0; i < static_cast<int>(hs.size()); ++i) {
      if (std::find(work.begin(), work.end(), i) != work.end()) continue;
      const double ap = hs[i].n.dot(p);
      if (ap >= 0.0) continue;
      const double t = std::max(0.0, (hs[i].b - hs[i].n.dot(x)) / ap);
      if (t < alpha) {
        alpha = t;
        blocking = i;
      }
    }
    x += alpha * p;
    if (blocking >= 0) work.push_back(blocking);
  }
  ADD_FAILURE() << "oracle did not converge";
  return x;
}

// What a binary STL stores: every coordinate rounded to float.
TriangleMesh Float32(TriangleMesh m) {
  for (Vector3d& v : m.vertices) v = v.cast<float>().cast<double>();
  return m;
}

TriangleMesh Transformed(TriangleMesh m, const Eigen::Matrix3d& rot, const Vector3d& offset) {
  for (Vector3d& v : m.vertices) v = rot * v + offset;
  return m;
}

// Each triangle's plane offset by kR toward `inside` (a point on the burr's side).
std::vector<HalfSpace> OffsetHalfSpaces(const TriangleMesh& m, const Vector3d& inside) {
  std::vector<HalfSpace> hs;
  for (std::size_t i = 0; i < m.num_triangles(); ++i) {
    const auto t = m.triangle(i);
    Vector3d n = (t.b - t.a).cross(t.c - t.a);
    if (n.norm() == 0.0) continue;
    n.normalize();
    if (n.dot(inside - t.a) < 0.0) n = -n;
    hs.push_back({n, n.dot(t.a) + kR});
  }
  return hs;
}

// A hand stroke: home slides along `dir` (unit, tangent) at `speed_mm_s`,
// reversing every `stroke_ticks` with a jump of 2 mm in the new direction, and
// pressing `press_mm` below the offset surface given by `surface(x)` (which
// maps a point to its home: the caller presses it in).
struct Stroke {
  Vector3d centre;
  Vector3d dir;
  Vector3d side;
  double speed_mm_s;
  int stroke_ticks;
};

Vector3d StrokePoint(const Stroke& s, int tick) {
  // Triangle wave of the along-stroke coordinate, a slow sideways drift, and
  // a 2 mm jump at each reversal (the hand snaps back).
  const double step = s.speed_mm_s * 1e-3;
  const int period = 2 * s.stroke_ticks;
  const int phase = tick % period;
  const double along = phase < s.stroke_ticks
                           ? step * phase - 0.5 * step * s.stroke_ticks
                           : 0.5 * step * s.stroke_ticks - step * (phase - s.stroke_ticks) - 2.0;
  const double sideways = 2.0 * std::sin(2e-3 * tick);
  return s.centre + along * s.dir + sideways * s.side;
}

struct LivenessStats {
  double max_error = 0.0;
  double sum_error = 0.0;
  int ticks = 0;
  int stuck = 0;
  int first_stuck = -1;
  int worst_tick = -1;
  int worst_phases = 0;
  ControlStatus worst_status = ControlStatus::kFree;
};

// Runs the controller along `homes`, comparing each target with the oracle
// (the projection of home onto the half-spaces, warm-started from the last
// oracle answer). A tick is stuck when the target did not move although the
// exact target is more than 1 um away.
LivenessStats RunLiveness(const TriangleMesh& mesh, const std::vector<HalfSpace>& hs,
                          const Vector3d& start, const std::vector<Vector3d>& homes, bool slide,
                          int jump_period = 0) {
  const CollisionWorld world(mesh);
  PositionControllerOptions options;
  options.slide_after_contact = slide;
  PositionController ctrl(&world, options);
  LivenessStats st;
  EXPECT_EQ(ctrl.Step(start).status, ControlStatus::kFree);
  Vector3d last = start;
  Vector3d oracle = start;
  for (const Vector3d& home : homes) {
    oracle = ProjectOntoPolytope(home, hs, oracle);
    const ControlOutput& o = ctrl.Step(home);
    EXPECT_NE(o.status, ControlStatus::kPenetrating);
    EXPECT_GE(world.Distance(o.target, 2 * kR), kR - 1e-6) << o.target.transpose();
    // A 2 mm jump across a curved lat/long mesh crosses a dozen creases, one
    // sweep each: the iteration of the jump may use up max_sweeps before it
    // reaches the exact target, and the next two catch up (they are checked
    // for being stuck, not for the distance).
    const bool jump = jump_period > 0 && st.ticks > 0 && st.ticks % jump_period <= 2;
    const double err = jump ? 0.0 : (o.target - oracle).norm();
    if (err > st.max_error) {
      st.max_error = err;
      st.worst_tick = st.ticks;
      st.worst_phases = o.phases;
      st.worst_status = o.status;
    }
    st.sum_error += err;
    const bool stuck = (o.target - last).norm() <= 1e-9 && (oracle - last).norm() > 1e-3;
    if (stuck && st.first_stuck < 0) st.first_stuck = st.ticks;
    st.stuck += stuck ? 1 : 0;
    ++st.ticks;
    last = o.target;
  }
  return st;
}

// Where the largest error occurred, for failure messages.
std::string Worst(const LivenessStats& st) {
  return "worst tick " + std::to_string(st.worst_tick) + " (" + std::to_string(st.worst_phases) +
         " sweeps, " + ToString(st.worst_status) + ")";
}

Eigen::Matrix3d RandomRotation(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> angle(0.2, 3.0);
  return Eigen::AngleAxisd{angle(rng), atc::testing::RandomUnitVector(rng)}.toRotationMatrix();
}

// A plane through `offset` with normal rot * z, tessellated in square cells,
// stored as float32; home presses `press` mm into it while stroking.
LivenessStats RunPlane(double cell_mm, const Vector3d& offset, const Eigen::Matrix3d& rot,
                       double press, double speed, bool float32, bool slide) {
  const double half_u = 10.0, half_v = 4.0;
  const int nu = static_cast<int>(std::lround(2 * half_u / cell_mm));
  const int nv = static_cast<int>(std::lround(2 * half_v / cell_mm));
  TriangleMesh local = geometry::MakeQuadPatch({-half_u, -half_v, 0}, {2 * half_u, 0, 0},
                                               {0, 2 * half_v, 0}, nu, nv);
  TriangleMesh mesh = Transformed(local, rot, offset);
  if (float32) mesh = Float32(mesh);
  const Vector3d n = rot.col(2);
  // The exact plane (before rounding): the oracle's only half-space.
  const std::vector<HalfSpace> hs = {{n, n.dot(offset) + kR}};
  const Stroke s{offset + (kR - press) * n, rot.col(0), rot.col(1), speed, 300};
  std::vector<Vector3d> homes;
  for (int t = 0; t < kTicks; ++t) homes.push_back(StrokePoint(s, t));
  return RunLiveness(mesh, hs, offset + (kR + 1.0) * n, homes, slide);
}

// The mechanism of the stuck burr, reduced to two triangles: coplanar
// neighbours with the burr resting 1e-9 to 1e-6 mm from their shared edge, and
// near-parallel concave creases (1e-9 to 1e-3 rad, below and above the old
// normal-merge and rank tolerances).
TEST(PositionControllerLiveness, TwoTrianglesCoplanarOrCreasedNeverStick) {
  auto rng = atc::testing::MakeRng(13);
  for (double crease : {0.0, 1e-9, 1e-8, 1.5e-7, 1e-6, 2e-4, 1e-3}) {
    for (double gap : {1e-9, 1e-8, 1e-7, 3e-7, 1e-6}) {
      const Eigen::Matrix3d rot = RandomRotation(rng);
      const Vector3d offset(37.0, -12.0, 80.0);
      // Two triangles sharing the edge x = 0 (y from -20 to 20), the second
      // folded up by `crease` about it: a concave crease (a valley).
      TriangleMesh m;
      m.vertices = {{-20, -20, 0},
                    {0, -20, 0},
                    {0, 20, 0},
                    {20 * std::cos(crease), -20, 20 * std::sin(crease)},
                    {20 * std::cos(crease), 20, 20 * std::sin(crease)},
                    {-20, 20, 0}};
      m.faces = {{0, 1, 2}, {0, 2, 5}, {1, 3, 4}, {1, 4, 2}};
      const TriangleMesh mesh = Transformed(m, rot, offset);
      const std::vector<HalfSpace> hs = OffsetHalfSpaces(mesh, offset + 10 * rot.col(2));
      // The burr slides along the shared edge, its foot `gap` from it, pressing
      // 0.5 mm in and drifting across the edge by +-2 um.
      std::vector<Vector3d> homes;
      for (int t = 0; t < 400; ++t) {
        const double y = -4.0 + 0.02 * (t % 200) - (t >= 200 ? 2.0 : 0.0);
        const double x = gap + 2e-6 * std::sin(0.05 * t);
        homes.push_back(rot * Vector3d(x, y, kR - 0.5) + offset);
      }
      const Vector3d start = rot * Vector3d(gap, -4.0, kR + 0.5) + offset;
      for (bool slide : {false, true}) {
        const LivenessStats st = RunLiveness(mesh, hs, start, homes, slide);
        EXPECT_EQ(st.stuck, 0) << "crease " << crease << " gap " << gap << " slide " << slide
                               << " first stuck tick " << st.first_stuck;
        if (slide) {
          EXPECT_LE(st.max_error, 1e-6)
              << "crease " << crease << " gap " << gap << ", " << Worst(st);
        }
      }
    }
  }
}

// Tilted float32 planes at several poses, distances from the origin (up to
// 3 m) and cell sizes (0.1 to 4 mm): every iteration within 0.01 mm of the
// exact target (the rounding of the vertices moves the surface by at most
// 1.2e-4 mm at 3 m), no iteration stuck.
TEST(PositionControllerLiveness, Float32TiltedPlanesFollowTheExactTarget) {
  auto rng = atc::testing::MakeRng(7);
  struct Case {
    double cell, distance, press, speed;
  };
  const Case cases[] = {{4.0, 0.0, 0.3, 15.0},    {0.25, 150.0, 1.0, 20.0},
                        {0.5, 1250.0, 0.6, 18.0}, {0.1, 3000.0, 0.8, 20.0},
                        {1.0, 3000.0, 0.3, 15.0}, {2.0, 600.0, 1.0, 17.0}};
  for (const Case& c : cases) {
    const Eigen::Matrix3d rot = RandomRotation(rng);
    const Vector3d offset = c.distance * atc::testing::RandomUnitVector(rng);
    for (bool slide : {false, true}) {
      const LivenessStats st = RunPlane(c.cell, offset, rot, c.press, c.speed, true, slide);
      EXPECT_EQ(st.stuck, 0) << "cell " << c.cell << " at " << c.distance << " mm, slide " << slide
                             << ", first stuck tick " << st.first_stuck;
      if (slide) {
        EXPECT_LE(st.max_error, 0.01) << "cell " << c.cell << " at " << c.distance << " mm"
                                      << ", " << Worst(st);
      }
    }
  }
}

// The same planes in double precision: the coplanar tessellation alone
// (internal edges everywhere) must give the exact target to rounding.
TEST(PositionControllerLiveness, CoplanarTessellationsAreExact) {
  auto rng = atc::testing::MakeRng(11);
  for (double cell : {0.1, 0.7, 4.0}) {
    const Eigen::Matrix3d rot = RandomRotation(rng);
    const Vector3d offset = 200.0 * atc::testing::RandomUnitVector(rng);
    for (bool slide : {false, true}) {
      const LivenessStats st = RunPlane(cell, offset, rot, 0.7, 18.0, false, slide);
      EXPECT_EQ(st.stuck, 0) << "cell " << cell << " slide " << slide;
      if (slide) {
        EXPECT_LE(st.max_error, 1e-6) << "cell " << cell << ", " << Worst(st);
      }
    }
  }
}

// Spherical caps as latitude/longitude meshes (float32): a hemispherical bowl
// R 17.5 mm (32 x 128 quads) and shallow dishes up to R 10 m, the burr inside
// pressing outward. The oracle projects onto the offset planes of all faces.
TEST(PositionControllerLiveness, LatLongBowlsAndShallowDishesNeverStick) {
  struct Case {
    double radius, max_polar;
    int rings, segments;
    double press, speed;
  };
  const Case cases[] = {{17.5, M_PI / 2, 32, 128, 0.5, 15.0},
                        {17.5, M_PI / 2, 32, 128, 1.0, 20.0},
                        {500.0, 14.0 / 500.0, 20, 96, 0.6, 18.0},
                        {10000.0, 14.0 / 10000.0, 20, 96, 0.8, 20.0}};
  const Vector3d pose(40.0, -25.0, 110.0);
  for (const Case& c : cases) {
    const Vector3d centre = pose + Vector3d(0, 0, c.radius);
    const TriangleMesh mesh =
        Float32(geometry::MakeSphereCap(centre, c.radius, c.max_polar, c.rings, c.segments, true));
    const std::vector<HalfSpace> hs = OffsetHalfSpaces(mesh, centre);
    // Home on a circle of polar angle up to ~35 deg (bowl) or 5 mm (dishes)
    // around the bottom, pressed outward beyond the offset sphere.
    const double reach = std::min(0.6, 5.0 / c.radius);
    const double rho = c.radius - kR + c.press;
    std::vector<Vector3d> homes;
    double phi = 0.0, sense = 1.0;
    for (int t = 0; t < kTicks; ++t) {
      const double theta = reach * (0.6 + 0.4 * std::sin(0.003 * t));
      const double circle = rho * std::sin(theta);  // Radius of the circle home runs on.
      if (t > 0 && t % 400 == 0) {                  // Stroke reversal with a 2 mm jump back.
        sense = -sense;
        phi += sense * 2.0 / circle;
      }
      phi += sense * c.speed * 1e-3 / circle;
      const Vector3d dir(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                         -std::cos(theta));
      homes.push_back(centre + rho * dir);
    }
    const Vector3d start = centre + Vector3d(0, 0, -(c.radius - kR - 1.0));
    for (bool slide : {false, true}) {
      const LivenessStats st = RunLiveness(mesh, hs, start, homes, slide, 400);
      EXPECT_EQ(st.stuck, 0) << "R " << c.radius << " slide " << slide << " first stuck tick "
                             << st.first_stuck;
      if (!slide) continue;
      // The creases of the mesh are concave, but float32 rounding makes a few
      // slightly convex: there the straight path to the slid target is cut at
      // its contact and the target lags by at most one iteration's travel. On
      // average the target is the exact one to a fraction of a micrometre.
      EXPECT_LE(st.max_error, c.speed * 1e-3) << "R " << c.radius << ", " << Worst(st);
      EXPECT_LE(st.sum_error / st.ticks, 1e-4) << "R " << c.radius;
    }
  }
}

}  // namespace
}  // namespace atc::control
