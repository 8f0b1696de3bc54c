#include "stage_config.h"

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"

namespace atc::app {
namespace {

using nlohmann::json;

// The integer fields have always accepted 2.0 for 2: WholeNumber, not Integer.
void ParseSpindle(const JsonFields& sp, hw::TechnosoftStageOptions* o) {
  sp.RejectUnknown({"node", "output", "bit", "refresh_cycles", "readback", "readback_bit",
                    "mismatch_timeout_ms"});
  sp.Choice("output", {"digital_output_0x60FE"});  // The only backend.
  o->spindle.enabled = true;
  o->spindle.node = static_cast<std::uint8_t>(sp.WholeNumber("node", 1, 127));
  o->spindle.bit = static_cast<int>(sp.WholeNumber("bit", o->spindle.bit, 0, 31));
  o->spindle.refresh_cycles =
      static_cast<int>(sp.WholeNumber("refresh_cycles", o->spindle.refresh_cycles, 1, 1000));
  // The read-back: the output object itself, or an input wired to the enable line.
  const bool input = sp.Has("readback") &&
                     sp.Choice("readback", {"digital_output_0x60FE", "digital_input_0x60FD"}) ==
                         "digital_input_0x60FD";
  o->spindle.readback = input ? hw::SpindleOutputOptions::Readback::kDigitalInput
                              : hw::SpindleOutputOptions::Readback::kOutputObject;
  o->spindle.readback_bit = static_cast<int>(sp.WholeNumber("readback_bit", o->spindle.bit, 0, 31));
  if (sp.Has("mismatch_timeout_ms")) {
    o->spindle.mismatch_timeout_s = 1e-3 * sp.Number("mismatch_timeout_ms", FieldRange::Any());
  }
}

// The SYNC counter and its echo (feedback freshness; hw/README.md): a drive
// without the echo object needs "echo_cycles": 0, which leaves only the count
// of TPDOs per SYNC to judge freshness.
void ParseSyncCounter(const JsonFields& sc, hw::TechnosoftStageOptions* o) {
  sc.RejectUnknown({"overflow", "echo_cycles", "echo_index", "max_feedback_lag_syncs"});
  o->sync_counter_overflow =
      static_cast<int>(sc.WholeNumber("overflow", o->sync_counter_overflow, 0, 240));
  o->sync_echo_cycles =
      static_cast<int>(sc.WholeNumber("echo_cycles", o->sync_echo_cycles, 0, 240));
  o->sync_echo_index =
      static_cast<std::uint16_t>(sc.WholeNumber("echo_index", o->sync_echo_index, 0, 0xFFFF));
  o->max_feedback_lag_syncs =
      static_cast<int>(sc.WholeNumber("max_feedback_lag_syncs", o->max_feedback_lag_syncs, 1, 120));
}

void ParseAxes(const JsonFields& root, hw::TechnosoftStageOptions* o) {
  const std::vector<JsonFields> axes = root.Objects("axes");
  if (axes.size() != 3) {
    root.Fail("axes", "expected an array of 3 axis objects, got an array of " +
                          std::to_string(axes.size()));
  }
  const FieldRange any = FieldRange::Any();
  for (std::size_t i = 0; i < 3; ++i) {
    const JsonFields& a = axes[i];
    a.RejectUnknown(
        {"pitch_mm_per_rev", "counts_per_rev", "reverse", "offset_mm", "min_mm", "max_mm"});
    hw::AxisScaling& s = o->scaling[i];
    s.pitch_mm_per_rev = a.Number("pitch_mm_per_rev", s.pitch_mm_per_rev, any);
    s.counts_per_rev = a.Number("counts_per_rev", s.counts_per_rev, any);
    s.reverse = a.Bool("reverse", s.reverse);
    s.offset_mm = a.Number("offset_mm", s.offset_mm, any);
    const int k = static_cast<int>(i);
    o->joint_min_mm[k] = a.Number("min_mm", o->joint_min_mm[k], any);
    o->joint_max_mm[k] = a.Number("max_mm", o->joint_max_mm[k], any);
  }
}

// The JSON key of an option that TechnosoftStageOptions::Validate (or the
// AxisScaling and CanopenMasterOptions it calls) names: the file's units are
// ms where the options' are s. Options the file does not set (feedback
// timeouts, the drive-limit margin) have no key.
std::string KeyOfOption(const std::string& option, const std::string& index) {
  static const std::map<std::string, std::string> kKeys = {
      {"sync_period_s", "sync_period_ms"},
      {"heartbeat_period_s", "heartbeat_period_ms"},
      {"heartbeat_timeout_s", "heartbeat_timeout_ms"},
      {"state_timeout_s", "state_timeout_ms"},
      {"boot_timeout_s", "boot_timeout_ms"},
      {"sdo_timeout_s", "sdo_timeout_ms"},
      {"master_heartbeat_period_s", "master_heartbeat_period_ms"},
      {"drive_heartbeat_timeout_s", "drive_heartbeat_timeout_ms"},
      {"node_ids", "node_ids"},
      {"bus_load_limit", "bus_load_limit"},
      {"max_speed_mm_per_s", "max_speed_mm_per_s"},
      {"master_node_id", "master_node_id"},
      {"abort_connection_option", "abort_connection_option"},
      {"quick_stop_option", "quick_stop_option"},
      {"shutdown_option", "shutdown_option"},
      {"disable_operation_option", "disable_operation_option"},
      {"fault_reaction_option", "fault_reaction_option"},
      {"quick_stop_decel_mm_per_s2", "quick_stop_decel_mm_per_s2"},
      {"spindle.node", "spindle.node"},
      {"spindle.bit", "spindle.bit"},
      {"spindle.refresh_cycles", "spindle.refresh_cycles"},
      {"sync_counter_overflow", "sync_counter.overflow"},
      {"sync_echo_cycles", "sync_counter.echo_cycles"},
      {"sync_echo_index", "sync_counter.echo_index"},
      {"max_feedback_lag_syncs", "sync_counter.max_feedback_lag_syncs"}};
  if (option == "joint_min_mm" && !index.empty()) return "axes[" + index + "].min_mm";
  const auto it = kKeys.find(option);
  return it == kKeys.end() ? "" : it->second;
}

// Validate's message "TechnosoftStageOptions.<option>[<i>] = <value>: <rule>"
// as "<file>: field '<key>': <option>[<i>] = <value>: <rule>". A message
// naming no option of the file keeps the form "<file>: <message>".
[[noreturn]] void FailValidate(const JsonFields& root, const std::string& message,
                               const std::string& axis_key = "") {
  const std::size_t dot = message.find('.');
  const std::string tail = dot == std::string::npos ? message : message.substr(dot + 1);
  const std::size_t end = tail.find_first_of(" [:");
  const std::string option = tail.substr(0, end);
  std::string index;
  if (end != std::string::npos && tail[end] == '[') {
    index = tail.substr(end + 1, tail.find(']', end) - end - 1);
  }
  const std::string key = !axis_key.empty() ? axis_key + "." + option : KeyOfOption(option, index);
  if (key.empty()) throw Error(root.file() + ": " + message);
  root.Fail(key, tail);
}

}  // namespace

StageConfig ParseStageConfig(const std::string& text, const std::string& source) {
  const json doc = ParseExternalJson<json>(text, source, "not valid JSON");
  const JsonFields root(doc, source);
  root.RejectUnknown({"can_interface",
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
                      "spindle",
                      "sync_counter"});
  StageConfig c;
  c.source = source;
  hw::TechnosoftStageOptions& o = c.options;
  c.can_interface = root.String("can_interface", c.can_interface);
  if (root.Has("node_ids")) {
    const std::vector<std::int64_t> ids = root.WholeNumbers("node_ids", 3, 1, 127);
    for (std::size_t i = 0; i < 3; ++i) o.node_ids[i] = static_cast<std::uint8_t>(ids[i]);
  }
  // Any finite number here: TechnosoftStageOptions::Validate holds the ranges.
  const FieldRange any = FieldRange::Any();
  auto ms = [&](const char* key, double* seconds) {
    if (root.Has(key)) *seconds = 1e-3 * root.Number(key, any);
  };
  ms("sync_period_ms", &o.sync_period_s);
  ms("heartbeat_period_ms", &o.heartbeat_period_s);
  ms("heartbeat_timeout_ms", &o.heartbeat_timeout_s);
  ms("sdo_timeout_ms", &o.master.sdo_timeout_s);
  ms("state_timeout_ms", &o.state_timeout_s);
  ms("boot_timeout_ms", &o.boot_timeout_s);
  ms("master_heartbeat_period_ms", &o.master_heartbeat_period_s);
  ms("drive_heartbeat_timeout_ms", &o.drive_heartbeat_timeout_s);
  o.master_node_id =
      static_cast<std::uint8_t>(root.WholeNumber("master_node_id", o.master_node_id, 1, 127));
  for (const auto& [key, field] : {std::pair<const char*, std::int16_t*>{
                                       "abort_connection_option", &o.abort_connection_option},
                                   {"quick_stop_option", &o.quick_stop_option},
                                   {"shutdown_option", &o.shutdown_option},
                                   {"disable_operation_option", &o.disable_operation_option},
                                   {"fault_reaction_option", &o.fault_reaction_option}}) {
    *field = static_cast<std::int16_t>(root.WholeNumber(key, *field, -32768, 32767));
  }
  o.quick_stop_decel_mm_per_s2 =
      root.Number("quick_stop_decel_mm_per_s2", o.quick_stop_decel_mm_per_s2, any);
  if (const auto spindle = root.OptionalObject("spindle")) ParseSpindle(*spindle, &o);
  if (const auto sc = root.OptionalObject("sync_counter")) ParseSyncCounter(*sc, &o);
  if (root.Has("bitrate_kbps")) o.bitrate_bps = 1e3 * root.Number("bitrate_kbps", any);
  o.bus_load_limit = root.Number("bus_load_limit", o.bus_load_limit, any);
  o.max_speed_mm_per_s = root.Number("max_speed_mm_per_s", o.max_speed_mm_per_s, any);
  if (root.Has("axes")) ParseAxes(root, &o);
  // The options' own rules (TechnosoftStageOptions::Validate), reported at
  // the JSON key they concern: each axis's scaling first, so that its error
  // names the axis.
  for (std::size_t i = 0; i < o.scaling.size(); ++i) {
    try {
      o.scaling[i].Validate();
    } catch (const atc::Error& e) {
      FailValidate(root, e.what(), "axes[" + std::to_string(i) + "]");
    }
  }
  try {
    o.Validate();
  } catch (const atc::Error& e) {
    FailValidate(root, e.what());
  }
  return c;
}

StageConfig ReadStageConfig(const std::filesystem::path& path) {
  return ParseStageConfig(ReadFileToString(path), path.string());
}

}  // namespace atc::app
