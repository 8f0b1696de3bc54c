#pragma once
/// @file
/// Fitting operator-profile fields to the paper's tables (`atc fit-operators`).
///
/// The operator profiles are the free parameters of the simulated experiment
/// (docs/experiment.md). A fit makes their choice reproducible: chosen fields
/// of the profiles a config uses are moved by a bounded Nelder-Mead simplex
/// (nelder_mead.h) to minimise
///
///   J = sum over the fitted cells (geometry, mode) of (m_sim - m_paper)^2  [mm^2]
///
/// where m_sim is the mean delta_rms of a cell over every trial of every
/// replicate and m_paper the mean of the paper's trials of that mode (Tables 1
/// and 2, datasets::PaperReferenceTable). Common random numbers: every
/// evaluation runs the same replicates with the same seeds (FitSeeds), so the
/// hands, camera frames and digitizer draws are the same at every point and J
/// is a deterministic function of the fields; the differences between points
/// are the fields' effect, not sampling noise.
///
/// A fit on one table predicts the other (the held-out table's cells at the
/// start and at the fitted point, beside the paper's): a calibration that only
/// reproduces what it was fitted to is not yet a validation.
///
/// Outputs in DIR: fit.json (contract in README.md), fitted-config.json (the
/// config with the fitted profiles inline: `atc experiment` on it re-runs
/// replicate 0), best/replicate-<k>/ (the runs at the best point, as `atc
/// experiment` writes them) and prediction/{start,best}/replicate-<k>/.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "atc/experiment/experiment.h"
#include "atc/experiment/nelder_mead.h"

namespace atc::experiment {

/// One fitted number: field `field` of every operator entry named `profile`.
struct FitParameter {
  std::string name;               ///< "novice_a.push_mm", as given (without bounds).
  std::string profile;            ///< An operator name of the config.
  std::string field;              ///< A numeric field of eval::OperatorProfile.
  double lower{0.0}, upper{0.0};  ///< The search box.
  double start{0.0};              ///< The config's value.
};

/// Parses field specs "PROFILE.FIELD" or "PROFILE.FIELD=LO:HI" against the
/// config's operators. Without LO:HI the box is the field's valid range
/// (eval::OperatorProfileNumericFields); an open end is moved inside by
/// kOpenEndInset of the range's width. LO:HI must lie in the valid range.
/// @throws atc::Error naming the spec: an unknown profile (listing the
///   config's) or field (listing the numeric ones), a repeated field, bounds
///   that are not LO < HI inside the valid range, a start outside the box, or
///   two operator entries of that name that differ.
std::vector<FitParameter> ParseFitParameters(const ExperimentConfig& config,
                                             const std::vector<std::string>& specs);
inline constexpr double kOpenEndInset = 1e-3;

/// `config` with parameter i set to values[i] in every operator entry of its
/// profile. @throws atc::Error naming the parameter when a profile becomes
/// invalid (e.g. tremor_high_hz below tremor_low_hz).
ExperimentConfig ApplyFitValues(const ExperimentConfig& config,
                                const std::vector<FitParameter>& parameters,
                                const std::vector<double>& values);

/// The geometries of a table: "1" cuboid, "2" half_sphere, "both" the two.
/// @throws atc::Error for another text.
std::vector<std::string> FitTableGeometries(std::string_view table);

/// The seeds of the fit's replicates 0..R-1: replicate 0 is the config's own
/// seed (so fitted-config.json re-runs it with `atc experiment`), replicate k
/// >= 1 that of study replicate k (ReplicateSeed).
std::vector<std::uint64_t> FitSeeds(std::uint64_t config_seed, int replicates);

struct OperatorFitOptions {
  std::vector<std::string> fields;  ///< Specs for ParseFitParameters; not empty.
  std::string table{"both"};        ///< "1", "2" or "both".
  int replicates{1};                ///< Common-random-number replicates, >= 1.
  int max_evaluations{40};          ///< Simulated experiments at most (start included).
  /// Initial simplex step of each parameter as a fraction of its start value
  /// (of the box width when the start is 0), at most half the box.
  double initial_step{0.1};
  /// Converged when every vertex of the simplex is within x_tolerance of
  /// each field's box width of the best vertex, and within f_tolerance (mm^2)
  /// of its objective (NelderMeadOptions; the defaults are its own).
  double x_tolerance{NelderMeadOptions{}.x_tolerance};
  double f_tolerance{NelderMeadOptions{}.f_tolerance};
  bool predict{true};         ///< Run the held-out table (table "1" or "2" only).
  std::string reference_dir;  ///< Reference tables (LoadPaperTables); empty: the paper's.
  int jobs{0};                ///< Trials at once (RunnerOptions::jobs).
  /// @throws atc::Error naming the field.
  void Validate() const;
  static constexpr int kMaxReplicates = 1000;
  static constexpr int kMaxEvaluations = 100000;
};

/// One cell of a table at one point.
struct FitCell {
  std::string geometry, mode;
  std::vector<double> replicate_means_mm;  ///< Mean delta_rms over the trials, per replicate.
  double simulated_mean_mm{0.0};           ///< Mean over replicates (= over all trials).
  double paper_mean_mm{0.0};
  int unconverged_trials{0};
};

/// sum over cells of (simulated - paper)^2, mm^2.
double FitObjective(const std::vector<FitCell>& cells);

struct FitEvaluation {
  std::vector<double> values;
  std::optional<double> objective_mm2;  ///< Absent when the point was unusable.
  std::string error;                    ///< Why it was unusable.
  std::vector<FitCell> cells;
};

struct FitPrediction {
  std::string table;  ///< "1" or "2": the held-out one.
  std::vector<std::string> geometries;
  std::vector<FitCell> start_cells, best_cells;
};

struct OperatorFitResult {
  std::vector<FitParameter> parameters;
  std::vector<std::string> geometries;  ///< Fitted.
  std::vector<std::uint64_t> seeds;
  std::vector<FitEvaluation> evaluations;  ///< In the order they ran; 0 is the start.
  int best_evaluation{0};
  std::string stop_reason;
  bool converged{false};
  ExperimentConfig fitted_config;
  std::optional<FitPrediction> prediction;
};

/// Called after each evaluation: its index, it, and the best objective so far.
using FitProgress = std::function<void(int index, const FitEvaluation& e, double best_mm2)>;

/// Runs the fit into out_dir (see the file comment). fit.json is rewritten
/// after every evaluation ("complete": false until the end, so an interrupted
/// fit keeps its history) and fitted-config.json after every new best.
/// @throws atc::Error (bad options or fields before any trial runs).
OperatorFitResult RunOperatorFit(const ExperimentConfig& config, const OperatorFitOptions& options,
                                 const std::filesystem::path& out_dir, const FitProgress& progress);

/// Writes out_dir/fit.json atomically; `complete` says whether the fit ended.
void WriteFitJson(const ExperimentConfig& config, const OperatorFitOptions& options,
                  const OperatorFitResult& result, bool complete,
                  const std::filesystem::path& out_dir);

}  // namespace atc::experiment
