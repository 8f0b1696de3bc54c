#pragma once
/// @file
/// The kinematic model of the Kinematic Controller (KC, Sec. 2.3 and Fig. 2 of
/// the paper): forward and inverse kinematics of a 3-DoF device plus the
/// plausibility check that a target is reachable by the joints.
///
/// Frames (docs/frames.md): C is the joint frame fixed to the device base (the
/// handle of a handheld device; for the table-top prototype the linear stages'
/// frame, the paper's C of Sec. 2.7).
/// T is the tool centre (the centre of the spherical burr). All positions are
/// in millimetres; rotational joints are in radians, linear joints in mm.
///
/// Every query is real-time safe: noexcept, no heap allocation, no NaN output
/// for finite input. Problems are reported through IkStatus, never by clamping.

#include <cstdint>
#include <string_view>

#include <Eigen/Core>

namespace atc::kinematics {

/// Outcome of an inverse-kinematics query.
enum class IkStatus : std::uint8_t {
  kOk = 0,            ///< q is within the joint limits and reaches the target exactly.
  kUnreachable = 1,   ///< The exact solution violates a joint limit (q is NOT clamped).
  kSingular = 2,      ///< The target lies on a kinematic singularity; q is one of the
                      ///< infinitely many solutions (undetermined joints set to 0).
  kInvalidInput = 3,  ///< The target has a NaN or infinite coordinate.
};

/// "ok", "unreachable", "singular" or "invalid_input".
std::string_view ToString(IkStatus status) noexcept;

/// Result of KinematicModel::Inverse.
struct IkResult {
  /// Joint values solving the kinematic equations. For kUnreachable this is the
  /// exact, unclamped solution (outside the limits) for diagnostics only: it must
  /// not be commanded. For kInvalidInput it is the home configuration.
  Eigen::Vector3d q{Eigen::Vector3d::Zero()};
  IkStatus status{IkStatus::kInvalidInput};
  /// ReachabilityMargin of the target in mm (negative unless reachable).
  double margin_mm{0.0};

  /// True when q may be commanded.
  bool ok() const { return status == IkStatus::kOk; }
};

/// Box limits of the three joints, lower <= q <= upper component-wise.
struct JointLimits {
  Eigen::Vector3d lower{Eigen::Vector3d::Zero()};
  Eigen::Vector3d upper{Eigen::Vector3d::Zero()};
};

/// A 3-DoF kinematic model. Implementations are immutable after construction,
/// so one instance may be queried from several threads.
class KinematicModel {
 public:
  virtual ~KinematicModel() = default;

  /// Short identifier, e.g. "xyz_stage".
  virtual std::string_view name() const noexcept = 0;

  /// Forward kinematics: tool centre p_CT_C (mm) for joint values q. Defined for
  /// any finite q, also outside the joint limits.
  virtual Eigen::Vector3d Forward(const Eigen::Vector3d& q) const noexcept = 0;

  /// Inverse kinematics of the tool centre p_CT_C (mm), in closed form. Status
  /// kOk exactly when the solution is non-singular and WithinLimits(q); the
  /// reported margin_mm is then >= 0 (the two tests agree up to rounding of
  /// targets lying on the boundary itself).
  virtual IkResult Inverse(const Eigen::Vector3d& p_CT_C) const noexcept = 0;

  /// Signed Euclidean distance in mm from p_CT_C to the boundary of the set of
  /// tool positions the joints can reach within their limits: positive inside,
  /// 0 on the boundary, negative outside. -infinity for non-finite input.
  virtual double ReachabilityMargin(const Eigen::Vector3d& p_CT_C) const noexcept = 0;

  /// Unit direction of the tool shaft in C at joint values q (from the handle
  /// towards the burr), used to orient the smoothing oscillation.
  virtual Eigen::Vector3d ShaftAxis(const Eigen::Vector3d& q) const noexcept = 0;

  /// Joint limits (units of each joint).
  virtual const JointLimits& joint_limits() const noexcept = 0;

  /// Joint values of the home position (no deflection, Sec. 2.3).
  virtual const Eigen::Vector3d& home_joints() const noexcept = 0;

  /// Home position of the tool centre, Forward(home_joints()).
  Eigen::Vector3d HomePosition() const noexcept { return Forward(home_joints()); }

  /// True when every joint is finite and within its limits.
  bool WithinLimits(const Eigen::Vector3d& q) const noexcept;
};

}  // namespace atc::kinematics
