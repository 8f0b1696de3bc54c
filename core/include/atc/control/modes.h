#pragma once
/// @file
/// The three control modes compared in the paper's accuracy tests (Sec. 2.8.1),
/// the semi-automatic mode of its future work (Sec. 4) and the oscillation of
/// the smoothing mode.

#include <array>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace atc::control {

/// Control mode of the behaviour controller.
enum class Mode : std::uint8_t {
  /// Power-controlled mode: no deflection; the power is turned off and the end
  /// effector stopped as soon as a constraint is touched.
  kPcm = 0,
  /// Evasive mode: the full position control (deflection, then power off at the
  /// maximum deflection).
  kEm = 1,
  /// Smoothing mode: evasive mode while the home position oscillates about the
  /// shaft (SmoothingOscillator).
  kSm = 2,
  /// Semi-automatic mode: while the hand is held still the controller moves
  /// the burr itself through the reachable material of the plan
  /// (pipeline/semi_automatic.h), through the position controller of EM.
  kSam = 3,
};

/// The number of modes (PCM, EM, SM, SAM).
inline constexpr std::size_t kNumModes = 4;
/// Every mode's name, indexed by its value: the paper's three in its order
/// (Sec. 2.8.1), then SAM. The one list of the names: ParseMode, ToString and
/// the command line's choices read it, and the reports' modes
/// (reports/modes.h) are checked against it at compile time.
inline constexpr std::array<std::string_view, kNumModes> kModeNames{"PCM", "EM", "SM", "SAM"};

/// kModeNames as strings, e.g. for a command-line choice.
std::vector<std::string> ModeNames();

/// Parses "PCM", "EM", "SM" or "SAM" (case-insensitive, surrounding blanks
/// ignored).
/// @throws atc::Error naming the text and the accepted values.
Mode ParseMode(std::string_view text);

/// "PCM", "EM", "SM" or "SAM".
std::string_view ToString(Mode mode) noexcept;

/// Parameters of PcmPowerGate (mm).
///
/// Why a band: in PCM the power follows the clearance of the burr at home
/// (distance to the nearest constraint minus the radius). A single threshold
/// switches on every crossing, and at the boundary the hand's tremor (about
/// 0.2 mm at 8-12 Hz) and the tracker's noise (a few hundredths of a mm) cross
/// it many times a second: the spindle (50 ms dead time and spin-up) would
/// chatter. With the band the power goes off at the threshold but comes back
/// only once the clearance exceeds threshold + band, so a switch needs a
/// deliberate move of the hand away from the surface. 0.05 mm is above the
/// tracking noise and well below what the operator sees; it never delays the
/// power-off (safety), only the power-on.
struct PcmPowerOptions {
  /// The burr touches (power off) when the clearance is at most this.
  double contact_tolerance_mm{1e-6};
  /// The power comes back only above contact_tolerance_mm + release_band_mm.
  double release_band_mm{0.05};
  /// @throws atc::Error naming the field, its value and the rule it breaks.
  void Validate() const;
};

/// The power decision of PCM with hysteresis (see PcmPowerOptions).
class PcmPowerGate {
 public:
  /// @throws atc::Error if options.Validate() fails.
  explicit PcmPowerGate(const PcmPowerOptions& options = {});
  /// Updates the state with the clearance of the burr at home (mm; NaN counts
  /// as touching) and returns true while the burr counts as touching (power
  /// off). Real-time safe.
  bool Update(double clearance_mm) noexcept;
  /// Back to "not touching" (e.g. when the mode changes).
  void Reset() noexcept { touching_ = false; }
  bool touching() const { return touching_; }
  const PcmPowerOptions& options() const { return options_; }

 private:
  PcmPowerOptions options_;
  bool touching_{false};
};

/// Path traced by the smoothing oscillation in the plane normal to the shaft.
enum class OscillationPattern : std::uint8_t {
  kCircle = 0,       ///< (A cos wt, A sin wt).
  kFigureEight = 1,  ///< Lissajous 1:2, (A sin wt, A sin 2wt).
  kLissajous = 2,    ///< (A sin(a wt + phase), A sin(b wt)) with a, b from the options.
};

/// Parses "circle", "figure-eight" (or "figure_eight") or "lissajous", case-insensitive.
/// @throws atc::Error naming the text and the accepted values.
OscillationPattern ParseOscillationPattern(std::string_view text);
/// "circle", "figure-eight" or "lissajous".
std::string_view ToString(OscillationPattern pattern) noexcept;

/// Parameters of SmoothingOscillator.
///
/// Why 1.25 mm at 10 Hz: what SM removes are the scallop ridges left between
/// freehand strokes (about 4.5 mm apart with a 5 mm burr); a lateral sweep of the
/// burr of at least ~1.2 mm radius is needed to cut them down, while latency and
/// tremor errors are not reduced by an oscillation at all (feasibility study,
/// notes/tables-feasibility.md: a = 0.75 mm leaves 0.26 mm floor RMS against
/// 0.19 mm at 1.25 mm; 5-20 Hz changes the result by <= 0.03 mm). 10 Hz makes
/// the circle several times faster than the hand (~15 mm/s), so every point of
/// a stroke is swept, at a path speed of 2 pi * 1.25 mm * 10 Hz = 79 mm/s, far
/// below the stage's 877.5 mm/s, and an acceleration of A (2 pi f)^2 = 4.9 m/s^2.
struct SmoothingOscillatorOptions {
  OscillationPattern pattern{OscillationPattern::kCircle};
  /// Peak excursion along each in-plane axis (the radius for the circle), mm.
  /// 0 switches the oscillation off (the offset is zero; SM then commands what
  /// EM does), which the experiment's ablations use.
  double amplitude_mm{1.25};
  /// Base frequency f (w = 2 pi f), Hz.
  double frequency_hz{10.0};
  /// Lissajous frequency ratios a and b (positive integers keep the path
  /// closed) and phase of the first axis, rad. Used by kLissajous only.
  int lissajous_a{3};
  int lissajous_b{2};
  double lissajous_phase_rad{0.5 * std::numbers::pi};
  /// The amplitude grows smoothly from 0 to amplitude_mm over this time after
  /// the start, s: a full-amplitude start would jump 1.25 mm in one 1 ms cycle,
  /// more than the stage's 0.88 mm per cycle. 0 disables the fade-in.
  double fade_in_s{0.1};
  /// Peak path speed of the pattern must not exceed this, mm/s (the stage's top
  /// speed by default), otherwise the axes could not follow the offset.
  double max_speed_mm_per_s{877.5};
  /// In-plane x axis of the pattern: this direction projected onto the plane
  /// normal to the shaft, both in the constraint frame K (the pipeline passes
  /// the shaft in K). If it is within ~8 deg of the shaft, the
  /// coordinate axis least aligned with the shaft is used instead.
  Eigen::Vector3d reference_direction_K{1.0, 0.0, 0.0};

  /// @throws atc::Error naming the field, its value and the rule it breaks
  ///         (including a peak speed above max_speed_mm_per_s).
  void Validate() const;
};

/// Offset of the home position for the smoothing mode: a periodic path in the
/// plane normal to the shaft, centred on the home position.
class SmoothingOscillator {
 public:
  /// @throws atc::Error if options.Validate() fails.
  explicit SmoothingOscillator(const SmoothingOscillatorOptions& options = {});

  /// Offset in D (mm) at time t_s since the oscillation started; zero for
  /// t_s <= 0 and for a shaft axis that is not finite or has zero length (it is
  /// normalised otherwise). Always perpendicular to the shaft axis. Real-time safe.
  Eigen::Vector3d Offset(double t_s, const Eigen::Vector3d& shaft_axis_unit) const noexcept;

  /// Peak path speed of the pattern at full amplitude, mm/s.
  double PeakSpeedMmPerS() const noexcept;

  const SmoothingOscillatorOptions& options() const { return options_; }

 private:
  SmoothingOscillatorOptions options_;
};

}  // namespace atc::control
