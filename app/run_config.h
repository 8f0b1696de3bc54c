#pragma once
/// @file
/// The run configuration of `atc run --config FILE` (JSON), parsed and
/// validated without touching the hardware or the file system: paths are kept
/// as written, and the caller resolves the input files (constraints,
/// calibration, stage_config, hand) against the config file's directory.
/// Every key but `constraints` is optional; unknown keys are errors.
///
///   {
///     "comment": "free text, ignored",
///     "constraints": ["pocket.obj"],        // mesh files, at least one
///     "mode": "EM",                          // PCM | EM | SM | SAM (any case)
///     "radius_mm": 2.5,                      // (0, 10]; must agree with a calibration's
///     "calibration": "cal.json",             // X_CA, r_A, burr radius (optional)
///     "motors": "sim",                       // sim | socketcan:IFACE
///     "stage_config": "stage.json",          // socketcan only (app/stage_config.h)
///     "tracker": "sim",                      // sim | igtl:HOST:PORT
///     "hand": "home.csv",                    // scripted hand; required by tracker sim
///     "camera": {"rate_hz": 60, "latency_s": 0.01, "noise_mm": 0.0},  // tracker sim
///     "igtl_bodies": {"device": "Tool", "bone": "Reference"},         // tracker igtl
///     "period_s": 0.001,                     // control period, [1e-5, 1]
///     "telemetry": "run.atctlm",             // relative to the working directory
///     "checks": {                            // input checks (RunChecksConfig), all optional
///       "tracker_timeout_s": 0.1, "future_stamp_tolerance_s": 0.001,
///       "max_pose_skew_s": 0.005, "frozen_pose_timeout_s": 0.5,
///       "max_pose_jump_mm": 20, "max_pose_jump_rad": 0.5,
///       "joint_feedback_timeout_s": 0.02, "enable_timeout_s": 0.5,
///       "following_error_limit_mm": 3.0},
///     "prediction": {"enabled": false, "theta": 0.5, "lead_s": 0.0,   // latency compensation
///       "max_horizon_s": 0.1, "max_frame_gap_s": 0.1},  // (pipeline/pose_predictor_json.h)
///     "sam": {"region_min_K": [-15, -15, -15], "region_max_K": [15, 15, 0],  // mode SAM:
///       "step_mm": 1.0, "feed_mm_per_s": 20}  // the plan's volume
///       (pipeline/semi_automatic_json.h)
///   }
///
/// Keys that the chosen backends do not use (e.g. `camera` with an igtl
/// tracker) are still checked, so switching a backend never brings a broken
/// value to light later.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "atc/control/modes.h"
#include "atc/pipeline/atc_pipeline.h"

namespace atc::app {

/// Which stage drives the burr.
enum class MotorBackend { kSim, kSocketCan };
/// Where the poses come from.
enum class TrackerBackend { kSim, kIgtl };

/// "camera": the simulated camera of tracker "sim".
struct RunCameraConfig {
  double rate_hz{60.0};    ///< Frame rate, (0, 10000] Hz.
  double latency_s{0.01};  ///< Acquisition to availability, [0, 10) s.
  double noise_mm{0.0};    ///< Position noise per axis (standard deviation), [0, 100] mm.

  bool operator==(const RunCameraConfig&) const = default;
};

/// "checks": the thresholds of the pipeline's input checks (PipelineOptions
/// fields of the same names; docs/hazards.md lists what each one guards).
struct RunChecksConfig {
  double tracker_timeout_s{0.1};          ///< Poses older than this are stale, (0, 10] s.
  double future_stamp_tolerance_s{1e-3};  ///< Stamps later than the loop clock, [0, 1] s.
  double max_pose_skew_s{5e-3};           ///< Device vs bone stamp (one frame), (0, 1] s.
  /// A pose re-sent bit-identical for this long is stale, [0, 60] s (0 = off).
  /// Absent, it is 0.5 s with an igtl tracker and 0 with tracker "sim", whose
  /// noise-free camera repeats the static bone marker exactly.
  double frozen_pose_timeout_s{0.0};
  double max_pose_jump_mm{20.0};          ///< Between two frames, [0, 1000] mm (0 = off).
  double max_pose_jump_rad{0.5};          ///< Between two frames, [0, 3.14159] rad (0 = off).
  double joint_feedback_timeout_s{0.02};  ///< Joint feedback age, (0, 10] s, > period_s.
  double enable_timeout_s{0.5};           ///< Drives re-enabling after `ack`, (0, 60] s.
  double following_error_limit_mm{3.0};   ///< Measured vs commanded burr, (0, 100] mm.

  bool operator==(const RunChecksConfig&) const = default;
};
/// frozen_pose_timeout_s when "checks" does not give it and the tracker is igtl.
inline constexpr double kIgtlFrozenPoseTimeoutS = 0.5;

/// A parsed and validated run configuration (see the file comment); every
/// field holds its default when the key is absent.
struct RunConfig {
  std::string source{"defaults"};  ///< File name the errors named, or "defaults".
  std::string comment{};           ///< "comment", ignored.
  /// "constraints": mesh files as written. Required and non-empty in a file.
  std::vector<std::string> constraints{};
  control::Mode mode{control::Mode::kEm};  ///< "mode".
  /// "radius_mm": burr radius, mm. With a calibration, the calibration's burr
  /// radius is used, and `atc run` refuses a radius_mm that differs from it
  /// by more than 1 um (a burr larger than the controller's sphere mills into
  /// the constraints).
  double radius_mm{2.5};
  bool radius_mm_given{false};               ///< "radius_mm" was in the file.
  std::optional<std::string> calibration{};  ///< "calibration" file as written.

  MotorBackend motors{MotorBackend::kSim};    ///< "motors".
  std::string can_interface{};                ///< IFACE of "socketcan:IFACE" (1..15 characters).
  std::optional<std::string> stage_config{};  ///< "stage_config" file, read for socketcan only.

  TrackerBackend tracker{TrackerBackend::kSim};  ///< "tracker".
  std::string igtl_host{};  ///< HOST of "igtl:HOST:PORT" ("[::1]" is given as "::1").
  int igtl_port{0};         ///< PORT of "igtl:HOST:PORT", 1..65535.
  /// "hand": scripted hand trajectory (t_s,x_mm,y_mm,z_mm); empty when absent,
  /// which only an igtl tracker allows.
  std::string hand{};
  RunCameraConfig camera{};            ///< "camera".
  std::string igtl_device{"Tool"};     ///< "igtl_bodies"."device": device marker name.
  std::string igtl_bone{"Reference"};  ///< "igtl_bodies"."bone": block marker name.

  double period_s{1e-3};                ///< "period_s": control period, [1e-5, 1] s.
  std::string telemetry{"run.atctlm"};  ///< "telemetry": output file (`--telemetry` overrides).
  RunChecksConfig checks{};             ///< "checks".
  pipeline::PosePredictorOptions prediction{};  ///< "prediction" (off by default).
  /// "sam": the semi-automatic mode's plan volume (a box in K) and path;
  /// required (with a region) for mode SAM.
  pipeline::SemiAutomaticOptions sam{};

  bool operator==(const RunConfig&) const = default;
};

/// Parses and validates JSON text.
/// @param source names the text in errors (the file name).
/// @throws atc::Error "<source>: field '<key>' ...: <what>" for a wrong type,
///         an out-of-range value, an unknown mode or a malformed backend spec,
///         and "<source>: unknown field '<key>' (expected one of ...)".
RunConfig ParseRunConfig(std::string_view text, const std::string& source);

/// Reads and parses a file. @throws atc::Error naming the file.
RunConfig ReadRunConfig(const std::filesystem::path& path);

/// Copies the thresholds of `checks` into the PipelineOptions fields of the
/// same names (the mapping `atc run` uses).
void ApplyChecks(const RunChecksConfig& checks, pipeline::PipelineOptions* options);

/// The loop sends one SYNC per tick, while the drives interpolate (0x60C2),
/// the step clip and the bus-load budget assume the stage's SYNC period: the
/// two must be the same.
/// @param sync_period_s the stage config's SYNC period (its "sync_period_ms").
/// @param stage_source names the stage config in the error.
/// @throws atc::Error naming both fields when they differ by more than 1 ns.
void CheckLoopMatchesSync(const RunConfig& config, double sync_period_s,
                          const std::string& stage_source);

/// The canonical JSON of `config`: every field, defaults filled in, paths as
/// written (`source` is not part of it). ParseRunConfig of the result gives
/// `config` back (with the new source).
std::string FormatRunConfig(const RunConfig& config);

}  // namespace atc::app
