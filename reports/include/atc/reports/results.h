#pragma once
/// @file
/// The experiment runner's output, results.json (contract: reports/README.md),
/// as the reports use it: read and validated by the one reader of the file,
/// eval::ParseResultsFile (eval/results_file.h), with its report check.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "atc/eval/results_file.h"

namespace atc::reports {

/// Relative (to the results directory) or absolute paths of a trial's files;
/// empty when results.json does not give the file (all are optional).
struct TrialFiles {
  std::string deviations_csv{};     ///< x_mm,y_mm,z_mm,d_mm per digitized point.
  std::string deviation_map_csv{};  ///< x_mm,y_mm,d_mm grid of the milled surface.
  std::string mesh_ply{};           ///< Milled surface mesh.
  std::string cloud_pcd{};          ///< Digitized point cloud.
};

/// How a trial's fit ended (results.json "fit", optional).
struct TrialFit {
  bool converged{true};       ///< False: the solver stopped without a minimum.
  std::string termination{};  ///< e.g. "converged", "no_convergence", "failure".
  std::int64_t iterations{0};
};

/// One cut face of an osteotomy trial against its planned plane (results.json
/// "cut_planes", optional; paper Sec. 2.8.2). Signs as the deviations': a
/// position error > 0 leaves material in front of the plane, < 0 cuts into
/// the protected bone.
struct TrialCutPlane {
  std::string name{};  ///< e.g. "distal_cut", "proximal_cut".
  std::int64_t n{0};   ///< Digitized points on the face.
  double rms_mm{0.0};  ///< Flatness: RMS of the residuals from the fitted plane.
  double pv_mm{0.0};   ///< Flatness: their peak-to-valley.
  double position_error_mm{0.0};
  double angle_error_deg{0.0};
};

/// One milled and measured trial (one row of Table 1 or 2).
struct TrialResult {
  std::size_t index{0};    ///< Position in results.json's "trials" array.
  std::string geometry{};  ///< IsGeometryName; the paper's are "cuboid" and "half_sphere".
  int trial{0};            ///< >= 1.
  std::string mode{};      ///< One of kReportModes (modes.h): "PCM", "EM", "SM" or "SAM".
  std::string operator_name{};
  std::uint64_t seed{0};
  std::int64_t n{0};  ///< Points used for the statistics.
  double rms_mm{0.0};
  double var_mm2{0.0};
  double min_mm{0.0};  ///< Most negative signed deviation.
  double max_mm{0.0};  ///< Most positive signed deviation.
  double mean_mm{0.0};
  std::optional<double> pv_minzone_mm{};   ///< Minimum-zone peak-to-valley, if computed.
  std::optional<double> milling_time_s{};  ///< Simulated or measured milling time.
  /// Material removed inside the planned remaining material (overcut) and
  /// planned removal left standing (undercut), mm^3; absent in older runs.
  std::optional<double> overcut_volume_mm3{};
  std::optional<double> undercut_volume_mm3{};
  std::string model_json{};  ///< The fitted model as compact JSON ("" if absent).
  TrialFiles files{};
  std::optional<TrialFit> fit{};            ///< Absent in runs that do not record it.
  std::vector<TrialCutPlane> cut_planes{};  ///< Osteotomy trials only; else empty.
};

/// A whole run.
struct RunResults {
  std::string source{};  ///< File the results came from.
  std::string toolkit_version{};
  std::string git_describe{};                  ///< Source revision of the run ("" if not recorded).
  std::string config_json{};                   ///< "config", pretty-printed JSON.
  std::optional<std::uint64_t> config_seed{};  ///< config.seed when it is a non-negative integer.
  std::vector<TrialResult> trials{};

  /// The trials of one geometry, in file order.
  std::vector<const TrialResult*> Trials(std::string_view geometry) const;
  /// The geometries of the trials, each once, in order of first appearance.
  std::vector<std::string> Geometries() const;
};

/// What a geometry name must be, and the test of one (eval/results_file.h).
using eval::IsGeometryName;
using eval::kGeometryNameRule;

/// Parses results.json text (eval::ParseResultsFile, ResultsCheck::kReport).
/// @throws atc::Error in the JsonFields wording (e.g. "results.json: field
///         'trials[3].rms_mm': expected a number >= 0, got 'x'") on malformed JSON,
///         a missing or mistyped field, a geometry that is not IsGeometryName, a
///         mode not in kReportModes, trial < 1,
///         n < 0, negative rms or variance, min > max, mean outside [min, max],
///         or a duplicate (geometry, trial, mode).
RunResults ParseRunResults(std::string_view json_text, const std::string& source_name);

/// Reads and parses a results.json file. @throws atc::Error as ParseRunResults.
RunResults LoadRunResults(const std::filesystem::path& path);

}  // namespace atc::reports
