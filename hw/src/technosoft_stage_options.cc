// TechnosoftStageOptions: validation of every field, with the rule it breaks.
#include <algorithm>
#include <cmath>

#include "atc/common/error.h"
#include "atc/hw/technosoft_stage.h"

#include "technosoft_stage_internal.h"

namespace atc::hw {
namespace {

constexpr int kNumAxes = 3;

}  // namespace

void InterpolationPeriod(double period_s, std::uint8_t* value, std::int8_t* index) {
  for (int e = -3; e >= -6; --e) {
    const double v = period_s / std::pow(10.0, e);
    const double r = std::round(v);
    if (std::abs(v - r) < 1e-6 * std::max(1.0, v) && r >= 1.0 && r <= 255.0) {
      *value = static_cast<std::uint8_t>(r);
      *index = static_cast<std::int8_t>(e);
      return;
    }
  }
  *value = 0;
  *index = 0;
}

void TechnosoftStageOptions::Validate() const {
  for (int i = 0; i < kNumAxes; ++i) {
    const int id = node_ids[static_cast<std::size_t>(i)];
    ATC_THROW_UNLESS(id >= 1 && id <= 127, "TechnosoftStageOptions.node_ids["
                                               << i << "] = " << id << ": must be in 1..127");
    for (int j = 0; j < i; ++j) {
      ATC_THROW_UNLESS(id != node_ids[static_cast<std::size_t>(j)],
                       "TechnosoftStageOptions.node_ids: node " << id << " used twice");
    }
    scaling[static_cast<std::size_t>(i)].Validate();
    ATC_THROW_UNLESS(joint_min_mm[i] < joint_max_mm[i],
                     "TechnosoftStageOptions.joint_min_mm["
                         << i << "] = " << joint_min_mm[i]
                         << " must be below joint_max_mm = " << joint_max_mm[i]);
  }
  ATC_THROW_UNLESS(drive_limit_margin_mm >= 0.0, "TechnosoftStageOptions.drive_limit_margin_mm = "
                                                     << drive_limit_margin_mm << ": must be >= 0");
  std::uint8_t v = 0;
  std::int8_t e = 0;
  InterpolationPeriod(sync_period_s, &v, &e);
  ATC_THROW_UNLESS(v != 0, "TechnosoftStageOptions.sync_period_s = "
                               << sync_period_s
                               << ": must be 1..255 units of 1 ms, 100 us, 10 us or 1 us (0x60C2)");
  ATC_THROW_UNLESS(
      sync_period_s >= 2.5e-4 && sync_period_s <= 0.1,
      "TechnosoftStageOptions.sync_period_s = " << sync_period_s << ": must be in [0.25, 100] ms");
  ATC_THROW_UNLESS(max_speed_mm_per_s > 0.0 && max_speed_mm_per_s <= kStageMaxSpeedMmPerS,
                   "TechnosoftStageOptions.max_speed_mm_per_s = "
                       << max_speed_mm_per_s << ": must be in (0, " << kStageMaxSpeedMmPerS
                       << "] (11.7 rev/s x 75 mm)");
  ATC_THROW_UNLESS(heartbeat_period_s >= 0.001 && heartbeat_period_s <= 65.535,
                   "TechnosoftStageOptions.heartbeat_period_s = "
                       << heartbeat_period_s << ": must be in [1 ms, 65.535 s]");
  ATC_THROW_UNLESS(heartbeat_timeout_s > heartbeat_period_s,
                   "TechnosoftStageOptions.heartbeat_timeout_s = "
                       << heartbeat_timeout_s
                       << ": must exceed heartbeat_period_s = " << heartbeat_period_s);
  ATC_THROW_UNLESS(state_timeout_s > 0.0, "TechnosoftStageOptions.state_timeout_s = "
                                              << state_timeout_s << ": must be > 0");
  ATC_THROW_UNLESS(boot_timeout_s > 0.0,
                   "TechnosoftStageOptions.boot_timeout_s = " << boot_timeout_s << ": must be > 0");
  ATC_THROW_UNLESS(feedback_timeout_s > 0.0, "TechnosoftStageOptions.feedback_timeout_s = "
                                                 << feedback_timeout_s << ": must be > 0");
  ATC_THROW_UNLESS(max_missed_feedback >= 1, "TechnosoftStageOptions.max_missed_feedback = "
                                                 << max_missed_feedback << ": must be >= 1");
  ATC_THROW_UNLESS(
      sync_counter_overflow == 0 || (sync_counter_overflow >= 2 && sync_counter_overflow <= 240),
      "TechnosoftStageOptions.sync_counter_overflow = "
          << sync_counter_overflow << ": must be 0 (no counter) or 2..240 (0x1019)");
  ATC_THROW_UNLESS(sync_echo_cycles == 0 || (sync_echo_cycles >= 1 && sync_echo_cycles <= 240),
                   "TechnosoftStageOptions.sync_echo_cycles = "
                       << sync_echo_cycles << ": must be 0 (no echo) or 1..240");
  ATC_THROW_UNLESS(sync_echo_cycles == 0 || sync_counter_overflow > 0,
                   "TechnosoftStageOptions.sync_echo_cycles = "
                       << sync_echo_cycles
                       << ": the echo needs the SYNC counter (sync_counter_overflow > 0)");
  ATC_THROW_UNLESS(
      sync_echo_cycles == 0 || (sync_echo_index >= 0x2000 && sync_echo_index <= 0x5FFF),
      "TechnosoftStageOptions.sync_echo_index = 0x"
          << std::hex << sync_echo_index << std::dec
          << ": must be a manufacturer-specific object (0x2000..0x5FFF)");
  // A lag is measured modulo the counter's period: it must stay well inside it.
  ATC_THROW_UNLESS(
      max_feedback_lag_syncs >= 1 &&
          (sync_counter_overflow == 0 || 2 * max_feedback_lag_syncs < sync_counter_overflow),
      "TechnosoftStageOptions.max_feedback_lag_syncs = "
          << max_feedback_lag_syncs << ": must be >= 1 and below half of sync_counter_overflow");
  ATC_THROW_UNLESS(
      bus_load_limit > 0.0 && bus_load_limit <= 1.0,
      "TechnosoftStageOptions.bus_load_limit = " << bus_load_limit << ": must be in (0, 1]");
  ValidateSupervision();
  master.Validate();
}

void TechnosoftStageOptions::ValidateSupervision() const {
  ATC_THROW_UNLESS(
      master_node_id >= 1 && master_node_id <= 127,
      "TechnosoftStageOptions.master_node_id = " << int{master_node_id} << ": must be in 1..127");
  for (std::uint8_t id : node_ids) {
    ATC_THROW_UNLESS(id != master_node_id, "TechnosoftStageOptions.master_node_id = "
                                               << int{master_node_id} << ": used by a drive");
  }
  ATC_THROW_UNLESS(master_heartbeat_period_s >= 0.001 && master_heartbeat_period_s <= 1.0,
                   "TechnosoftStageOptions.master_heartbeat_period_s = "
                       << master_heartbeat_period_s << ": must be in [1 ms, 1 s]");
  // CiA 301: the consumer time must leave room for a late heartbeat.
  ATC_THROW_UNLESS(drive_heartbeat_timeout_s >= 2.0 * master_heartbeat_period_s &&
                       drive_heartbeat_timeout_s <= 65.535,
                   "TechnosoftStageOptions.drive_heartbeat_timeout_s = "
                       << drive_heartbeat_timeout_s
                       << ": must be in [2 x master_heartbeat_period_s = "
                       << 2.0 * master_heartbeat_period_s << " s, 65.535 s]");
  ATC_THROW_UNLESS(abort_connection_option >= 1 && abort_connection_option <= 3,
                   "TechnosoftStageOptions.abort_connection_option = "
                       << abort_connection_option
                       << ": must be 1 (fault), 2 (disable voltage) or 3 (quick stop); 0 would "
                          "leave the drives enabled when the master is lost");
  ATC_THROW_UNLESS(quick_stop_option >= 1 && quick_stop_option <= 8,
                   "TechnosoftStageOptions.quick_stop_option = " << quick_stop_option
                                                                 << ": must be in 1..8 (0x605A)");
  ATC_THROW_UNLESS(shutdown_option == 0 || shutdown_option == 1,
                   "TechnosoftStageOptions.shutdown_option = " << shutdown_option
                                                               << ": must be 0 or 1 (0x605B)");
  ATC_THROW_UNLESS(disable_operation_option == 0 || disable_operation_option == 1,
                   "TechnosoftStageOptions.disable_operation_option = "
                       << disable_operation_option << ": must be 0 or 1 (0x605C)");
  ATC_THROW_UNLESS(fault_reaction_option >= 0 && fault_reaction_option <= 2,
                   "TechnosoftStageOptions.fault_reaction_option = "
                       << fault_reaction_option << ": must be in 0..2 (0x605E)");
  ATC_THROW_UNLESS(quick_stop_decel_mm_per_s2 > 0.0 && quick_stop_decel_mm_per_s2 <= 1.0e6,
                   "TechnosoftStageOptions.quick_stop_decel_mm_per_s2 = "
                       << quick_stop_decel_mm_per_s2 << ": must be in (0, 1e6]");
  if (spindle.enabled) {
    bool known = false;
    for (std::uint8_t id : node_ids) known = known || id == spindle.node;
    ATC_THROW_UNLESS(known, "TechnosoftStageOptions.spindle.node = "
                                << int{spindle.node} << ": must be one of the axes' node ids");
    ATC_THROW_UNLESS(
        spindle.bit >= 0 && spindle.bit <= 31,
        "TechnosoftStageOptions.spindle.bit = " << spindle.bit << ": must be in 0..31");
    // The read-back TPDO answers every refresh_cycles-th SYNC (transmission type 1..240).
    ATC_THROW_UNLESS(spindle.refresh_cycles >= 1 && spindle.refresh_cycles <= 240,
                     "TechnosoftStageOptions.spindle.refresh_cycles = " << spindle.refresh_cycles
                                                                        << ": must be in 1..240");
    ATC_THROW_UNLESS(spindle.readback_bit >= 0 && spindle.readback_bit <= 31,
                     "TechnosoftStageOptions.spindle.readback_bit = " << spindle.readback_bit
                                                                      << ": must be in 0..31");
    ATC_THROW_UNLESS(spindle.readback != SpindleOutputOptions::Readback::kOutputObject ||
                         spindle.readback_bit == spindle.bit,
                     "TechnosoftStageOptions.spindle.readback_bit = "
                         << spindle.readback_bit << ": must equal spindle.bit = " << spindle.bit
                         << " when reading back the output object 0x60FE:01");
    // A healthy read-back lags the output by up to refresh_cycles + 1 periods.
    const double lag_s = (spindle.refresh_cycles + 1) * sync_period_s;
    ATC_THROW_UNLESS(spindle.mismatch_timeout_s >= 2.0 * lag_s && spindle.mismatch_timeout_s <= 1.0,
                     "TechnosoftStageOptions.spindle.mismatch_timeout_s = "
                         << spindle.mismatch_timeout_s << ": must be in [2 x (refresh_cycles + 1) "
                         << "x sync_period_s = " << 2.0 * lag_s << " s, 1 s]");
  }
}

}  // namespace atc::hw
