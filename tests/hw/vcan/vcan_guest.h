#pragma once
/// @file
/// What the files of the guest program (vcan_guest_main.cc) share: the
/// SocketCAN endpoints on vcan0 and the cases kept in files of their own.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "atc/hw/can_transport.h"

namespace atc::hw::vcan {

inline constexpr const char* kIface = "vcan0";

/// A SocketCAN endpoint on vcan0 with `filters` (none: every frame).
std::unique_ptr<CanTransport> Open(std::vector<CanFilter> filters = {}, bool errors = true);

/// Filters of a drive: its own COB-IDs (yarp-devices style mask), NMT, SYNC
/// and the master's heartbeat (the drives supervise it, 0x1016).
std::vector<CanFilter> NodeFilters(std::uint8_t node);

/// Case atc_run_killed (vcan_guest_atc_run.cc): kill -9 of a real `atc run`
/// while its drives (simulated in this process) are enabled with the spindle
/// on. Returns the case's detail ("FAIL: ..." or "SKIP: ..." when so).
std::string AtcRunKilled();

}  // namespace atc::hw::vcan
