// The stage config keys of the drives' supervision, the stop behaviour and the spindle output.
#include "stage_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/error_of.h"

namespace atc::app {
namespace {

std::string ErrorOf(const std::string& text) {
  return ::atc::testing::ErrorOf([&] { ParseStageConfig(text, "stage.json"); });
}

TEST(StageConfigSupervision, ShippedExampleParses) {
  const StageConfig c = ReadStageConfig("datasets/hw/stage/table-top.json");
  const hw::TechnosoftStageOptions& o = c.options;
  EXPECT_EQ(o.master_node_id, 127);
  EXPECT_DOUBLE_EQ(o.master_heartbeat_period_s, 0.02);
  EXPECT_DOUBLE_EQ(o.drive_heartbeat_timeout_s, 0.1);
  EXPECT_EQ(o.abort_connection_option, 3);
  EXPECT_EQ(o.quick_stop_option, 2);
  EXPECT_EQ(o.shutdown_option, 0);
  EXPECT_EQ(o.disable_operation_option, 1);
  EXPECT_EQ(o.fault_reaction_option, 2);
  EXPECT_DOUBLE_EQ(o.quick_stop_decel_mm_per_s2, 20000.0);
  EXPECT_TRUE(o.spindle.enabled);
  EXPECT_EQ(o.spindle.node, 1);
  EXPECT_EQ(o.spindle.bit, 16);
  EXPECT_EQ(o.spindle.refresh_cycles, 10);
  EXPECT_EQ(o.spindle.readback, hw::SpindleOutputOptions::Readback::kOutputObject);
  EXPECT_EQ(o.spindle.readback_bit, 16);
  EXPECT_DOUBLE_EQ(o.spindle.mismatch_timeout_s, 0.05);
}

TEST(StageConfigSupervision, SpindleReadBackFromAWiredInput) {
  const StageConfig c = ParseStageConfig(
      R"({"spindle": {"node": 2, "output": "digital_output_0x60FE", "bit": 17,
                      "readback": "digital_input_0x60FD", "readback_bit": 21,
                      "mismatch_timeout_ms": 80}})",
      "stage.json");
  EXPECT_EQ(c.options.spindle.readback, hw::SpindleOutputOptions::Readback::kDigitalInput);
  EXPECT_EQ(c.options.spindle.readback_bit, 21);
  EXPECT_DOUBLE_EQ(c.options.spindle.mismatch_timeout_s, 0.08);
}

// A drive without the SYNC counter echo object runs with the echo off; the
// options' cross-check (the echo needs the counter) is reported at its key.
TEST(StageConfigSupervision, SyncCounterAndItsEcho) {
  const StageConfig c = ParseStageConfig(
      R"({"sync_counter": {"overflow": 100, "echo_cycles": 0, "echo_index": 12032,
                           "max_feedback_lag_syncs": 2}})",
      "stage.json");
  EXPECT_EQ(c.options.sync_counter_overflow, 100);
  EXPECT_EQ(c.options.sync_echo_cycles, 0);
  EXPECT_EQ(c.options.sync_echo_index, 0x2F00);
  EXPECT_EQ(c.options.max_feedback_lag_syncs, 2);
  const StageConfig d = ParseStageConfig("{}", "stage.json");
  EXPECT_EQ(d.options.sync_echo_cycles, hw::TechnosoftStageOptions{}.sync_echo_cycles);
  EXPECT_EQ(ErrorOf(R"({"sync_counter": {"overflow": 0}})"),
            "stage.json: field 'sync_counter.echo_cycles': sync_echo_cycles = 20: the echo needs "
            "the SYNC counter (sync_counter_overflow > 0)");
  EXPECT_EQ(ErrorOf(R"({"sync_counter": {"echo_cycles": 300}})"),
            "stage.json: field 'sync_counter.echo_cycles': expected an integer in [0, 240], got "
            "300");
  EXPECT_EQ(ErrorOf(R"({"sync_counter": {"echo": 1}})").rfind("stage.json: ", 0), 0u);
}

TEST(StageConfigSupervision, DefaultsHaveNoSpindleOutput) {
  const StageConfig c = ParseStageConfig("{}", "stage.json");
  EXPECT_FALSE(c.options.spindle.enabled);
  EXPECT_DOUBLE_EQ(c.options.drive_heartbeat_timeout_s, 0.1);
}

// The file's own fields are read by JsonFields (file, field path, expected
// type or range); the options' cross-checks (Validate) are reported at the
// JSON key they concern, with the option's rule.
TEST(StageConfigSupervision, BadValuesNameTheKey) {
  EXPECT_EQ(ErrorOf(R"({"spindle": {"node": 1, "output": "relay"}})"),
            "stage.json: field 'spindle.output': expected one of: digital_output_0x60FE, got "
            "'relay'");
  EXPECT_EQ(ErrorOf(R"({"spindle": {"output": "digital_output_0x60FE"}})"),
            "stage.json: missing field 'spindle.node'");
  EXPECT_EQ(
      ErrorOf(R"({"spindle": {"node": 9, "output": "digital_output_0x60FE"}})"),
      "stage.json: field 'spindle.node': spindle.node = 9: must be one of the axes' node ids");
  EXPECT_EQ(ErrorOf(R"({"spindle": {"node": 1, "output": "digital_output_0x60FE", "bit": 40}})"),
            "stage.json: field 'spindle.bit': expected an integer in [0, 31], got 40");
  EXPECT_EQ(ErrorOf(R"({"spindle": {"node": 1, "output": "digital_output_0x60FE", "pin": 4}})"),
            "stage.json: unknown field 'spindle.pin' (expected one of: node, output, bit, "
            "refresh_cycles, readback, readback_bit, mismatch_timeout_ms)");
  EXPECT_EQ(ErrorOf(R"({"spindle": {"node": 1, "output": "digital_output_0x60FE",
                                     "readback": "relay"}})"),
            "stage.json: field 'spindle.readback': expected one of: digital_output_0x60FE, "
            "digital_input_0x60FD, got 'relay'");
  EXPECT_NE(ErrorOf(R"({"spindle": {"node": 1, "output": "digital_output_0x60FE",
                                     "mismatch_timeout_ms": 10}})")
                .find("spindle.mismatch_timeout_s = 0.01: must be in [2 x (refresh_cycles + 1)"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"spindle": {"node": 1, "output": "digital_output_0x60FE",
                                     "readback_bit": 3}})")
                .find("spindle.readback_bit = 3: must equal spindle.bit = 16"),
            std::string::npos);
  EXPECT_THAT(ErrorOf(R"({"abort_connection_option": 0})"),
              ::testing::StartsWith("stage.json: field 'abort_connection_option': "
                                    "abort_connection_option = 0: must be 1 (fault)"));
  EXPECT_EQ(ErrorOf(R"({"abort_connection_option": 2.5})"),
            "stage.json: field 'abort_connection_option': expected an integer in [-32768, 32767], "
            "got 2.5");
  EXPECT_EQ(ErrorOf(R"({"master_node_id": 2})"),
            "stage.json: field 'master_node_id': master_node_id = 2: used by a drive");
  EXPECT_THAT(ErrorOf(R"({"drive_heartbeat_timeout_ms": 30})"),
              ::testing::StartsWith("stage.json: field 'drive_heartbeat_timeout_ms': "
                                    "drive_heartbeat_timeout_s = 0.03: must be in [2 x "
                                    "master_heartbeat_period_s"));
}

TEST(StageConfigFields, TypesAndShapesNameTheField) {
  EXPECT_EQ(ErrorOf(R"({"node_ids": [1, 2, 200]})"),
            "stage.json: field 'node_ids[2]': expected an integer in [1, 127], got 200");
  EXPECT_EQ(ErrorOf(R"({"node_ids": [1, 2]})"),
            "stage.json: field 'node_ids': expected an array of 3 integers, got an array of 2");
  EXPECT_EQ(ErrorOf(R"({"sync_period_ms": "1"})"),
            "stage.json: field 'sync_period_ms': expected a finite number, got '1'");
  EXPECT_EQ(ErrorOf(R"({"axes": [{}, {}]})"),
            "stage.json: field 'axes': expected an array of 3 axis objects, got an array of 2");
  EXPECT_EQ(ErrorOf(R"({"axes": [{}, {"reverse": 1}, {}]})"),
            "stage.json: field 'axes[1].reverse': expected true or false, got 1");
  EXPECT_EQ(ErrorOf(R"({"can_interface": 0})"),
            "stage.json: field 'can_interface': expected a string, got 0");
  EXPECT_EQ(ErrorOf("[]"), "stage.json: expected a JSON object at the top level, found an array");
  EXPECT_THAT(ErrorOf(R"({"sync_period": 1})"),
              ::testing::EndsWith("; did you mean 'sync_period_ms'?)"));
}

// Every rule of TechnosoftStageOptions::Validate (and of the AxisScaling and
// CanopenMasterOptions it checks) that a key of the file can break names
// that key, in the file's units.
TEST(StageConfigFields, OptionRulesNameTheJsonKey) {
  const std::pair<const char*, const char*> cases[] = {
      {R"({"sync_period_ms": 200})", "sync_period_ms"},
      {R"({"sync_period_ms": 0.0005})", "sync_period_ms"},
      {R"({"heartbeat_period_ms": 0.5})", "heartbeat_period_ms"},
      {R"({"heartbeat_timeout_ms": 50})", "heartbeat_timeout_ms"},
      {R"({"state_timeout_ms": 0})", "state_timeout_ms"},
      {R"({"boot_timeout_ms": -1})", "boot_timeout_ms"},
      {R"({"sdo_timeout_ms": 0})", "sdo_timeout_ms"},
      {R"({"bus_load_limit": 1.5})", "bus_load_limit"},
      {R"({"max_speed_mm_per_s": 0})", "max_speed_mm_per_s"},
      {R"({"master_heartbeat_period_ms": 2000})", "master_heartbeat_period_ms"},
      {R"({"quick_stop_option": 9})", "quick_stop_option"},
      {R"({"shutdown_option": 2})", "shutdown_option"},
      {R"({"disable_operation_option": 2})", "disable_operation_option"},
      {R"({"fault_reaction_option": 3})", "fault_reaction_option"},
      {R"({"quick_stop_decel_mm_per_s2": 0})", "quick_stop_decel_mm_per_s2"},
      {R"({"node_ids": [1, 1, 3]})", "node_ids"},
      {R"({"axes": [{}, {"pitch_mm_per_rev": 0}, {}]})", "axes[1].pitch_mm_per_rev"},
      {R"({"axes": [{}, {}, {"counts_per_rev": 0.5}]})", "axes[2].counts_per_rev"},
      {R"({"axes": [{"min_mm": 5, "max_mm": 1}, {}, {}]})", "axes[0].min_mm"},
  };
  for (const auto& [text, key] : cases) {
    EXPECT_THAT(ErrorOf(text),
                ::testing::StartsWith(std::string("stage.json: field '") + key + "': "))
        << text;
  }
  // The value is shown in the option's units, with its rule.
  EXPECT_EQ(ErrorOf(R"({"sync_period_ms": 200})"),
            "stage.json: field 'sync_period_ms': sync_period_s = 0.2: must be in [0.25, 100] ms");
  EXPECT_EQ(ErrorOf(R"({"axes": [{}, {"pitch_mm_per_rev": 0}, {}]})"),
            "stage.json: field 'axes[1].pitch_mm_per_rev': pitch_mm_per_rev = 0: must be > 0");
}

// Whole numbers written as 2.0 have always been accepted where an integer is
// meant; they still are.
TEST(StageConfigFields, WholeNumbersMayBeWrittenWithAFraction) {
  const StageConfig c = ParseStageConfig(
      R"({"node_ids": [4.0, 5, 6], "master_node_id": 100.0, "quick_stop_option": 6.0,
          "spindle": {"node": 5.0, "output": "digital_output_0x60FE", "bit": 17.0}})",
      "stage.json");
  EXPECT_EQ(c.options.node_ids[0], 4);
  EXPECT_EQ(c.options.master_node_id, 100);
  EXPECT_EQ(c.options.quick_stop_option, 6);
  EXPECT_EQ(c.options.spindle.node, 5);
  EXPECT_EQ(c.options.spindle.bit, 17);
}

}  // namespace
}  // namespace atc::app
