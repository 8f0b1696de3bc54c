#pragma once
// The live status line of `atc run`: every value with its label, so that the
// columns read without the README.

#include <cstddef>
#include <cstdint>
#include <string>

namespace atc::app {

/// What the status line shows.
struct StatusLineValues {
  long ticks{0};
  double rate_hz{0};
  double worst_latency_us{0};
  std::string bus_load{};  ///< "bus 3.1 %", or empty without a CAN bus.
  bool powered{false};     ///< Safe-state cause "none": the spindle may run.
  std::string cause{};     ///< pipeline::ToString(SafeCause).
  std::size_t telemetry_records{0};
  bool awaiting_acknowledge{false};  ///< A latched fault waits for the operator (a + Enter).
  std::string sam{};                 ///< pipeline::ToString(SamState) in mode SAM, empty otherwise.
  /// What latched, in words (DescribeMotorFault); shown while awaiting the
  /// acknowledge, empty when the cause says it all (e.g. deadline_miss).
  std::string fault{};
};

/// "ticks 1234 | rate 1000.0 Hz | worst latency 12.3 us | bus 3.1 % | power on |
/// safe state none | telemetry 1234 records", fixed widths so it redraws in
/// place; a latched fault adds " | fault: over-current (drive EMCY)" (when
/// `fault` is given) and " | acknowledge: a + Enter"; in mode SAM
/// " | SAM milling" (or following, planning), and " | SAM done: move on" once
/// nothing reachable is left where the device is held.
std::string FormatStatusLine(const StatusLineValues& v);

/// A motor fault in words: the names of its MotorFault bits
/// (pipeline::MotorFaultNames) and the backend's reason in parentheses,
/// "over-current (drive EMCY)"; either part alone when the other is missing,
/// "" when both are (kFaultNone and a null or empty reason).
std::string DescribeMotorFault(std::uint32_t faults, const char* reason);

}  // namespace atc::app
