#include "atc/geometry/principal_axes.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "atc/common/error.h"

namespace atc::geometry {

PrincipalAxes PrincipalAxesOf(const std::vector<Eigen::Vector3d>& points,
                              const std::vector<double>& weights,
                              const std::optional<Eigen::Vector3d>& about) {
  ATC_THROW_UNLESS(!points.empty(), "PrincipalAxesOf: no points");
  ATC_THROW_UNLESS(
      weights.empty() || weights.size() == points.size(),
      "PrincipalAxesOf: " << weights.size() << " weights for " << points.size() << " points");
  const auto weight = [&](std::size_t i) { return weights.empty() ? 1.0 : weights[i]; };
  PrincipalAxes out;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double w = weight(i);
    ATC_THROW_UNLESS(std::isfinite(w) && w > 0,
                     "PrincipalAxesOf: weight " << i << " = " << w << " must be finite and > 0");
    out.weight_sum += w;
    sum += w * points[i];
  }
  out.centre = about ? *about : Eigen::Vector3d(sum / out.weight_sum);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d d = points[i] - out.centre;
    out.scatter += weight(i) * d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(out.scatter);
  out.axes = es.eigenvectors();
  out.spread = (es.eigenvalues().cwiseMax(0.0) / out.weight_sum).cwiseSqrt();
  return out;
}

}  // namespace atc::geometry
