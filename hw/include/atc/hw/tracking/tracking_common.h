#pragma once
/// @file
/// Clocks and small helpers shared by the tracker sources.

#include <string_view>

#include "atc/pipeline/hardware.h"
#include "atc/pipeline/loop_runner.h"

namespace atc::hw {

/// CLOCK_MONOTONIC in seconds, the loop clock of the pipeline (core's, one
/// definition for both modules). Every TrackedPose::stamp_s a hardware source
/// produces is on this clock unless the source is given another one.
using pipeline::MonotonicSeconds;

/// CLOCK_REALTIME in seconds since 1970 UTC: the clock OpenIGTLink time stamps
/// are expressed in (comparable with a sender's stamps only when both hosts
/// are synchronised, e.g. by NTP/PTP, or are the same host).
double RealtimeSeconds() noexcept;

/// "device", "bone" or "pointer".
std::string_view TrackedBodyName(pipeline::TrackedBody body) noexcept;

/// True when `body` is one of the kNumTrackedBodies enumerators.
constexpr bool IsValidTrackedBody(pipeline::TrackedBody body) noexcept {
  return static_cast<unsigned>(body) < static_cast<unsigned>(pipeline::kNumTrackedBodies);
}

}  // namespace atc::hw
