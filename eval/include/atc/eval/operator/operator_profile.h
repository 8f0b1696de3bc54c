#pragma once
/// @file
/// Parameters of a simulated surgeon: how the hand
/// plans and executes the milling path, and how it moves around that plan.
///
/// Units: mm, s, Hz. Every amplitude is an rms *per axis* of the tool frame T
/// (z_T along the shaft, from the burr toward the handle; x_T, y_T across it):
/// "across 0.22 mm" means each of x_T and y_T has 0.22 mm rms, so the in-plane
/// (radial) rms is sqrt(2) * 0.22 = 0.31 mm. The feasibility note
/// (notes/tables-feasibility.md) states its amplitudes without saying which of
/// the two it meant; per-axis rms is the convention of tool-tip tremor
/// measurements (e.g. PMC3032442 Fig. 4: 254 / 166 / 15 um rms in x / y / z for
/// a braced hand-held instrument), so that is what these fields mean.
///
/// Named profiles (MakeOperatorProfile). The paper (Sec. 2.8.1) had one
/// experienced and two first-time users; it does not say which trial row belongs
/// to whom. "nominal" is the one parameter set of the feasibility fit (15 mm/s,
/// stroke 4.5 mm, stock 1.2 mm, drift 0.5 / 0.1 mm, tremor 0.22 / 0.05 mm, push
/// 0.5 mm, return 20 mm/s, vertical shaft). The three users bracket it:
///
/// | field                  | experienced | novice_a (cautious) | novice_b (hasty) |
/// |------------------------|-------------|---------------------|------------------|
/// | speed_mm_per_s         | 15          | 12                  | 17               |
/// | stroke_spacing_mm      | 4.25        | 4.75                | 4.5              |
/// | tremor across / along  | 0.20 / 0.04 | 0.25 / 0.05         | 0.30 / 0.06      |
/// | drift across / along   | 0.40 / 0.08 | 0.50 / 0.10         | 0.60 / 0.12      |
/// | push_mm                | 0.35        | 0.45                | 0.50             |
///
/// Everything else (stock, depth of cut, return speed, spiral, shaft) is the
/// nominal value for all three. These are the values with which the shipped
/// paper experiment (datasets/experiments/paper.json, seed 1) reproduces the
/// mean delta_rms of Tables 1 and 2 within 0.05 mm, in the real pipeline (not
/// the note's projection model); docs/experiment.md lists the scans behind them.
/// Justification (judgement, not measurement; six means cannot separate users):
///  - tremor: physiological hand tremor has its peak between 6 and 12 Hz (Lakie
///    et al., J Physiol 593:4411, 2015); 0.1-0.5 mm at a hand-held tool tip is the
///    range the feasibility note calls plausible. Bracing lowers it (PMC3032442
///    Fig. 4, braced instrument): an experienced user braces, a first-time user
///    often does not. Across-shaft tremor drives the sphere's EM and SM errors
///    (the wall normal is mostly across a vertical shaft), the along/across ratio
///    of about 1:5 keeps cuboid SM low (isotropic tremor gives 0.34 mm there).
///  - stroke spacing, the strongest lever on the floor: the ridges between
///    strokes are what SM's oscillation sweeps away. A cautious first-time user
///    steps over widely (few, slow strokes); the experienced user overlaps more.
///  - push: an experienced user has learnt where the virtual wall is and leans on
///    it less; PCM's error grows with it (the burr is never deflected there).
///  - speed: the cautious novice is slower, the hasty one faster.
///  - shaft: vertical (shaft_normal_blend 0) for everyone. A shaft tilted toward
///    the sphere's normal (0.3) aligns the tremor with the wall and makes sphere
///    SM far better than the paper's (0.31 instead of 0.40 mm).
///    Spread between the three profiles is deliberate: the note found simulated
///    trial-to-trial spread far below the paper's user-to-user spread (sphere EM
///    0.29-0.58 mm).

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace atc::eval {

/// One operator. In-class defaults are the "nominal" (feasibility-fit) set.
struct OperatorProfile {
  std::string name{"nominal"};

  // --- Milling strategy (the intended path; see milling_path.h). ---
  /// Hand speed along the intended path, cutting and transits alike (mm/s).
  double speed_mm_per_s{15.0};
  /// Distance between neighbouring strokes (raster lines, spiral turns),
  /// measured on the milled surface (mm). Fit: 4.5 mm with a 5 mm burr.
  double stroke_spacing_mm{4.5};
  /// Roughing layer thickness (mm). Not in the fit (roughing leaves no trace on
  /// the final surface); 2.5 mm = the burr radius, so the burr's equator never
  /// goes below the top of the uncut layer and the neck stays in air.
  double depth_of_cut_mm{2.5};
  /// Stock h0 left above the final surface by the last roughing layer (mm). Fit: 1.2.
  double stock_mm{1.2};
  /// Push-in p: the final-layer burr-centre path (and the stroke ends at the
  /// pocket walls in every layer) lies this far beyond the constraint, along its
  /// normal (mm). A user who feels no resistance pushes past the boundary. Fit: 0.5.
  double push_mm{0.5};
  /// Half sphere only: the shaft is normalize((1 - b) z_K + b n), n the inward
  /// surface normal (from the burr centre toward the sphere centre), b this
  /// factor in [0, 1). 0 = vertical shaft (the feasibility model; on the wall the
  /// shaft is then far from the normal, the paper's "the shaft does not point
  /// perpendicular"); 0.3 tilts it by 23 deg toward the normal at the rim.
  double shaft_normal_blend{0.0};
  /// Half sphere only: spiral from the pole outward to the rim instead of from
  /// the rim down to the pole (the feasibility model).
  bool spiral_from_pole{false};

  // --- Hand motion around the intended path, in the tool frame (per axis). ---
  /// Physiological tremor rms across the shaft, per axis (mm). Fit: 0.22.
  double tremor_across_rms_mm{0.22};
  /// Tremor rms along the shaft (mm). Fit: 0.05.
  double tremor_along_rms_mm{0.05};
  /// Tremor band (Hz): the spectrum is flat inside and zero outside.
  double tremor_low_hz{8.0};
  double tremor_high_hz{12.0};
  /// Low-frequency drift rms across the shaft, per axis (mm). Fit: 0.5.
  double drift_across_rms_mm{0.5};
  /// Drift rms along the shaft (mm). Fit: 0.1.
  double drift_along_rms_mm{0.1};
  /// Drift spectrum: white noise through a 2nd-order Butterworth low-pass with
  /// this cutoff (Hz), truncated at 5x the cutoff. Fit: 1 Hz.
  double drift_cutoff_hz{1.0};

  // --- Power-controlled mode reaction. ---
  /// After a hold-back the hand closes the gap to its intent at this speed (mm/s). Fit: 20.
  double return_speed_mm_per_s{20.0};

  /// @throws atc::Error naming the field, its value and the rule.
  void Validate() const;

  bool operator==(const OperatorProfile&) const = default;
};

/// A numeric field of OperatorProfile by its JSON key, with the interval
/// Validate() admits for it alone (Validate() also relates tremor_high_hz to
/// tremor_low_hz and drift_cutoff_hz to tremor_low_hz): for tools that change
/// fields by name, such as `atc fit-operators`.
struct OperatorProfileNumericField {
  std::string_view key;
  double OperatorProfile::*member;
  double lo, hi;
  bool lo_closed, hi_closed;
};

/// Every numeric field, in the order of OperatorProfileToJson.
std::vector<OperatorProfileNumericField> OperatorProfileNumericFields();

/// "nominal", "experienced", "novice_a", "novice_b" (see the file comment).
std::vector<std::string> OperatorProfileNames();

/// The named profile.
/// @throws atc::Error for an unknown name (the message lists the known ones).
OperatorProfile MakeOperatorProfile(std::string_view name);

/// Parses a JSON object whose keys are the field names above, plus optional
/// "base" (a profile name the other fields override; default "nominal").
/// Missing fields keep the base value; "name" defaults to the base name.
/// Example: {"base": "novice_b", "name": "heavy_hand", "push_mm": 1.0}
/// @param source names the text in error messages (e.g. the file path).
/// @throws atc::Error "<source>: field '<key>': ..." for malformed JSON, unknown
///   keys, wrong types and values that fail Validate().
OperatorProfile ParseOperatorProfileJson(std::string_view text, std::string_view source);

/// Reads and parses a JSON file. @throws atc::Error naming the path.
OperatorProfile LoadOperatorProfile(const std::filesystem::path& path);

/// All fields as a JSON object (pretty-printed); ParseOperatorProfileJson
/// reads it back to an equal profile.
std::string OperatorProfileToJson(const OperatorProfile& profile);

}  // namespace atc::eval
