#include "status_line.h"

#include <cstdio>

#include "atc/pipeline/hardware.h"

namespace atc::app {

std::string FormatStatusLine(const StatusLineValues& v) {
  char buf[320];
  std::snprintf(buf, sizeof(buf),
                "ticks %8ld | rate %7.1f Hz | worst latency %7.1f us | %s%spower %-3s | safe "
                "state %-16s | telemetry %zu records",
                v.ticks, v.rate_hz, v.worst_latency_us, v.bus_load.c_str(),
                v.bus_load.empty() ? "" : " | ", v.powered ? "on" : "off", v.cause.c_str(),
                v.telemetry_records);
  std::string line = buf;
  if (v.awaiting_acknowledge) {
    if (!v.fault.empty()) line += " | fault: " + v.fault;
    line += " | acknowledge: a + Enter";
  }
  if (!v.sam.empty()) {
    line += " | SAM " + (v.sam == "done" ? std::string("done: move on") : v.sam);
  }
  return line;
}

std::string DescribeMotorFault(std::uint32_t faults, const char* reason) {
  const bool has_reason = reason != nullptr && *reason != '\0';
  if (faults == pipeline::kFaultNone) return has_reason ? reason : "";
  std::string out = pipeline::MotorFaultNames(faults);
  if (has_reason) out += std::string(" (") + reason + ")";
  return out;
}

}  // namespace atc::app
