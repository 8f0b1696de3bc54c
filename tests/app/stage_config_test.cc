// The stage config keys of the drives' supervision, the stop behaviour and the spindle output.
#include "stage_config.h"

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
}

TEST(StageConfigSupervision, DefaultsHaveNoSpindleOutput) {
  const StageConfig c = ParseStageConfig("{}", "stage.json");
  EXPECT_FALSE(c.options.spindle.enabled);
  EXPECT_DOUBLE_EQ(c.options.drive_heartbeat_timeout_s, 0.1);
}

TEST(StageConfigSupervision, BadValuesNameTheKey) {
  EXPECT_NE(ErrorOf(R"({"spindle": {"node": 1, "output": "relay"}})")
                .find("stage.json: spindle.output = \"relay\": the only backend is "
                      "\"digital_output_0x60FE\""),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"spindle": {"output": "digital_output_0x60FE"}})")
                .find("spindle: needs \"node\" and \"output\""),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"spindle": {"node": 9, "output": "digital_output_0x60FE"}})")
                .find("spindle.node = 9: must be one of the axes' node ids"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"spindle": {"node": 1, "output": "digital_output_0x60FE", "bit": 40}})")
                .find("spindle.bit = 40: must be an integer in 0..31"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"spindle": {"node": 1, "output": "digital_output_0x60FE", "pin": 4}})")
                .find("spindle: unknown key 'pin'"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"abort_connection_option": 0})").find("abort_connection_option = 0"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"abort_connection_option": 2.5})")
                .find("abort_connection_option = 2.5: must be an integer"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"master_node_id": 2})").find("master_node_id = 2: used by a drive"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf(R"({"drive_heartbeat_timeout_ms": 30})")
          .find("drive_heartbeat_timeout_s = 0.03: must be in [2 x master_heartbeat_period_s"),
      std::string::npos);
}

}  // namespace
}  // namespace atc::app
