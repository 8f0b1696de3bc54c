#pragma once
/// @file
/// Kinematics of the 3-DoF handheld device of Fig. 1 of the paper: two
/// rotational joints about orthogonal axes through a pivot, followed by one
/// translational joint along the shaft. The burr centre sits on the shaft at
/// distance L0 + d from the pivot.
///
/// Joint frame J (fixed to the handle, pose X_CJ in C): origin at the pivot,
/// x = axis of the first rotation q1, y = axis of the second rotation q2 at
/// q1 = 0, z = shaft direction at q1 = q2 = 0. With q = (q1, q2, d):
///
///   u(q1, q2) = Rx(q1) * Ry(q2) * z = (sin q2, -sin q1 cos q2, cos q1 cos q2)
///   p_JT_J    = (L0 + d) * u,    p_CT_C = X_CJ * p_JT_J.
///
/// In words, (L0 + d, q1, q2) are spherical coordinates about the pole x_J:
/// q2 is the latitude (angle out of the y-z plane) and q1 the longitude (angle
/// about x_J). The joint limits therefore carve a "spherical box" out of space:
/// a shell L0 + d_min <= r <= L0 + d_max, a wedge q1_min <= q1 <= q1_max about
/// x_J and a band between two cones q2_min <= q2 <= q2_max about x_J.
///
/// Singularities: the shaft along x_J (q2 = +-90 deg, q1 undetermined) and the
/// target at the pivot (r = 0, direction undetermined). Both angle ranges are
/// required to lie inside (-90, 90) deg, which makes the inverse unique (no
/// second branch q2' = 180 deg - q2) and keeps both singularities outside the
/// reachable set; they are still detected and reported as kSingular.

#include <string_view>

#include <Eigen/Core>

#include "atc/geometry/rigid_transform.h"
#include "atc/kinematics/kinematic_model.h"

namespace atc::kinematics {

/// Parameters of Handheld2R1P. Defaults give a working volume close to the
/// 25 mm cube of the table-top prototype (about +-12.5 mm in every direction).
struct Handheld2R1POptions {
  /// Pose of the joint frame J in C (origin at the pivot, see the file comment).
  geometry::RigidTransform X_CJ{};
  /// Pivot to burr centre at d = 0, mm.
  double shaft_length_mm{60.0};
  /// Limits of q1 (rotation about x_J), rad; within (-pi/2, pi/2).
  double q1_min_rad{-0.21};
  double q1_max_rad{0.21};
  /// Limits of q2 (rotation about y_J), rad; within (-pi/2, pi/2).
  double q2_min_rad{-0.21};
  double q2_max_rad{0.21};
  /// Limits of the translational joint d, mm; shaft_length_mm + d_min_mm > 0.
  double d_min_mm{-12.5};
  double d_max_mm{12.5};
  /// Home configuration (q1, q2, d); strictly inside the limits.
  Eigen::Vector3d home_joints{Eigen::Vector3d::Zero()};

  /// @throws atc::Error naming the field, its value and the rule it breaks.
  void Validate() const;
};

/// 2R1P handheld kinematics with closed-form inverse and exact reachability
/// margin.
///
/// ReachabilityMargin is the exact signed Euclidean distance to the spherical
/// box (not a Jacobian estimate):
///  - inside, the largest ball around the target that fits in the intersection
///    of shell, wedge and cone band is the smallest of the balls that fit in
///    each: min(r - r_min, r_max - r, rho * sin(dq1), r * sin(dq2)), where rho
///    is the distance from the x_J axis and dq1, dq2 the angular distances to
///    the nearest q1 and q2 limits;
///  - outside, the distance to a point at radius s and angle g from the target
///    direction grows with g for every s, so the nearest reachable point lies in
///    the direction of the limit patch closest on the unit sphere (found in
///    closed form: nearest q1 limit, then the best latitude on that meridian),
///    at radius s = clamp(r cos g, r_min, r_max).
class Handheld2R1P final : public KinematicModel {
 public:
  /// @throws atc::Error if options.Validate() fails.
  explicit Handheld2R1P(const Handheld2R1POptions& options = {});

  std::string_view name() const noexcept override { return "handheld_2r1p"; }
  Eigen::Vector3d Forward(const Eigen::Vector3d& q) const noexcept override;
  IkResult Inverse(const Eigen::Vector3d& p_CT_C) const noexcept override;
  double ReachabilityMargin(const Eigen::Vector3d& p_CT_C) const noexcept override;
  Eigen::Vector3d ShaftAxis(const Eigen::Vector3d& q) const noexcept override;
  const JointLimits& joint_limits() const noexcept override { return limits_; }
  const Eigen::Vector3d& home_joints() const noexcept override { return options_.home_joints; }

  const Handheld2R1POptions& options() const { return options_; }

  /// Relative tolerance below which a target counts as singular: distance from
  /// the pivot below kSingularTolerance * shaft_length_mm, or distance from the
  /// x_J axis below kSingularTolerance * (distance from the pivot).
  static constexpr double kSingularTolerance = 1e-12;

 private:
  // ReachabilityMargin of a target given in J (relative to the pivot).
  double MarginInJ(const Eigen::Vector3d& p_JT_J) const noexcept;

  Handheld2R1POptions options_;
  JointLimits limits_;
};

}  // namespace atc::kinematics
