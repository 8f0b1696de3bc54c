#pragma once
/// @file
/// The "prediction" object of the run and experiment configs (the latency
/// compensation, pose_predictor.h), read and written in one place:
///   "prediction": {"enabled": true, "theta": 0.5, "lead_s": 0.0,
///                  "max_horizon_s": 0.1, "max_frame_gap_s": 0.1}
/// Every key is optional (absent: the default of PosePredictorOptions);
/// unknown keys and values out of range are errors naming "prediction.<key>".

#include <string_view>

#include <nlohmann/json.hpp>

#include "atc/common/json_fields.h"
#include "atc/pipeline/pose_predictor.h"

namespace atc::pipeline {

/// The object `key` of `fields` (absent: the defaults, i.e. off).
/// @throws atc::Error "<file>: field '<key>.<field>': ...".
PosePredictorOptions ReadPosePredictorOptions(const JsonFields& fields, std::string_view key);
/// Every field, for results.json and the canonical run config.
nlohmann::json PosePredictorOptionsJson(const PosePredictorOptions& options);

}  // namespace atc::pipeline
