#include "stage_config.h"

#include <set>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"

namespace atc::app {
namespace {

using nlohmann::json;

double Number(const json& j, const std::string& where) {
  ATC_THROW_UNLESS(j.is_number(), where << ": expected a number, got " << j.dump());
  return j.get<double>();
}

bool Bool(const json& j, const std::string& where) {
  ATC_THROW_UNLESS(j.is_boolean(), where << ": expected true or false, got " << j.dump());
  return j.get<bool>();
}

void CheckKeys(const json& object, const std::set<std::string>& allowed, const std::string& where) {
  ATC_THROW_UNLESS(object.is_object(), where << ": expected an object");
  for (const auto& [key, value] : object.items()) {
    (void)value;
    ATC_THROW_UNLESS(allowed.count(key) == 1, where << ": unknown key '" << key << "'");
  }
}

}  // namespace

StageConfig ParseStageConfig(const std::string& text, const std::string& source) {
  const json root = ParseExternalJson<json>(text, source, "not valid JSON");
  CheckKeys(root,
            {"can_interface",
             "node_ids",
             "sync_period_ms",
             "bitrate_kbps",
             "bus_load_limit",
             "max_speed_mm_per_s",
             "heartbeat_period_ms",
             "heartbeat_timeout_ms",
             "sdo_timeout_ms",
             "state_timeout_ms",
             "boot_timeout_ms",
             "axes",
             "master_node_id",
             "master_heartbeat_period_ms",
             "drive_heartbeat_timeout_ms",
             "abort_connection_option",
             "quick_stop_option",
             "shutdown_option",
             "disable_operation_option",
             "fault_reaction_option",
             "quick_stop_decel_mm_per_s2",
             "spindle"},
            source);
  StageConfig c;
  c.source = source;
  hw::TechnosoftStageOptions& o = c.options;
  const std::string at = source + ": ";
  if (root.contains("can_interface")) {
    ATC_THROW_UNLESS(root["can_interface"].is_string(), at << "can_interface: expected a string");
    c.can_interface = root["can_interface"].get<std::string>();
  }
  if (root.contains("node_ids")) {
    const json& ids = root["node_ids"];
    ATC_THROW_UNLESS(ids.is_array() && ids.size() == 3, at << "node_ids: expected 3 node ids");
    for (std::size_t i = 0; i < 3; ++i) {
      const double v = Number(ids[i], at + "node_ids[" + std::to_string(i) + "]");
      ATC_THROW_UNLESS(v >= 1 && v <= 127 && v == static_cast<int>(v),
                       at << "node_ids[" << i << "] = " << v << ": must be an integer in 1..127");
      o.node_ids[i] = static_cast<std::uint8_t>(v);
    }
  }
  auto ms = [&](const char* key, double* seconds) {
    if (root.contains(key)) *seconds = 1e-3 * Number(root[key], at + key);
  };
  ms("sync_period_ms", &o.sync_period_s);
  ms("heartbeat_period_ms", &o.heartbeat_period_s);
  ms("heartbeat_timeout_ms", &o.heartbeat_timeout_s);
  ms("sdo_timeout_ms", &o.master.sdo_timeout_s);
  ms("state_timeout_ms", &o.state_timeout_s);
  ms("boot_timeout_ms", &o.boot_timeout_s);
  ms("master_heartbeat_period_ms", &o.master_heartbeat_period_s);
  ms("drive_heartbeat_timeout_ms", &o.drive_heartbeat_timeout_s);
  auto integer = [](const json& j, const std::string& where, double lo, double hi) {
    const double v = Number(j, where);
    ATC_THROW_UNLESS(v == static_cast<int>(v) && v >= lo && v <= hi,
                     where << " = " << v << ": must be an integer in " << lo << ".." << hi);
    return static_cast<int>(v);
  };
  if (root.contains("master_node_id")) {
    o.master_node_id =
        static_cast<std::uint8_t>(integer(root["master_node_id"], at + "master_node_id", 1, 127));
  }
  for (const auto& [key, field] : {std::pair<const char*, std::int16_t*>{
                                       "abort_connection_option", &o.abort_connection_option},
                                   {"quick_stop_option", &o.quick_stop_option},
                                   {"shutdown_option", &o.shutdown_option},
                                   {"disable_operation_option", &o.disable_operation_option},
                                   {"fault_reaction_option", &o.fault_reaction_option}}) {
    if (root.contains(key)) {
      *field = static_cast<std::int16_t>(integer(root[key], at + key, -32768, 32767));
    }
  }
  if (root.contains("quick_stop_decel_mm_per_s2")) {
    o.quick_stop_decel_mm_per_s2 =
        Number(root["quick_stop_decel_mm_per_s2"], at + "quick_stop_decel_mm_per_s2");
  }
  if (root.contains("spindle")) {
    const json& sp = root["spindle"];
    const std::string w = at + "spindle";
    CheckKeys(sp, {"node", "output", "bit", "refresh_cycles"}, w);
    ATC_THROW_UNLESS(sp.contains("node") && sp.contains("output"),
                     w << ": needs \"node\" and \"output\"");
    ATC_THROW_UNLESS(sp["output"] == "digital_output_0x60FE",
                     w << ".output = " << sp["output"].dump()
                       << ": the only backend is \"digital_output_0x60FE\"");
    o.spindle.enabled = true;
    o.spindle.node = static_cast<std::uint8_t>(integer(sp["node"], w + ".node", 1, 127));
    if (sp.contains("bit")) o.spindle.bit = integer(sp["bit"], w + ".bit", 0, 31);
    if (sp.contains("refresh_cycles")) {
      o.spindle.refresh_cycles = integer(sp["refresh_cycles"], w + ".refresh_cycles", 1, 1000);
    }
  }
  if (root.contains("bitrate_kbps"))
    o.bitrate_bps = 1e3 * Number(root["bitrate_kbps"], at + "bitrate_kbps");
  if (root.contains("bus_load_limit")) {
    o.bus_load_limit = Number(root["bus_load_limit"], at + "bus_load_limit");
  }
  if (root.contains("max_speed_mm_per_s")) {
    o.max_speed_mm_per_s = Number(root["max_speed_mm_per_s"], at + "max_speed_mm_per_s");
  }
  if (root.contains("axes")) {
    const json& axes = root["axes"];
    ATC_THROW_UNLESS(axes.is_array() && axes.size() == 3, at << "axes: expected 3 axis objects");
    for (std::size_t i = 0; i < 3; ++i) {
      const std::string w = at + "axes[" + std::to_string(i) + "]";
      const json& a = axes[i];
      CheckKeys(
          a, {"pitch_mm_per_rev", "counts_per_rev", "reverse", "offset_mm", "min_mm", "max_mm"}, w);
      hw::AxisScaling& s = o.scaling[i];
      if (a.contains("pitch_mm_per_rev"))
        s.pitch_mm_per_rev = Number(a["pitch_mm_per_rev"], w + ".pitch_mm_per_rev");
      if (a.contains("counts_per_rev"))
        s.counts_per_rev = Number(a["counts_per_rev"], w + ".counts_per_rev");
      if (a.contains("reverse")) s.reverse = Bool(a["reverse"], w + ".reverse");
      if (a.contains("offset_mm")) s.offset_mm = Number(a["offset_mm"], w + ".offset_mm");
      if (a.contains("min_mm"))
        o.joint_min_mm[static_cast<int>(i)] = Number(a["min_mm"], w + ".min_mm");
      if (a.contains("max_mm"))
        o.joint_max_mm[static_cast<int>(i)] = Number(a["max_mm"], w + ".max_mm");
    }
  }
  try {
    o.Validate();
  } catch (const atc::Error& e) {
    ATC_THROW_UNLESS(false, at << e.what());
  }
  return c;
}

StageConfig ReadStageConfig(const std::filesystem::path& path) {
  return ParseStageConfig(ReadFileToString(path), path.string());
}

}  // namespace atc::app
