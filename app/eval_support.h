#pragma once
// Checks and naming rules of `atc eval` that do not depend on the fit: the
// residual file names of a batch, cropping to a box, the scale plausibility
// of a cloud, the second-surface check of the residuals, the inlier report
// of a robust fit, and the paired-fiducial registration of a cloud or scan.

#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "atc/eval/registration/fiducial_registration.h"

namespace atc::app {

/// Residual file names, one per cloud, in order: "<stem>_residuals.csv";
/// clouds whose stems collide get the path below their common folder, with
/// '/' and '.' as '_' ("a/floor.csv", "b/floor.csv" -> "a_floor_csv_residuals.csv").
/// @throws atc::Error when a file is given twice or two names still collide.
std::vector<std::string> ResidualNames(const std::vector<std::string>& clouds);

/// The columns of `points_mm` inside the box {xmin, ymin, zmin, xmax, ymax, zmax}
/// (bounds included). @throws atc::Error when a min exceeds its max.
Eigen::Matrix3Xd CropToBox(const Eigen::Matrix3Xd& points_mm, std::span<const double> box);

/// Warnings about a cloud whose size does not fit its unit: a cloud read as
/// millimetres that spans less than 1 mm, one read as metres that spans more
/// than 10 m, and a sphere radius 100 times off the cloud's extent. Each
/// names the fix (--unit, a header with a unit, --radius-mm).
std::vector<std::string> ScaleWarnings(const Eigen::Matrix3Xd& points_mm, bool read_as_metres,
                                       const std::string& unit_source,
                                       std::optional<double> sphere_radius_mm);

/// Robust spread of deviations: median and sigma = 1.4826 * MAD (the
/// standard deviation for normal data, unmoved by a minority of outliers).
struct RobustSpread {
  double median{0};
  double sigma{0};
};
RobustSpread ComputeRobustSpread(std::span<const double> d);

/// A warning when the residuals show points of another surface (a wall, a
/// rim) or chips: at least max(5, 1 %) of the points lie more than 5 robust
/// sigmas from the median of `dominant` (the residuals from a fit to the
/// dominant surface; for normal noise 6e-7 of the points would, for a uniform
/// form error none). The message quotes pv and rms of `l2`, the reported fit.
/// nullopt for a clean or noise-free cloud.
std::optional<std::string> SecondSurfaceWarning(std::span<const double> dominant,
                                                std::span<const double> l2);

/// Inliers of a robust fit: |d - median| <= 3 sigma (RobustSpread); the
/// JSON holds inliers, outliers, inlier_threshold_mm and inlier_rms_mm.
nlohmann::ordered_json InlierReport(std::span<const double> d);

/// The two files of a --fiducials value "NOMINAL.csv:<CLOUD>.csv", split at
/// its colon; `cloud_key` ("cloud", "scan") names the second file, upper case
/// in the error. @throws atc::Error "--fiducials <value>: expected
/// NOMINAL.csv:CLOUD.csv" when either part is empty or there is no colon.
std::pair<std::string, std::string> SplitFiducialPair(const std::string& pair,
                                                      const std::string& cloud_key);

/// X_KS from the paired fiducials of a --fiducials value, and the
/// "fiducials" object of the registration JSON: {"nominal", <cloud_key>,
/// "n", "max_residual_mm"}.
struct FiducialStep {
  eval::registration::FiducialRegistration registration;
  nlohmann::ordered_json fiducials;
};
/// @throws atc::Error from SplitFiducialPair and RegisterFiducialFiles.
FiducialStep RegisterFiducialPair(const std::string& pair, const std::string& cloud_key);

/// A CSV field: quoted (RFC 4180) when it holds a comma, quote or newline.
std::string CsvField(const std::string& s);

}  // namespace atc::app
