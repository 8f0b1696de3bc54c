#pragma once
/// @file
/// Synthetic burr trajectories for tests and benchmarks of material removal:
/// a layered raster of the 30 x 30 x 15 mm cuboid pocket and a layered raster
/// plus finishing spiral of the R 15 mm half sphere, at a constant hand speed,
/// with band-limited hand noise (8-12 Hz tremor, < 1 Hz drift) and optionally
/// the evasive controller's effect idealised as the exact projection onto the
/// allowed burr-centre set. Every trajectory is reproducible from the seed of
/// the generator passed in. They stand in for controller output, which feeds
/// DexelBlock::Cut the same way (one capsule per 1 kHz step).
///
/// Geometry conventions (frame K, mm): the pocket or half sphere opens in the
/// plane z = top (pocket) or z = centre.z (half sphere), material below; the
/// tool shaft is along z, so "lateral" noise is in x, y and "axial" in z.
/// Defaults follow the feasibility model of the tables (15 mm/s, 4.5 mm
/// stroke spacing, 0.22 / 0.05 mm rms tremor, 0.5 / 0.1 mm rms drift).

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

namespace atc::eval {

class DexelBlock;

/// Burr centre samples at a fixed period. Step i (i >= 1) moves the centre
/// from p_KT[i - 1] to p_KT[i] and cuts when cutting[i] != 0 (cutting[0] is
/// unused).
struct BurrTrajectory {
  double dt{1e-3};                      ///< Sample period, s.
  double burr_radius{2.5};              ///< mm.
  std::vector<Eigen::Vector3d> p_KT{};  ///< Burr centre (tool point T) in K, mm.
  std::vector<std::uint8_t> cutting{};  ///< Same size as p_KT.
  /// Duration, s.
  double duration() const { return p_KT.empty() ? 0.0 : dt * static_cast<double>(p_KT.size() - 1); }
};

/// Band-limited hand motion added to the nominal path: per axis a sum of
/// `components` sinusoids with frequencies drawn uniformly in the band and
/// random phases, scaled to the given rms (lateral rms is the rms length of
/// the xy vector, split equally between x and y).
struct HandNoiseOptions {
  double tremor_lateral_rms{0.22};  ///< mm, 8-12 Hz, across the shaft.
  double tremor_axial_rms{0.05};    ///< mm, along the shaft.
  double tremor_min_hz{8.0};
  double tremor_max_hz{12.0};
  double drift_lateral_rms{0.5};  ///< mm, below drift_max_hz.
  double drift_axial_rms{0.1};    ///< mm.
  double drift_min_hz{0.05};
  double drift_max_hz{1.0};
  int components{6};  ///< Sinusoids per axis and band.

  /// @throws atc::Error naming the field, its value and the rule.
  void Validate() const;
};

/// Layered zig-zag raster of a cuboid pocket.
struct PocketRasterOptions {
  Eigen::Vector3d top_centre_K{0.0, 0.0, 0.0};  ///< Centre of the pocket opening, mm.
  double length_x{30.0};                        ///< mm.
  double length_y{30.0};                        ///< mm.
  double depth{15.0};                           ///< mm.
  double burr_radius{2.5};                      ///< mm.
  double speed{15.0};                           ///< Nominal hand speed, mm/s.
  double dt{1e-3};                              ///< s.
  double stroke_spacing{4.5};                   ///< mm between raster lines.
  /// Layers: layers - 1 roughing layers in equal depth steps down to
  /// finish_stock above the floor, then one finishing layer on the floor.
  int layers{7};
  double finish_stock{1.2};  ///< mm (h0 of the feasibility model).
  /// Shift the lines of every second layer by half a stroke, so that no fin
  /// between lines survives from the top to the floor.
  bool stagger_layers{true};
  double approach_height{1.0};  ///< Burr bottom starts this far above the top, mm.
  HandNoiseOptions noise{};
  /// Project every sample onto the allowed centre set (walls and floor offset
  /// by the burr radius), as the evasive mode does with an ideal tracker.
  bool constrain_to_pocket{true};

  /// @throws atc::Error naming the field, its value and the rule.
  void Validate() const;
};

/// The defaults give 99.4 s of motion (99 400 samples at 1 kHz, 1491 mm).
/// @throws atc::Error if options.Validate() throws.
BurrTrajectory GeneratePocketRaster(const PocketRasterOptions& options, std::mt19937_64& rng);

/// Layered raster of a half-sphere cavity (each layer a zig-zag over the disc
/// the burr centre may reach at that depth), then a finishing spiral of the
/// centre on the sphere of radius R - r from the rim to the pole.
struct HemisphereMillingOptions {
  Eigen::Vector3d centre_K{0.0, 0.0, 0.0};  ///< Sphere centre (in the opening plane), mm.
  double radius{15.0};                      ///< mm.
  double burr_radius{2.5};                  ///< mm.
  double speed{15.0};                       ///< mm/s.
  double dt{1e-3};                          ///< s.
  double stroke_spacing{4.5};               ///< Roughing raster spacing, mm.
  int layers{6};                            ///< Roughing layers.
  /// Roughing keeps the burr centre within R - r - finish_stock; the spiral
  /// removes the rest.
  double finish_stock{1.2};
  bool stagger_layers{true};    ///< As for the pocket.
  double finish_spacing{2.0};   ///< Spiral pitch on the surface, mm.
  double approach_height{1.0};  ///< mm above the opening plane.
  HandNoiseOptions noise{};
  /// Project every sample into the ball |c - centre| <= R - r.
  bool constrain_to_sphere{true};

  /// @throws atc::Error naming the field, its value and the rule.
  void Validate() const;
};

/// The defaults give 68.2 s of motion (68 191 samples at 1 kHz).
/// @throws atc::Error if options.Validate() throws.
BurrTrajectory GenerateHemisphereMilling(const HemisphereMillingOptions& options,
                                         std::mt19937_64& rng);

/// Feeds every step of the trajectory to block->Cut. Returns the number of
/// steps that cut (CutStatus::kCut).
std::int64_t MillTrajectory(const BurrTrajectory& trajectory, DexelBlock* block);

}  // namespace atc::eval
