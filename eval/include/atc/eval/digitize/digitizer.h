#pragma once
/// @file
/// A simulated navigation pointer that digitizes a milled surface the way the
/// paper did (section 2.8.1: the FP6000 pointer, localised with a standard
/// deviation of 0.15 mm; 1200-3500 points per test).
///
/// Model, per point:
///  1. A position is drawn uniformly by area on the nominal surface patch
///     (NominalSurface::Sample: the pocket floor away from the walls, or the
///     half sphere up to a polar angle near the rim), with its nominal normal n.
///  2. The operator's tip is brought onto the real, milled surface along n: a
///     probe ray starts `standoff` mm out along n (in air for any plausible
///     undercut) and runs along -n for up to standoff + max_depth mm; the first
///     material point is the true contact (DexelBlock::FirstHit, exact by
///     default). So the digitized point lies on the milled surface, near the
///     nominal position, displaced along the nominal normal.
///  3. The navigation system adds isotropic Gaussian noise, sigma per axis.
/// The tip is a point: a ball tip's radius is assumed to be compensated by the
/// navigation software's tip calibration. Rays that find no material within
/// the search length (a hole) or start inside material (an undercut larger
/// than the standoff) are redrawn and counted; if the attempts run out the
/// cloud has fewer points than requested (counted, never hidden).
/// Every random draw comes from the generator passed in, in a fixed order
/// (count, then per attempt: position, and per accepted point: 3 noise draws),
/// so a run is reproducible from its seed. The draws use the project's own
/// transforms (atc/common/random.h), not std:: distributions, so the cloud is
/// the same on every standard library.

#include <random>
#include <vector>

#include <Eigen/Core>

#include "atc/eval/milling/dexel_block.h"
#include "atc/eval/milling/nominal_surface.h"

namespace atc::eval {

/// Options of Digitize.
struct DigitizerOptions {
  /// Points per cloud, drawn uniformly in [min_points, max_points] per call
  /// (set both equal for a fixed count). Paper: 1200 to 3500.
  int min_points{1200};
  int max_points{3500};
  /// Pointer noise, mm, per axis (isotropic). Paper: 0.15 mm.
  double noise_sigma{0.15};
  /// The probe ray starts this far out along the nominal normal, mm.
  double standoff{3.0};
  /// ... and searches this far beyond the nominal surface, mm.
  double max_depth{5.0};
  /// Attempts allowed per requested point before giving up.
  int max_attempts_per_point{4};
  /// Exact (default) or dexel-only surface contact.
  ProbeMode probe_mode{ProbeMode::kExact};

  /// @throws atc::Error naming the field, its value and the rule.
  void Validate() const;
};

/// A digitized point cloud and what it took to get it.
struct DigitizedCloud {
  std::vector<Eigen::Vector3d> points_K;          ///< Measured: contact + noise.
  std::vector<Eigen::Vector3d> contact_points_K;  ///< Noise-free contacts on the milled surface.
  std::vector<SurfacePoint> nominal{};            ///< Nominal position and normal per point.
  int requested{0};                               ///< Points drawn for this cloud.
  int attempts{0};                                ///< Probe rays cast.
  int misses{0};          ///< Rays that found no material within the search length.
  int started_inside{0};  ///< Rays whose start point was already in material.
  /// Signed deviation of contact i from the nominal surface along its normal
  /// (> 0: material left above nominal, < 0: overcut), mm.
  double ContactDeviation(std::size_t i) const;
};

/// Digitizes `surface` of the milled `block`; see the file comment.
/// @throws atc::Error if options.Validate() throws.
DigitizedCloud Digitize(const DexelBlock& block, const NominalSurface& surface,
                        const DigitizerOptions& options, std::mt19937_64& rng);

}  // namespace atc::eval
