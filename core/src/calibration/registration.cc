#include "atc/calibration/registration.h"

#include <algorithm>
#include <cmath>

#include <Eigen/SVD>

#include "atc/common/error.h"
#include "atc/geometry/principal_axes.h"

namespace atc::calibration {
namespace {

void CheckPointSet(const std::vector<Eigen::Vector3d>& p, const char* name,
                   const RegistrationOptions& options) {
  for (std::size_t i = 0; i < p.size(); ++i) {
    ATC_THROW_UNLESS(p[i].allFinite(), "registration: " << name << "[" << i << "] = ("
                                                        << p[i].transpose() << ") is not finite");
  }
  // Quadratic, but registrations use tens to hundreds of pairs.
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double distance = (p[i] - p[j]).norm();
      ATC_THROW_UNLESS(distance >= options.min_point_separation_mm,
                       "registration: " << name << "[" << i << "] and " << name << "[" << j
                                        << "] are duplicates (" << distance
                                        << " mm apart, minimum min_point_separation_mm = "
                                        << options.min_point_separation_mm << ")");
    }
  }
  const double line_rms = LineRmsMm(p);
  ATC_THROW_UNLESS(line_rms >= options.min_line_deviation_mm,
                   "registration: the points of "
                       << name << " are collinear (RMS distance " << line_rms
                       << " mm from their best-fit line, minimum min_line_deviation_mm = "
                       << options.min_line_deviation_mm
                       << "); the rotation about that line is undetermined");
}

}  // namespace

double LineRmsMm(const std::vector<Eigen::Vector3d>& p) {
  ATC_THROW_UNLESS(!p.empty(), "registration: no points to fit a line to");
  // The two smallest spreads are the rms distances across the principal line.
  const geometry::PrincipalAxes pa = geometry::PrincipalAxesOf(p);
  return std::hypot(pa.spread(0), pa.spread(1));
}

void RegistrationOptions::Validate() const {
  ATC_THROW_UNLESS(std::isfinite(min_point_separation_mm) && min_point_separation_mm >= 0.0,
                   "RegistrationOptions: min_point_separation_mm = " << min_point_separation_mm
                                                                     << " must be finite and >= 0");
  ATC_THROW_UNLESS(std::isfinite(min_line_deviation_mm) && min_line_deviation_mm > 0.0,
                   "RegistrationOptions: min_line_deviation_mm = " << min_line_deviation_mm
                                                                   << " must be finite and > 0");
}

RegistrationResult RegisterPointPairs(const std::vector<Eigen::Vector3d>& p_D,
                                      const std::vector<Eigen::Vector3d>& p_C,
                                      const RegistrationOptions& options) {
  options.Validate();
  ATC_THROW_UNLESS(p_D.size() == p_C.size(), "registration: " << p_D.size() << " points in p_D but "
                                                              << p_C.size() << " in p_C");
  ATC_THROW_UNLESS(p_D.size() >= 3,
                   "registration: " << p_D.size() << " point pairs, at least 3 are needed");
  CheckPointSet(p_D, "p_D", options);
  CheckPointSet(p_C, "p_C", options);

  const double n = static_cast<double>(p_D.size());
  Eigen::Vector3d mean_D = Eigen::Vector3d::Zero();
  Eigen::Vector3d mean_C = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < p_D.size(); ++i) {
    mean_D += p_D[i];
    mean_C += p_C[i];
  }
  mean_D /= n;
  mean_C /= n;
  // Cross-covariance H = sum a c^T of the centred points; R = V D U^T with
  // H = U S V^T maximises trace(R H).
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < p_D.size(); ++i) {
    H += (p_D[i] - mean_D) * (p_C[i] - mean_C).transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  Eigen::Matrix3d flip = Eigen::Matrix3d::Identity();
  // A reflection fits better only for bad data; the best proper rotation flips
  // the direction of the smallest singular value (Umeyama 1991).
  if ((V * U.transpose()).determinant() < 0.0) flip(2, 2) = -1.0;
  const Eigen::Matrix3d R_CD = V * flip * U.transpose();
  const Eigen::Vector3d p_CD_C = mean_C - R_CD * mean_D;

  RegistrationResult result;
  result.X_CD = geometry::RigidTransform(R_CD, p_CD_C);
  result.residuals_mm.reserve(p_D.size());
  double sum_sq = 0.0;
  for (std::size_t i = 0; i < p_D.size(); ++i) {
    const double e = (result.X_CD * p_D[i] - p_C[i]).norm();
    result.residuals_mm.push_back(e);
    sum_sq += e * e;
    result.max_residual_mm = std::max(result.max_residual_mm, e);
  }
  result.rms_mm = std::sqrt(sum_sq / n);
  return result;
}

}  // namespace atc::calibration
