#pragma once
/// @file
/// The simulated foam-block experiment of Sec. 2.8.1 and Tables 1 and 2. One
/// config (JSON) names geometries, modes, operators, trials, seeds, latencies
/// and the burr; every trial runs
///   operator (eval/operator) -> simulated camera (hw) -> ATC pipeline (core)
///   -> simulated stage (hw) -> burr spindle -> material removal (eval/milling)
///   -> digitizer (eval/digitize) -> fit and statistics (eval/fit)
/// at 1 kHz in simulated time. The operator realisation (its seed) depends on
/// geometry and trial only, so PCM, EM and SM of one trial see the same hand:
/// the modes differ only in the controller. The geometry "osteotomy" is the
/// femoral neck osteotomy of Sec. 2.8.2 on the shipped plan (a slab between
/// two cut planes; each milled face is evaluated against its planned plane,
/// TrialResult::cut_planes; docs/experiment.md).
///
/// Outputs in the run directory: results.json = {"toolkit_version",
/// "git_describe", "library_versions", "config", "options", "trials": [...]}
/// (contract in reports/README.md), and per trial under
/// trials/<geometry>_<mode>_<trial>/: deviations.csv (x_mm,y_mm,z_mm,d_mm),
/// cloud.pcd, deviation_map.csv (x_mm,y_mm,d_mm) and telemetry-free summary.
/// results.json is rewritten atomically after every trial, so an interrupted
/// run keeps its finished trials and a rerun with resume skips them.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "atc/control/modes.h"
#include "atc/eval/operator/operator_profile.h"
#include "atc/experiment/trial_evaluation.h"
#include "atc/pipeline/pose_predictor.h"
#include "atc/pipeline/semi_automatic.h"

namespace atc::experiment {

/// Everything a run needs; defaults are the paper experiment.
struct ExperimentConfig {
  std::string name{"paper"};
  std::vector<std::string> geometries{"cuboid", "half_sphere"};
  std::vector<control::Mode> modes{control::Mode::kPcm, control::Mode::kEm, control::Mode::kSm};
  /// Operator profile of trial i (1-based) is operators[(i - 1) % size]. In the
  /// config file each entry is a built-in profile name ("experienced"), a JSON
  /// object read by eval::ParseOperatorProfileJson ({"base": "novice_b",
  /// "push_mm": 0.6}) or the path of such a file (relative to the config file).
  std::vector<eval::OperatorProfile> operators{eval::MakeOperatorProfile("experienced"),
                                               eval::MakeOperatorProfile("novice_a"),
                                               eval::MakeOperatorProfile("novice_b")};
  int trials{3};
  std::uint64_t seed{1};
  double burr_radius_mm{2.5};  ///< 5 mm burr.
  double rate_hz{1000.0};      ///< Control loop.
  // Tracker (the paper's main error source: latency).
  double camera_rate_hz{30.0};
  double camera_latency_s{0.030};
  double camera_noise_mm{0.0};
  /// Rotation noise of every tracked pose, rad per axis (SimulatedCameraOptions
  /// rotation_noise_rad); 0 in the paper experiment.
  double camera_rotation_noise_rad{0.0};
  // PCM's power switch: the band beyond contact the burr must leave before the
  // power returns (control/modes.h PcmPowerOptions). 0 is the paper's PCM,
  // which switched at the contact itself; `atc run` uses 0.05 mm.
  double pcm_release_band_mm{0.0};
  // Burr spindle (see eval/operator/burr_spindle.h).
  double spin_up_s{0.05};
  double spin_down_s{0.05};
  double dead_time_s{0.05};
  // SM's oscillation (control/modes.h SmoothingOscillatorOptions): circle
  // radius and frequency. 0 mm disables it (SM then runs as EM), an ablation.
  double sm_amplitude_mm{1.25};
  double sm_frequency_hz{10.0};
  // Stage dynamics (hw/simulated_stage.h): first-order time constant.
  double stage_time_constant_s{0.002};
  double stage_max_accel_mm_per_s2{2.0e4};
  // Material and digitizer.
  double resolution_mm{0.05};
  /// The burr's 1 kHz steps are merged into one capsule for the cut while the
  /// path stays within this distance of it (eval::MergedCutOptions, mm): the
  /// milled surface moves by at most this much. 0 cuts every step as it is.
  double cut_tolerance_mm{0.001};
  int min_points{1200};
  int max_points{3500};
  double pointer_sigma_mm{0.15};
  double half_sphere_max_polar_deg{85.0};
  double floor_margin_mm{3.0};
  /// Extra time after the operator's path (s).
  double settle_s{0.2};
  /// Passes over the final layer (eval::MillingTaskOptions finishing_passes):
  /// 1 in the paper experiment, 2 for the extra-finishing-pass ablation.
  int finishing_passes{1};
  /// "prediction": the pipeline's latency compensation (pose_predictor_json.h); off by default.
  pipeline::PosePredictorOptions prediction{};
  /// The semi-automatic mode (pipeline/semi_automatic.h): the lattice step
  /// and the feed of its path (the pipeline's defaults), and the limit of a
  /// SAM trial's simulated time.
  double sam_step_mm{pipeline::SemiAutomaticOptions{}.step_mm};
  double sam_feed_mm_per_s{pipeline::SemiAutomaticOptions{}.feed_mm_per_s};
  double sam_max_time_s{3600.0};
  /// "device": the kinematics in the operator's hand, "stage" (the paper's
  /// xyz table, Sec. 2.7) or "handheld_2r1p" (Fig. 1's device; trial_device.h).
  std::string device{"stage"};
  /// @throws atc::Error naming the field.
  void Validate() const;
};

/// Reads a config (JSON). Unknown fields and bad values are errors naming the
/// file and the field. @throws atc::Error.
ExperimentConfig LoadExperimentConfig(const std::filesystem::path& path);
/// Parses the JSON text of a config. Integer fields (trials, seed, min_points,
/// max_points) take integral numbers in the range of their type only.
/// @param source_name used in error messages (usually the file path).
/// @throws atc::Error "<source>: ..." naming the field.
ExperimentConfig ParseExperimentConfig(std::string_view text, const std::string& source_name);
/// The config as JSON text (stored in results.json).
std::string ExperimentConfigToJson(const ExperimentConfig& config);

/// One trial's outcome (the fields of results.json "trials").
struct TrialResult {
  std::string geometry;
  std::string mode;
  int trial{0};
  std::string operator_name;
  std::uint64_t seed{0};
  std::size_t n{0};
  double rms_mm{0}, var_mm2{0}, min_mm{0}, max_mm{0}, mean_mm{0}, pv_mm{0}, pv_minzone_mm{0};
  std::string model_json;  ///< The fitted model as a JSON object.
  double milling_time_s{0};
  double wall_time_s{0};
  std::int64_t ticks{0}, powered_ticks{0}, safe_ticks{0}, overflows{0};
  std::string dir;   ///< Relative to the run directory.
  FitQuality fit{};  ///< Whether the fit converged and its numbers may be used.
  /// Material removed outside the planned cavity and planned cavity left
  /// standing, mm^3, from the dexel block (eval/milling/plan_volume.h); empty
  /// for a trial resumed from a results.json that predates them.
  std::optional<double> overcut_volume_mm3{}, undercut_volume_mm3{};
  /// The digitizer's counters (eval::DigitizedCloud): points requested, probe
  /// rays cast, rays that found no material, rays that started inside it, and
  /// the points obtained (n).
  struct Digitizer {
    int requested{0}, attempts{0}, misses{0}, started_inside{0}, points{0};
  } digitizer{};
  /// The osteotomy's cut faces against the plan (EvaluateCutPlanes), distal
  /// first; empty for the paper's geometries (results.json has no record then).
  std::vector<CutPlaneEvaluation> cut_planes{};
  /// What the semi-automatic mode did (SAM trials only; results.json "sam").
  struct Sam {
    int stations{0};                               ///< Stations laid out for the simulated user.
    int stations_held{0};                          ///< Stations the hand reached and held.
    std::int64_t cells{0};                         ///< Lattice cells of the plan's free volume.
    std::int64_t done_cells{0}, skipped_cells{0};  ///< pipeline::SamStatus.
    bool finished{false};  ///< Done at the last station within sam_max_time_s.
  };
  std::optional<Sam> sam{};
};

/// Runs one trial and writes its files under out_dir/trials/...
/// @throws atc::Error on failure.
TrialResult RunTrial(const ExperimentConfig& config, const std::string& geometry,
                     control::Mode mode, int trial, const std::filesystem::path& out_dir);

/// Progress callback: (done, total, last finished trial).
using Progress = std::function<void(int done, int total, const TrialResult& last)>;

/// Runs every trial (in parallel on the available cores), rewriting
/// results.json after each. With `resume`, trials present in an existing
/// results.json (same geometry, mode, trial and seed) are kept and skipped.
/// `stop` (optional) ends the run early after the trials in flight. The
/// overload with RunnerOptions (runner.h) also takes --jobs and --shard.
/// @throws atc::Error on failure.
std::vector<TrialResult> RunExperiment(const ExperimentConfig& config,
                                       const std::filesystem::path& out_dir, bool resume,
                                       const Progress& progress, std::atomic<bool>* stop);

/// The trials of out_dir/results.json that this config would run the same way
/// (same geometry, mode, trial and seed); none when there is no results.json.
/// Read by the file's one reader, eval::LoadResultsFile with
/// eval::ResultsCheck::kResume (eval/results_file.h); a record without "fit"
/// is left out, to be run again.
/// @throws atc::Error naming the file and the field when it is corrupt, or
/// the file when it was written with another config.
std::vector<TrialResult> ReadFinishedTrials(const ExperimentConfig& config,
                                            const std::filesystem::path& out_dir);

/// Writes results.json atomically: toolkit_version, git_describe,
/// library_versions, config, options (every pipeline, hardware, material and
/// digitizer option the trials ran with) and trials. How the trials were run
/// (jobs, shards, ranks, a resume) is not recorded: the file is the same.
void WriteResults(const ExperimentConfig& config, const std::vector<TrialResult>& trials,
                  const std::filesystem::path& out_dir);

}  // namespace atc::experiment
