#pragma once
/// @file
/// Latency compensation on the tracker stream: a predictor of the relative
/// pose X_KD (device marker D in the bone frame K) to the loop time, the
/// remedy the paper names for its largest error source (Sec. 4: "One source
/// for this high range of deviations are the latencies of the prototype and
/// the navigation camera").
///
/// Filter. A critically damped alpha-beta (g-h) filter per tracker frame, the
/// steady state of a constant-velocity Kalman filter with discounted memory:
/// with the discount theta in (0, 1),
///   alpha = 1 - theta^2,  beta = (1 - theta)^2,
/// both eigenvalues of the error dynamics equal theta (no oscillation).
/// Position: p_KD with velocity v_K. Rotation: R_KD with the angular velocity
/// w_D in D (R(t) = R0 Exp([w_D] t)), corrected by the small-angle residual
/// Log(R_pred^T R_meas) - the same filter on the rotation vector, so a
/// constant body-frame angular velocity is predicted exactly.
/// Initialisation is two-point: the first frame sets the pose (velocity 0),
/// the second the velocities by differencing; from then on a constant
/// velocity (linear and angular) is predicted exactly, without lag.
///
/// Step response (the analytic bound the tests check). After a step S of the
/// measured position from a settled state, the extrapolation over a horizon of
/// k frame periods, y_n = x_n + k T v_n after n frames, satisfies
///   y_n - S = S theta^n (c n - 1),  c = (1 - theta) (1 + k (1 - theta) / theta),
/// so it never undershoots below the old value and overshoots S by at most
///   S c theta^(1/c) / (e |ln theta|)            (StepOvershootBound).
///
/// Horizon. Predict(t) extrapolates from the frame's acquisition stamp to
/// t + lead_s: the measured latency (the pose's age on the loop clock, camera
/// latency plus the time since the frame) plus a configured lead for the
/// latency after the command (drive, stage). It is capped at max_horizon_s:
/// the predictor never extrapolates further, whatever the stamps say; stale,
/// hidden or NaN poses never reach it (the pipeline's checks come first and
/// reset it), and frames further apart than max_frame_gap_s restart it.
///
/// Real-time safe: noexcept, no allocation.

#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "atc/geometry/rigid_transform.h"

namespace atc::pipeline {

/// Options of PosePredictor (s). Off by default: the pipeline then uses the
/// newest measured pose as it always did.
struct PosePredictorOptions {
  bool enabled{false};
  /// Discount of the critically damped alpha-beta filter, (0, 1): small
  /// follows the measurements (theta -> 0 is two-point differencing), large
  /// smooths noise at the cost of a slower, larger step response.
  double theta{0.5};
  /// Added to the measured age of the pose, [0, max_horizon_s] s.
  double lead_s{0.0};
  /// The cap of the prediction horizon, (0, 0.5] s.
  double max_horizon_s{0.1};
  /// Frames further apart restart the filter (no velocity across a gap), (0, 1] s.
  double max_frame_gap_s{0.1};

  double alpha() const { return 1.0 - theta * theta; }
  double beta() const { return (1.0 - theta) * (1.0 - theta); }
  /// @throws atc::Error naming the field ("prediction.<field>").
  void Validate() const;
  bool operator==(const PosePredictorOptions&) const = default;
};

/// Bound of the overshoot above S, as a fraction of the step S, of the
/// extrapolation over `horizon_frames` frame periods after a position step
/// (see the file comment). theta in (0, 1), horizon_frames >= 0.
double StepOvershootBound(double theta, double horizon_frames);

/// The predictor. Not thread-safe (the loop thread).
class PosePredictor {
 public:
  /// @throws atc::Error when the options are invalid.
  explicit PosePredictor(const PosePredictorOptions& options);

  /// Forgets every frame (the next Update initialises).
  void Reset() noexcept;
  /// Feeds the measurement X_KD acquired at stamp_s. A frame with the stamp
  /// of the last one is the same frame and is ignored; a stamp going back or
  /// a gap beyond max_frame_gap_s restarts the filter with this frame.
  /// Non-finite input resets (the pipeline refuses it before).
  void Update(const geometry::RigidTransform& X_KD, double stamp_s) noexcept;
  /// True once a frame was fed since the last Reset.
  bool ready() const noexcept { return frames_ > 0; }
  /// The pose predicted at loop time t_s (the filtered pose before the first
  /// Update). horizon_s (optional) receives the horizon used, after the cap.
  geometry::RigidTransform Predict(double t_s, double* horizon_s = nullptr) const noexcept;

  /// Filter state (for tests and telemetry).
  const Eigen::Vector3d& velocity_K() const noexcept { return v_; }
  const Eigen::Vector3d& angular_velocity_D() const noexcept { return w_; }
  double stamp_s() const noexcept { return stamp_s_; }
  const PosePredictorOptions& options() const noexcept { return options_; }

 private:
  PosePredictorOptions options_;
  std::int64_t frames_{0};
  double stamp_s_{0.0};
  Eigen::Vector3d p_{Eigen::Vector3d::Zero()};
  Eigen::Quaterniond q_{Eigen::Quaterniond::Identity()};
  Eigen::Vector3d v_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d w_{Eigen::Vector3d::Zero()};
};

}  // namespace atc::pipeline
