#pragma once
/// @file
/// Object dictionary entries of the simulated DS402 drive (private to atc_hw):
/// value types, their little-endian encoding, and the value ranges the drive
/// accepts for its application objects.

#include <cstdint>
#include <string>

#include "atc/hw/canopen_codec.h"

namespace atc::hw::sim {

enum class OdType : std::uint8_t { kU8, kI8, kU16, kI16, kU32, kI32, kString };

inline int TypeSize(OdType t) {
  switch (t) {
    case OdType::kU8:
    case OdType::kI8:
      return 1;
    case OdType::kU16:
    case OdType::kI16:
      return 2;
    case OdType::kU32:
    case OdType::kI32:
      return 4;
    case OdType::kString:
      return 0;
  }
  return 0;
}

inline std::int64_t DecodeValue(OdType t, const std::uint8_t* d) {
  switch (t) {
    case OdType::kU8:
      return d[0];
    case OdType::kI8:
      return static_cast<std::int8_t>(d[0]);
    case OdType::kU16:
      return canopen::GetU16(d);
    case OdType::kI16:
      return static_cast<std::int16_t>(canopen::GetU16(d));
    case OdType::kU32:
      return canopen::GetU32(d);
    case OdType::kI32:
      return static_cast<std::int32_t>(canopen::GetU32(d));
    case OdType::kString:
      return 0;
  }
  return 0;
}

inline void EncodeValue(std::int64_t v, int size, std::uint8_t* d) {
  const auto u = static_cast<std::uint64_t>(v);
  for (int i = 0; i < size; ++i) d[i] = static_cast<std::uint8_t>(u >> (8 * i));
}

struct OdEntry {
  OdType type{OdType::kU8};
  bool writable{false};
  bool readable{true};
  bool mappable{false};
  std::int64_t value{0};
  std::string text;
};

constexpr std::uint32_t Key(std::uint16_t index, std::uint8_t sub) {
  return (static_cast<std::uint32_t>(index) << 8) | sub;
}

/// 0 when `v` is a value the drive accepts for index:sub, otherwise the SDO
/// abort code (modes of operation, interpolation period, stop objects).
std::uint32_t ValueRangeAbort(std::uint16_t index, std::uint8_t sub, std::int64_t v) noexcept;

}  // namespace atc::hw::sim
