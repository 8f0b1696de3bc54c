#include "atc/calibration/pivot.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include "atc/common/error.h"

namespace atc::calibration {

void PivotOptions::Validate() const {
  ATC_THROW_UNLESS(std::isfinite(min_rotation_spread_deg) && min_rotation_spread_deg > 0.0 &&
                       min_rotation_spread_deg <= 180.0,
                   "PivotOptions: min_rotation_spread_deg = " << min_rotation_spread_deg
                                                              << " must be in (0, 180]");
  ATC_THROW_UNLESS(min_poses >= 3, "PivotOptions: min_poses = " << min_poses << " must be >= 3");
}

PivotResult PivotCalibration(const std::vector<geometry::RigidTransform>& X_WD,
                             const PivotOptions& options) {
  options.Validate();
  const std::size_t n = X_WD.size();
  ATC_THROW_UNLESS(n >= static_cast<std::size_t>(options.min_poses),
                   "pivot calibration: " << n << " poses, at least min_poses = "
                                         << options.min_poses << " are needed");
  Eigen::Matrix3d R_mean = Eigen::Matrix3d::Zero();
  Eigen::Vector3d p_mean = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    ATC_THROW_UNLESS(X_WD[i].IsRigid(1e-6),
                     "pivot calibration: pose " << i << " is not a finite proper rigid transform");
    R_mean += X_WD[i].rotation();
    p_mean += X_WD[i].translation();
  }
  R_mean /= static_cast<double>(n);
  p_mean /= static_cast<double>(n);

  const Eigen::Matrix3d S = Eigen::Matrix3d::Identity() - R_mean.transpose() * R_mean;
  const double lambda_min = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(S).eigenvalues()[0];
  PivotResult result;
  result.rotation_spread_deg =
      2.0 * std::asin(std::sqrt(std::clamp(lambda_min, 0.0, 1.0))) * 180.0 / std::numbers::pi;
  ATC_THROW_UNLESS(result.rotation_spread_deg >= options.min_rotation_spread_deg,
                   "pivot calibration: the poses do not rotate enough (rotation spread "
                       << result.rotation_spread_deg << " deg, minimum min_rotation_spread_deg = "
                       << options.min_rotation_spread_deg
                       << " deg); tilt the tool about two different axes around the pivot");

  Eigen::MatrixXd A(3 * n, 3);
  Eigen::VectorXd b(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    A.block<3, 3>(3 * static_cast<Eigen::Index>(i), 0) = X_WD[i].rotation() - R_mean;
    b.segment<3>(3 * static_cast<Eigen::Index>(i)) = -(X_WD[i].translation() - p_mean);
  }
  result.p_DH_D = A.colPivHouseholderQr().solve(b);
  result.p_WP_W = R_mean * result.p_DH_D + p_mean;

  result.residuals_mm.reserve(n);
  double sum_sq = 0.0;
  for (const auto& X : X_WD) {
    const double e = (X * result.p_DH_D - result.p_WP_W).norm();
    result.residuals_mm.push_back(e);
    sum_sq += e * e;
    result.max_residual_mm = std::max(result.max_residual_mm, e);
  }
  result.rms_mm = std::sqrt(sum_sq / static_cast<double>(n));
  return result;
}

}  // namespace atc::calibration
