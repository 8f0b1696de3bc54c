// `atc doctor`: the CAN bus-load budget of a stage configuration and, when a
// CAN interface is given, a probe of that interface (bus state, live nodes,
// optionally the identification of the configured drives). Without an
// interface it needs no hardware. `--stage` takes a stage config
// (app/stage_config.h) or a run config (app/run_config.h, recognised by its
// "constraints" key): then its stage config (or the defaults), its CAN
// interface, its loop period against the SYNC period and its calibration file
// are checked.
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "atc/calibration/calibration_file.h"
#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/hw/bus_load.h"
#include "atc/hw/canopen_master.h"
#include "atc/hw/socketcan_transport.h"
#include "atc/hw/technosoft_stage.h"

#include "command.h"
#include "run_config.h"
#include "stage_config.h"

namespace atc::app {
namespace {

struct DoctorArgs {
  std::string stage_file;
  std::string can_interface;
  double listen_ms{500.0};
  bool identify{false};
};

/// Returns false when the probe found a problem.
bool Probe(const StageConfig& config, const DoctorArgs& args) {
  const std::string iface = args.can_interface;
  std::printf("CAN probe %s:\n", iface.c_str());
  std::unique_ptr<hw::SocketCanTransport> transport;
  try {
    hw::SocketCanOptions o;
    o.interface = iface;
    transport = std::make_unique<hw::SocketCanTransport>(o);
  } catch (const atc::Error& e) {
    std::printf("  cannot open: %s\n", e.what());
    return false;
  }
  hw::CanopenMasterOptions mo = config.options.master;
  hw::CanopenMaster master(transport.get(), mo);
  master.Listen(1e-3 * args.listen_ms);
  const hw::CanTransportStats stats = transport->stats();
  std::printf(
      "  listened %.0f ms: %llu data frames, %llu error frames, %llu with 29-bit ids, "
      "controller %s\n",
      args.listen_ms, static_cast<unsigned long long>(stats.rx_frames),
      static_cast<unsigned long long>(stats.error_frames),
      static_cast<unsigned long long>(master.extended_frames()),
      hw::ToString(transport->bus_state()));
  int alive = 0;
  for (int id = 1; id <= 127; ++id) {
    const hw::NodeMonitor& m = master.node(static_cast<std::uint8_t>(id));
    if (!m.heartbeat_seen) continue;
    ++alive;
    std::printf("  node %d: heartbeat, %s (%llu seen)\n", id, hw::canopen::ToString(m.nmt_state),
                static_cast<unsigned long long>(m.heartbeats));
  }
  if (alive == 0)
    std::printf("  no heartbeat seen (drives may have heartbeats off: use --identify)\n");
  bool ok = transport->bus_state() != hw::CanBusState::kBusOff;
  if (!ok) std::printf("  the controller is bus-off\n");
  if (args.identify) {
    for (std::uint8_t id : config.options.node_ids) {
      try {
        std::printf("  %s\n", master.Identify(id).Describe().c_str());
      } catch (const atc::Error& e) {
        std::printf("  REFUSED %s\n", e.what());
        ok = false;
      }
    }
  }
  return ok;
}

// A run config names its stage config (relative to itself) and calibration;
// both are read and checked here as `atc run` would before enabling anything.
StageConfig ReadRunConfigStage(const std::string& path) {
  const RunConfig run = ReadRunConfig(path);
  const std::filesystem::path base = std::filesystem::path(path).parent_path();
  auto rel = [&](const std::string& p) {
    return std::filesystem::path(p).is_absolute() ? std::filesystem::path(p) : base / p;
  };
  StageConfig stage = run.stage_config ? ReadStageConfig(rel(*run.stage_config)) : StageConfig{};
  std::printf("run config %s: motors %s, stage config %s\n", path.c_str(),
              run.motors == MotorBackend::kSim ? "sim" : ("socketcan:" + run.can_interface).c_str(),
              stage.source.c_str());
  if (run.motors == MotorBackend::kSocketCan) {
    stage.can_interface = run.can_interface;
    CheckLoopMatchesSync(run, stage.options.sync_period_s, stage.source);
    std::printf("loop period %.3f ms = SYNC period: OK\n", 1e3 * run.period_s);
  }
  if (run.calibration) {
    const auto cal = calibration::ReadCalibrationFile(rel(*run.calibration));
    std::printf(
        "calibration %s: OK (registration rms %.3f mm, pivot rms %.3f mm, burr radius %.3f mm, "
        "homing offsets [%.3f %.3f %.3f] mm)\n",
        rel(*run.calibration).string().c_str(), cal.registration_rms_mm, cal.pivot_rms_mm,
        cal.burr_radius_mm, cal.homing_offsets_mm.x(), cal.homing_offsets_mm.y(),
        cal.homing_offsets_mm.z());
  } else {
    std::printf("calibration: none (atc run refuses a CAN stage without one)\n");
  }
  return stage;
}

bool IsRunConfig(const std::string& path) {
  // Malformed JSON is reported by the stage config reader.
  try {
    const auto j = ParseExternalJson<nlohmann::json>(ReadFileToString(path), path);
    return j.is_object() && j.contains("constraints");
  } catch (const atc::Error&) {
    return false;
  }
}

void Run(const DoctorArgs& args) {
  const StageConfig config = args.stage_file.empty()        ? StageConfig{}
                             : IsRunConfig(args.stage_file) ? ReadRunConfigStage(args.stage_file)
                                                            : ReadStageConfig(args.stage_file);
  const hw::TechnosoftStageOptions& o = config.options;
  std::printf("stage: Technosoft CANopen, nodes %d,%d,%d (%s)\n", o.node_ids[0], o.node_ids[1],
              o.node_ids[2], config.source.c_str());
  std::printf(
      "mapping: RPDO1 = controlword 0x6040 + target 0x607A, TPDO1 = statusword 0x6041 + "
      "position 0x6064, both every SYNC\n");
  const hw::BusLoadReport report = hw::ComputeBusLoad(hw::StageBusTraffic(o));
  std::fputs(report.Format().c_str(), stdout);
  bool budget_ok = true;
  try {
    hw::CheckBusLoad(report, o.bus_load_limit);
    std::printf("budget: OK (worst case %.1f %% <= limit %.1f %%)\n",
                100.0 * report.total_load_worst, 100.0 * o.bus_load_limit);
  } catch (const atc::Error& e) {
    std::printf("budget: REFUSED: %s\n", e.what());
    budget_ok = false;
  }
  bool probe_ok = true;
  if (args.can_interface.empty()) {
    std::printf("CAN probe: not requested (give --can IFACE)\n");
  } else {
    probe_ok = Probe(config, args);
  }
  std::fflush(stdout);
  if (!budget_ok) throw WorkFailed("the bus-load budget exceeds its limit");
  if (!probe_ok) throw WorkFailed("the CAN probe of " + args.can_interface + " failed");
}

void Setup(CLI::App& root) {
  auto args = std::make_shared<DoctorArgs>();
  CLI::App* cmd = root.add_subcommand(
      "doctor", "Check the CAN bus-load budget of a stage configuration; probe a CAN interface");
  cmd->add_option("--stage", args->stage_file,
                  "Stage configuration or run configuration (JSON); defaults otherwise")
      ->check(CLI::ExistingFile);
  cmd->add_option("--can", args->can_interface, "CAN interface to probe, e.g. can0 or vcan0");
  cmd->add_option("--listen-ms", args->listen_ms, "How long the probe listens (ms)")
      ->check(CLI::Range(0.0, 60000.0));
  cmd->add_flag("--identify", args->identify,
                "Identify the configured nodes over SDO (refuses TMLCAN firmware)");
  cmd->callback([args] { Run(*args); });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
