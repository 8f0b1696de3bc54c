#pragma once
/// @file
/// Helpers shared by the sources of TechnosoftStage (not a public header).

#include <cstdint>

namespace atc::hw {

/// 0x60C2 of a SYNC period: period = value * 10^index s, value 1..255, index
/// -6..-3; value 0 when the period cannot be expressed.
void InterpolationPeriod(double period_s, std::uint8_t* value, std::int8_t* index);

}  // namespace atc::hw
