#pragma once
/// @file
/// The nominal (CAD) surfaces of the paper's foam-block tests (section 2.8.1)
/// that the digitizer samples and deviation maps compare against: the bottom
/// plane of the 30 x 30 x 15 mm cuboid pocket (away from the walls) and the
/// R 15 mm half-sphere cavity (up to a polar angle near the rim).
///
/// Frame K, mm. Both open upwards (+z): material lies below the surface, and
/// every normal here points from material into air (out of the surface).

#include <optional>
#include <random>

#include <Eigen/Core>

namespace atc::eval {

/// A point of a nominal surface and its unit normal (material -> air), in K.
struct SurfacePoint {
  Eigen::Vector3d p_K{Eigen::Vector3d::Zero()};
  Eigen::Vector3d n_K{Eigen::Vector3d::UnitZ()};
};

/// A nominal surface patch.
class NominalSurface {
 public:
  virtual ~NominalSurface() = default;
  /// A point drawn uniformly by area over the patch.
  virtual SurfacePoint Sample(std::mt19937_64& rng) const = 0;
  /// The patch point whose x, y are (x_K, y_K), if the patch has one.
  virtual std::optional<SurfacePoint> AtXY(double x_K, double y_K) const = 0;
  /// Area of the patch, mm^2.
  virtual double Area() const = 0;
  /// Signed distance of p_K from the (unbounded) nominal surface along its
  /// normal: > 0 in air above it, < 0 inside the material.
  virtual double SignedDistance(const Eigen::Vector3d& p_K) const = 0;
};

/// The floor of a cuboid pocket: the rectangle of the plane z = centre.z with
/// |x - centre.x| <= length_x / 2 - margin, |y - centre.y| <= length_y / 2 -
/// margin; normal +z. Defaults: the paper's pocket (30 x 30 mm floor at
/// z = -15, opening at z = 0) sampled 3 mm from the walls, i.e. [3, 27]^2 as in
/// the feasibility model of the tables (docs/experiment.md).
struct PocketFloorOptions {
  Eigen::Vector3d centre_K{0.0, 0.0, -15.0};  ///< Centre of the floor, mm.
  double length_x{30.0};                      ///< mm.
  double length_y{30.0};                      ///< mm.
  double margin{3.0};                         ///< Distance kept from the walls, mm.
  /// @throws atc::Error naming the field, its value and the rule.
  void Validate() const;
};

class PocketFloor final : public NominalSurface {
 public:
  /// @throws atc::Error if options.Validate() throws.
  explicit PocketFloor(const PocketFloorOptions& options = {});
  SurfacePoint Sample(std::mt19937_64& rng) const override;
  std::optional<SurfacePoint> AtXY(double x_K, double y_K) const override;
  double Area() const override;
  double SignedDistance(const Eigen::Vector3d& p_K) const override;
  const PocketFloorOptions& options() const { return options_; }

 private:
  PocketFloorOptions options_;
  double half_x_{0.0};
  double half_y_{0.0};
};

/// The half-sphere cavity: the sphere |p - centre| = radius below its centre,
/// from the pole (polar angle 0, straight below the centre) up to
/// max_polar_angle (pi/2 is the rim in the plane z = centre.z); normal towards
/// the centre. Defaults: the paper's R 15 mm half sphere opening at z = 0,
/// sampled up to 85 degrees.
struct HemisphereOptions {
  Eigen::Vector3d centre_K{0.0, 0.0, 0.0};                        ///< mm.
  double radius{15.0};                                            ///< mm.
  double max_polar_angle{85.0 * 3.14159265358979323846 / 180.0};  ///< rad, in (0, pi/2].
  /// @throws atc::Error naming the field, its value and the rule.
  void Validate() const;
};

class Hemisphere final : public NominalSurface {
 public:
  /// @throws atc::Error if options.Validate() throws.
  explicit Hemisphere(const HemisphereOptions& options = {});
  SurfacePoint Sample(std::mt19937_64& rng) const override;
  std::optional<SurfacePoint> AtXY(double x_K, double y_K) const override;
  double Area() const override;
  double SignedDistance(const Eigen::Vector3d& p_K) const override;
  const HemisphereOptions& options() const { return options_; }

 private:
  HemisphereOptions options_;
};

}  // namespace atc::eval
