#pragma once
/// @file
/// The "sam" object of the run config and of results.json's options (the
/// semi-automatic mode, semi_automatic.h), read and written in one place:
///   "sam": {"region_min_K": [-15, -15, -15], "region_max_K": [15, 15, 0],
///           "step_mm": 1.0, "feed_mm_per_s": 20, "overshoot_mm": 1.25,
///           "still_radius_mm": 1.5, "still_time_s": 0.3, "hold_margin_mm": 3,
///           "handback_speed_mm_per_s": 50, "waypoint_timeout_s": 0.3,
///           "cells_per_tick": 256, "max_passes": 3}
/// Every key is optional (absent: the default of SemiAutomaticOptions, whose
/// region is empty: no SAM; an absent "overshoot_mm" is raised to "step_mm",
/// SemiAutomaticOptions::SetStep); unknown keys and values out of range are
/// errors naming "sam.<key>".

#include <string_view>

#include <nlohmann/json.hpp>

#include "atc/common/json_fields.h"
#include "atc/pipeline/semi_automatic.h"

namespace atc::pipeline {

/// The object `key` of `fields`, checked by SemiAutomaticOptions::Validate
/// with the burr radius when it gives a region.
/// @throws atc::Error "<file>: field '<key>.<field>': ...".
SemiAutomaticOptions ReadSemiAutomaticOptions(const JsonFields& fields, std::string_view key,
                                              double radius_mm);
/// Every field, for results.json and the canonical run config; the region
/// only when `with_region` (the experiment's is each trial's stock).
nlohmann::json SemiAutomaticOptionsJson(const SemiAutomaticOptions& options, bool with_region);

}  // namespace atc::pipeline
