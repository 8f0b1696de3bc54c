#pragma once
/// @file
/// The one reader of results.json, the experiment runner's output (contract:
/// reports/README.md; writer: experiment::WriteResults). `atc report` reads it
/// to tabulate a run, the runner reads it back to resume one (--resume,
/// shards, studies); both go through ParseResultsFile, so a field has one
/// rule and one error wording ("results.json: field 'trials[3].rms_mm':
/// expected a number >= 0, got 'x'") whoever reads it.
///
/// The record holds every field either reader uses. Two checks differ by
/// purpose (ResultsCheck): a report needs a whole, reportable run; a resume
/// reads what the runner wrote, possibly an interrupted or older run, and
/// skips the records of another config without judging the rest of them.

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace atc::eval {

/// What a results.json must hold beyond the common rules of every field.
enum class ResultsCheck {
  /// A run to report (`atc report`): "toolkit_version" and "config" present,
  /// "trials" non-empty, trial numbers in [1, 1000000]; the records' optional
  /// fields may be absent (runs of older versions, hand-made files).
  kReport,
  /// A run to resume: "toolkit_version" and "config" may be absent and
  /// "trials" empty (an interrupted run); trial numbers are any int, stored
  /// as 3 or 3.0; a kept record must have "model" and, per cut plane, the
  /// planned range, normal, offset and fit that WriteResults writes.
  kResume,
};

/// The identity of a record, read before the rest of it.
struct ResultsTrialKey {
  std::string geometry{};
  int trial{0};
  std::string mode{};
  std::uint64_t seed{0};
};

/// Options of ParseResultsFile.
struct ResultsFileOptions {
  ResultsCheck check{ResultsCheck::kReport};
  /// When set, a record for which it returns false is skipped after its key
  /// (and "n") is read: the rest of it is neither read nor judged.
  std::function<bool(const ResultsTrialKey&)> keep{};
};

/// How a fit ended ("fit" of a trial and of a cut plane).
struct ResultsFitRecord {
  bool converged{false};
  std::string termination{};  ///< "converged", "no_convergence" or "failure".
  std::int64_t iterations{0};
  std::string message{};  ///< The solver's message ("" when absent).
};

/// One cut face against its planned plane ("cut_planes"; paper Sec. 2.8.2).
struct ResultsCutPlaneRecord {
  std::string name{};
  std::int64_t n{0};
  double rms_mm{0.0};
  double pv_mm{0.0};
  double position_error_mm{0.0};
  double angle_error_deg{0.0};
  /// The fields the report does not use: absent is allowed by kReport only
  /// (then 0, the x axis and a default fit).
  double planned_min_mm{0.0};
  double planned_max_mm{0.0};
  std::array<double, 3> normal{1.0, 0.0, 0.0};
  double offset_mm{0.0};
  ResultsFitRecord fit{};
};

/// The digitizer's counters ("digitizer").
struct ResultsDigitizerRecord {
  int requested{0}, attempts{0}, misses{0}, started_inside{0}, points{0};
};

/// What the semi-automatic mode did ("sam", SAM trials only).
struct ResultsSamRecord {
  int stations{0}, stations_held{0};
  std::int64_t cells{0}, done_cells{0}, skipped_cells{0};
  bool finished{false};
};

/// A trial's files ("files"), relative to the results directory or absolute;
/// "" when absent or null.
struct ResultsFilesRecord {
  std::string deviations_csv{}, deviation_map_csv{}, mesh_ply{}, cloud_pcd{};
};

/// One record of "trials". Optional fields are empty when absent or null.
struct ResultsTrialRecord {
  std::size_t index{0};  ///< Position in the file's "trials" array.
  ResultsTrialKey key{};
  std::string operator_name{};
  std::int64_t n{0};
  double rms_mm{0.0}, var_mm2{0.0}, min_mm{0.0}, max_mm{0.0}, mean_mm{0.0};
  std::optional<double> pv_mm{}, pv_minzone_mm{}, milling_time_s{}, wall_time_s{};
  std::int64_t ticks{0}, powered_ticks{0}, safe_ticks{0}, interval_overflows{0};
  std::optional<double> overcut_volume_mm3{}, undercut_volume_mm3{};
  std::string model_json{};  ///< "model" as compact JSON ("" when absent).
  ResultsFilesRecord files{};
  std::optional<ResultsFitRecord> fit{};  ///< Absent in runs before the fit record.
  std::optional<ResultsDigitizerRecord> digitizer{};
  std::vector<ResultsCutPlaneRecord> cut_planes{};  ///< Osteotomy trials only.
  std::optional<ResultsSamRecord> sam{};
};

/// A whole results.json.
struct ResultsFile {
  std::string source{};  ///< The file the results came from.
  std::string toolkit_version{};
  std::string git_describe{};  ///< "" when not recorded.
  /// "config" pretty-printed ("" when absent, kResume only).
  std::string config_json{};
  std::optional<std::uint64_t> config_seed{};  ///< config.seed when a non-negative integer.
  std::vector<ResultsTrialRecord> trials{};    ///< The kept records, in file order.
};

/// What a geometry name must be, as the error says it.
inline constexpr const char* kGeometryNameRule =
    "a geometry name (a letter, then up to 63 letters, digits, '_' or '-')";

/// True for a name usable in file names, table labels and LaTeX: a letter,
/// then letters, digits, '_' or '-', at most 64 characters.
bool IsGeometryName(std::string_view name);

/// Parses results.json text.
/// @throws atc::Error in the JsonFields wording ("<source>: field
///         'trials[3].rms_mm': expected a number >= 0, got 'x'") on malformed
///         JSON ("<source>: malformed JSON ..."), a missing or mistyped field,
///         a geometry that is not IsGeometryName, a mode not in
///         control::kModeNames, n < 0, negative rms, variance, pv, times or
///         volumes, min > max, mean outside [min, max], a duplicate
///         (geometry, trial, mode), or what `options.check` requires.
ResultsFile ParseResultsFile(std::string_view text, const std::string& source_name,
                             const ResultsFileOptions& options = {});

/// Reads and parses a results.json file. @throws atc::Error as ParseResultsFile.
ResultsFile LoadResultsFile(const std::filesystem::path& path,
                            const ResultsFileOptions& options = {});

}  // namespace atc::eval
