#pragma once
/// @file
/// A TrackerSource in simulated time: an optical camera sampling ground-truth
/// body poses at a fixed rate, with latency, Gaussian noise and marker
/// occlusion. No threads and no clock: Latest(t) computes the frame, so the
/// experiment runner can step it faster (or slower) than real time.
///
/// Frames. Frame k (k = 0, 1, ...) of every body is acquired at
///   t_k = first_frame_s + k / rate_hz
/// and becomes available at t_k + latency_s. Latest(body, t) returns the
/// newest frame with t_k + latency_s <= t, stamped stamp_s = t_k (plus
/// stamp_error_s, to model an uncalibrated latency), sequence = k + 1.
///
/// Noise. Position: p_WM + n, n ~ N(0, position_noise_mm^2 I) in W. Rotation:
/// R_WM * exp([w]x), w ~ N(0, rotation_noise_rad^2 I) in M (a small rotation
/// about a random axis).
///
/// Occlusion. In each frame a dropout burst starts with probability
/// dropout_probability, independently per body; a burst occludes its frame
/// and the following dropout_burst_frames - 1 frames (overlapping bursts
/// merge), so a frame is occluded with probability 1 - (1 - p)^L. A frame is
/// also occluded when the trajectory returns no pose. Occluded frames come
/// back as kOk with visible = false and X_WM = identity.
///
/// Determinism. Noise and dropouts of frame k are a pure function of (seed,
/// body, k) (a counter-based generator: SplitMix64 finaliser over the triple),
/// so results do not depend on the order or number of Latest() calls.

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "atc/geometry/rigid_transform.h"
#include "atc/pipeline/hardware.h"

namespace atc::hw {

/// Ground truth: the pose X_WM of `body` at time t_s (seconds, same clock as
/// Latest()), or std::nullopt while it is out of view. Must not throw; it is
/// called from the real-time Latest() (so it should not allocate either).
using GroundTruthTrajectory =
    std::function<std::optional<geometry::RigidTransform>(pipeline::TrackedBody body, double t_s)>;

struct SimulatedCameraOptions {
  double rate_hz{60.0};             ///< Frame rate, e.g. 20/30/60 (NDI Vega), 300 (fusionTrack).
  double first_frame_s{0.0};        ///< Acquisition time of frame 0.
  double latency_s{0.0};            ///< Acquisition to availability, >= 0.
  double stamp_error_s{0.0};        ///< Added to every stamp (a timestamp bias).
  double position_noise_mm{0.0};    ///< Standard deviation per axis.
  double rotation_noise_rad{0.0};   ///< Standard deviation per axis of w.
  double dropout_probability{0.0};  ///< Burst start probability per frame.
  int dropout_burst_frames{1};      ///< Frames per burst, >= 1.
  std::uint64_t seed{1};
  /// Bodies that carry markers; the others are never seen (kNoData).
  std::vector<pipeline::TrackedBody> bodies{pipeline::TrackedBody::kDevice,
                                            pipeline::TrackedBody::kBone};

  /// @throws atc::Error naming the field, its value and the rule.
  void Validate() const;
};

class SimulatedCamera final : public pipeline::TrackerSource {
 public:
  /// @throws atc::Error when the options are invalid or trajectory is empty.
  SimulatedCamera(SimulatedCameraOptions options, GroundTruthTrajectory trajectory);

  /// E.g. "simulated camera 60 Hz, latency 0.02 s, noise 0.1 mm / 0.001 rad,
  /// dropout 0.01 x 5 frames, seed 1".
  std::string Describe() const override;
  /// Enables Latest(); no threads are started.
  void Start() override;
  void Stop() noexcept override;
  /// Newest frame available at t_s (see the file comment). kNoData before
  /// Start(), before the first frame is available, or for a body without
  /// markers; kError for a null output or an invalid body. Real-time safe as
  /// long as the trajectory is.
  pipeline::HwStatus Latest(pipeline::TrackedBody body, double t_s,
                            pipeline::TrackedPose* pose) noexcept override;

  /// Frame k (>= 0) of `body`, regardless of Start() and of time. kNoData for
  /// k < 0 or a body without markers; kError for a null output.
  pipeline::HwStatus Frame(pipeline::TrackedBody body, std::int64_t k,
                           pipeline::TrackedPose* pose) const noexcept;
  /// Index of the newest frame available at t_s, or -1 when none is.
  std::int64_t NewestFrameIndex(double t_s) const noexcept;
  /// t_k = first_frame_s + k / rate_hz.
  double AcquisitionTime(std::int64_t k) const noexcept;
  /// True when a dropout burst covers frame k of `body` (ignores the
  /// trajectory's own out-of-view periods).
  bool InDropout(pipeline::TrackedBody body, std::int64_t k) const noexcept;

  const SimulatedCameraOptions& options() const { return options_; }

 private:
  SimulatedCameraOptions options_;
  GroundTruthTrajectory trajectory_;
  std::array<bool, pipeline::kNumTrackedBodies> has_markers_{};
  bool started_{false};
};

}  // namespace atc::hw
