// Closed-loop tests of the ATC pipeline with a fake tracker and fake motors.
#include "atc/pipeline/atc_pipeline.h"

#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/geometry/primitives.h"
#include "atc/pipeline/fakes.h"

#include "utils/alloc_counter.h"
#include "utils/brute_force.h"
#include "utils/error_of.h"
#include "utils/pipeline_rig.h"
#include "utils/test_meshes.h"

namespace atc::pipeline {
namespace {

using ::atc::testing::PipelineRig;
using Eigen::Vector3d;
using geometry::RigidTransform;
constexpr double kR = PipelineRig::kRadiusMm;
constexpr double kDt = 1e-3;

Vector3d V(const double* p) { return Vector3d(p[0], p[1], p[2]); }

geometry::TriangleMesh Floor() {
  return geometry::MakeQuadPatch({-40, -40, 0}, {80, 0, 0}, {0, 80, 0}, 8, 8);
}

// A hand coming down onto the floor, sweeping across it pressing 2 mm into
// it, then lifting.
Vector3d SweepPath(double t) {
  const double z =
      t < 1.5 ? std::max(kR - 2.0, 8.0 - 20 * t) : std::min(kR + 5.0, kR - 2.0 + 20 * (t - 1.5));
  return Vector3d(-10 + 10 * t, 3 * std::sin(t), z);
}

TEST(AtcPipeline, EmNeverPenetratesAndDeflects) {
  PipelineRig rig(Floor(), SweepPath);
  Vector3d prev_target(NAN, NAN, NAN);
  double max_deflection = 0;
  for (int i = 0; i < 2000; ++i) {
    const auto& r = rig.pipeline().Tick(i * kDt);
    const auto& rec = r.record;
    if (i * kDt < rig.options().recover_hold_s + kDt) continue;  // Start-up hold.
    ASSERT_EQ(r.safe_cause, SafeCause::kNone) << i << " " << ToString(r.safe_cause);
    const Vector3d target = V(rec.target_K);
    EXPECT_GE(rig.brute().Distance(target), kR - 1e-6);
    // With an exact mirror the burr (FK of the measured joints, in K) is the
    // previous target moved by one tick of hand motion.
    if (prev_target.allFinite()) {
      EXPECT_LT((V(rec.actual_K) - prev_target).norm(), 0.05) << i;
    }
    if (prev_target.allFinite()) {
      EXPECT_GE(rig.brute().SegmentDistance(prev_target, target), kR - 1e-6);
    }
    prev_target = target;
    max_deflection = std::max(max_deflection, (target - V(rec.home_K)).norm());
    EXPECT_TRUE(r.powered);
  }
  EXPECT_NEAR(max_deflection, 2.0, 1e-6);
}

TEST(AtcPipeline, SpeedLawFollowsTheDeflection) {
  // Pressing 10 mm into the floor: margin 12.5 - 10 = 2.5 mm -> 56250 rpm.
  PipelineRig rig(Floor(),
                  [](double t) { return Vector3d(0, 0, std::max(kR - 10.0, 5.0 - 20 * t)); });
  for (int i = 0; i < 1000; ++i) rig.pipeline().Tick(i * kDt);
  const auto& r = rig.pipeline().Tick(1.0);
  ASSERT_EQ(r.safe_cause, SafeCause::kNone);
  // The 10 mm deflection along K's z, seen in the stage frame C (the rig's
  // calibration rotations): the margin is 12.5 minus its largest component.
  const Eigen::Matrix3d R_CD = Eigen::AngleAxisd(-0.5, Vector3d(0, 0, 1)).toRotationMatrix();
  const Eigen::Matrix3d R_KD = Eigen::AngleAxisd(0.2, Vector3d(0, 1, 0)).toRotationMatrix();
  const Vector3d d_C = R_CD * R_KD.transpose() * Vector3d(0, 0, 10);
  const double margin = 12.5 - d_C.cwiseAbs().maxCoeff();
  EXPECT_NEAR(r.record.margin_mm, margin, 1e-9);
  EXPECT_NEAR(r.spindle_rpm, 50000 + 10000 * std::min(1.0, margin / 4.0), 1e-6);
}

TEST(AtcPipeline, PcmStaysAtHomeAndPowersOffOnContact) {
  PipelineRig rig(Floor(), SweepPath, {.mode = control::Mode::kPcm});
  // The power follows the brute-force clearance of the burr at home with the
  // hysteresis band of PcmPowerOptions: off at contact, on again only beyond
  // contact + band, as an independent state machine over the same ticks.
  const control::PcmPowerOptions pcm = rig.options().pcm;
  ASSERT_GT(pcm.release_band_mm, 0.0);
  int off = 0, on = 0, held_by_the_band = 0;
  bool touching = false;
  for (int i = 0; i < 2000; ++i) {
    const auto& r = rig.pipeline().Tick(i * kDt);
    const double clearance = rig.brute().Distance(V(r.record.home_K)) - kR;
    if (clearance <= pcm.contact_tolerance_mm) {
      touching = true;
    } else if (clearance > pcm.contact_tolerance_mm + pcm.release_band_mm) {
      if (touching && i * kDt >= rig.options().recover_hold_s + kDt) touching = false;
    } else if (touching) {
      ++held_by_the_band;
    }
    if (i * kDt < rig.options().recover_hold_s + kDt) continue;           // Start-up hold.
    EXPECT_LT((V(r.record.target_K) - V(r.record.home_K)).norm(), 1e-9);  // No deflection.
    EXPECT_EQ(r.powered, !touching) << i << ", clearance " << clearance;
    (r.powered ? on : off)++;
  }
  EXPECT_GT(off, 1000);
  EXPECT_GT(on, 300);
  EXPECT_GT(held_by_the_band, 0);  // The path leaves the surface through the band.
}

TEST(AtcPipeline, SmOscillatesAroundTheShaft) {
  PipelineRig rig(Floor(), [](double) { return Vector3d(0, 0, 20); }, {.mode = control::Mode::kSm});
  Vector3d centre = Vector3d::Zero();
  std::vector<Vector3d> homes;
  for (int i = 0; i < 1000; ++i) {
    const auto& r = rig.pipeline().Tick(i * kDt);
    if (i > 200) homes.push_back(V(r.record.home_K));  // After the fade-in.
  }
  for (const auto& h : homes) centre += h / homes.size();
  const Vector3d shaft_K(0, 0, 1);  // The rig's shaft points along K's z.
  for (const auto& h : homes) {
    EXPECT_NEAR((h - Vector3d(0, 0, 20)).norm(), 1.25, 1e-6);       // Circle of 1.25 mm.
    EXPECT_NEAR((h - Vector3d(0, 0, 20)).dot(shaft_K), 0.0, 1e-9);  // Normal to the shaft.
  }
}

TEST(AtcPipeline, ConcaveCornerAndPocketNeverPenetrate) {
  // The cuboid pocket (floor + walls, open top) with a hand circling the
  // corners 1.5 mm beyond the walls and floor.
  auto mesh = geometry::MakeBox({-15, -15, -15}, {15, 15, 0}, 4, /*open_top=*/true);
  PipelineRig rig(mesh, [](double t) {
    const double a = 2 * M_PI * t / 2.0;
    const double radius = std::min(14.0, 20 * t);  // 1.5 mm beyond the walls on the axes.
    return Vector3d(radius * std::cos(a), radius * std::sin(a), std::max(-16.5, 5.0 - 40 * t));
  });
  for (int i = 0; i < 4000; ++i) {
    const auto& r = rig.pipeline().Tick(i * kDt);
    if (i == 0) continue;
    ASSERT_NE(r.safe_cause, SafeCause::kPenetrating);
    EXPECT_GE(rig.brute().Distance(V(r.record.target_K)), kR - 1e-6) << i;
  }
}

TEST(AtcPipeline, EverySafeStateCauseTriggersAndRecovers) {
  PipelineRig rig(Floor(), [](double t) {
    // Starts inside the floor (penetrating start), rises at t = 0.1 s, and
    // dives 20 mm below the floor between 1.0 and 1.2 s (unreachable).
    if (t < 0.1) return Vector3d(0, 0, 1.0);
    if (t > 1.0 && t < 1.2) return Vector3d(0, 0, kR - 20.0);
    return Vector3d(0, 0, 10.0);
  });
  rig.options().recover_hold_s = 0.02;
  AtcPipeline& p = rig.pipeline();
  double t = 0;
  auto run = [&](double until) {
    SafeCause last = SafeCause::kNone;
    for (; t < until - 1e-9; t += kDt) last = p.Tick(t).safe_cause;
    return last;
  };
  EXPECT_EQ(run(0.05), SafeCause::kPenetrating);
  EXPECT_EQ(run(0.3), SafeCause::kNone);
  rig.tracker().Freeze(t);
  EXPECT_EQ(run(0.5), SafeCause::kStaleTracker);
  rig.tracker().Unfreeze();
  EXPECT_EQ(run(0.55), SafeCause::kNone);
  rig.tracker().set_hidden(true);
  EXPECT_EQ(run(0.6), SafeCause::kInvalidPose);
  rig.tracker().set_hidden(false);
  rig.tracker().set_corrupt(true);
  EXPECT_EQ(run(0.65), SafeCause::kInvalidPose);
  rig.tracker().set_corrupt(false);
  EXPECT_EQ(run(0.7), SafeCause::kNone);
  rig.motors().InjectFaults(kFaultOverCurrent);
  EXPECT_EQ(p.Tick(t).safe_cause, SafeCause::kMotorFault);
  t += kDt;
  // The pipeline used to reset the drives by itself and power up again; a
  // fault now latches until the operator acknowledges it (IEC 60204-1: no
  // automatic restart), and only the acknowledge resets the drives.
  EXPECT_EQ(run(0.75), SafeCause::kMotorFault);
  EXPECT_EQ(rig.motors().resets(), 0);
  p.AcknowledgeFaults();
  EXPECT_EQ(run(0.8), SafeCause::kNone);
  EXPECT_EQ(rig.motors().resets(), 1);
  rig.motors().InjectPositionError(Vector3d(5, 0, 0));
  EXPECT_EQ(p.Tick(t).safe_cause, SafeCause::kFollowingError);
  t += kDt;
  rig.motors().InjectPositionError(Vector3d::Zero());
  EXPECT_EQ(run(0.9), SafeCause::kNone);
  p.EnterSafeState(SafeCause::kDeadlineMiss, t);
  EXPECT_EQ(p.Tick(t).safe_cause, SafeCause::kDeadlineMiss);
  t += kDt;
  EXPECT_EQ(run(0.95), SafeCause::kDeadlineMiss);  // Latched as well.
  p.AcknowledgeFaults();
  EXPECT_EQ(run(1.0), SafeCause::kNone);
  const SafeCause dive = run(1.15);
  // The dive takes the held burr through the floor with the hand: the BC
  // refuses to re-seed on the far side, so the pipeline stays off.
  EXPECT_TRUE(dive == SafeCause::kUnreachable || dive == SafeCause::kPenetrating) << ToString(dive);
  EXPECT_FALSE(p.last().powered);
  EXPECT_EQ(run(1.4), SafeCause::kNone);
  EXPECT_TRUE(p.last().powered);
  const auto& stats = p.safe_stats();
  for (SafeCause c : {SafeCause::kPenetrating, SafeCause::kStaleTracker, SafeCause::kInvalidPose,
                      SafeCause::kMotorFault, SafeCause::kFollowingError, SafeCause::kDeadlineMiss,
                      SafeCause::kUnreachable}) {
    EXPECT_GE(stats.count[static_cast<int>(c)], 1u) << ToString(c);
    EXPECT_GE(stats.first_time_s[static_cast<int>(c)], 0.0);
  }
}

// Runs `p` from *t to `until` in steps of kDt; returns the last result.
TickResult RunUntil(AtcPipeline& p, double* t, double until) {
  TickResult last;
  for (; *t < until - 1e-9; *t += kDt) last = p.Tick(*t);
  return last;
}

// A fault, and an STO (the drives drop out of Operation Enabled with a fault),
// keep the power off after they are gone until the operator acknowledges;
// the drives' faults are reset by the acknowledge only.
TEST(AtcPipeline, FaultsAndStoLatchUntilAcknowledged) {
  PipelineRig rig(Floor(), [](double) { return Vector3d(0, 0, 10.0); });
  rig.options().recover_hold_s = 0.02;
  AtcPipeline& p = rig.pipeline();
  double t = 0;
  EXPECT_TRUE(RunUntil(p, &t, 0.1).powered);
  // STO: the E-stop opens; the drives report a fault and leave Operation Enabled.
  rig.motors().InjectFaults(kFaultOther);
  rig.motors().set_drive_disabled(true);
  EXPECT_FALSE(p.Tick(t).powered);
  t += kDt;
  // The E-stop is released (fault and disable gone without any reset): still off.
  rig.motors().InjectFaults(kFaultNone);
  rig.motors().set_drive_disabled(false);
  TickResult r = RunUntil(p, &t, 2.0);
  EXPECT_FALSE(r.powered);
  EXPECT_TRUE(r.awaiting_acknowledge);
  EXPECT_EQ(r.safe_cause, SafeCause::kMotorFault);
  EXPECT_EQ(rig.motors().resets(), 0);
  p.AcknowledgeFaults();
  r = RunUntil(p, &t, 2.1);
  EXPECT_TRUE(r.powered);
  EXPECT_FALSE(r.awaiting_acknowledge);
  EXPECT_EQ(rig.motors().resets(), 1);
  EXPECT_EQ(p.acknowledges(), 1u);

  // A fault that the reset does not clear latches again at once.
  rig.motors().set_read_error(true);
  EXPECT_EQ(RunUntil(p, &t, 2.2).safe_cause, SafeCause::kMotorFault);
  p.AcknowledgeFaults();
  r = RunUntil(p, &t, 2.5);
  EXPECT_FALSE(r.powered);
  EXPECT_TRUE(r.awaiting_acknowledge);
  EXPECT_EQ(rig.motors().resets(), 2);
  rig.motors().set_read_error(false);
  EXPECT_FALSE(RunUntil(p, &t, 3.0).powered);
  p.AcknowledgeFaults();
  EXPECT_TRUE(RunUntil(p, &t, 3.1).powered);
}

// What latched, for the operator: the fault bits of the motor fault gathered
// until the acknowledge, the bus's reason, and the run's record of both.
TEST(AtcPipeline, ALatchedMotorFaultKeepsItsBitsAndReasonUntilTheAcknowledge) {
  PipelineRig rig(Floor(), [](double) { return Vector3d(0, 0, 10.0); });
  rig.options().recover_hold_s = 0.02;
  AtcPipeline& p = rig.pipeline();
  double t = 0;
  TickResult r = RunUntil(p, &t, 0.1);
  ASSERT_TRUE(r.powered);
  EXPECT_EQ(r.latched_faults, kFaultNone);
  EXPECT_STREQ(r.fault_reason, "");

  rig.motors().InjectFaults(kFaultOverCurrent | kFaultTemperature);
  rig.motors().set_fault_reason("drive EMCY");
  RunUntil(p, &t, 0.2);
  rig.motors().InjectFaults(kFaultLimitSwitch);  // A second fault while latched.
  RunUntil(p, &t, 0.3);
  rig.motors().InjectFaults(kFaultNone);  // Gone without a reset: still latched.
  r = RunUntil(p, &t, 0.4);
  EXPECT_EQ(r.safe_cause, SafeCause::kMotorFault);
  EXPECT_TRUE(r.awaiting_acknowledge);
  EXPECT_EQ(r.latched_faults, kFaultOverCurrent | kFaultTemperature | kFaultLimitSwitch);
  EXPECT_STREQ(r.fault_reason, "drive EMCY");

  p.AcknowledgeFaults();
  r = RunUntil(p, &t, 0.5);
  EXPECT_TRUE(r.powered);
  EXPECT_EQ(r.latched_faults, kFaultNone);
  EXPECT_STREQ(r.fault_reason, "");

  // A read error without bits: the cause and the bus's reason say it all.
  rig.motors().set_read_error(true);
  rig.motors().set_fault_reason("CAN bus-off");
  r = RunUntil(p, &t, 0.6);
  EXPECT_EQ(r.safe_cause, SafeCause::kMotorFault);
  EXPECT_EQ(r.latched_faults, kFaultNone);
  EXPECT_STREQ(r.fault_reason, "CAN bus-off");
  // The run's record: every bit, and the first reason given.
  EXPECT_EQ(p.safe_stats().motor_faults, kFaultOverCurrent | kFaultTemperature | kFaultLimitSwitch);
  EXPECT_STREQ(p.safe_stats().first_fault_reason, "drive EMCY");
}

// After an acknowledge the drives get enable_timeout_s to report Operation
// Enabled; if they do not, "drive disabled" latches again.
TEST(AtcPipeline, DrivesDisabledLatchesAndGetTheirEnableTime) {
  PipelineRig rig(Floor(), [](double) { return Vector3d(0, 0, 10.0); });
  rig.options().recover_hold_s = 0.02;
  rig.options().enable_timeout_s = 0.2;
  AtcPipeline& p = rig.pipeline();
  double t = 0;
  EXPECT_TRUE(RunUntil(p, &t, 0.1).powered);
  rig.motors().set_drive_disabled(true);  // No fault bit: a drive just dropped out.
  TickResult r = RunUntil(p, &t, 0.5);
  EXPECT_EQ(r.safe_cause, SafeCause::kDriveDisabled);
  EXPECT_TRUE(r.awaiting_acknowledge);
  // Acknowledged; the drives come back within the enable time: power returns.
  p.AcknowledgeFaults();
  r = RunUntil(p, &t, 0.6);
  EXPECT_FALSE(r.powered);
  EXPECT_FALSE(r.awaiting_acknowledge);
  rig.motors().set_drive_disabled(false);
  EXPECT_TRUE(RunUntil(p, &t, 0.7).powered);
  // Acknowledged, but the drives stay disabled beyond the enable time.
  rig.motors().set_drive_disabled(true);
  RunUntil(p, &t, 0.8);
  p.AcknowledgeFaults();
  r = RunUntil(p, &t, 0.8 + 0.2 - kDt / 2);
  EXPECT_FALSE(r.awaiting_acknowledge);
  r = RunUntil(p, &t, 1.1);
  EXPECT_EQ(r.safe_cause, SafeCause::kDriveDisabled);
  EXPECT_TRUE(r.awaiting_acknowledge);
  rig.motors().set_drive_disabled(false);
  EXPECT_FALSE(RunUntil(p, &t, 1.5).powered);
}

// NaN joint feedback (which passed `err > limit`) and stale feedback trip
// the joint-feedback check, latch, and the joints are held at a finite setpoint.
TEST(AtcPipeline, NanAndStaleJointFeedbackTrip) {
  PipelineRig rig(Floor(), [](double t) { return Vector3d(t, 0, 10.0); });
  rig.options().recover_hold_s = 0.02;
  rig.options().joint_feedback_timeout_s = 0.02;
  AtcPipeline& p = rig.pipeline();
  double t = 0;
  EXPECT_TRUE(RunUntil(p, &t, 0.1).powered);
  const Vector3d held = rig.motors().setpoint();
  rig.motors().InjectPositionError(Vector3d(NAN, 0, 0));
  TickResult r = RunUntil(p, &t, 0.2);
  EXPECT_EQ(r.safe_cause, SafeCause::kJointFeedback);
  EXPECT_FALSE(r.powered);
  EXPECT_TRUE(rig.motors().setpoint().allFinite());
  EXPECT_EQ(rig.motors().setpoint(), held);
  rig.motors().InjectPositionError(Vector3d::Zero());
  EXPECT_EQ(RunUntil(p, &t, 0.3).safe_cause, SafeCause::kJointFeedback);  // Latched.
  p.AcknowledgeFaults();
  EXPECT_TRUE(RunUntil(p, &t, 0.4).powered);

  // Feedback stamps stop: within joint_feedback_timeout_s the data counts as
  // fresh, beyond it the pipeline stops.
  const double frozen_at = t - kDt;  // The stamp of the last Read.
  rig.motors().set_feedback_frozen(true);
  r = RunUntil(p, &t, frozen_at + 0.02 - kDt / 2);
  EXPECT_EQ(r.safe_cause, SafeCause::kNone);
  EXPECT_TRUE(r.powered);
  r = RunUntil(p, &t, frozen_at + 0.02 + 2 * kDt);
  EXPECT_EQ(r.safe_cause, SafeCause::kJointFeedback);
  EXPECT_FALSE(r.powered);
}

// Tracker poses stamped in the future, poses of different camera frames, a
// pose re-sent unchanged and a jump between frames, each at its threshold.
TEST(AtcPipeline, TrackerPoseChecksAtTheirThresholds) {
  PipelineRig rig(Floor(), [](double t) { return Vector3d(5 * std::sin(t), 0, 10.0); },
                  {.bone_wobble = true});
  rig.options().recover_hold_s = 0.02;
  rig.options().future_stamp_tolerance_s = 1e-3;
  rig.options().max_pose_skew_s = 5e-3;
  rig.options().frozen_pose_timeout_s = 0.1;
  rig.options().max_pose_jump_mm = 5.0;
  rig.options().max_pose_jump_rad = 0.1;
  AtcPipeline& p = rig.pipeline();
  FakeTracker& tr = rig.tracker();
  double t = 0;
  EXPECT_TRUE(RunUntil(p, &t, 0.1).powered);

  tr.set_stamp_offset(0.5e-3);
  EXPECT_TRUE(RunUntil(p, &t, 0.2).powered);
  tr.set_stamp_offset(2e-3);
  EXPECT_EQ(RunUntil(p, &t, 0.3).safe_cause, SafeCause::kInvalidPose);
  tr.set_stamp_offset(0.0);
  EXPECT_TRUE(RunUntil(p, &t, 0.4).powered);

  tr.set_bone_stamp_offset(-4e-3);
  EXPECT_TRUE(RunUntil(p, &t, 0.5).powered);
  tr.set_bone_stamp_offset(-6e-3);
  EXPECT_EQ(RunUntil(p, &t, 0.6).safe_cause, SafeCause::kInvalidPose);
  tr.set_bone_stamp_offset(0.0);
  EXPECT_TRUE(RunUntil(p, &t, 0.7).powered);

  tr.HoldPose(true, t);  // From now on the same poses with new stamps.
  const double held_at = t;
  EXPECT_TRUE(RunUntil(p, &t, held_at + 0.1 - kDt / 2).powered);
  EXPECT_EQ(RunUntil(p, &t, held_at + 0.15).safe_cause, SafeCause::kStaleTracker);
  tr.HoldPose(false);
  EXPECT_TRUE(RunUntil(p, &t, 1.0).powered);

  tr.set_device_offset(Vector3d(0, 4.9, 0));  // Below the jump limit.
  EXPECT_EQ(p.Tick(t).safe_cause, SafeCause::kNone);
  t += kDt;
  tr.set_device_offset(Vector3d(0, -0.2, 0));  // A 5.1 mm jump (plus the hand's motion).
  EXPECT_EQ(p.Tick(t).safe_cause, SafeCause::kInvalidPose);
  t += kDt;
  tr.set_device_offset(Vector3d::Zero());
  EXPECT_TRUE(RunUntil(p, &t, 1.1).powered);
  tr.set_device_rotation(Eigen::AngleAxisd(0.09, Vector3d(0, 0, 1)).toRotationMatrix());
  EXPECT_EQ(p.Tick(t).safe_cause, SafeCause::kNone);
  t += kDt;
  tr.set_device_rotation(Eigen::AngleAxisd(-0.02, Vector3d(0, 0, 1)).toRotationMatrix());
  EXPECT_EQ(p.Tick(t).safe_cause, SafeCause::kInvalidPose);  // 0.11 rad.
  t += kDt;
  const auto& stats = p.safe_stats();
  EXPECT_EQ(stats.count[static_cast<int>(SafeCause::kStaleTracker)], 1u);
  EXPECT_EQ(stats.count[static_cast<int>(SafeCause::kInvalidPose)], 4u);
}

// A NaN in a tracked pose (translation or rotation) is refused as invalid.
TEST(AtcPipeline, NanTrackerPoseIsInvalid) {
  PipelineRig rig(Floor(), [](double) { return Vector3d(0, 0, 10.0); });
  rig.options().recover_hold_s = 0.02;
  AtcPipeline& p = rig.pipeline();
  double t = 0;
  EXPECT_TRUE(RunUntil(p, &t, 0.1).powered);
  rig.tracker().set_device_offset(Vector3d(0, NAN, 0));
  TickResult r = RunUntil(p, &t, 0.2);
  EXPECT_EQ(r.safe_cause, SafeCause::kInvalidPose);
  EXPECT_FALSE(r.powered);
  rig.tracker().set_device_offset(Vector3d::Zero());
  EXPECT_TRUE(RunUntil(p, &t, 0.3).powered);
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  R(0, 1) = NAN;
  rig.tracker().set_device_rotation(R);
  EXPECT_EQ(RunUntil(p, &t, 0.4).safe_cause, SafeCause::kInvalidPose);
  EXPECT_TRUE(rig.motors().setpoint().allFinite());
}

// With the frozen and jump checks at 0 (their defaults) neither trips.
TEST(AtcPipeline, FrozenAndJumpChecksOffAtZero) {
  PipelineRig rig(Floor(),
                  [](double) { return Vector3d(0, 0, 10.0); });  // Static: identical poses.
  rig.options().recover_hold_s = 0.02;
  AtcPipeline& p = rig.pipeline();
  double t = 0;
  EXPECT_TRUE(RunUntil(p, &t, 1.0).powered);
  rig.tracker().set_device_offset(Vector3d(0, 6, 0));
  EXPECT_EQ(p.Tick(t).safe_cause, SafeCause::kNone);
}

TEST(AtcPipeline, SafeStateHoldsPositionWithPowerOff) {
  PipelineRig rig(Floor(), [](double t) { return Vector3d(t, 0, 10.0); });
  AtcPipeline& p = rig.pipeline();
  for (int i = 0; i < 100; ++i) p.Tick(i * kDt);
  const Vector3d held = rig.motors().setpoint();
  rig.tracker().set_hidden(true);
  for (int i = 100; i < 200; ++i) {
    const auto& r = p.Tick(i * kDt);
    EXPECT_FALSE(r.powered);
    EXPECT_EQ(rig.motors().setpoint(), held);
  }
}

// Telemetry records the spindle's command (powered, spindle_rpm) and its
// actual state as the motor bus reports it (spindle_on, one tick later): a
// drive whose output does not switch shows as powered ticks with the output off.
TEST(AtcPipeline, TelemetryRecordsTheCommandedAndTheActualSpindleState) {
  PipelineRig rig(Floor(), [](double t) { return Vector3d(t, 0, 10.0); });
  AtcPipeline& p = rig.pipeline();
  double t = 0;
  ASSERT_TRUE(RunUntil(p, &t, 0.1).powered);
  const TelemetryRecord& rec = p.Tick(t).record;
  EXPECT_EQ(rec.powered, 1);
  EXPECT_GT(rec.spindle_rpm, 0.0);
  EXPECT_EQ(rec.spindle_on, 1);  // The output follows.
  rig.motors().set_spindle_stuck_off(true);
  for (int i = 0; i < 20; ++i) {
    t += kDt;
    const TelemetryRecord& r = p.Tick(t).record;
    EXPECT_EQ(r.powered, 1) << i;     // Still commanded on ...
    EXPECT_EQ(r.spindle_on, 0) << i;  // ... but actually off.
  }
  rig.motors().set_spindle_stuck_off(false);
  t += kDt;
  EXPECT_EQ(p.Tick(t).record.spindle_on, 1);
  // The safe state: commanded off at once, reported off from the next tick.
  rig.tracker().set_hidden(true);
  t += kDt;
  const TelemetryRecord& off = p.Tick(t).record;
  EXPECT_EQ(off.powered, 0);
  EXPECT_EQ(off.spindle_on, 1);  // Read before this tick's Write.
  t += kDt;
  EXPECT_EQ(p.Tick(t).record.spindle_on, 0);
}

TEST(AtcPipeline, TickNoAlloc) {
  PipelineRig rig(Floor(), SweepPath, {.mode = control::Mode::kSm});
  AtcPipeline& p = rig.pipeline();
  p.Tick(0);
  atc::testing::AllocationCounter counter;
  for (int i = 1; i < 2000; ++i) p.Tick(i * kDt);
  EXPECT_EQ(counter.count(), 0u);
}

TEST(AtcPipeline, RejectsBadOptions) {
  PipelineRig rig(Floor(), SweepPath);
  rig.options().tracker_timeout_s = 0;
  EXPECT_THROW(rig.pipeline(), std::exception);
  const auto error_of = [](const PipelineOptions& o) {
    return ::atc::testing::ErrorOf([&] { o.Validate(); });
  };
  const PipelineOptions good;
  EXPECT_EQ(error_of(good), "no error");
  for (auto [name, field, bad] :
       std::vector<std::tuple<std::string, double PipelineOptions::*, double>>{
           {"joint_feedback_timeout_s", &PipelineOptions::joint_feedback_timeout_s, 0.0},
           {"enable_timeout_s", &PipelineOptions::enable_timeout_s, NAN},
           {"future_stamp_tolerance_s", &PipelineOptions::future_stamp_tolerance_s, -1e-3},
           {"max_pose_skew_s", &PipelineOptions::max_pose_skew_s, 0.0},
           {"frozen_pose_timeout_s", &PipelineOptions::frozen_pose_timeout_s, -1.0},
           {"max_pose_jump_mm", &PipelineOptions::max_pose_jump_mm, INFINITY},
           {"max_pose_jump_rad", &PipelineOptions::max_pose_jump_rad, -0.1}}) {
    PipelineOptions o;
    o.*field = bad;
    EXPECT_NE(error_of(o).find("'" + name + "'"), std::string::npos) << name << ": " << error_of(o);
  }
}

}  // namespace
}  // namespace atc::pipeline
