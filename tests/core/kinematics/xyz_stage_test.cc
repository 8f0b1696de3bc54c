#include "atc/kinematics/xyz_stage.h"

#include <cmath>
#include <limits>
#include <random>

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

XyzStageOptions SkewedOptions() {
  XyzStageOptions o;
  o.axis_sign = Eigen::Vector3d(-1.0, 1.0, -1.0);
  o.home_joints_mm = Eigen::Vector3d(150.0, -20.0, 37.5);
  o.p_CH_C = Eigen::Vector3d(1.0, 2.0, -3.0);
  return o;
}

// Independent reference: distance to the clamped point outside, distance to
// the nearest face inside.
double ReferenceMargin(const Eigen::Vector3d& p, const Eigen::Vector3d& centre, double half) {
  const Eigen::Vector3d lo = centre.array() - half;
  const Eigen::Vector3d hi = centre.array() + half;
  const Eigen::Vector3d clamped = p.cwiseMax(lo).cwiseMin(hi);
  if ((clamped - p).norm() > 0.0) return -(clamped - p).norm();
  double m = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) m = std::min({m, p[i] - lo[i], hi[i] - p[i]});
  return m;
}

TEST(XyzStage, ForwardFollowsSignsAndOffsets) {
  const XyzStage stage(SkewedOptions());
  EXPECT_TRUE(CompareMatrices(stage.HomePosition(), Eigen::Vector3d(1.0, 2.0, -3.0), 0.0));
  const Eigen::Vector3d q = stage.home_joints() + Eigen::Vector3d(1.0, 2.0, 3.0);
  EXPECT_TRUE(CompareMatrices(stage.Forward(q), Eigen::Vector3d(0.0, 4.0, -6.0), 1e-12));
  EXPECT_TRUE(CompareMatrices(stage.joint_limits().lower, Eigen::Vector3d(137.5, -32.5, 25.0), 0));
  EXPECT_TRUE(CompareMatrices(stage.joint_limits().upper, Eigen::Vector3d(162.5, -7.5, 50.0), 0));
}

TEST(XyzStage, ForwardOfInverseIsIdentityOverRandomSamples) {
  const XyzStage stage(SkewedOptions());
  auto rng = atc::testing::MakeRng(11);
  std::uniform_real_distribution<double> u(-20.0, 20.0);  // inside and outside the cube
  int reachable = 0;
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector3d p = stage.HomePosition() + Eigen::Vector3d{u(rng), u(rng), u(rng)};
    const IkResult ik = stage.Inverse(p);
    ASSERT_NE(ik.status, IkStatus::kInvalidInput);
    ASSERT_TRUE(CompareMatrices(stage.Forward(ik.q), p, 1e-9));
    ASSERT_EQ(ik.ok(), stage.WithinLimits(ik.q));
    ASSERT_EQ(ik.ok(), ik.margin_mm >= 0.0) << ik.margin_mm;
    reachable += ik.ok();
  }
  // Both regions were exercised: (25/40)^3 = 24 % of the samples are inside.
  EXPECT_GT(reachable, 900);
  EXPECT_LT(reachable, 1600);
}

TEST(XyzStage, MarginIsTheSignedDistanceToTheCube) {
  const XyzStage stage(SkewedOptions());
  const Eigen::Vector3d c = stage.HomePosition();
  EXPECT_DOUBLE_EQ(stage.ReachabilityMargin(c), 12.5);
  EXPECT_DOUBLE_EQ(stage.ReachabilityMargin(c + Eigen::Vector3d(12.0, 0.0, 0.0)), 0.5);
  EXPECT_DOUBLE_EQ(stage.ReachabilityMargin(c + Eigen::Vector3d(0.0, -12.5, 3.0)), 0.0);
  EXPECT_DOUBLE_EQ(stage.ReachabilityMargin(c + Eigen::Vector3d(0.0, 0.0, 13.5)), -1.0);
  EXPECT_NEAR(stage.ReachabilityMargin(c + Eigen::Vector3d(13.5, -13.5, 13.5)), -std::sqrt(3.0),
              1e-12);
  auto rng = atc::testing::MakeRng(12);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d p = c + Eigen::Vector3d{u(rng), u(rng), u(rng)};
    ASSERT_NEAR(stage.ReachabilityMargin(p), ReferenceMargin(p, c, 12.5), 1e-12);
  }
}

TEST(XyzStage, MarginAtEveryJointLimit) {
  const XyzStage stage(SkewedOptions());
  const JointLimits& lim = stage.joint_limits();
  for (int axis = 0; axis < 3; ++axis) {
    for (double bound : {lim.lower[axis], lim.upper[axis]}) {
      Eigen::Vector3d q = stage.home_joints();
      q[axis] = bound;
      EXPECT_NEAR(stage.ReachabilityMargin(stage.Forward(q)), 0.0, 1e-12);
      const double inward = bound == lim.lower[axis] ? 1.0 : -1.0;
      q[axis] = bound + inward * 1e-3;
      EXPECT_NEAR(stage.ReachabilityMargin(stage.Forward(q)), 1e-3, 1e-9);
      EXPECT_TRUE(stage.Inverse(stage.Forward(q)).ok());
      q[axis] = bound - inward * 1e-3;
      const IkResult ik = stage.Inverse(stage.Forward(q));
      EXPECT_NEAR(ik.margin_mm, -1e-3, 1e-9);
      EXPECT_EQ(ik.status, IkStatus::kUnreachable);
    }
  }
}

TEST(XyzStage, UnreachableTargetIsReportedNotClamped) {
  const XyzStage stage;
  const Eigen::Vector3d p(0.0, 0.0, 20.0);
  const IkResult ik = stage.Inverse(p);
  EXPECT_EQ(ik.status, IkStatus::kUnreachable);
  EXPECT_EQ(ToString(ik.status), "unreachable");
  EXPECT_DOUBLE_EQ(ik.q.z(), 20.0);  // the exact solution, beyond the 12.5 mm limit
  EXPECT_DOUBLE_EQ(ik.margin_mm, -7.5);
  EXPECT_FALSE(stage.WithinLimits(ik.q));
}

TEST(XyzStage, NonFiniteTargetIsInvalidInput) {
  const XyzStage stage(SkewedOptions());
  const IkResult ik = stage.Inverse(Eigen::Vector3d(0.0, std::nan(""), 0.0));
  EXPECT_EQ(ik.status, IkStatus::kInvalidInput);
  EXPECT_TRUE(ik.q.allFinite());
  EXPECT_TRUE(CompareMatrices(ik.q, stage.home_joints(), 0.0));
  EXPECT_EQ(ik.margin_mm, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(stage.ReachabilityMargin(Eigen::Vector3d::Constant(INFINITY)),
            -std::numeric_limits<double>::infinity());
}

TEST(XyzStage, UnitConversions) {
  XyzStageOptions o;
  o.counts_per_rev = 4096;
  const XyzStage stage(o);
  EXPECT_DOUBLE_EQ(stage.max_speed_mm_per_s(), 877.5);
  EXPECT_DOUBLE_EQ(stage.MmToCounts(75.0), 4096.0);
  EXPECT_DOUBLE_EQ(stage.CountsToMm(2048.0), 37.5);
  EXPECT_DOUBLE_EQ(stage.RevPerSToMmPerS(11.7), 877.5);
  EXPECT_DOUBLE_EQ(stage.MmPerSToRevPerS(877.5), 11.7);
  EXPECT_DOUBLE_EQ(stage.MmPerSToCountsPerS(150.0), 8192.0);
  auto rng = atc::testing::MakeRng(13);
  std::uniform_real_distribution<double> u(-500.0, 500.0);
  for (int i = 0; i < 100; ++i) {
    const double mm = u(rng);
    EXPECT_NEAR(stage.CountsToMm(stage.MmToCounts(mm)), mm, 1e-12);
  }
  EXPECT_TRUE(
      CompareMatrices(stage.ShaftAxis(Eigen::Vector3d::Zero()), Eigen::Vector3d::UnitZ(), 0));
}

TEST(XyzStage, OptionsValidateNamesTheField) {
  const auto expect_error = [](const XyzStageOptions& o, const char* field) {
    EXPECT_THAT(::atc::testing::ErrorOf([&] { o.Validate(); }), HasSubstr(field));
    EXPECT_THROW(XyzStage{o}, Error);
  };
  XyzStageOptions o;
  o.pitch_mm_per_rev = 0.0;
  expect_error(o, "pitch_mm_per_rev = 0");
  o = {};
  o.max_speed_rev_per_s = std::nan("");
  expect_error(o, "max_speed_rev_per_s");
  o = {};
  o.counts_per_rev = -5;
  expect_error(o, "counts_per_rev = -5");
  o = {};
  o.cube_edge_mm = -25.0;
  expect_error(o, "cube_edge_mm = -25");
  o = {};
  o.axis_sign.y() = 0.5;
  expect_error(o, "axis_sign[1] = 0.5");
  o = {};
  o.home_joints_mm.z() = INFINITY;
  expect_error(o, "home_joints_mm");
  o = {};
  o.p_CH_C.x() = std::nan("");
  expect_error(o, "p_CH_C");
  o = {};
  o.shaft_axis_C.setZero();
  expect_error(o, "shaft_axis_C");
  EXPECT_NO_THROW(XyzStageOptions{}.Validate());
}

TEST(XyzStage, QueriesNoAlloc) {
  const XyzStage stage(SkewedOptions());
  const KinematicModel& model = stage;
  double sink = 0.0;
  atc::testing::AllocationCounter counter;
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d p = model.HomePosition() + Eigen::Vector3d(0.03 * i, -0.01 * i, 0.0);
    const IkResult ik = model.Inverse(p);
    sink += model.Forward(ik.q).sum() + model.ReachabilityMargin(p) + ik.margin_mm +
            model.ShaftAxis(ik.q).x() + static_cast<double>(model.WithinLimits(ik.q));
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace atc::kinematics
