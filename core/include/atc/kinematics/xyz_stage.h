#pragma once
/// @file
/// Kinematics of the table-top prototype (Sec. 2.7): three orthogonal linear
/// stages (CCM rails, 75 mm per motor revolution, Technosoft NEMA23 motors up to
/// 11.7 rev/s = 877.5 mm/s), restricted by software to a cube of 25 mm edge
/// centred on the home position, which mimics the working volume of the target
/// handheld device.

#include <string_view>

#include <Eigen/Core>

#include "atc/kinematics/kinematic_model.h"

namespace atc::kinematics {

/// Parameters of XyzStage.
struct XyzStageOptions {
  /// Travel per motor revolution, mm/rev (CCM rails of the prototype).
  double pitch_mm_per_rev{75.0};
  /// Top motor speed, rev/s (Technosoft NEMA23 intelligent motors).
  double max_speed_rev_per_s{11.7};
  /// Encoder resolution in counts per motor revolution (500-line quadrature
  /// encoder by default; set to the drive's configured resolution).
  int counts_per_rev{2000};
  /// Edge of the software-limit cube centred on the home position, mm.
  double cube_edge_mm{25.0};
  /// Direction of each joint in C: p_CT_C[i] grows by axis_sign[i] * dq[i].
  /// Every entry must be +1 or -1.
  Eigen::Vector3d axis_sign{1.0, 1.0, 1.0};
  /// Joint values (mm) at the home position, i.e. at the centre of the cube.
  Eigen::Vector3d home_joints_mm{Eigen::Vector3d::Zero()};
  /// Tool centre at the home position, p_CH_C (mm).
  Eigen::Vector3d p_CH_C{Eigen::Vector3d::Zero()};
  /// Shaft direction in C (the stage does not rotate the tool). Normalised on
  /// construction; must be finite and non-zero.
  Eigen::Vector3d shaft_axis_C{0.0, 0.0, 1.0};

  /// @throws atc::Error naming the field, its value and the rule it breaks.
  void Validate() const;
};

/// Three linear axes: p_CT_C = p_CH_C + axis_sign .* (q - home_joints_mm).
///
/// The reachable set is the axis-aligned cube of edge cube_edge_mm centred on
/// p_CH_C; ReachabilityMargin is the exact signed distance to its surface
/// (inside: distance to the nearest face; outside: Euclidean distance to the
/// cube, which is larger than the largest face violation near edges/corners).
class XyzStage final : public KinematicModel {
 public:
  /// @throws atc::Error if options.Validate() fails.
  explicit XyzStage(const XyzStageOptions& options = {});

  std::string_view name() const noexcept override { return "xyz_stage"; }
  Eigen::Vector3d Forward(const Eigen::Vector3d& q) const noexcept override;
  IkResult Inverse(const Eigen::Vector3d& p_CT_C) const noexcept override;
  double ReachabilityMargin(const Eigen::Vector3d& p_CT_C) const noexcept override;
  Eigen::Vector3d ShaftAxis(const Eigen::Vector3d& q) const noexcept override;
  const JointLimits& joint_limits() const noexcept override { return limits_; }
  const Eigen::Vector3d& home_joints() const noexcept override { return options_.home_joints_mm; }

  const XyzStageOptions& options() const { return options_; }

  /// Top linear speed, pitch * max rev/s (877.5 mm/s by default).
  double max_speed_mm_per_s() const noexcept;

  /// Unit conversions of one axis (no sign or offset: those belong to joint
  /// space vs. task space, these to joint space vs. motor space).
  double MmToCounts(double mm) const noexcept;
  double CountsToMm(double counts) const noexcept;
  double MmPerSToRevPerS(double mm_per_s) const noexcept;
  double RevPerSToMmPerS(double rev_per_s) const noexcept;
  double MmPerSToCountsPerS(double mm_per_s) const noexcept;

 private:
  XyzStageOptions options_;
  JointLimits limits_;
};

}  // namespace atc::kinematics
