// pipeline::MotorFaultNames (pipeline/hardware.h): every MotorFault bit has a
// name of its own, bits without one are shown in hex, and several bits are
// listed in bit order.
#include <cstdint>
#include <cstdio>
#include <set>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "atc/pipeline/hardware.h"

namespace atc::pipeline {
namespace {

// The MotorFault enumerators as hardware.h defines them, with the words the
// operator reads (written out here, independently of the function's table).
const std::pair<std::uint32_t, std::string> kDefined[] = {
    {kFaultOverCurrent, "over-current"},
    {kFaultVoltage, "voltage"},
    {kFaultTemperature, "temperature"},
    {kFaultLimitSwitch, "limit switch"},
    {kFaultFollowingError, "following error"},
    {kFaultI2t, "I2t"},
    {kFaultCommunication, "communication"},
    {kFaultHeartbeatLost, "heartbeat lost"},
    {kFaultBusOff, "bus off"},
    {kFaultDriveState, "drive state"},
    {kFaultSoftwareLimit, "software limit"},
    {kFaultSpindle, "spindle output"},
    {kFaultOther, "other"},
};

// All 32 bits, one at a time: a defined bit gets its name (and no two the
// same), any other bit its value in hex.
TEST(MotorFaultNames, EveryDefinedBitHasANameAndOtherBitsAreShownInHex) {
  std::set<std::string> names;
  for (int i = 0; i < 32; ++i) {
    const std::uint32_t bit = 1u << i;
    const std::string name = MotorFaultNames(bit);
    std::string expected;
    for (const auto& [b, n] : kDefined) {
      if (b == bit) expected = n;
    }
    if (expected.empty()) {
      char hex[16];
      std::snprintf(hex, sizeof(hex), "bits 0x%x", static_cast<unsigned>(bit));
      expected = hex;
    } else {
      EXPECT_TRUE(names.insert(name).second) << "bit " << i << " shares its name " << name;
    }
    EXPECT_EQ(name, expected) << "bit " << i;
  }
  EXPECT_EQ(names.size(), std::size(kDefined));
}

TEST(MotorFaultNames, SeveralBitsAreListedInBitOrderWithTheUnknownOnesLast) {
  EXPECT_EQ(MotorFaultNames(kFaultNone), "none");
  EXPECT_EQ(MotorFaultNames(kFaultBusOff | kFaultOverCurrent), "over-current, bus off");
  EXPECT_EQ(MotorFaultNames(kFaultOther | (1u << 12) | (1u << 20) | kFaultLimitSwitch),
            "limit switch, other, bits 0x101000");
  EXPECT_EQ(MotorFaultNames(0x7FFFF000u), "bits 0x7ffff000");
}

}  // namespace
}  // namespace atc::pipeline
