#include "atc/pipeline/hardware.h"

#include <cstdio>
#include <utility>

namespace atc::pipeline {

std::string MotorFaultNames(std::uint32_t faults) {
  // One entry per MotorFault bit (hardware.h), in bit order.
  static constexpr std::pair<std::uint32_t, const char*> kNames[] = {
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
  if (faults == kFaultNone) return "none";
  std::string out;
  std::uint32_t known = 0;
  for (const auto& [bit, name] : kNames) {
    known |= bit;
    if ((faults & bit) == 0) continue;
    if (!out.empty()) out += ", ";
    out += name;
  }
  if ((faults & ~known) != 0) {
    char hex[24];
    std::snprintf(hex, sizeof(hex), "bits 0x%x", static_cast<unsigned>(faults & ~known));
    if (!out.empty()) out += ", ";
    out += hex;
  }
  return out;
}

}  // namespace atc::pipeline
