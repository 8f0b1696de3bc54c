// The latency compensation's predictor against independent oracles: the
// exact constant-velocity trajectory, a scalar alpha-beta recursion and the
// closed-form step response.
#include "atc/pipeline/pose_predictor.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/error_of.h"

namespace atc::pipeline {
namespace {

using Eigen::AngleAxisd;
using Eigen::Matrix3d;
using Eigen::Vector3d;
using geometry::RigidTransform;

constexpr double kFrame = 1.0 / 30.0;  // The paper's tracker: 30 Hz ...
constexpr double kLatency = 0.030;     // ... with 30 ms latency.
constexpr double kTick = 1e-3;

PosePredictorOptions On(double theta = 0.5) {
  PosePredictorOptions o;
  o.enabled = true;
  o.theta = theta;
  return o;
}

// The stamp of the newest frame a 30 Hz camera with kLatency has delivered at t
// (negative: none yet).
double NewestStamp(double t) {
  if (t < kLatency) return -1.0;
  return std::floor((t - kLatency) / kFrame + 1e-9) * kFrame;
}

double AngleBetween(const Matrix3d& a, const Matrix3d& b) {
  return AngleAxisd(a.transpose() * b).angle();
}

void ExpectThrowsNaming(const PosePredictorOptions& o, const std::string& field) {
  EXPECT_THAT(::atc::testing::ErrorOf([&] { o.Validate(); }), ::testing::HasSubstr(field));
}

TEST(PosePredictorOptions, ValidateNamesTheField) {
  EXPECT_NO_THROW(PosePredictorOptions{}.Validate());
  PosePredictorOptions o;
  for (double bad : {0.0, 1.0, -0.1, std::nan("")}) {
    o = {};
    o.theta = bad;
    ExpectThrowsNaming(o, "prediction.theta");
  }
  for (double bad : {0.0, 0.51, std::nan("")}) {
    o = {};
    o.max_horizon_s = bad;
    ExpectThrowsNaming(o, "prediction.max_horizon_s");
  }
  o = {};
  o.lead_s = 0.2;  // Beyond the cap of 0.1 s.
  ExpectThrowsNaming(o, "prediction.lead_s");
  o = {};
  o.lead_s = -0.01;
  ExpectThrowsNaming(o, "prediction.lead_s");
  o = {};
  o.max_frame_gap_s = 0.0;
  ExpectThrowsNaming(o, "prediction.max_frame_gap_s");
  EXPECT_THROW(PosePredictor{o}, atc::Error);
}

// Linear and body-frame angular velocity constant: from the second frame on
// the prediction is the true pose at the loop time (plus the lead), for every
// tick between frames.
TEST(PosePredictor, ConstantVelocityIsPredictedExactly) {
  for (double lead : {0.0, 0.012}) {
    for (double theta : {0.2, 0.5, 0.9}) {
      PosePredictorOptions o = On(theta);
      o.lead_s = lead;
      PosePredictor predictor(o);
      const Vector3d p0(1, -2, 3), v(40, -15, 7);  // mm, mm/s
      const Vector3d w(0.8, -0.3, 1.1);            // rad/s in D
      const Matrix3d R0 = AngleAxisd(0.4, Vector3d(1, 2, -1).normalized()).toRotationMatrix();
      auto truth = [&](double t) {
        return RigidTransform(R0 * AngleAxisd(w.norm() * t, w.normalized()).toRotationMatrix(),
                              p0 + v * t);
      };
      int checked = 0;
      for (int i = 0; i <= 1000; ++i) {
        const double t = i * kTick;
        const double stamp = NewestStamp(t);
        if (stamp < 0) continue;
        predictor.Update(truth(stamp), stamp);
        if (stamp < kFrame - 1e-9) continue;  // One frame: no velocity yet.
        double h = -1;
        const RigidTransform X = predictor.Predict(t, &h);
        ASSERT_NEAR(h, t + lead - stamp, 1e-12);
        const RigidTransform X_true = truth(t + lead);
        ASSERT_LT((X.translation() - X_true.translation()).norm(), 1e-9) << t;
        ASSERT_LT(AngleBetween(X.rotation(), X_true.rotation()), 1e-9) << t;
        ++checked;
      }
      EXPECT_GT(checked, 900);
    }
  }
}

// The closed form of the step response (file comment of pose_predictor.h)
// against a plain scalar alpha-beta recursion.
TEST(PosePredictor, StepResponseClosedFormMatchesRecursion) {
  for (double theta : {0.1, 0.5, 0.85}) {
    const double a = 1 - theta * theta, b = (1 - theta) * (1 - theta);
    for (double k : {0.0, 0.9, 1.9}) {
      const double S = 1.0;
      double x = 0, wT = 0;  // wT: velocity times the frame period.
      const double c = (1 - theta) * (1 + k * (1 - theta) / theta);
      double max_y = -1e9;
      for (int n = 1; n <= 400; ++n) {
        const double xp = x + wT;
        const double r = S - xp;
        x = xp + a * r;
        wT += b * r;
        const double y = x + k * wT;
        ASSERT_NEAR(y - S, S * std::pow(theta, n) * (c * n - 1), 1e-12) << theta << " " << n;
        max_y = std::max(max_y, y - S);
      }
      const double bound = StepOvershootBound(theta, k);
      EXPECT_LE(max_y, bound + 1e-15);
      // The bound is the supremum of the closed form over real n (a dense grid).
      double sup = -1e9;
      for (double n = 0; n < 400; n += 1e-3) {
        sup = std::max(sup, std::pow(theta, n) * (c * n - 1));
      }
      EXPECT_NEAR(sup, bound, 1e-6 * std::max(1.0, bound));
    }
  }
}

// A position step in the 1 kHz loop: never below the old value, never above
// the new one by more than the analytic bound at the largest horizon the loop
// uses (latency plus one frame), and it settles on the new value.
TEST(PosePredictor, StepOvershootStaysWithinTheAnalyticBound) {
  for (double theta : {0.3, 0.5, 0.8}) {
    PosePredictor predictor(On(theta));
    const double S = 2.0;
    const double t_step = 10 * kFrame - 1e-6;  // Frames 10, 11, ... see the step.
    double lo = 1e9, hi = -1e9, last = NAN;
    for (int i = 0; i <= 3000; ++i) {
      const double t = i * kTick;
      const double stamp = NewestStamp(t);
      if (stamp < 0) continue;
      const Vector3d p(stamp >= t_step ? S : 0.0, 0.5, -1.0);
      predictor.Update(RigidTransform(Matrix3d::Identity(), p), stamp);
      const RigidTransform X = predictor.Predict(t);
      ASSERT_NEAR(X.translation().y(), 0.5, 1e-12);
      lo = std::min(lo, X.translation().x());
      hi = std::max(hi, X.translation().x());
      last = X.translation().x();
    }
    const double k_max = (kLatency + kFrame) / kFrame;
    EXPECT_GE(lo, -1e-12) << theta;
    EXPECT_LE(hi - S, S * StepOvershootBound(theta, k_max) + 1e-12) << theta;
    EXPECT_GT(hi - S, 0.0) << theta;  // It does overshoot: the bound is not vacuous.
    EXPECT_NEAR(last, S, 1e-6) << theta;
  }
}

// However old the frame, the prediction never goes beyond max_horizon_s.
TEST(PosePredictor, HorizonIsCapped) {
  PosePredictorOptions o = On(0.5);
  o.max_horizon_s = 0.05;
  PosePredictor predictor(o);
  const Vector3d v(30, 0, -10);
  predictor.Update(RigidTransform(Matrix3d::Identity(), Vector3d::Zero()), 0.0);
  predictor.Update(RigidTransform(Matrix3d::Identity(), v * kFrame), kFrame);
  for (double age : {0.01, 0.05, 0.2, 10.0, std::numeric_limits<double>::infinity()}) {
    double h = -1;
    const RigidTransform X = predictor.Predict(kFrame + age, &h);
    const double expected = std::min(age, 0.05);
    EXPECT_NEAR(h, expected, 1e-12) << age;
    EXPECT_LT((X.translation() - v * (kFrame + expected)).norm(), 1e-9) << age;
  }
  // A loop time before the stamp (a clock within the future tolerance) and a
  // NaN loop time: no extrapolation at all, never a NaN pose.
  for (double t : {0.0, std::nan("")}) {
    double h = -1;
    const RigidTransform X = predictor.Predict(t, &h);
    EXPECT_EQ(h, 0.0);
    EXPECT_TRUE(X.translation().allFinite());
  }
}

TEST(PosePredictor, RestartsAfterNanGapsAndBackwardStamps) {
  PosePredictor predictor(On(0.5));
  const Vector3d v(30, 0, 0);
  auto feed = [&](double stamp) {
    predictor.Update(RigidTransform(Matrix3d::Identity(), v * stamp), stamp);
  };
  feed(0.0);
  feed(kFrame);
  EXPECT_LT((predictor.velocity_K() - v).norm(), 1e-9);
  // The same frame again changes nothing.
  predictor.Update(RigidTransform(Matrix3d::Identity(), Vector3d(99, 99, 99)), kFrame);
  EXPECT_LT((predictor.velocity_K() - v).norm(), 1e-9);
  // NaN input resets.
  predictor.Update(RigidTransform(Matrix3d::Identity(), Vector3d(NAN, 0, 0)), 2 * kFrame);
  EXPECT_FALSE(predictor.ready());
  feed(3 * kFrame);
  EXPECT_TRUE(predictor.ready());
  EXPECT_EQ(predictor.velocity_K().norm(), 0.0);
  feed(4 * kFrame);
  EXPECT_LT((predictor.velocity_K() - v).norm(), 1e-9);
  // A gap beyond max_frame_gap_s (0.1 s) restarts without velocity.
  feed(4 * kFrame + 0.15);
  EXPECT_EQ(predictor.velocity_K().norm(), 0.0);
  // A stamp going back restarts too.
  feed(4 * kFrame + 0.15 + kFrame);
  EXPECT_GT(predictor.velocity_K().norm(), 0.0);
  feed(kFrame);
  EXPECT_EQ(predictor.velocity_K().norm(), 0.0);
  EXPECT_EQ(predictor.stamp_s(), kFrame);
}

TEST(StepOvershootBound, RefusesOutOfDomain) {
  EXPECT_THROW(StepOvershootBound(0.0, 1.0), atc::Error);
  EXPECT_THROW(StepOvershootBound(1.0, 1.0), atc::Error);
  EXPECT_THROW(StepOvershootBound(0.5, -1.0), atc::Error);
  // Grows with the horizon (more extrapolation of the step's velocity).
  EXPECT_LT(StepOvershootBound(0.5, 0.0), StepOvershootBound(0.5, 2.0));
}

}  // namespace
}  // namespace atc::pipeline
