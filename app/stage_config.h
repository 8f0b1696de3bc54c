#pragma once
/// @file
/// The stage configuration file of the `atc` command line (JSON), mapped to
/// hw::TechnosoftStageOptions. Every key is optional; unknown keys are errors.
///
///   {
///     "can_interface": "can0",
///     "node_ids": [1, 2, 3],
///     "sync_period_ms": 1.0,           // SYNC and 0x60C2 interpolation period
///     "bitrate_kbps": 1000,
///     "bus_load_limit": 0.8,            // worst-case fraction refused above
///     "max_speed_mm_per_s": 877.5,
///     "heartbeat_period_ms": 100,
///     "heartbeat_timeout_ms": 350,
///     "sdo_timeout_ms": 20,
///     "state_timeout_ms": 2000,
///     "boot_timeout_ms": 2000,
///     "master_node_id": 127,            // the master's heartbeat: COB-ID 0x700 + id
///     "master_heartbeat_period_ms": 20,
///     "drive_heartbeat_timeout_ms": 100, // 0x1016 consumer time of every drive
///     "abort_connection_option": 3,     // 0x6007 on heartbeat loss: 3 quick stop
///     "quick_stop_option": 2, "shutdown_option": 0, "disable_operation_option": 1,
///     "fault_reaction_option": 2,       // 0x605A, 0x605B, 0x605C, 0x605E
///     "quick_stop_decel_mm_per_s2": 20000,  // 0x6085
///     // Spindle enable: bit `bit` of 0x60FE:01 of drive `node`, wired to the
///     // milling console's enable input (hw/README.md). Absent: no output.
///     // Read back every refresh_cycles SYNCs from 0x60FE:01 or from input
///     // readback_bit of 0x60FD wired to the enable line; a read-back that
///     // does not follow for mismatch_timeout_ms latches a spindle fault.
///     "spindle": {"node": 1, "output": "digital_output_0x60FE", "bit": 16,
///                 "refresh_cycles": 10, "readback": "digital_output_0x60FE",
///                 "readback_bit": 16, "mismatch_timeout_ms": 50},
///     "axes": [ { "pitch_mm_per_rev": 75, "counts_per_rev": 2000, "reverse": false,
///                 "offset_mm": 0, "min_mm": -12.5, "max_mm": 12.5 }, {...}, {...} ]
///   }

#include <filesystem>
#include <string>

#include "atc/hw/technosoft_stage.h"

namespace atc::app {

/// A parsed stage configuration.
struct StageConfig {
  std::string source{"defaults"};  ///< File name, or "defaults".
  std::string can_interface{"can0"};
  hw::TechnosoftStageOptions options{};
};

/// Parses JSON text. @throws atc::Error in the JsonFields wording ("<source>:
/// field 'axes[1].reverse': expected true or false, got 1"); a rule of
/// TechnosoftStageOptions::Validate is reported at the JSON key it concerns
/// ("<source>: field 'sync_period_ms': sync_period_s = 0.2: must be in
/// [0.25, 100] ms").
StageConfig ParseStageConfig(const std::string& text, const std::string& source);
/// Reads and parses a file. @throws atc::Error naming the file.
StageConfig ReadStageConfig(const std::filesystem::path& path);

}  // namespace atc::app
