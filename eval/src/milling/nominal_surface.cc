#include "atc/eval/milling/nominal_surface.h"

#include <cmath>
#include <numbers>

#include "atc/common/error.h"
#include "atc/common/random.h"

namespace atc::eval {

void PocketFloorOptions::Validate() const {
  ATC_THROW_UNLESS(centre_K.allFinite(), "PocketFloorOptions.centre_K: not finite");
  ATC_THROW_UNLESS(std::isfinite(margin) && margin >= 0.0,
                   "PocketFloorOptions.margin = " << margin << ": must be >= 0");
  ATC_THROW_UNLESS(
      std::isfinite(length_x) && length_x > 2.0 * margin,
      "PocketFloorOptions.length_x = " << length_x << ": must be > 2 * margin = " << 2.0 * margin);
  ATC_THROW_UNLESS(
      std::isfinite(length_y) && length_y > 2.0 * margin,
      "PocketFloorOptions.length_y = " << length_y << ": must be > 2 * margin = " << 2.0 * margin);
}

PocketFloor::PocketFloor(const PocketFloorOptions& options) : options_(options) {
  options_.Validate();
  half_x_ = 0.5 * options_.length_x - options_.margin;
  half_y_ = 0.5 * options_.length_y - options_.margin;
}

SurfacePoint PocketFloor::Sample(std::mt19937_64& rng) const {
  // The project's own uniform transform: the same draw on every standard library.
  SurfacePoint s;
  const double x = random::UniformReal(rng, -half_x_, half_x_);
  const double y = random::UniformReal(rng, -half_y_, half_y_);
  s.p_K = options_.centre_K + Eigen::Vector3d(x, y, 0.0);
  s.n_K = Eigen::Vector3d::UnitZ();
  return s;
}

std::optional<SurfacePoint> PocketFloor::AtXY(double x_K, double y_K) const {
  const double dx = x_K - options_.centre_K.x();
  const double dy = y_K - options_.centre_K.y();
  if (std::abs(dx) > half_x_ || std::abs(dy) > half_y_) return std::nullopt;
  SurfacePoint s;
  s.p_K = Eigen::Vector3d(x_K, y_K, options_.centre_K.z());
  return s;
}

double PocketFloor::Area() const { return 4.0 * half_x_ * half_y_; }

double PocketFloor::SignedDistance(const Eigen::Vector3d& p_K) const {
  return p_K.z() - options_.centre_K.z();
}

void HemisphereOptions::Validate() const {
  ATC_THROW_UNLESS(centre_K.allFinite(), "HemisphereOptions.centre_K: not finite");
  ATC_THROW_UNLESS(std::isfinite(radius) && radius > 0.0,
                   "HemisphereOptions.radius = " << radius << ": must be > 0");
  ATC_THROW_UNLESS(
      max_polar_angle > 0.0 && max_polar_angle <= 0.5 * std::numbers::pi,
      "HemisphereOptions.max_polar_angle = " << max_polar_angle << " rad: must be in (0, pi/2]");
}

Hemisphere::Hemisphere(const HemisphereOptions& options) : options_(options) {
  options_.Validate();
}

SurfacePoint Hemisphere::Sample(std::mt19937_64& rng) const {
  // Uniform by area on a spherical cap: cos(theta) uniform in [cos(max), 1].
  const double c = random::UniformReal(rng, std::cos(options_.max_polar_angle), 1.0);
  const double phi = random::UniformReal(rng, 0.0, 2.0 * std::numbers::pi);
  const double s = std::sqrt(std::max(0.0, 1.0 - c * c));
  const Eigen::Vector3d u(s * std::cos(phi), s * std::sin(phi), -c);  // centre -> surface
  SurfacePoint out;
  out.p_K = options_.centre_K + options_.radius * u;
  out.n_K = -u;
  return out;
}

std::optional<SurfacePoint> Hemisphere::AtXY(double x_K, double y_K) const {
  const double dx = x_K - options_.centre_K.x();
  const double dy = y_K - options_.centre_K.y();
  const double rho = std::hypot(dx, dy);
  if (rho > options_.radius * std::sin(options_.max_polar_angle)) return std::nullopt;
  const double dz = std::sqrt(std::max(0.0, options_.radius * options_.radius - rho * rho));
  const Eigen::Vector3d u = Eigen::Vector3d(dx, dy, -dz) / options_.radius;
  SurfacePoint out;
  out.p_K = options_.centre_K + options_.radius * u;
  out.n_K = -u;
  return out;
}

double Hemisphere::Area() const {
  return 2.0 * std::numbers::pi * options_.radius * options_.radius *
         (1.0 - std::cos(options_.max_polar_angle));
}

double Hemisphere::SignedDistance(const Eigen::Vector3d& p_K) const {
  // Air is inside the sphere.
  return options_.radius - (p_K - options_.centre_K).norm();
}

}  // namespace atc::eval
