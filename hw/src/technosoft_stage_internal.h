#pragma once
/// @file
/// Helpers shared by the sources of TechnosoftStage (not a public header).

#include <cstdint>

#include "atc/hw/canopen_master.h"
#include "atc/hw/technosoft_stage.h"

namespace atc::hw {

/// 0x60C2 of a SYNC period: period = value * 10^index s, value 1..255, index
/// -6..-3; value 0 when the period cannot be expressed.
void InterpolationPeriod(double period_s, std::uint8_t* value, std::int8_t* index);

/// RPDO2 of the spindle node: the digital outputs 0x60FE:01, acting on receipt.
PdoConfig SpindleOutputPdo();
/// TPDO2 of the spindle node: the read-back object, every refresh_cycles-th SYNC.
PdoConfig SpindleReadbackPdo(const SpindleOutputOptions& spindle);

}  // namespace atc::hw
