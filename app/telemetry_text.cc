#include "telemetry_text.h"

#include <algorithm>
#include <cstdio>
#include <map>

#include "atc/common/csv.h"
#include "atc/common/file_io.h"
#include "atc/control/modes.h"
#include "atc/control/position_controller.h"
#include "atc/pipeline/atc_pipeline.h"

namespace atc::app {
namespace {

std::string Unknown(unsigned code) { return "unknown(" + std::to_string(code) + ")"; }

std::string Line(const char* fmt, auto... values) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), fmt, values...);
  return buf;
}

}  // namespace

std::string ModeName(unsigned code) {
  if (code > static_cast<unsigned>(control::Mode::kSam)) return Unknown(code);
  return std::string(control::ToString(static_cast<control::Mode>(code)));
}

std::string ControlStatusName(unsigned code) {
  if (code > static_cast<unsigned>(control::ControlStatus::kInvalidInput)) return Unknown(code);
  return control::ToString(static_cast<control::ControlStatus>(code));
}

std::string SafeCauseName(unsigned code) {
  if (code >= static_cast<unsigned>(pipeline::kNumSafeCauses)) return Unknown(code);
  return pipeline::ToString(static_cast<pipeline::SafeCause>(code));
}

void WriteNamedTelemetryCsv(const std::vector<pipeline::TelemetryRecord>& records,
                            const std::filesystem::path& path) {
  std::string out = pipeline::TelemetryFieldList();
  out += ",t_run_s,mode_name,bc_status_name,safe_cause_name\n";
  const double t0 = records.empty() ? 0 : records.front().t_s;
  for (const auto& r : records) {
    // The columns of the telemetry format as core writes them; only the
    // named ones after them are this file's.
    pipeline::AppendTelemetryRow(r, &out);
    out += ',';
    // Differences of the clock's seconds: 12 digits keep microseconds.
    out += FormatDouble(r.t_s - t0, 12) + ',' + ModeName(r.mode) + ',' +
           ControlStatusName(r.bc_status) + ',' + SafeCauseName(r.safe_cause) + '\n';
  }
  WriteFileAtomically(path, out);
}

std::string TelemetrySummary(const std::vector<pipeline::TelemetryRecord>& records) {
  if (records.empty()) return "ticks:          0 (no records)\n";
  const double t0 = records.front().t_s;
  const double duration = records.back().t_s - t0;
  struct Cause {
    long ticks{0};
    long episodes{0};
    double first_s{0};
  };
  std::map<unsigned, Cause> causes;
  std::map<unsigned, long> modes;
  long powered = 0, spindle_on = 0, spindle_recorded = 0, powered_but_off = 0;
  std::size_t worst_exec = 0, worst_gap = 0, worst_age = 0;
  for (std::size_t i = 0; i < records.size(); ++i) {
    const auto& r = records[i];
    Cause& c = causes[r.safe_cause];
    if (c.ticks++ == 0) c.first_s = r.t_s - t0;
    if (i == 0 || records[i - 1].safe_cause != r.safe_cause) ++c.episodes;
    ++modes[r.mode];
    powered += r.powered ? 1 : 0;
    if (r.spindle_on != pipeline::kSpindleStateNotRecorded) {
      ++spindle_recorded;
      spindle_on += r.spindle_on ? 1 : 0;
      // The report lags the command by a tick: compare with the previous command.
      if (i > 0 && records[i - 1].powered && !r.spindle_on) ++powered_but_off;
    }
    if (r.exec_us > records[worst_exec].exec_us) worst_exec = i;
    if (r.tracker_age_s > records[worst_age].tracker_age_s) worst_age = i;
    if (i > 0 && (worst_gap == 0 || r.t_s - records[i - 1].t_s >
                                        records[worst_gap].t_s - records[worst_gap - 1].t_s)) {
      worst_gap = i;
    }
  }
  const double n = static_cast<double>(records.size());
  std::string out;
  out += Line("ticks:          %zu\n", records.size());
  out += Line("duration:       %.3f s (run time from the first tick)\n", duration);
  if (records.size() > 1 && duration > 0) {
    out += Line("rate:           %.1f Hz mean\n", (n - 1) / duration);
    out += Line("worst interval: %.3f ms, ending at %.3f s\n",
                1e3 * (records[worst_gap].t_s - records[worst_gap - 1].t_s),
                records[worst_gap].t_s - t0);
  }
  out += Line("worst tick:     %.1f us at %.3f s\n", records[worst_exec].exec_us,
              records[worst_exec].t_s - t0);
  out += Line("worst tracker age: %.3f ms at %.3f s\n", 1e3 * records[worst_age].tracker_age_s,
              records[worst_age].t_s - t0);
  for (const auto& [m, count] : modes) {
    out += Line("mode:           %s, %ld ticks\n", ModeName(m).c_str(), count);
  }
  out += Line("powered:        %ld ticks (%.1f %%)\n", powered, 100.0 * powered / n);
  if (spindle_recorded > 0) {
    out += Line(
        "spindle on:     %ld ticks as reported by the motor bus; %ld ticks off after a "
        "powered tick\n",
        spindle_on, powered_but_off);
  } else {
    out += "spindle on:     not recorded (telemetry version 1)\n";
  }
  out += "safe-state causes (none = operating):\n";
  out += Line("  %-16s %8s %8s %10s\n", "cause", "ticks", "episodes", "first at");
  for (const auto& [code, c] : causes) {
    out += Line("  %-16s %8ld %8ld %8.3f s\n", SafeCauseName(code).c_str(), c.ticks, c.episodes,
                c.first_s);
  }
  return out;
}

}  // namespace atc::app
