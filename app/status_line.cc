#include "status_line.h"

#include <cstdio>

namespace atc::app {

std::string FormatStatusLine(const StatusLineValues& v) {
  char buf[320];
  std::snprintf(buf, sizeof(buf),
                "ticks %8ld | rate %7.1f Hz | worst latency %7.1f us | %s%spower %-3s | safe "
                "state %-16s | telemetry %zu records%s",
                v.ticks, v.rate_hz, v.worst_latency_us, v.bus_load.c_str(),
                v.bus_load.empty() ? "" : " | ", v.powered ? "on" : "off", v.cause.c_str(),
                v.telemetry_records, v.awaiting_acknowledge ? " | acknowledge: a + Enter" : "");
  std::string line = buf;
  if (!v.sam.empty()) {
    line += " | SAM " + (v.sam == "done" ? std::string("done: move on") : v.sam);
  }
  return line;
}

}  // namespace atc::app
