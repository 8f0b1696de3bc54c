#pragma once
/// @file
/// A rigid transform X_AB (pose of frame B in frame A), after Drake's
/// RigidTransform: a rotation R_AB and a translation p_AB_A in millimetres.
/// Frames used across ATC (see docs/frames.md): W tracker camera, K constraint
/// (bone/block) frame, D device marker, C joint (stage) frame, J handle joints.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace atc::geometry {

/// Pose of frame B measured in frame A. Composition follows monogram notation:
/// X_AC = X_AB * X_BC, and p_AQ = X_AB * p_BQ.
class RigidTransform {
 public:
  /// Identity.
  RigidTransform() = default;
  /// @param R_AB rotation (must be orthonormal with det +1, see IsRigid()).
  /// @param p_AB_A translation in millimetres, expressed in A.
  RigidTransform(const Eigen::Matrix3d& R_AB, const Eigen::Vector3d& p_AB_A)
      : R_(R_AB), p_(p_AB_A) {}
  /// Pure translation.
  static RigidTransform Translation(const Eigen::Vector3d& p_AB_A) {
    return RigidTransform(Eigen::Matrix3d::Identity(), p_AB_A);
  }

  const Eigen::Matrix3d& rotation() const { return R_; }
  const Eigen::Vector3d& translation() const { return p_; }
  /// The homogeneous 4x4 matrix.
  Eigen::Matrix4d matrix() const;

  /// X_BA.
  RigidTransform inverse() const { return RigidTransform(R_.transpose(), -(R_.transpose() * p_)); }
  RigidTransform operator*(const RigidTransform& X_BC) const {
    return RigidTransform(R_ * X_BC.R_, R_ * X_BC.p_ + p_);
  }
  /// p_AQ = X_AB * p_BQ.
  Eigen::Vector3d operator*(const Eigen::Vector3d& p_BQ) const { return R_ * p_BQ + p_; }

  /// True when every entry is finite, |R^T R - I| <= tol and det(R) > 0.
  bool IsRigid(double tolerance = 1e-6) const;

 private:
  Eigen::Matrix3d R_{Eigen::Matrix3d::Identity()};
  Eigen::Vector3d p_{Eigen::Vector3d::Zero()};
};

}  // namespace atc::geometry
