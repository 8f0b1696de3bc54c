#pragma once
/// @file
/// Test helpers for a simulated drive run in cyclic synchronous position mode
/// straight through a CanopenMaster (no stage): its PDO mapping and one cycle.

#include <cstdint>

#include "atc/hw/can_transport.h"
#include "atc/hw/canopen_codec.h"
#include "atc/hw/canopen_master.h"

namespace atc::hw::testing {

/// Maps RPDO1 = controlword + target position and TPDO1 = statusword +
/// position (both on every SYNC), disables TPDO2 and selects CSP (0x6060 = 8).
inline void MapCspPdos(CanopenMaster& master, std::uint8_t node) {
  master.ConfigurePdo(node,
                      PdoConfig{true, 1, true, 0, 1, 0, 0, 0, {{0x6040, 0, 16}, {0x607A, 0, 32}}});
  master.ConfigurePdo(node,
                      PdoConfig{false, 1, true, 0, 1, 0, 0, 0, {{0x6041, 0, 16}, {0x6064, 0, 32}}});
  PdoConfig off;
  off.number = 2;
  off.enabled = false;
  master.ConfigurePdo(node, off);
  master.WriteI8(node, 0x6060, 0, 8);
}

/// One CSP cycle: RPDO1 (cw, target), SYNC, then polls (bounded, ~2 s) until
/// the node's TPDO1 answers. False if no new TPDO1 arrived.
inline bool CspCycle(CanopenMaster& master, CanTransport& endpoint, std::uint8_t node,
                     std::uint16_t cw, std::int32_t target) {
  std::uint8_t d[6];
  canopen::PutU16(d, cw);
  canopen::PutU32(&d[2], static_cast<std::uint32_t>(target));
  const std::uint64_t before = master.node(node).tpdo[0].count;
  master.SendPdo(canopen::RpdoCobId(1, node), d, 6);
  master.SendSync();
  for (int i = 0; i < 1000 && master.node(node).tpdo[0].count == before; ++i) {
    endpoint.WaitReadable(0.002);
    master.Poll();
  }
  return master.node(node).tpdo[0].count > before;
}

}  // namespace atc::hw::testing
