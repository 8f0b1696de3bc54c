#include "atc/pipeline/pose_predictor_json.h"

#include <exception>

namespace atc::pipeline {

PosePredictorOptions ReadPosePredictorOptions(const JsonFields& fields, std::string_view key) {
  const JsonFields f = fields.ObjectOrEmpty(key);
  f.RejectUnknown({"enabled", "theta", "lead_s", "max_horizon_s", "max_frame_gap_s"});
  PosePredictorOptions o;
  o.enabled = f.Bool("enabled", o.enabled);
  o.theta = f.Number("theta", o.theta, {0, 1, false, false});
  o.max_horizon_s = f.Number("max_horizon_s", o.max_horizon_s, FieldRange::AboveUpTo(0, 0.5));
  o.lead_s = f.Number("lead_s", o.lead_s, FieldRange::Closed(0, 0.5));
  if (o.lead_s > o.max_horizon_s) {
    f.Fail("lead_s", "must not exceed max_horizon_s = " + std::to_string(o.max_horizon_s) +
                         " s (the cap of the prediction horizon)");
  }
  o.max_frame_gap_s = f.Number("max_frame_gap_s", o.max_frame_gap_s, FieldRange::AboveUpTo(0, 1));
  return o;
}

nlohmann::json PosePredictorOptionsJson(const PosePredictorOptions& o) {
  return {{"enabled", o.enabled},
          {"theta", o.theta},
          {"lead_s", o.lead_s},
          {"max_horizon_s", o.max_horizon_s},
          {"max_frame_gap_s", o.max_frame_gap_s}};
}

}  // namespace atc::pipeline
