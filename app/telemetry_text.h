#pragma once
// Readable forms of a telemetry file for `atc telemetry csv|info`: codes as
// names, time from the run's start, and a summary of the run.

#include <filesystem>
#include <string>
#include <vector>

#include "atc/pipeline/telemetry.h"

namespace atc::app {

/// "EM", "contact", "stale_tracker"; a code outside the enum as "unknown(9)"
/// (a .partial file of another build may hold one).
std::string ModeName(unsigned code);
std::string ControlStatusName(unsigned code);
std::string SafeCauseName(unsigned code);

/// The CSV of pipeline::WriteTelemetryCsv (same columns, same numbers) with
/// four columns appended: t_run_s (seconds since the first record), mode_name,
/// bc_status_name and safe_cause_name. Written atomically.
void WriteNamedTelemetryCsv(const std::vector<pipeline::TelemetryRecord>& records,
                            const std::filesystem::path& path);

/// The summary `atc telemetry info` prints: ticks, duration, mean rate,
/// worst tick time and tick interval (when, in run time), worst tracker age,
/// modes, power, and the safe-state causes with tick counts, episodes and
/// first time.
std::string TelemetrySummary(const std::vector<pipeline::TelemetryRecord>& records);

}  // namespace atc::app
