// Scenarios of Sec. 2.5 (Figs. 5, 7, 9) and the hard cases of the issue.
#include "atc/control/position_controller.h"

#include <cmath>

#include <gtest/gtest.h>

#include "atc/geometry/primitives.h"

#include "utils/alloc_counter.h"
#include "utils/brute_force.h"
#include "utils/test_meshes.h"

namespace atc::control {
namespace {

using Eigen::Vector3d;
using geometry::CollisionWorld;
using geometry::MakeQuadPatch;
using geometry::Triangle;
using geometry::TriangleMesh;
constexpr double kR = 2.5;

// A square patch of half-size `h` through `c` with unit normal `n` facing the
// side where the burr lives.
TriangleMesh Plane(const Vector3d& c, const Vector3d& n, double h = 20, int cells = 1) {
  Vector3d u = n.unitOrthogonal();
  Vector3d v = n.cross(u);
  return MakeQuadPatch(c - h * u - h * v, 2 * h * u, 2 * h * v, cells, cells);
}

class Scene {
 public:
  explicit Scene(TriangleMesh mesh, PositionControllerOptions options = {})
      : mesh_(std::move(mesh)), world_(mesh_), brute_(mesh_), ctrl_(&world_, options) {}
  PositionController& ctrl() { return ctrl_; }
  const atc::testing::BruteForce& brute() const { return brute_; }
  // Starts at `l` (must be free) then runs one iteration toward `home`.
  const ControlOutput& From(const Vector3d& l, const Vector3d& home) {
    ctrl_.Reset();
    EXPECT_NE(ctrl_.Step(l).status, ControlStatus::kPenetrating);
    return ctrl_.Step(home);
  }
  // The invariants every iteration must keep.
  void ExpectValid(const Vector3d& from, const Vector3d& to) const {
    EXPECT_GE(brute_.Distance(to), kR - 1e-6) << to.transpose();
    EXPECT_GE(brute_.SegmentDistance(from, to), kR - 1e-6)
        << from.transpose() << " -> " << to.transpose();
  }

 private:
  TriangleMesh mesh_;
  CollisionWorld world_;
  atc::testing::BruteForce brute_;
  PositionController ctrl_;
};

TriangleMesh Floor(int cells = 1) { return Plane({0, 0, 0}, {0, 0, 1}, 20, cells); }
TriangleMesh FloorAndWall() {  // Floor z = 0, wall x = 5 facing -x.
  TriangleMesh m = Floor();
  m.Append(Plane({5, 0, 0}, {-1, 0, 0}));
  return m;
}

TEST(PositionController, FreeMoveReachesHome) {
  Scene s(Floor());
  const auto& o = s.From({0, 0, 10}, {1, 2, 8});
  EXPECT_EQ(o.status, ControlStatus::kFree);
  EXPECT_TRUE(atc::testing::CompareMatrices(o.target, Vector3d(1, 2, 8), 0));
}

TEST(PositionController, Fig5aStopsAtFirstContact) {
  Scene s(Floor());
  const auto& o = s.From({0, 0, 5}, {0, 0, 1});
  EXPECT_EQ(o.status, ControlStatus::kContact);
  EXPECT_NEAR(o.s, 0.625, 1e-15);
  EXPECT_TRUE(atc::testing::CompareMatrices(o.target, Vector3d(0, 0, kR), 1e-14));
  EXPECT_EQ(o.phases, 1);
}

TEST(PositionController, Fig5bProjectsOntoTheTouchedPlaneThenStopsAtTheNext) {
  Scene s(FloorAndWall());
  const auto& o = s.From({0, 0, kR}, {10, 0, 0});
  EXPECT_EQ(o.phases, 2);
  EXPECT_TRUE(atc::testing::CompareMatrices(o.target, Vector3d(2.5, 0, kR), 1e-12));
  s.ExpectValid({0, 0, kR}, o.target);
  // Sliding on from the wall contact (docs/controller.md): a third sweep tries
  // the wall's plane, enters the floor at s = 0, and the corner allows no move.
  PositionControllerOptions slide;
  slide.slide_after_contact = true;
  Scene t(FloorAndWall(), slide);
  const auto& p = t.From({0, 0, kR}, {10, 0, 0});
  EXPECT_EQ(p.phases, 3);
  EXPECT_TRUE(atc::testing::CompareMatrices(p.target, Vector3d(2.5, 0, kR), 1e-12));
}

TEST(PositionController, Fig5cTwoContactsProjectOntoTheirLine) {
  Scene s(FloorAndWall());
  const auto& o = s.From({2.5, 0, kR}, {10, 5, -3});
  EXPECT_EQ(o.rank, 2);
  EXPECT_TRUE(atc::testing::CompareMatrices(o.target, Vector3d(2.5, 5, kR), 1e-12));
  EXPECT_FALSE(o.special_case);
}

TEST(PositionController, Fig5dThirdPhaseProjectsOntoTheLine) {
  // A wall leaning over the floor: the move enters only the floor; its
  // projection onto the floor enters the wall (phase 2), so the third phase
  // projects onto the floor-wall line.
  const Vector3d eta_w = Vector3d(-std::cos(M_PI / 6), 0, -std::sin(M_PI / 6));
  const Vector3d l(2.5, 0, kR);
  TriangleMesh m = Floor();
  m.Append(Plane(l - kR * eta_w, eta_w));
  Scene s(m);
  const Vector3d home = l + Vector3d(1, 2, -3);
  const auto& o = s.From(l, home);
  EXPECT_EQ(o.phases, 3);
  EXPECT_EQ(o.rank, 2);
  EXPECT_TRUE(atc::testing::CompareMatrices(o.target, l + Vector3d(0, 2, 0), 1e-9));
  s.ExpectValid(l, o.target);
}

TEST(PositionController, Fig7SlidesAroundAnEdgeUsingTheMovePlaneNormal) {
  // Block top z = 0 for x <= 0 with its side x = 0. Home lies beyond the edge
  // and below the top, but free: with eta the burr rolls round the edge to it;
  // with the face normal it would stay on the plane of the top.
  TriangleMesh m = MakeQuadPatch({-20, -20, 0}, {0, 40, 0}, {20, 0, 0});  // top, +z
  m.Append(MakeQuadPatch({0, -20, -20}, {0, 40, 0}, {0, 0, 20}));         // side, normal -x?
  Scene s(m);
  const Vector3d home(2.6, 0, -1);
  Vector3d l(-1, 0, kR);
  s.ctrl().Reset();
  s.ctrl().Step(l);
  bool reached = false;
  for (int i = 0; i < 200 && !reached; ++i) {
    const auto& o = s.ctrl().Step(home);
    s.ExpectValid(l, o.target);
    l = o.target;
    reached = (o.target - home).norm() < 1e-9;
  }
  EXPECT_TRUE(reached) << l.transpose();
}

// Fig. 9: a V-groove with normals at +-30 deg from +z, the burr touching both.
class Fig9 : public ::testing::Test {
 protected:
  Fig9() : s_(Groove()) {}
  static TriangleMesh Groove() {
    const double b = M_PI / 6;
    TriangleMesh m = Plane({0, 0, 0}, {std::sin(b), 0, std::cos(b)});
    m.Append(Plane({0, 0, 0}, {-std::sin(b), 0, std::cos(b)}));
    return m;
  }
  Vector3d l_{0, 0, kR / std::cos(M_PI / 6)};
  Scene s_;
};

TEST_F(Fig9, CaseDMovingAwayIsFree) {
  const auto& o = s_.From(l_, l_ + Vector3d(0.3, 0.2, 2));
  EXPECT_EQ(o.status, ControlStatus::kFree);
}

TEST_F(Fig9, CaseCEntersOneConstraintAndSlidesOnIt) {
  const Vector3d m(1, 0, -0.3);  // Away from plane 1, into plane 2.
  const auto& o = s_.From(l_, l_ + m);
  const Vector3d eta2(-0.5, 0, std::cos(M_PI / 6));
  EXPECT_TRUE(atc::testing::CompareMatrices(o.target, l_ + m - m.dot(eta2) * eta2, 1e-12));
  s_.ExpectValid(l_, o.target);
}

TEST_F(Fig9, CaseAIntoBothGoesAlongTheLine) {
  const auto& o = s_.From(l_, l_ + Vector3d(0, 1, -1));
  EXPECT_TRUE(atc::testing::CompareMatrices(o.target, l_ + Vector3d(0, 1, 0), 1e-12));
}

TEST_F(Fig9, CaseBSpecialCaseChoosesTheLongerPlaneMove) {
  const Vector3d m(0.8, 0, -0.69282032302755);  // m.eta1 = -0.2, m.eta2 = -1.
  const Vector3d eta2(-0.5, 0, std::cos(M_PI / 6));
  const auto& o = s_.From(l_, l_ + m);
  EXPECT_TRUE(o.special_case);
  EXPECT_TRUE(atc::testing::CompareMatrices(o.target, l_ + m - m.dot(eta2) * eta2, 1e-9));
  s_.ExpectValid(l_, o.target);
}

TEST(PositionController, ConcaveCornerOfThreePlanesIsStuckOrSlidesOnItsEdge) {
  TriangleMesh m = Floor();
  m.Append(Plane({0, 0, 0}, {1, 0, 0}));
  m.Append(Plane({0, 0, 0}, {0, 1, 0}));
  Scene s(m);
  const Vector3d l(kR, kR, kR);
  const auto& stuck = s.From(l, {-1, -1, -1});
  EXPECT_EQ(stuck.status, ControlStatus::kStuck);
  EXPECT_TRUE(atc::testing::CompareMatrices(stuck.target, l, 0));
  const auto& up = s.From(l, {-1, -1, 5});
  EXPECT_TRUE(atc::testing::CompareMatrices(up.target, Vector3d(kR, kR, 5), 1e-12));
}

TEST(PositionController, TetrahedronTipIsStuck) {
  // Three faces of a tetrahedral cavity meeting at the origin (acute tip).
  const Vector3d n1 = Vector3d(1, 0, 0.4).normalized();
  const Vector3d n2 = Vector3d(-0.5, 0.866, 0.4).normalized();
  const Vector3d n3 = Vector3d(-0.5, -0.866, 0.4).normalized();
  TriangleMesh m = Plane({0, 0, 0}, n1);
  m.Append(Plane({0, 0, 0}, n2));
  m.Append(Plane({0, 0, 0}, n3));
  Scene s(m);
  // The centre where the sphere touches all three: on the axis.
  Vector3d l(0, 0, 10);
  s.ctrl().Reset();
  s.ctrl().Step(l);
  for (int i = 0; i < 50; ++i) {
    const auto& o = s.ctrl().Step({0.1, 0.05, -5});
    s.ExpectValid(l, o.target);
    l = o.target;
  }
  const auto& o = s.ctrl().Step({0.0, 0.0, -5});
  EXPECT_EQ(o.status, ControlStatus::kStuck);
  EXPECT_EQ(o.num_normals, 3);
}

TEST(PositionController, KnifeEdgeIsCrossedWithoutPenetration) {
  // A blade: two faces meeting at a sharp convex ridge along y at z = 0, each
  // falling 20 mm over 1 mm (about 2.9 deg from vertical).
  TriangleMesh m;
  m.vertices = {{0, -20, 0},    {0, 20, 0},   {-1, 20, -20},
                {-1, -20, -20}, {1, 20, -20}, {1, -20, -20}};
  m.faces = {{0, 1, 2}, {0, 2, 3}, {0, 4, 1}, {0, 5, 4}};
  Scene s(m);
  // Home passes 0.5 mm under the height at which the burr clears the ridge, so
  // the burr must roll over it (eta turns round the ridge) and come down.
  Vector3d l(-8, 0, 2);
  s.ctrl().Reset();
  ASSERT_EQ(s.ctrl().Step(l).status, ControlStatus::kFree);
  for (int i = 0; i <= 160; ++i) {
    const Vector3d home(-8 + 0.1 * i, 0, 2);
    const auto& o = s.ctrl().Step(home);
    s.ExpectValid(l, o.target);
    l = o.target;
  }
  EXPECT_TRUE(atc::testing::CompareMatrices(l, Vector3d(8, 0, 2), 1e-9));  // Rode over the ridge.
}

TEST(PositionController, ThinOpenPlateFromBothSidesAndNoTunnelling) {
  Scene s(Plane({0, 0, 0}, {0, 0, 1}, 10));
  EXPECT_NEAR(s.From({0, 0, 5}, {0, 0, -5}).target.z(), kR, 1e-12);   // 10 mm jump.
  EXPECT_NEAR(s.From({0, 0, -5}, {0, 0, 5}).target.z(), -kR, 1e-12);  // From below.
  EXPECT_NEAR(s.From({1, 2, 3}, {1, 2, -3}).target.z(), kR, 1e-12);
}

TEST(PositionController, TessellatedCoplanarPatchHasNoBumps) {
  Scene s(Floor(60));  // 7200 triangles, 0.67 mm cells.
  Vector3d l(-10, -3, kR);
  s.ctrl().Reset();
  s.ctrl().Step(l);
  for (int i = 1; i <= 400; ++i) {
    const Vector3d home(-10 + 0.05 * i, -3 + 0.013 * i, -1.0);
    const auto& o = s.ctrl().Step(home);
    EXPECT_NEAR(o.target.z(), kR, 1e-9);
    EXPECT_NEAR(o.target.x(), home.x(), 1e-9);
    EXPECT_NEAR(o.target.y(), home.y(), 1e-9);
    l = o.target;
  }
}

TEST(PositionController, SliverTrianglesBehaveLikeThePlane) {
  // A fan of 200 slivers (aspect ratio ~ 1e4) tiling a strip of the floor.
  TriangleMesh m;
  for (int i = 0; i < 200; ++i) {
    const double x0 = -10 + 0.1 * i;
    m.vertices.insert(m.vertices.end(),
                      {{x0, -10, 0}, {x0 + 0.1, -10, 0}, {x0 + 0.1, 10, 0}, {x0, 10, 0}});
    const auto b = static_cast<std::int32_t>(4 * i);
    m.faces.push_back({b, b + 1, b + 2});
    m.faces.push_back({b, b + 2, b + 3});
  }
  Scene s(m);
  Vector3d l(-8, 0.3, kR);
  s.ctrl().Reset();
  s.ctrl().Step(l);
  for (int i = 1; i <= 300; ++i) {
    const Vector3d home(-8 + 0.05 * i, 0.3 + 0.01 * i, -0.5);
    const auto& o = s.ctrl().Step(home);
    EXPECT_NEAR(o.target.z(), kR, 1e-9);
    EXPECT_NEAR(o.target.x(), home.x(), 1e-9);
  }
}

TEST(PositionController, NearParallelNormalsDoNotProduceASpuriousLine) {
  // Two patches meeting along y with normals 1e-6 rad apart (both concave and
  // convex creases); sliding across the crease keeps following home's x.
  for (double sign : {1.0, -1.0}) {
    const double a = sign * 1e-6;
    TriangleMesh m = MakeQuadPatch({-20, -20, 0}, {20, 0, 0}, {0, 40, 0}, 8, 8);
    m.Append(MakeQuadPatch({0, -20, 0}, {20 * std::cos(a), 0, 20 * std::sin(a)}, {0, 40, 0}, 8, 8));
    Scene s(m);
    Vector3d l(-3, 1, kR);
    s.ctrl().Reset();
    s.ctrl().Step(l);
    for (int i = 1; i <= 120; ++i) {
      const Vector3d home(-3 + 0.05 * i, 1, -1);
      const auto& o = s.ctrl().Step(home);
      EXPECT_NE(o.status, ControlStatus::kStuck);
      // Sliding on the tilted half lags home by |push| * angle = 3.5e-6 mm; a
      // spurious line would stop x altogether (0.05 mm per step).
      EXPECT_NEAR(o.target.x(), home.x(), 1e-5) << "step " << i;
      s.ExpectValid(l, o.target);
      l = o.target;
    }
  }
}

TEST(PositionController, StepSizesFromOneMicronToTenMillimetres) {
  Scene s(FloorAndWall());
  const Vector3d goal(10, 3, -5);  // Beyond the floor-wall corner.
  for (double step : {1e-3, 1e-2, 0.1, 1.0, 10.0}) {
    Vector3d l(-6, 0, 4);
    s.ctrl().Reset();
    s.ctrl().Step(l);
    // Home walks toward the goal in steps of `step` and then stays there.
    Vector3d home = l;
    for (int i = 0; i < 40000; ++i) {
      const Vector3d to_goal = goal - home;
      home += to_goal.norm() <= step ? to_goal : Vector3d(step * to_goal.normalized());
      const auto& o = s.ctrl().Step(home);
      if (i % 97 == 0 || step >= 1.0) s.ExpectValid(l, o.target);
      l = o.target;
      if ((home - goal).norm() == 0 && i > 20000 * step) break;
    }
    EXPECT_TRUE(atc::testing::CompareMatrices(l, Vector3d(2.5, 3, kR), 1e-9))
        << step << " residual " << (l - Vector3d(2.5, 3, kR)).transpose();
  }
}

TEST(PositionController, PenetratingStartFollowsHomeUntilFree) {
  Scene s(Floor());
  s.ctrl().Reset();
  const auto& a = s.ctrl().Step({0, 0, 1});
  EXPECT_EQ(a.status, ControlStatus::kPenetrating);
  EXPECT_TRUE(atc::testing::CompareMatrices(a.target, Vector3d(0, 0, 1), 0));
  EXPECT_EQ(s.ctrl().Step({0, 0, 2}).status, ControlStatus::kPenetrating);
  EXPECT_EQ(s.ctrl().Step({0, 0, 3}).status, ControlStatus::kFree);
  EXPECT_NEAR(s.ctrl().Step({0, 0, 0}).target.z(), kR, 1e-12);
}

TEST(PositionController, InvalidHomeKeepsTarget) {
  Scene s(Floor());
  s.From({0, 0, 5}, {0, 0, 4});
  const auto& o = s.ctrl().Step({NAN, 0, 0});
  EXPECT_EQ(o.status, ControlStatus::kInvalidInput);
  EXPECT_TRUE(atc::testing::CompareMatrices(o.target, Vector3d(0, 0, 4), 0));
}

TEST(PositionController, RejectsBadOptions) {
  const CollisionWorld world(Floor());
  PositionControllerOptions o;
  o.radius_mm = -1;
  EXPECT_THROW(PositionController(&world, o), std::exception);
  o = {};
  o.max_sweeps = 1;
  EXPECT_THROW(PositionController(&world, o), std::exception);
  o = {};
  o.cache_margin_mm = -0.1;
  EXPECT_THROW(PositionController(&world, o), std::exception);
  o.cache_margin_mm = NAN;
  EXPECT_THROW(PositionController(&world, o), std::exception);
  o = {};
  o.cache_capacity = 0;
  EXPECT_THROW(PositionController(&world, o), std::exception);
  o = {};
  o.cache_margin_mm = 0.0;  // Disabled: valid.
  EXPECT_NO_THROW(PositionController(&world, o));
}

// A cache too small for the triangles near l (every gather overflows, also
// with the halved margins) leaves the hierarchy to answer: same outputs.
TEST(PositionController, OverflowingCacheFallsBackToTheHierarchy) {
  const TriangleMesh plate =
      geometry::MakeHeightField(-10, 10, -10, 10, 80, [](double, double) { return 0.0; });
  const CollisionWorld world(plate);
  PositionControllerOptions tiny;
  tiny.cache_capacity = 2;
  PositionControllerOptions none;
  none.cache_margin_mm = 0.0;
  PositionController a(&world, tiny), b(&world, none);
  a.Step({0, 0, 5});
  b.Step({0, 0, 5});
  for (int i = 0; i < 200; ++i) {
    const Vector3d home(0.02 * i, 0.01 * i, 1.5);
    const ControlOutput& oa = a.Step(home);
    const ControlOutput& ob = b.Step(home);
    ASSERT_EQ(oa.status, ob.status) << i;
    EXPECT_EQ(oa.cached_sweeps, 0) << i;
    EXPECT_TRUE(atc::testing::CompareMatrices(oa.target, ob.target, 1e-12)) << i;
  }
}

TEST(PositionController, IterationNoAlloc) {
  TriangleMesh m = FloorAndWall();
  m.Append(Plane({0, 5, 0}, {0, -1, 0}));
  const CollisionWorld world(m);
  PositionController ctrl(&world, {});
  ctrl.Step({0, 0, 5});
  atc::testing::AllocationCounter counter;
  for (int i = 0; i < 500; ++i) {
    ctrl.Step({3.0 + 0.01 * i, 3.0 - 0.02 * i, -1.0});  // Corner: all phases and special cases.
  }
  EXPECT_EQ(counter.count(), 0u);
}

}  // namespace
}  // namespace atc::control
