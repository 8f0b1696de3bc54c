#include "atc/pipeline/semi_automatic_json.h"

#include <exception>
#include <string>
#include <vector>

#include "atc/common/error.h"

namespace atc::pipeline {

SemiAutomaticOptions ReadSemiAutomaticOptions(const JsonFields& fields, std::string_view key,
                                              double radius_mm) {
  const JsonFields f = fields.ObjectOrEmpty(key);
  f.RejectUnknown({"region_min_K", "region_max_K", "step_mm", "feed_mm_per_s", "overshoot_mm",
                   "still_radius_mm", "still_time_s", "hold_margin_mm", "handback_speed_mm_per_s",
                   "waypoint_timeout_s", "cells_per_tick", "max_passes"});
  SemiAutomaticOptions o;
  const FieldRange coordinate = FieldRange::Closed(-1e4, 1e4);
  if (f.Has("region_min_K") != f.Has("region_max_K")) {
    f.Fail(f.Has("region_min_K") ? "region_max_K" : "region_min_K",
           "is required with the other corner of the region");
  }
  if (f.Has("region_min_K")) {
    const std::vector<double> lo = f.Numbers("region_min_K", 3, coordinate);
    const std::vector<double> hi = f.Numbers("region_max_K", 3, coordinate);
    o.region_min_K = Eigen::Vector3d(lo[0], lo[1], lo[2]);
    o.region_max_K = Eigen::Vector3d(hi[0], hi[1], hi[2]);
    if (!(o.region_max_K.array() > o.region_min_K.array()).all()) {
      f.Fail("region_max_K", "must exceed region_min_K on every axis");
    }
  }
  // Without "overshoot_mm" the push follows the step (SetStep).
  o.SetStep(f.Number("step_mm", o.step_mm, FieldRange::AboveUpTo(0, 10)));
  o.feed_mm_per_s = f.Number("feed_mm_per_s", o.feed_mm_per_s, FieldRange::AboveUpTo(0, 500));
  o.overshoot_mm = f.Number("overshoot_mm", o.overshoot_mm, FieldRange::AboveUpTo(0, 10));
  o.still_radius_mm = f.Number("still_radius_mm", o.still_radius_mm, FieldRange::AboveUpTo(0, 50));
  o.still_time_s = f.Number("still_time_s", o.still_time_s, FieldRange::Closed(0, 60));
  o.hold_margin_mm = f.Number("hold_margin_mm", o.hold_margin_mm, FieldRange::AboveUpTo(0, 50));
  o.handback_speed_mm_per_s =
      f.Number("handback_speed_mm_per_s", o.handback_speed_mm_per_s, FieldRange::AboveUpTo(0, 500));
  o.waypoint_timeout_s =
      f.Number("waypoint_timeout_s", o.waypoint_timeout_s, FieldRange::AboveUpTo(0, 60));
  o.cells_per_tick = static_cast<int>(f.Integer("cells_per_tick", o.cells_per_tick, 1, 100000));
  o.max_passes = static_cast<int>(f.Integer("max_passes", o.max_passes, 1, 100));
  // The rules between the fields and against the burr (step below the radius,
  // the push at least a step, the drift margin beyond the stillness radius).
  if (o.enabled()) {
    try {
      o.Validate(radius_mm);
    } catch (const std::exception& e) {
      ATC_THROW_UNLESS(false, f.file() << ": field '" << key << "': " << e.what());
    }
  }
  return o;
}

nlohmann::json SemiAutomaticOptionsJson(const SemiAutomaticOptions& o, bool with_region) {
  nlohmann::json j = {{"step_mm", o.step_mm},
                      {"feed_mm_per_s", o.feed_mm_per_s},
                      {"overshoot_mm", o.overshoot_mm},
                      {"still_radius_mm", o.still_radius_mm},
                      {"still_time_s", o.still_time_s},
                      {"hold_margin_mm", o.hold_margin_mm},
                      {"handback_speed_mm_per_s", o.handback_speed_mm_per_s},
                      {"waypoint_timeout_s", o.waypoint_timeout_s},
                      {"cells_per_tick", o.cells_per_tick},
                      {"max_passes", o.max_passes}};
  if (with_region) {
    const auto vec = [](const Eigen::Vector3d& v) {
      return nlohmann::json::array({v.x(), v.y(), v.z()});
    };
    j["region_min_K"] = vec(o.region_min_K);
    j["region_max_K"] = vec(o.region_max_K);
  }
  return j;
}

}  // namespace atc::pipeline
