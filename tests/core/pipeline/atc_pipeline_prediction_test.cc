// The pipeline with latency compensation: a 30 Hz camera with 30 ms latency,
// a hand pressing down onto a floor at constant velocity. Oracle: the burr the
// command puts in K at the true pose of the hand at the loop time.
#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/geometry/primitives.h"
#include "atc/kinematics/xyz_stage.h"
#include "atc/pipeline/atc_pipeline.h"
#include "atc/pipeline/fakes.h"

#include "utils/error_of.h"

namespace atc::pipeline {
namespace {

using ::atc::testing::ErrorOf;
using Eigen::Vector3d;
using geometry::RigidTransform;
using ::testing::HasSubstr;

constexpr double kR = 2.5;
constexpr double kTick = 1e-3;
constexpr double kFrame = 1.0 / 30.0;
constexpr double kLatency = 0.030;
constexpr double kDownMmPerS = 20.0;

// Frames at k / 30 s, each available kLatency later, of a scripted pose;
// faults injected by the test.
class FrameCamera final : public TrackerSource {
 public:
  explicit FrameCamera(std::function<RigidTransform(TrackedBody, double)> script)
      : script_(std::move(script)) {}
  std::string Describe() const override { return "30 Hz test camera"; }
  void Start() override {}
  void Stop() noexcept override {}
  HwStatus Latest(TrackedBody body, double t_s, TrackedPose* pose) noexcept override {
    if (t_s < kLatency) return HwStatus::kNoData;
    double k = std::floor((t_s - kLatency) / kFrame + 1e-9);
    if (frozen_from_ >= 0) k = std::min(k, frozen_from_);
    pose->stamp_s = k * kFrame;
    pose->X_WM = script_(body, pose->stamp_s);
    if (nan_ && body == TrackedBody::kDevice) {
      pose->X_WM = RigidTransform(pose->X_WM.rotation(), Vector3d(NAN, 0, 0));
    }
    pose->sequence = static_cast<std::uint64_t>(k) + 1;
    pose->visible = true;
    return HwStatus::kOk;
  }
  void set_nan(bool nan) { nan_ = nan; }
  /// No frame after frame k (the camera stops); negative: running.
  void FreezeAfter(double k) { frozen_from_ = k; }

 private:
  std::function<RigidTransform(TrackedBody, double)> script_;
  bool nan_{false};
  double frozen_from_{-1.0};
};

// Bone marker at a non-trivial pose in W; the device D (= C, home at its
// origin) turned about z in K, its home descending onto the floor z = 0 and
// sliding along x.
class PredictionRig {
 public:
  explicit PredictionRig(bool predict, double max_horizon_s = 0.1)
      : world_(geometry::MakeQuadPatch({-40, -40, 0}, {80, 0, 0}, {0, 80, 0}, 8, 8)),
        X_WK_(Eigen::AngleAxisd(0.3, Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
              Vector3d(100, -50, 900)),
        R_KD_(Eigen::AngleAxisd(0.4, Vector3d::UnitZ()).toRotationMatrix()),
        camera_([this](TrackedBody b, double t) {
          return b == TrackedBody::kBone ? X_WK_ : X_WK_ * X_KD(t);
        }) {
    motors_.set_position(model_.home_joints());
    options_.mode = control::Mode::kEm;
    options_.controller.radius_mm = kR;
    options_.tracker_timeout_s = 0.2;
    options_.prediction.enabled = predict;
    options_.prediction.theta = 0.5;
    options_.prediction.max_horizon_s = max_horizon_s;
    pipeline_ = std::make_unique<AtcPipeline>(&world_, &model_, &motors_, &camera_,
                                              PipelineCalibration{}, options_);
  }
  static Vector3d Home(double t) { return Vector3d(-5 + 10 * t, 1.0, 6.0 - kDownMmPerS * t); }
  RigidTransform X_KD(double t) const { return RigidTransform(R_KD_, Home(t)); }
  // The burr in K where the command of this tick puts it, at the true pose.
  Vector3d CommandedBurrK(const TickResult& r, double t) const {
    const Vector3d q(r.record.q_cmd[0], r.record.q_cmd[1], r.record.q_cmd[2]);
    return X_KD(t) * model_.Forward(q);
  }
  AtcPipeline& pipeline() { return *pipeline_; }
  FrameCamera& camera() { return camera_; }

 private:
  geometry::CollisionWorld world_;
  RigidTransform X_WK_;
  Eigen::Matrix3d R_KD_;
  FrameCamera camera_;
  FakeMotorBus motors_;
  kinematics::XyzStage model_{};
  PipelineOptions options_;
  std::unique_ptr<AtcPipeline> pipeline_;
};

// While pressing, the target is on the floor (z = r). Without prediction the
// command is computed for the hand of 30-63 ms ago: the burr lands v * age
// into the floor. With it, on the floor exactly.
TEST(AtcPipelinePrediction, CompensatesTheLatencyOfConstantVelocity) {
  for (bool predict : {false, true}) {
    PredictionRig rig(predict);
    double max_penetration = 0, min_penetration = 1e9;
    int pressing = 0;
    for (int i = 0; i <= 400; ++i) {
      const double t = i * kTick;
      const TickResult& r = rig.pipeline().Tick(t);
      // From the third frame (two frames to start, recover_hold_s) and while
      // the hand is below the floor by more than the latency's reach.
      if (t < kLatency + 2 * kFrame + 0.06 || PredictionRig::Home(t).z() > kR - 2.0) continue;
      ASSERT_EQ(r.safe_cause, SafeCause::kNone) << t;
      const double penetration = kR - rig.CommandedBurrK(r, t).z();
      max_penetration = std::max(max_penetration, penetration);
      min_penetration = std::min(min_penetration, penetration);
      ++pressing;
    }
    ASSERT_GT(pressing, 100);
    if (predict) {
      EXPECT_LT(max_penetration, 1e-6);
      EXPECT_GT(min_penetration, -1e-6);
    } else {
      // v * age with age in [latency, latency + frame).
      EXPECT_NEAR(min_penetration, kDownMmPerS * kLatency, 2 * kDownMmPerS * kTick);
      EXPECT_NEAR(max_penetration, kDownMmPerS * (kLatency + kFrame), 2 * kDownMmPerS * kTick);
    }
  }
}

// A NaN pose is refused exactly as without prediction (invalid pose, power
// off) and the predictor restarts from the next good frame: no velocity from
// before the fault.
TEST(AtcPipelinePrediction, NanPoseKeepsTheSafetyChecksAndRestartsThePredictor) {
  PredictionRig rig(true);
  int i = 0;
  for (; i * kTick < 0.2; ++i) rig.pipeline().Tick(i * kTick);
  EXPECT_GT(rig.pipeline().predictor().velocity_K().norm(), 1.0);
  rig.camera().set_nan(true);
  const TickResult& bad = rig.pipeline().Tick(i++ * kTick);
  EXPECT_EQ(bad.safe_cause, SafeCause::kInvalidPose);
  EXPECT_FALSE(bad.powered);
  EXPECT_FALSE(rig.pipeline().predictor().ready());
  rig.camera().set_nan(false);
  const TickResult& good = rig.pipeline().Tick(i++ * kTick);
  EXPECT_FALSE(good.powered);  // recover_hold_s first.
  EXPECT_TRUE(rig.pipeline().predictor().ready());
  EXPECT_EQ(rig.pipeline().predictor().velocity_K().norm(), 0.0);
}

// A camera that stops: the home is extrapolated at most max_horizon_s past
// the last frame, then the pose goes stale and the pipeline falls to the
// safe state as it always did.
TEST(AtcPipelinePrediction, StoppedCameraExtrapolatesNoFurtherThanTheCap) {
  constexpr double kCap = 0.05;
  PredictionRig rig(true, kCap);
  const double last_frame = 5;  // Frame 5, stamp 5/30 s.
  rig.camera().FreezeAfter(last_frame);
  const double stamp = last_frame * kFrame;
  bool stale = false;
  for (int i = 0; i <= 500; ++i) {
    const double t = i * kTick;
    const TickResult& r = rig.pipeline().Tick(t);
    if (t < stamp + kLatency) continue;
    const double age = t - stamp;
    if (age > 0.2) {  // tracker_timeout_s
      EXPECT_EQ(r.safe_cause, SafeCause::kStaleTracker) << t;
      EXPECT_FALSE(r.powered);
      stale = true;
      continue;
    }
    const Vector3d home(r.record.home_K[0], r.record.home_K[1], r.record.home_K[2]);
    // Oracle: the constant-velocity hand at the frame plus the capped horizon.
    const Vector3d expected = PredictionRig::Home(stamp + std::min(age, kCap));
    ASSERT_LT((home - expected).norm(), 1e-9) << t;
  }
  EXPECT_TRUE(stale);
}

TEST(AtcPipelinePrediction, InvalidPredictionOptionsAreRefused) {
  PipelineOptions o;
  o.prediction.max_horizon_s = 2.0;
  EXPECT_THAT(ErrorOf([&] { o.Validate(); }), HasSubstr("prediction.max_horizon_s"));
}

}  // namespace
}  // namespace atc::pipeline
