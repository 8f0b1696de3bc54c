#pragma once
/// @file
/// Whether a trial's deviation map agrees with its digitized points: each
/// point is compared with the map cell it falls on. The two references differ
/// (points: the fitted plane or sphere; map: the nominal surface), so the
/// comparison is about the median difference (the offset between the
/// references); a point further than `tolerance_mm` from map + offset means
/// the map shows something else than the pointer touched (e.g. an overhang
/// read as floor).

#include <array>
#include <cstddef>
#include <filesystem>
#include <optional>
#include <span>

#include "atc/reports/deviations.h"

namespace atc::reports {

struct MapPointConsistency {
  std::size_t points{0};    ///< Points given.
  std::size_t compared{0};  ///< Points on a map cell with a value.
  double offset_mm{0.0};    ///< Median of d_point - d_map.
  double p95_abs_mm{0.0};   ///< 95th percentile of |d_point - d_map - offset|.
  std::size_t outliers{0};  ///< Compared points with that above tolerance_mm.
  double tolerance_mm{1.0};
  /// The worst point: position, its d and the map's d there.
  double worst_x_mm{0.0}, worst_y_mm{0.0}, worst_point_d_mm{0.0}, worst_map_d_mm{0.0};

  /// True when no more than 1 % of the compared points are outliers and at
  /// least half of the points fall on the map.
  bool Consistent() const { return compared * 2 >= points && outliers * 100 <= compared; }
};

/// @throws atc::Error if x, y and d differ in length or tolerance_mm <= 0.
MapPointConsistency CheckMapAgainstPoints(const DeviationMap& map, std::span<const double> x,
                                          std::span<const double> y, std::span<const double> d,
                                          double tolerance_mm = 1.0);

/// The check for the points of a deviations CSV (columns x_mm, y_mm, d_mm);
/// nullopt when the file has no x_mm or y_mm column. With `sphere_centre_mm`
/// (a half sphere: the map samples the nominal bowl at x, y, probing along
/// its normal, which is radial) each point is first moved along the ray from
/// that centre onto the sphere of `sphere_radius_mm` (needs z_mm), to the
/// nominal point it was probed from; on the steep walls its own x, y lie up
/// to |d| away from there.
/// @throws atc::Error naming the file and line of a bad field.
std::optional<MapPointConsistency> CheckMapAgainstDeviationsFile(
    const DeviationMap& map, const std::filesystem::path& deviations_csv, double tolerance_mm = 1.0,
    std::optional<std::array<double, 3>> sphere_centre_mm = {}, double sphere_radius_mm = 15.0);

}  // namespace atc::reports
