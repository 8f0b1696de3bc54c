#include "atc/hw/tracking/simulated_camera.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/alloc_counter.h"
#include "utils/test_meshes.h"

namespace atc::hw {
namespace {

using geometry::RigidTransform;
using pipeline::HwStatus;
using pipeline::TrackedBody;
using pipeline::TrackedPose;

// A device moving on a circle (radius 50 mm, 0.5 Hz) while turning about z;
// the bone still; the pointer out of view for t in [2, 3) s.
std::optional<RigidTransform> GroundTruth(TrackedBody body, double t) {
  const double w = 2.0 * std::numbers::pi * 0.5;
  switch (body) {
    case TrackedBody::kDevice:
      return RigidTransform(Eigen::AngleAxisd(w * t, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                            Eigen::Vector3d(50.0 * std::cos(w * t), 50.0 * std::sin(w * t), 900.0));
    case TrackedBody::kBone:
      return RigidTransform::Translation(Eigen::Vector3d(10.0, -20.0, 1000.0));
    case TrackedBody::kPointer:
      if (t >= 2.0 && t < 3.0) return std::nullopt;
      return RigidTransform::Translation(Eigen::Vector3d(0.0, 0.0, 800.0 + t));
  }
  return std::nullopt;
}

SimulatedCamera MakeCamera(SimulatedCameraOptions o) {
  SimulatedCamera camera(std::move(o), GroundTruth);
  camera.Start();
  return camera;
}

// Rotation vector of R_a^T R_b (in frame a).
Eigen::Vector3d RotationError(const Eigen::Matrix3d& R_a, const Eigen::Matrix3d& R_b) {
  const Eigen::AngleAxisd aa(R_a.transpose() * R_b);
  return aa.angle() * aa.axis();
}

struct Moments {
  double mean{0.0};
  double stddev{0.0};
};

Moments MomentsOf(const std::vector<double>& x) {
  Moments m;
  for (double v : x) m.mean += v;
  m.mean /= static_cast<double>(x.size());
  for (double v : x) m.stddev += (v - m.mean) * (v - m.mean);
  m.stddev = std::sqrt(m.stddev / static_cast<double>(x.size() - 1));
  return m;
}

TEST(SimulatedCamera, FrameRateMatchesConfiguration) {
  for (double rate : {20.0, 30.0, 60.0, 300.0}) {
    SimulatedCameraOptions o;
    o.rate_hz = rate;
    SimulatedCamera camera = MakeCamera(o);
    // Step a 1 kHz loop over 10 s and collect the distinct frames it sees.
    std::vector<TrackedPose> frames;
    for (int i = 0; i <= 10000; ++i) {
      TrackedPose pose;
      ASSERT_EQ(camera.Latest(TrackedBody::kBone, i / 1000.0, &pose), HwStatus::kOk);
      if (frames.empty() || pose.sequence != frames.back().sequence) frames.push_back(pose);
    }
    EXPECT_EQ(frames.size(), static_cast<std::size_t>(std::lround(10.0 * rate)) + 1) << rate;
    for (std::size_t i = 1; i < frames.size(); ++i) {
      EXPECT_EQ(frames[i].sequence, frames[i - 1].sequence + 1) << rate;
      EXPECT_NEAR(frames[i].stamp_s - frames[i - 1].stamp_s, 1.0 / rate, 1e-12) << rate;
    }
  }
}

TEST(SimulatedCamera, LatencyDelaysAvailabilityNotStamps) {
  SimulatedCameraOptions o;
  o.rate_hz = 60.0;
  o.latency_s = 0.025;
  o.first_frame_s = 0.5;
  SimulatedCamera camera = MakeCamera(o);
  TrackedPose pose;
  // Frame 0 is acquired at 0.5 s and available at 0.525 s.
  EXPECT_EQ(camera.Latest(TrackedBody::kBone, 0.5249, &pose), HwStatus::kNoData);
  ASSERT_EQ(camera.Latest(TrackedBody::kBone, 0.525, &pose), HwStatus::kOk);
  EXPECT_EQ(pose.sequence, 1u);
  EXPECT_DOUBLE_EQ(pose.stamp_s, 0.5);
  std::mt19937_64 rng = testing::MakeRng(11);
  std::uniform_real_distribution<double> t_dist(0.6, 100.0);
  for (int i = 0; i < 10000; ++i) {
    const double t = t_dist(rng);
    ASSERT_EQ(camera.Latest(TrackedBody::kBone, t, &pose), HwStatus::kOk);
    // Newest frame with stamp + latency <= t: within one period of t - latency.
    EXPECT_LE(pose.stamp_s + o.latency_s, t);
    EXPECT_GT(pose.stamp_s + o.latency_s, t - 1.0 / o.rate_hz);
    EXPECT_DOUBLE_EQ(pose.stamp_s,
                     camera.AcquisitionTime(static_cast<std::int64_t>(pose.sequence) - 1));
  }
  // Exactly at a frame boundary the frame is available (<=, not <).
  const double t_frame = camera.AcquisitionTime(600) + o.latency_s;
  ASSERT_EQ(camera.Latest(TrackedBody::kBone, t_frame, &pose), HwStatus::kOk);
  EXPECT_EQ(pose.sequence, 601u);
  EXPECT_EQ(camera.NewestFrameIndex(t_frame), 600);
  EXPECT_EQ(camera.NewestFrameIndex(std::nextafter(t_frame, 0.0)), 599);
}

TEST(SimulatedCamera, NoiseFreeFramesEqualGroundTruthAtAcquisition) {
  SimulatedCameraOptions o;
  o.rate_hz = 30.0;
  o.latency_s = 0.04;
  o.bodies = {TrackedBody::kDevice, TrackedBody::kBone, TrackedBody::kPointer};
  SimulatedCamera camera = MakeCamera(o);
  for (int i = 0; i < 5000; ++i) {
    const double t = 0.04 + 1e-3 * i;
    TrackedPose pose;
    ASSERT_EQ(camera.Latest(TrackedBody::kDevice, t, &pose), HwStatus::kOk);
    ASSERT_TRUE(pose.visible);
    const RigidTransform truth = *GroundTruth(TrackedBody::kDevice, pose.stamp_s);
    EXPECT_TRUE(testing::CompareMatrices(pose.X_WM.matrix(), truth.matrix(), 0.0));
    // Pointer out of view in [2, 3): occluded frames, not missing ones.
    ASSERT_EQ(camera.Latest(TrackedBody::kPointer, t, &pose), HwStatus::kOk);
    const bool in_gap = pose.stamp_s >= 2.0 && pose.stamp_s < 3.0;
    EXPECT_EQ(pose.visible, !in_gap) << pose.stamp_s;
    if (in_gap) {
      EXPECT_TRUE(testing::CompareMatrices(pose.X_WM.matrix(), Eigen::Matrix4d::Identity(), 0.0));
    }
  }
}

TEST(SimulatedCamera, StampErrorBiasesStamps) {
  SimulatedCameraOptions o;
  o.stamp_error_s = -0.01;
  SimulatedCamera camera = MakeCamera(o);
  TrackedPose pose;
  ASSERT_EQ(camera.Latest(TrackedBody::kDevice, 1.0, &pose), HwStatus::kOk);
  EXPECT_DOUBLE_EQ(pose.stamp_s, camera.AcquisitionTime(60) - 0.01);
  // The pose is the one acquired at the true time, not at the biased stamp.
  EXPECT_TRUE(testing::CompareMatrices(pose.X_WM.matrix(),
                                       GroundTruth(TrackedBody::kDevice, 1.0)->matrix(), 1e-12));
}

TEST(SimulatedCamera, PositionNoiseIsGaussianWithConfiguredSigma) {
  SimulatedCameraOptions o;
  o.rate_hz = 300.0;
  o.position_noise_mm = 0.25;
  o.seed = 42;
  SimulatedCamera camera = MakeCamera(o);
  constexpr int kFrames = 30000;
  std::array<std::vector<double>, 3> e;
  int within_one_sigma = 0;
  for (int k = 0; k < kFrames; ++k) {
    TrackedPose pose;
    ASSERT_EQ(camera.Frame(TrackedBody::kDevice, k, &pose), HwStatus::kOk);
    const RigidTransform truth = *GroundTruth(TrackedBody::kDevice, camera.AcquisitionTime(k));
    const Eigen::Vector3d d = pose.X_WM.translation() - truth.translation();
    for (int a = 0; a < 3; ++a) e[a].push_back(d(a));
    if (std::abs(d.x()) <= o.position_noise_mm) ++within_one_sigma;
    // Position noise leaves the rotation untouched.
    EXPECT_TRUE(testing::CompareMatrices(pose.X_WM.rotation(), truth.rotation(), 0.0));
  }
  const double se_mean = o.position_noise_mm / std::sqrt(kFrames);
  for (int a = 0; a < 3; ++a) {
    const Moments m = MomentsOf(e[a]);
    EXPECT_NEAR(m.mean, 0.0, 4.0 * se_mean) << "axis " << a;
    // Standard error of the sample sigma is sigma / sqrt(2 N) = 0.4 %.
    EXPECT_NEAR(m.stddev, o.position_noise_mm, 0.02 * o.position_noise_mm) << "axis " << a;
  }
  // Gaussian shape: P(|x| <= sigma) = 0.6827.
  EXPECT_NEAR(static_cast<double>(within_one_sigma) / kFrames, 0.6827, 0.012);
  // Axes uncorrelated.
  double cov_xy = 0.0;
  for (int k = 0; k < kFrames; ++k) cov_xy += e[0][k] * e[1][k];
  EXPECT_NEAR(cov_xy / kFrames / (o.position_noise_mm * o.position_noise_mm), 0.0, 0.03);
}

TEST(SimulatedCamera, RotationNoiseHasConfiguredSigmaAndKeepsRotationsRigid) {
  SimulatedCameraOptions o;
  o.rate_hz = 300.0;
  o.rotation_noise_rad = 2e-3;
  o.seed = 43;
  SimulatedCamera camera = MakeCamera(o);
  constexpr int kFrames = 30000;
  std::array<std::vector<double>, 3> e;
  for (int k = 0; k < kFrames; ++k) {
    TrackedPose pose;
    ASSERT_EQ(camera.Frame(TrackedBody::kDevice, k, &pose), HwStatus::kOk);
    ASSERT_TRUE(pose.X_WM.IsRigid(1e-12));
    const RigidTransform truth = *GroundTruth(TrackedBody::kDevice, camera.AcquisitionTime(k));
    const Eigen::Vector3d w = RotationError(truth.rotation(), pose.X_WM.rotation());
    for (int a = 0; a < 3; ++a) e[a].push_back(w(a));
    EXPECT_TRUE(testing::CompareMatrices(pose.X_WM.translation(), truth.translation(), 0.0));
  }
  for (int a = 0; a < 3; ++a) {
    const Moments m = MomentsOf(e[a]);
    EXPECT_NEAR(m.mean, 0.0, 4.0 * o.rotation_noise_rad / std::sqrt(kFrames)) << "axis " << a;
    EXPECT_NEAR(m.stddev, o.rotation_noise_rad, 0.02 * o.rotation_noise_rad) << "axis " << a;
  }
}

// Occluded flags of frames [0, n) of one body.
std::vector<bool> OcclusionSeries(const SimulatedCamera& camera, TrackedBody body, int n) {
  std::vector<bool> occluded(n);
  for (int k = 0; k < n; ++k) {
    TrackedPose pose;
    EXPECT_EQ(camera.Frame(body, k, &pose), HwStatus::kOk);
    occluded[k] = !pose.visible;
    EXPECT_EQ(occluded[k], camera.InDropout(body, k));
  }
  return occluded;
}

TEST(SimulatedCamera, DropoutFractionAndBurstLengths) {
  SimulatedCameraOptions o;
  o.rate_hz = 60.0;
  o.dropout_probability = 0.02;
  o.dropout_burst_frames = 5;
  o.seed = 7;
  SimulatedCamera camera = MakeCamera(o);
  constexpr int kFrames = 200000;
  const std::vector<bool> device = OcclusionSeries(camera, TrackedBody::kDevice, kFrames);
  const std::vector<bool> bone = OcclusionSeries(camera, TrackedBody::kBone, kFrames);
  const double expected = 1.0 - std::pow(1.0 - o.dropout_probability, o.dropout_burst_frames);
  const double fraction =
      static_cast<double>(std::count(device.begin(), device.end(), true)) / kFrames;
  EXPECT_NEAR(fraction, expected, 0.006);  // ~4 standard errors with burst correlation
  // Every run of occluded frames is at least one burst long, and runs of
  // exactly one burst exist.
  std::map<int, int> runs;
  int run = 0;
  for (int k = 0; k <= kFrames; ++k) {
    if (k < kFrames && device[k]) {
      ++run;
    } else if (run > 0) {
      ++runs[run];
      run = 0;
    }
  }
  ASSERT_FALSE(runs.empty());
  EXPECT_EQ(runs.begin()->first, o.dropout_burst_frames);
  // A run of L frames is a burst not followed by another within L frames:
  // expected number of runs = N p (1-p)^L.
  const double expected_runs = kFrames * o.dropout_probability *
                               std::pow(1.0 - o.dropout_probability, o.dropout_burst_frames);
  int total_runs = 0;
  for (const auto& [length, n] : runs) total_runs += n;
  EXPECT_NEAR(total_runs, expected_runs, 4.0 * std::sqrt(expected_runs));
  // Bodies drop out independently.
  int both = 0;
  for (int k = 0; k < kFrames; ++k) both += device[k] && bone[k];
  EXPECT_NEAR(static_cast<double>(both) / kFrames, expected * expected, 0.004);
}

TEST(SimulatedCamera, DropoutExtremes) {
  SimulatedCameraOptions o;
  o.dropout_probability = 0.0;
  SimulatedCamera never = MakeCamera(o);
  o.dropout_probability = 1.0;
  SimulatedCamera always = MakeCamera(o);
  for (int k = 0; k < 1000; ++k) {
    TrackedPose pose;
    ASSERT_EQ(never.Frame(TrackedBody::kDevice, k, &pose), HwStatus::kOk);
    EXPECT_TRUE(pose.visible);
    ASSERT_EQ(always.Frame(TrackedBody::kDevice, k, &pose), HwStatus::kOk);
    EXPECT_FALSE(pose.visible);
    EXPECT_EQ(pose.sequence, static_cast<std::uint64_t>(k) + 1);  // frames still counted
  }
}

TEST(SimulatedCamera, DeterministicPerSeedRegardlessOfQueryOrder) {
  SimulatedCameraOptions o;
  o.rate_hz = 60.0;
  o.latency_s = 0.02;
  o.position_noise_mm = 0.2;
  o.rotation_noise_rad = 1e-3;
  o.dropout_probability = 0.05;
  o.dropout_burst_frames = 3;
  o.seed = 1234;
  SimulatedCamera a = MakeCamera(o);
  SimulatedCamera b = MakeCamera(o);
  o.seed = 1235;
  SimulatedCamera c = MakeCamera(o);
  std::vector<double> times;
  for (int i = 0; i < 3000; ++i) times.push_back(0.02 + 1e-3 * i);
  std::vector<double> shuffled = times;
  std::mt19937_64 rng = testing::MakeRng(5);
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  std::map<std::uint64_t, Eigen::Matrix4d> forward;
  for (double t : times) {
    TrackedPose pose;
    ASSERT_EQ(a.Latest(TrackedBody::kDevice, t, &pose), HwStatus::kOk);
    forward[pose.sequence] = pose.X_WM.matrix();
  }
  int differs_from_other_seed = 0;
  for (double t : shuffled) {
    TrackedPose pb, pc;
    ASSERT_EQ(b.Latest(TrackedBody::kDevice, t, &pb), HwStatus::kOk);
    ASSERT_EQ(c.Latest(TrackedBody::kDevice, t, &pc), HwStatus::kOk);
    ASSERT_EQ(pb.sequence, pc.sequence);
    EXPECT_TRUE(testing::CompareMatrices(pb.X_WM.matrix(), forward.at(pb.sequence), 0.0));
    if (!pb.X_WM.matrix().isApprox(pc.X_WM.matrix(), 1e-12)) ++differs_from_other_seed;
  }
  // Only frames occluded under both seeds (~2 %) can coincide.
  EXPECT_GT(differs_from_other_seed, 2700);
}

TEST(SimulatedCamera, NoDataCasesAndErrors) {
  SimulatedCameraOptions o;
  o.first_frame_s = 1.0;
  o.bodies = {TrackedBody::kDevice};
  SimulatedCamera camera(o, GroundTruth);
  TrackedPose pose;
  EXPECT_EQ(camera.Latest(TrackedBody::kDevice, 5.0, &pose), HwStatus::kNoData);  // not started
  camera.Start();
  EXPECT_EQ(camera.Latest(TrackedBody::kDevice, 5.0, &pose), HwStatus::kOk);
  EXPECT_EQ(camera.Latest(TrackedBody::kDevice, 0.999, &pose),
            HwStatus::kNoData);                                                 // before frame 0
  EXPECT_EQ(camera.Latest(TrackedBody::kBone, 5.0, &pose), HwStatus::kNoData);  // no markers
  EXPECT_EQ(camera.Latest(TrackedBody::kDevice, std::nan(""), &pose), HwStatus::kNoData);
  EXPECT_EQ(camera.Latest(TrackedBody::kDevice, 5.0, nullptr), HwStatus::kError);
  EXPECT_EQ(camera.Latest(static_cast<TrackedBody>(7), 5.0, &pose), HwStatus::kError);
  EXPECT_EQ(camera.Frame(TrackedBody::kDevice, -1, &pose), HwStatus::kNoData);
  camera.Stop();
  EXPECT_EQ(camera.Latest(TrackedBody::kDevice, 5.0, &pose), HwStatus::kNoData);
  EXPECT_NE(camera.Describe().find("60 Hz"), std::string::npos);
}

TEST(SimulatedCamera, ValidateNamesFieldAndRule) {
  auto expect_throw = [](SimulatedCameraOptions o, const std::string& field) {
    try {
      SimulatedCamera camera(o, GroundTruth);
      ADD_FAILURE() << "no throw for " << field;
    } catch (const atc::Error& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  SimulatedCameraOptions o;
  o.rate_hz = 0.0;
  expect_throw(o, "rate_hz");
  o = {};
  o.latency_s = -0.001;
  expect_throw(o, "latency_s");
  o = {};
  o.position_noise_mm = std::nan("");
  expect_throw(o, "position_noise_mm");
  o = {};
  o.rotation_noise_rad = -1.0;
  expect_throw(o, "rotation_noise_rad");
  o = {};
  o.dropout_probability = 1.5;
  expect_throw(o, "dropout_probability");
  o = {};
  o.dropout_burst_frames = 0;
  expect_throw(o, "dropout_burst_frames");
  o = {};
  o.bodies = {TrackedBody::kBone, TrackedBody::kBone};
  expect_throw(o, "bodies[1]");
  o = {};
  o.bodies.clear();
  expect_throw(o, "bodies");
  EXPECT_THROW(SimulatedCamera(SimulatedCameraOptions{}, GroundTruthTrajectory{}), atc::Error);
}

TEST(SimulatedCamera, LatestNoAlloc) {
  SimulatedCameraOptions o;
  o.rate_hz = 300.0;
  o.latency_s = 0.005;
  o.position_noise_mm = 0.1;
  o.rotation_noise_rad = 1e-3;
  o.dropout_probability = 0.01;
  o.dropout_burst_frames = 10;
  o.bodies = {TrackedBody::kDevice, TrackedBody::kBone, TrackedBody::kPointer};
  SimulatedCamera camera = MakeCamera(o);
  TrackedPose pose;
  int ok = 0;
  testing::AllocationCounter counter;
  for (int i = 0; i < 10000; ++i) {
    for (TrackedBody b : {TrackedBody::kDevice, TrackedBody::kBone, TrackedBody::kPointer}) {
      ok += camera.Latest(b, 1e-3 * i, &pose) == HwStatus::kOk;
    }
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_GT(ok, 29000);
}

}  // namespace
}  // namespace atc::hw
