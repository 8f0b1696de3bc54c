#include "atc/kinematics/handheld_2r1p.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/alloc_counter.h"
#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc::kinematics {
namespace {

using ::atc::testing::CompareMatrices;
using ::testing::HasSubstr;

// A mechanism that is neither aligned with C nor symmetric, so that frame and
// limit mix-ups show.
Handheld2R1POptions SkewedOptions() {
  Handheld2R1POptions o;
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, -2.0, 0.5).normalized()).toRotationMatrix();
  o.X_CJ = geometry::RigidTransform(R, Eigen::Vector3d(10.0, -25.0, 40.0));
  o.shaft_length_mm = 80.0;
  o.q1_min_rad = -0.15;
  o.q1_max_rad = 0.30;
  o.q2_min_rad = -0.35;
  o.q2_max_rad = 0.10;
  o.d_min_mm = -8.0;
  o.d_max_mm = 15.0;
  o.home_joints = Eigen::Vector3d(0.05, -0.1, 2.0);
  return o;
}

Eigen::Vector3d RandomJoints(const JointLimits& lim, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::Vector3d q;
  for (int i = 0; i < 3; ++i) q[i] = lim.lower[i] + u(rng) * (lim.upper[i] - lim.lower[i]);
  return q;
}

// Dense samples of the boundary of the reachable set: the six faces of the
// joint box mapped through Forward.
std::vector<Eigen::Vector3d> BoundarySamples(const Handheld2R1P& model, int n) {
  const JointLimits& lim = model.joint_limits();
  std::vector<Eigen::Vector3d> out;
  for (int fixed = 0; fixed < 3; ++fixed) {
    const int a = (fixed + 1) % 3;
    const int b = (fixed + 2) % 3;
    for (double value : {lim.lower[fixed], lim.upper[fixed]}) {
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          Eigen::Vector3d q;
          q[fixed] = value;
          q[a] = lim.lower[a] + (lim.upper[a] - lim.lower[a]) * i / (n - 1);
          q[b] = lim.lower[b] + (lim.upper[b] - lim.lower[b]) * j / (n - 1);
          out.push_back(model.Forward(q));
        }
      }
    }
  }
  return out;
}

TEST(Handheld2R1P, ForwardMatchesTheJointChain) {
  const Handheld2R1P model(SkewedOptions());
  const auto& o = model.options();
  auto rng = atc::testing::MakeRng(21);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d q = RandomJoints(model.joint_limits(), rng);
    // Rotation about x_J, then about the rotated y axis, then along the shaft.
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(q[0], Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(q[1], Eigen::Vector3d::UnitY()))
                                  .toRotationMatrix();
    const Eigen::Vector3d expected =
        o.X_CJ * (R * Eigen::Vector3d(0.0, 0.0, o.shaft_length_mm + q[2]));
    ASSERT_TRUE(CompareMatrices(model.Forward(q), expected, 1e-12));
    const Eigen::Vector3d axis = model.ShaftAxis(q);
    ASSERT_NEAR(axis.norm(), 1.0, 1e-15);
    ASSERT_TRUE(CompareMatrices(axis, (expected - o.X_CJ.translation()).normalized(), 1e-12));
  }
  const Handheld2R1P straight;
  EXPECT_TRUE(CompareMatrices(straight.HomePosition(), Eigen::Vector3d(0.0, 0.0, 60.0), 0.0));
}

TEST(Handheld2R1P, ForwardOfInverseIsIdentityOverTheWorkspace) {
  for (const auto& options : {Handheld2R1POptions{}, SkewedOptions()}) {
    const Handheld2R1P model(options);
    auto rng = atc::testing::MakeRng(22);
    for (int i = 0; i < 5000; ++i) {
      const Eigen::Vector3d q = RandomJoints(model.joint_limits(), rng);
      const Eigen::Vector3d p = model.Forward(q);
      const IkResult ik = model.Inverse(p);
      ASSERT_EQ(ik.status, IkStatus::kOk) << q.transpose();
      ASSERT_TRUE(CompareMatrices(model.Forward(ik.q), p, 1e-9));
      ASSERT_TRUE(CompareMatrices(ik.q, q, 1e-10));
      ASSERT_GE(ik.margin_mm, -1e-12);
    }
  }
}

TEST(Handheld2R1P, ExactSolutionAlsoOutsideTheLimits) {
  const Handheld2R1P model(SkewedOptions());
  const Eigen::Vector3d pivot = model.options().X_CJ.translation();
  auto rng = atc::testing::MakeRng(23);
  std::uniform_real_distribution<double> u(-110.0, 110.0);
  int reachable = 0;
  int unreachable = 0;
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d p = pivot + Eigen::Vector3d{u(rng), u(rng), u(rng)};
    const IkResult ik = model.Inverse(p);
    ASSERT_TRUE(ik.q.allFinite());
    ASSERT_TRUE(std::isfinite(ik.margin_mm));
    if (ik.status == IkStatus::kSingular) continue;
    // Never clamped: the reported joints reproduce the target either way.
    ASSERT_TRUE(CompareMatrices(model.Forward(ik.q), p, 1e-9));
    ASSERT_EQ(ik.ok(), model.WithinLimits(ik.q));
    if (ik.margin_mm > 1e-9) {
      ASSERT_TRUE(ik.ok());
    }
    if (ik.margin_mm < -1e-9) {
      ASSERT_EQ(ik.status, IkStatus::kUnreachable);
    }
    ik.ok() ? ++reachable : ++unreachable;
  }
  EXPECT_GT(reachable, 20);
  EXPECT_GT(unreachable, 15000);
}

TEST(Handheld2R1P, MarginAtEveryJointLimit) {
  const Handheld2R1P model(SkewedOptions());
  const JointLimits& lim = model.joint_limits();
  auto rng = atc::testing::MakeRng(24);
  for (int trial = 0; trial < 50; ++trial) {
    for (int joint = 0; joint < 3; ++joint) {
      for (double bound : {lim.lower[joint], lim.upper[joint]}) {
        // Other joints strictly inside so that only this limit is active.
        Eigen::Vector3d q = RandomJoints(lim, rng);
        for (int k = 0; k < 3; ++k) {
          const double mid = 0.5 * (lim.lower[k] + lim.upper[k]);
          q[k] = mid + 0.5 * (q[k] - mid);
        }
        q[joint] = bound;
        const double on = model.ReachabilityMargin(model.Forward(q));
        ASSERT_NEAR(on, 0.0, 1e-9);
        const double inward = bound == lim.lower[joint] ? 1.0 : -1.0;
        const double step = joint == 2 ? 0.01 : 1e-4;  // mm or rad
        q[joint] = bound + inward * step;
        const IkResult inside = model.Inverse(model.Forward(q));
        ASSERT_GT(inside.margin_mm, 0.0);
        ASSERT_TRUE(inside.ok());
        q[joint] = bound - inward * step;
        const IkResult outside = model.Inverse(model.Forward(q));
        ASSERT_LT(outside.margin_mm, 0.0);
        ASSERT_EQ(outside.status, IkStatus::kUnreachable);
        if (joint == 2) {
          // Along the shaft the distance is exactly the joint excess.
          ASSERT_NEAR(outside.margin_mm, -step, 1e-9);
          ASSERT_NEAR(outside.q[2], bound - inward * step, 1e-9);
        }
      }
    }
  }
}

TEST(Handheld2R1P, MarginIsTheEuclideanDistanceToTheBoundary) {
  const Handheld2R1P model(SkewedOptions());
  const std::vector<Eigen::Vector3d> boundary = BoundarySamples(model, 150);
  // Covering radius of the samples: half the diagonal of the largest cell.
  const auto& o = model.options();
  const double r_max = o.shaft_length_mm + o.d_max_mm;
  const double cell =
      std::max({r_max * (o.q1_max_rad - o.q1_min_rad) / 149.0,
                r_max * (o.q2_max_rad - o.q2_min_rad) / 149.0, (o.d_max_mm - o.d_min_mm) / 149.0});
  const double cover = cell / std::sqrt(2.0);
  auto rng = atc::testing::MakeRng(25);
  std::normal_distribution<double> jitter(0.0, 6.0);
  int inside = 0;
  for (int i = 0; i < 300; ++i) {
    // Around a random reachable point, so that the queries straddle the boundary.
    const Eigen::Vector3d p = model.Forward(RandomJoints(model.joint_limits(), rng)) +
                              Eigen::Vector3d{jitter(rng), jitter(rng), jitter(rng)};
    double nearest = std::numeric_limits<double>::infinity();
    for (const auto& b : boundary) nearest = std::min(nearest, (b - p).norm());
    const double margin = model.ReachabilityMargin(p);
    // The samples lie on the boundary, so the exact distance can only be smaller.
    ASSERT_LE(std::abs(margin), nearest + 1e-9) << p.transpose();
    ASSERT_GE(std::abs(margin), nearest - cover) << p.transpose();
    inside += margin > 0.0;
  }
  EXPECT_GT(inside, 30);
  EXPECT_LT(inside, 270);
}

TEST(Handheld2R1P, MarginIsOneLipschitz) {
  const Handheld2R1P model(SkewedOptions());
  auto rng = atc::testing::MakeRng(26);
  std::uniform_real_distribution<double> u(-100.0, 100.0);
  std::normal_distribution<double> n(0.0, 2.0);
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d a{u(rng), u(rng), u(rng)};
    const Eigen::Vector3d b = a + Eigen::Vector3d{n(rng), n(rng), n(rng)};
    ASSERT_LE(std::abs(model.ReachabilityMargin(a) - model.ReachabilityMargin(b)),
              (a - b).norm() + 1e-9);
  }
}

TEST(Handheld2R1P, MarginClosedFormValues) {
  const Handheld2R1P model;  // L0 60, d in [-12.5, 12.5], angles +-0.21 rad
  // Home: shell 12.5 mm either way, wedge and band 60 sin(0.21) = 12.508 mm.
  EXPECT_NEAR(model.ReachabilityMargin(Eigen::Vector3d(0.0, 0.0, 60.0)), 12.5, 1e-12);
  // Near the q1 limit the wedge is nearest: rho sin(0.21 - q1).
  EXPECT_NEAR(model.ReachabilityMargin(model.Forward(Eigen::Vector3d(0.2, 0.0, 0.0))),
              60.0 * std::sin(0.01), 1e-12);
  // Near the q2 limit the cone band: r sin(0.21 - q2).
  EXPECT_NEAR(model.ReachabilityMargin(model.Forward(Eigen::Vector3d(0.0, -0.19, 5.0))),
              65.0 * std::sin(0.02), 1e-12);
  EXPECT_NEAR(model.ReachabilityMargin(Eigen::Vector3d(0.0, 0.0, 70.0)), 2.5, 1e-12);
  EXPECT_NEAR(model.ReachabilityMargin(Eigen::Vector3d(0.0, 0.0, 80.0)), -7.5, 1e-12);
  EXPECT_NEAR(model.ReachabilityMargin(Eigen::Vector3d(0.0, 0.0, 40.0)), -7.5, 1e-12);
  // At the pivot the nearest reachable points lie on the inner sphere.
  EXPECT_NEAR(model.ReachabilityMargin(Eigen::Vector3d::Zero()), -47.5, 1e-12);
  // Behind the pivot, along -z: nearest is the corner direction of the patch.
  const double c = std::cos(0.21);
  const Eigen::Vector3d corner =
      47.5 * Eigen::Vector3d(std::sin(0.21), -std::sin(0.21) * c, std::cos(0.21) * c);
  // The four corners are equally far from -z; any is the nearest point.
  EXPECT_NEAR(model.ReachabilityMargin(Eigen::Vector3d(0.0, 0.0, -10.0)),
              -(corner - Eigen::Vector3d(0.0, 0.0, -10.0)).norm(), 1e-9);
}

TEST(Handheld2R1P, SingularTargetsAreReportedWithoutNaN) {
  const Handheld2R1P model(SkewedOptions());
  const auto& X_CJ = model.options().X_CJ;
  // At the pivot.
  IkResult ik = model.Inverse(X_CJ.translation());
  EXPECT_EQ(ik.status, IkStatus::kSingular);
  EXPECT_EQ(ToString(ik.status), "singular");
  EXPECT_TRUE(ik.q.allFinite());
  EXPECT_NEAR(ik.margin_mm, -(80.0 - 8.0), 1e-9);
  EXPECT_FALSE(ik.ok());
  // On the first rotation axis, both sides.
  for (double sign : {1.0, -1.0}) {
    ik = model.Inverse(X_CJ * Eigen::Vector3d(sign * 70.0, 0.0, 0.0));
    EXPECT_EQ(ik.status, IkStatus::kSingular);
    EXPECT_TRUE(ik.q.allFinite());
    EXPECT_DOUBLE_EQ(ik.q[1], sign * 0.5 * std::numbers::pi);
    EXPECT_NEAR(ik.q[2], -10.0, 1e-9);
    EXPECT_LT(ik.margin_mm, 0.0);
    EXPECT_TRUE(
        CompareMatrices(model.Forward(ik.q), X_CJ * Eigen::Vector3d(sign * 70.0, 0, 0), 1e-9));
  }
  // Close to, but not on, the axis: an ordinary (unreachable) solution.
  const Eigen::Vector3d near_axis = X_CJ * Eigen::Vector3d(70.0, 1e-6, 1e-6);
  ik = model.Inverse(near_axis);
  EXPECT_EQ(ik.status, IkStatus::kUnreachable);
  EXPECT_TRUE(CompareMatrices(model.Forward(ik.q), near_axis, 1e-9));
}

TEST(Handheld2R1P, NonFiniteTargetIsInvalidInput) {
  const Handheld2R1P model(SkewedOptions());
  const IkResult ik = model.Inverse(Eigen::Vector3d(std::nan(""), 0.0, 60.0));
  EXPECT_EQ(ik.status, IkStatus::kInvalidInput);
  EXPECT_TRUE(CompareMatrices(ik.q, model.home_joints(), 0.0));
  EXPECT_EQ(ik.margin_mm, -std::numeric_limits<double>::infinity());
  EXPECT_FALSE(model.WithinLimits(Eigen::Vector3d(0.0, std::nan(""), 0.0)));
}

TEST(Handheld2R1P, OptionsValidateNamesTheField) {
  const auto expect_error = [](const Handheld2R1POptions& o, const char* text) {
    EXPECT_THAT(::atc::testing::ErrorOf([&] { o.Validate(); }), HasSubstr(text));
  };
  Handheld2R1POptions o;
  o.X_CJ = geometry::RigidTransform(2.0 * Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  expect_error(o, "X_CJ");
  o = {};
  o.shaft_length_mm = 0.0;
  expect_error(o, "shaft_length_mm = 0");
  o = {};
  o.q1_min_rad = -2.0;
  expect_error(o, "q1_min_rad = -2");
  o = {};
  o.q2_max_rad = 1.6;
  expect_error(o, "q2_max_rad = 1.6");
  o = {};
  o.q1_min_rad = 0.3;
  expect_error(o, "q1_min_rad = 0.3 must be < q1_max_rad");
  o = {};
  o.d_min_mm = 20.0;
  expect_error(o, "d_min_mm = 20");
  o = {};
  o.d_min_mm = -70.0;
  expect_error(o, "through the pivot");
  o = {};
  o.home_joints = Eigen::Vector3d(0.0, 0.21, 0.0);  // on the limit, not strictly inside
  expect_error(o, "home_joints");
  EXPECT_THROW(Handheld2R1P{o}, Error);
  EXPECT_NO_THROW(Handheld2R1POptions{}.Validate());
  EXPECT_NO_THROW(SkewedOptions().Validate());
}

TEST(Handheld2R1P, QueriesNoAlloc) {
  const Handheld2R1P handheld(SkewedOptions());
  const KinematicModel& model = handheld;
  auto rng = atc::testing::MakeRng(27);
  std::uniform_real_distribution<double> u(-100.0, 100.0);
  std::vector<Eigen::Vector3d> targets;
  for (int i = 0; i < 1000; ++i) targets.push_back(Eigen::Vector3d{u(rng), u(rng), u(rng)});
  targets.push_back(handheld.options().X_CJ.translation());  // singular
  double sink = 0.0;
  atc::testing::AllocationCounter counter;
  for (const auto& p : targets) {
    const IkResult ik = model.Inverse(p);
    sink += model.Forward(ik.q).sum() + model.ReachabilityMargin(p) + ik.margin_mm +
            model.ShaftAxis(ik.q).norm();
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace atc::kinematics
