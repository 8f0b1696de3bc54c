#pragma once
/// @file
/// The simulated surgeon: the pose of the hand-held device over
/// time, so that PCM, EM and SM can be compared without a lab.
///
/// The hand pose X_KD(t) in the block frame K: its origin is the *home
/// position* of the burr (where the burr centre is with zero deflection), its
/// z axis the shaft (unit, from the burr toward the handle); x_D, y_D follow by
/// the minimal rotation from z_K (the shaft never points down). Composition:
///   home(t)     = path(v t) + R_KD(t) m_T(t) + o(t)
///   path(s)     the intended path at arc length s (milling_path.h), v the speed;
///   m_T(t)      tremor + drift in the tool frame (hand_motion.h);
///   o(t)        the PCM hold-back offset (0 unless held back).
/// The duration is known up front: length / speed. After it the hand stays at
/// the end of the path (above the block), still moving by m_T.
///
/// The PCM reaction (the feasibility note's model). In the power-controlled
/// mode the tool moves rigidly with the hand; when the power is cut the burr
/// stops cutting (after the spin-down, burr_spindle.h), "rests on the material
/// and the hand is held back; once it cuts again, the hand returns toward its
/// intent at speed v_p". Each Step receives a HandFeedback that the caller (the
/// experiment runner) computes from its material state for the *current* pose:
///  - blocked: the burr touches uncut material and is not cutting;
///  - normal_K: the blocking direction, pointing out of the material toward the
///    free side (e.g. the normal of the material surface at the contact, or the
///    unit vector from the contact point to the burr centre).
/// While blocked the hand cannot advance into the material: the component of
/// its motion along -normal is removed and accumulates in o; motion along the
/// surface and away from it goes on. When not blocked, |o| shrinks at
/// return_speed_mm_per_s, so the hand closes on its intent at v_p. A blocked
/// feedback with a zero or non-finite normal holds the whole hand still.
/// In EM and SM the feedback is never blocked: the deflected burr keeps
/// cutting, so the hand follows its intent (o stays 0).
///
/// Step() is noexcept and allocation-free (real-time style, so the runner can
/// call it every 1 ms tick); FreeHandAt() is a pure function of time.

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "atc/eval/operator/hand_motion.h"
#include "atc/eval/operator/milling_path.h"
#include "atc/eval/operator/operator_profile.h"
#include "atc/geometry/rigid_transform.h"

namespace atc::eval {

/// What the material does to the hand this step (see the file comment).
struct HandFeedback {
  bool blocked{false};
  Eigen::Vector3d normal_K{Eigen::Vector3d::UnitZ()};  ///< Need not be unit.
};

/// The hand at one instant.
struct HandPose {
  double time_s{0.0};
  geometry::RigidTransform X_KD;                        ///< Home position and shaft.
  Eigen::Vector3d intended_K{Eigen::Vector3d::Zero()};  ///< path(v t), no hand motion.
  Eigen::Vector3d motion_T{Eigen::Vector3d::Zero()};    ///< Tremor + drift, tool frame.
  Eigen::Vector3d holdback_K{Eigen::Vector3d::Zero()};  ///< o(t).
  PathSegmentKind kind{PathSegmentKind::kApproach};
  int layer{0};
  bool held{false};  ///< The hold-back removed motion in this step.

  /// Burr home position (mm, K).
  const Eigen::Vector3d& home_K() const { return X_KD.translation(); }
  /// Unit shaft direction (K).
  Eigen::Vector3d shaft_K() const { return X_KD.rotation().col(2); }
};

/// A simulated surgeon milling one path.
class Operator {
 public:
  /// Draws the hand-motion realisation from `rng` (the operator keeps no
  /// reference to it). The pose starts at time 0.
  /// @throws atc::Error when the profile is invalid.
  Operator(MillingPath path, const OperatorProfile& profile, std::mt19937_64& rng);

  /// Path length / speed (s).
  double duration_s() const { return duration_; }
  /// Steps of 1 / rate_hz needed to cover the duration.
  std::int64_t NumSteps(double rate_hz) const;
  bool done() const { return pose_.time_s >= duration_; }

  /// The hand at time t without hold-back (intent + tremor + drift): the whole
  /// series for EM/SM at any rate. noexcept, no allocation.
  HandPose FreeHandAt(double t_s) const noexcept;

  /// The current pose (time 0 after construction or Reset()).
  const HandPose& pose() const { return pose_; }
  /// Advances by dt_s given the feedback for the current pose; returns the new
  /// pose. dt_s <= 0 or non-finite returns the current pose unchanged.
  const HandPose& Step(double dt_s, const HandFeedback& feedback) noexcept;
  /// Back to time 0 with no hold-back (same realisation).
  void Reset() noexcept;

  const MillingPath& path() const { return path_; }
  const HandMotion& motion() const { return motion_; }
  const OperatorProfile& profile() const { return profile_; }

 private:
  HandPose Free(double t_s, int* segment_hint) const noexcept;

  MillingPath path_;
  OperatorProfile profile_;
  HandMotion motion_;
  double duration_{0.0};
  HandPose pose_{};
  int segment_hint_{0};
};

/// The free hand (no hold-back) sampled at rate_hz from 0 to the duration
/// (inclusive of the last step): NumSteps(rate_hz) + 1 poses.
std::vector<HandPose> SampleFreeHand(const Operator& op, double rate_hz);

/// The rotation with z axis `shaft` (unit), minimal from z_K.
Eigen::Matrix3d ShaftRotation(const Eigen::Vector3d& shaft);

}  // namespace atc::eval
