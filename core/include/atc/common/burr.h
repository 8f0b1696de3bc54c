#pragma once
/// @file
/// The one validity range of the burr radius. Every reader and Options struct
/// that takes a burr radius checks it against BurrRadiusRange(): the
/// controller's PositionControllerOptions::radius_mm (the radius's one home
/// in the pipeline), the calibration file's "burr_radius_mm", the run
/// config's "radius_mm", the experiment config's "burr_radius_mm" and the
/// simulated operator's MillingTaskOptions::burr_radius_mm.
///
/// Why (0, 10] mm: the paper's burr has a 5 mm diameter (Sec. 2.8.1), and
/// orthopaedic burrs stay well below 20 mm; a larger value is a unit or typing
/// error (a diameter, centimetres), which must be refused rather than run.

#include "atc/common/json_fields.h"

namespace atc {

/// The largest burr radius accepted, mm.
inline constexpr double kMaxBurrRadiusMm = 10.0;

/// (0, kMaxBurrRadiusMm] mm, with its text for messages ("in (0, 10]").
inline FieldRange BurrRadiusRange() { return FieldRange::AboveUpTo(0.0, kMaxBurrRadiusMm); }

}  // namespace atc
