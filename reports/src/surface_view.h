#pragma once
/// @file The 3D view of report.html (internal): every trial's digitized
/// points of the milled surface, in frame K, coloured by their signed
/// deviation with CloudCompare's default scalar-field scale (blue, green,
/// yellow, red from the most negative to the most positive), drawn by a
/// small inline WebGL 1 script (no library, no network: the page stays one
/// self-contained file under its Content-Security-Policy).

#include <filesystem>
#include <string>
#include <vector>

#include "atc/reports/results.h"

namespace atc::reports::internal {

/// The points of one trial for the view.
struct SurfacePoints {
  std::string geometry{};
  std::string label{};      ///< "trial 2, EM".
  std::vector<float> xyzd;  ///< x, y, z (mm, frame K), d (mm) per point.
  std::size_t total{0};     ///< Points in the file (the view keeps at most kMaxViewPoints).
};

/// At most this many points per trial go into the page (an even stride over
/// the file), which keeps a report of 18 trials near 1 MB.
inline constexpr std::size_t kMaxViewPoints = 4000;

/// Reads the trials' deviations_csv (x_mm, y_mm, z_mm, d_mm); trials without
/// a readable file with these columns are left out (the report lists them
/// as missing already).
std::vector<SurfacePoints> ReadSurfacePoints(const std::filesystem::path& dir,
                                             const RunResults& run);

/// The report section (heading id "surfaces"): one WebGL canvas per
/// geometry with a trial selector, drag to rotate, wheel to zoom, a colour
/// bar of +-limit mm (99th percentile of |d| of the geometry's points), the
/// points as base64 little-endian float32 in a JSON script element.
std::string SurfaceViewHtml(const std::vector<SurfacePoints>& surfaces);

}  // namespace atc::reports::internal
