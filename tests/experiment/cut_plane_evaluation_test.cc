// The osteotomy's cut-plane evaluation against closed forms: points on a
// plane tilted by a known angle and offset by a known distance from the
// planned one, with residuals of +-eps in balanced pairs (so the
// least-squares plane is the one they were made on), give that angle, that
// position error with the contract's sign (positive in front of the plane,
// on the free side; negative inside the protected bone), RMS eps and
// peak-to-valley 2 eps.

#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/experiment/trial_evaluation.h"

namespace atc::experiment {
namespace {

using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;

PlannedCutPlane Distal() { return {"distal_cut", {-5, 0, 0}, {1, 0, 0}, 15.0}; }
PlannedCutPlane Proximal() { return {"proximal_cut", {5, 0, 0}, {-1, 0, 0}, 15.0}; }

// Points of the plane through plan.centre + delta * plan.normal whose normal
// is the planned one turned by theta about z; the in-plane coordinates a
// (along the turned y axis) and b (along z) cover [-half, half]^2; each point
// appears twice, eps in front of and behind the plane.
Eigen::Matrix3Xd TiltedFace(const PlannedCutPlane& plan, double theta, double delta, double eps,
                            double half = 10.0, int cells = 12) {
  const Vector3d& n = plan.normal_K;
  const Vector3d m(n.x() * std::cos(theta), std::sin(theta), 0.0);  // |n.x| = 1
  const Vector3d u = Vector3d::UnitZ().cross(m);                    // in-plane, horizontal
  const Vector3d v = Vector3d::UnitZ();
  std::vector<Vector3d> pts;
  for (int i = 0; i <= cells; ++i) {
    for (int j = 0; j <= cells; ++j) {
      const double a = -half + 2 * half * i / cells;
      const double b = -half + 2 * half * j / cells;
      const Vector3d q = plan.centre_K + delta * n + a * u + b * v;
      pts.push_back(q + eps * m);
      pts.push_back(q - eps * m);
    }
  }
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) out.col(static_cast<Eigen::Index>(i)) = pts[i];
  return out;
}

TEST(CutPlaneEvaluationTest, TiltedAndOffsetFaceGivesItsAngleAndPosition) {
  const double theta = 2.0 * kPi / 180.0, delta = 0.3, eps = 0.05, half = 10.0;
  const PlannedCutPlane plan = Distal();
  const CutPlaneEvaluation e = EvaluateCutPlane(plan, TiltedFace(plan, theta, delta, eps, half));
  EXPECT_EQ(e.name, "distal_cut");
  EXPECT_EQ(e.n, 2u * 13u * 13u);
  EXPECT_TRUE(e.fit.converged) << e.fit.message;
  EXPECT_NEAR(e.angle_error_deg, 2.0, 1e-6);
  // The plane passes delta in front of the planned centre along the planned
  // normal (the tilt is about an axis through that point).
  EXPECT_NEAR(e.position_error_mm, delta, 1e-6);
  EXPECT_NEAR(e.rms_mm, eps, 1e-6);
  EXPECT_NEAR(e.pv_mm, 2 * eps, 1e-6);
  // Distances from the planned plane: delta -+ half sin(theta) -+ eps cos(theta).
  EXPECT_NEAR(e.planned_min_mm, delta - half * std::sin(theta) - eps * std::cos(theta), 1e-9);
  EXPECT_NEAR(e.planned_max_mm, delta + half * std::sin(theta) + eps * std::cos(theta), 1e-9);
  // The fitted normal points to the free side, like the planned one.
  EXPECT_GT(e.normal_K.x(), 0.99);
}

// A face milled 0.2 mm into the head (x = 5.2, beyond the proximal plane)
// is negative: the sign follows each plane's own normal.
TEST(CutPlaneEvaluationTest, FaceInsideTheProtectedBoneIsNegative) {
  const PlannedCutPlane plan = Proximal();
  const CutPlaneEvaluation e = EvaluateCutPlane(plan, TiltedFace(plan, 0.0, -0.2, 0.0));
  EXPECT_NEAR(e.position_error_mm, -0.2, 1e-9);
  EXPECT_NEAR(e.angle_error_deg, 0.0, 1e-6);
  EXPECT_NEAR(e.rms_mm, 0.0, 1e-9);
  EXPECT_NEAR(e.planned_min_mm, -0.2, 1e-9);
  EXPECT_NEAR(e.planned_max_mm, -0.2, 1e-9);
  EXPECT_LT(e.normal_K.x(), -0.99);
}

TEST(CutPlaneEvaluationTest, CloudIsSplitByNearestPlane) {
  const Eigen::Matrix3Xd distal = TiltedFace(Distal(), 1.0 * kPi / 180.0, 0.1, 0.02);
  const Eigen::Matrix3Xd proximal = TiltedFace(Proximal(), -0.5 * kPi / 180.0, -0.15, 0.04);
  // Interleaved, so that the split cannot rely on the order.
  Eigen::Matrix3Xd all(3, distal.cols() + proximal.cols());
  for (Eigen::Index i = 0; i < distal.cols(); ++i) {
    all.col(2 * i) = distal.col(i);
    all.col(2 * i + 1) = proximal.col(i);
  }
  const CloudEvaluation c = EvaluateCutPlanes({Distal(), Proximal()}, all);
  ASSERT_EQ(c.cut_planes.size(), 2u);
  EXPECT_EQ(c.cut_planes[0].name, "distal_cut");
  EXPECT_EQ(c.cut_planes[1].name, "proximal_cut");
  EXPECT_EQ(c.cut_planes[0].n, static_cast<std::size_t>(distal.cols()));
  EXPECT_NEAR(c.cut_planes[0].angle_error_deg, 1.0, 1e-6);
  EXPECT_NEAR(c.cut_planes[0].position_error_mm, 0.1, 1e-6);
  EXPECT_NEAR(c.cut_planes[1].angle_error_deg, 0.5, 1e-6);
  EXPECT_NEAR(c.cut_planes[1].position_error_mm, -0.15, 1e-6);
  // Each point's deviation is its residual from its own face: +-eps.
  for (Eigen::Index i = 0; i < all.cols(); ++i) {
    const double eps = i % 2 == 0 ? 0.02 : 0.04;
    EXPECT_NEAR(std::abs(c.d_mm[static_cast<std::size_t>(i)]), eps, 1e-6) << i;
  }
  EXPECT_NEAR(c.stats.max, 0.04, 1e-6);
  EXPECT_NEAR(c.pv_minzone_mm, 0.08, 1e-6);
  const nlohmann::json model = nlohmann::json::parse(c.model_json);
  EXPECT_EQ(model.at("type"), "cut_planes");
  EXPECT_EQ(model.at("planes").size(), 2u);
}

TEST(CutPlaneEvaluationTest, TooFewPointsIsAnError) {
  Eigen::Matrix3Xd two(3, 2);
  two << -5, -5, 0, 1, 0, 1;
  EXPECT_THROW(EvaluateCutPlane(Distal(), two), Error);
}

}  // namespace
}  // namespace atc::experiment
