#include "atc/kinematics/handheld_2r1p.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "atc/common/error.h"

namespace atc::kinematics {
namespace {

constexpr double kHalfPi = 0.5 * std::numbers::pi;

// Shaft direction in J for (q1, q2), see the header.
Eigen::Vector3d Direction(double q1, double q2) {
  const double c2 = std::cos(q2);
  return Eigen::Vector3d(std::sin(q2), -std::sin(q1) * c2, std::cos(q1) * c2);
}

void CheckAngleRange(const char* min_name, double min_value, const char* max_name,
                     double max_value) {
  ATC_THROW_UNLESS(
      std::isfinite(min_value) && min_value > -kHalfPi,
      "Handheld2R1POptions: " << min_name << " = " << min_value << " must be finite and > -pi/2");
  ATC_THROW_UNLESS(
      std::isfinite(max_value) && max_value < kHalfPi,
      "Handheld2R1POptions: " << max_name << " = " << max_value << " must be finite and < pi/2");
  ATC_THROW_UNLESS(min_value < max_value, "Handheld2R1POptions: " << min_name << " = " << min_value
                                                                  << " must be < " << max_name
                                                                  << " = " << max_value);
}

}  // namespace

void Handheld2R1POptions::Validate() const {
  ATC_THROW_UNLESS(X_CJ.IsRigid(1e-9),
                   "Handheld2R1POptions: X_CJ must be a finite proper rigid transform "
                   "(orthonormal rotation, det +1)");
  ATC_THROW_UNLESS(
      std::isfinite(shaft_length_mm) && shaft_length_mm > 0.0,
      "Handheld2R1POptions: shaft_length_mm = " << shaft_length_mm << " must be finite and > 0");
  CheckAngleRange("q1_min_rad", q1_min_rad, "q1_max_rad", q1_max_rad);
  CheckAngleRange("q2_min_rad", q2_min_rad, "q2_max_rad", q2_max_rad);
  ATC_THROW_UNLESS(
      std::isfinite(d_min_mm) && std::isfinite(d_max_mm) && d_min_mm < d_max_mm,
      "Handheld2R1POptions: d_min_mm = " << d_min_mm << ", d_max_mm = " << d_max_mm
                                         << " must be finite with d_min_mm < d_max_mm");
  ATC_THROW_UNLESS(shaft_length_mm + d_min_mm > 0.0,
                   "Handheld2R1POptions: shaft_length_mm + d_min_mm = "
                       << shaft_length_mm + d_min_mm
                       << " must be > 0 (the burr may not retract through the pivot)");
  const Eigen::Vector3d lower(q1_min_rad, q2_min_rad, d_min_mm);
  const Eigen::Vector3d upper(q1_max_rad, q2_max_rad, d_max_mm);
  ATC_THROW_UNLESS(home_joints.allFinite() && (home_joints.array() > lower.array()).all() &&
                       (home_joints.array() < upper.array()).all(),
                   "Handheld2R1POptions: home_joints = (" << home_joints.transpose()
                                                          << ") must lie strictly inside the "
                                                             "joint limits");
}

Handheld2R1P::Handheld2R1P(const Handheld2R1POptions& options) : options_(options) {
  options_.Validate();
  limits_.lower = Eigen::Vector3d(options_.q1_min_rad, options_.q2_min_rad, options_.d_min_mm);
  limits_.upper = Eigen::Vector3d(options_.q1_max_rad, options_.q2_max_rad, options_.d_max_mm);
}

Eigen::Vector3d Handheld2R1P::Forward(const Eigen::Vector3d& q) const noexcept {
  return options_.X_CJ * ((options_.shaft_length_mm + q[2]) * Direction(q[0], q[1]));
}

Eigen::Vector3d Handheld2R1P::ShaftAxis(const Eigen::Vector3d& q) const noexcept {
  return options_.X_CJ.rotation() * Direction(q[0], q[1]);
}

IkResult Handheld2R1P::Inverse(const Eigen::Vector3d& p_CT_C) const noexcept {
  IkResult result;
  if (!p_CT_C.allFinite()) {
    result.q = options_.home_joints;
    result.status = IkStatus::kInvalidInput;
    result.margin_mm = -std::numeric_limits<double>::infinity();
    return result;
  }
  const Eigen::Vector3d v =
      options_.X_CJ.rotation().transpose() * (p_CT_C - options_.X_CJ.translation());
  const double r = v.norm();
  const double rho = std::hypot(v.y(), v.z());
  const double L0 = options_.shaft_length_mm;
  result.margin_mm = ReachabilityMargin(p_CT_C);
  if (r <= kSingularTolerance * L0) {
    // At the pivot every direction fits: the angles are undetermined.
    result.q = Eigen::Vector3d(0.0, 0.0, r - L0);
    result.status = IkStatus::kSingular;
    return result;
  }
  if (rho <= kSingularTolerance * r) {
    // Shaft along the first rotation axis: q1 only spins the shaft about itself.
    result.q = Eigen::Vector3d(0.0, std::copysign(kHalfPi, v.x()), r - L0);
    result.status = IkStatus::kSingular;
    return result;
  }
  result.q = Eigen::Vector3d(std::atan2(-v.y(), v.z()), std::atan2(v.x(), rho), r - L0);
  // The status follows the joint limits of the exact solution; the margin (same
  // geometry in task space) agrees up to rounding at the boundary.
  result.status = WithinLimits(result.q) ? IkStatus::kOk : IkStatus::kUnreachable;
  return result;
}

double Handheld2R1P::ReachabilityMargin(const Eigen::Vector3d& p_CT_C) const noexcept {
  if (!p_CT_C.allFinite()) return -std::numeric_limits<double>::infinity();
  const Eigen::Vector3d v =
      options_.X_CJ.rotation().transpose() * (p_CT_C - options_.X_CJ.translation());
  return MarginInJ(v);
}

double Handheld2R1P::MarginInJ(const Eigen::Vector3d& v) const noexcept {
  const double r_min = options_.shaft_length_mm + options_.d_min_mm;
  const double r_max = options_.shaft_length_mm + options_.d_max_mm;
  const double r = v.norm();
  // At the pivot the nearest reachable points are on the inner sphere.
  if (r == 0.0) return -r_min;
  const double rho = std::hypot(v.y(), v.z());
  // On the x_J axis the longitude is undetermined; any value gives the same
  // distances because the point is then outside the latitude band.
  const double lon = rho > 0.0 ? std::atan2(-v.y(), v.z()) : 0.0;
  const double lat = std::atan2(v.x(), rho);
  const double lon_lo = options_.q1_min_rad;
  const double lon_hi = options_.q1_max_rad;
  const double lat_lo = options_.q2_min_rad;
  const double lat_hi = options_.q2_max_rad;

  if (lon >= lon_lo && lon <= lon_hi && lat >= lat_lo && lat <= lat_hi && r >= r_min &&
      r <= r_max) {
    // Largest ball inside each of shell, wedge and cone band. The angular
    // distances are below pi/2 because both ranges are narrower than pi.
    const double shell = std::min(r - r_min, r_max - r);
    const double wedge = rho * std::sin(std::min(lon - lon_lo, lon_hi - lon));
    const double band = r * std::sin(std::min(lat - lat_lo, lat_hi - lat));
    return std::min({shell, wedge, band});
  }

  // Outside: nearest direction of the limit patch on the unit sphere. With
  // cos(angle) = sin(lat) sin(lat') + cos(lat) cos(lat') cos(lon - lon') and
  // cos(lat) cos(lat') >= 0, the best longitude is the same for every lat'.
  double best_lon = lon;
  if (lon < lon_lo || lon > lon_hi) {
    best_lon = std::cos(lon - lon_lo) >= std::cos(lon - lon_hi) ? lon_lo : lon_hi;
  }
  const double a = std::sin(lat);
  const double b = std::cos(lat) * std::cos(lon - best_lon);
  // On that meridian cos(angle) = a sin(lat') + b cos(lat') peaks at
  // atan2(a, b) and is unimodal on the circle, so the maximum over the latitude
  // range is at the clamped peak or at an end.
  const double candidates[3] = {std::clamp(std::atan2(a, b), lat_lo, lat_hi), lat_lo, lat_hi};
  double best_lat = candidates[0];
  double best_cos = -2.0;
  for (double c : candidates) {
    const double cos_angle = a * std::sin(c) + b * std::cos(c);
    if (cos_angle > best_cos) {
      best_cos = cos_angle;
      best_lat = c;
    }
  }
  const double s = std::clamp(r * best_cos, r_min, r_max);
  // Vector difference rather than the law of cosines: no cancellation close to
  // the boundary.
  return -(v - s * Direction(best_lon, best_lat)).norm();
}

}  // namespace atc::kinematics
