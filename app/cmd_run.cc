// atc run --config FILE [--duration-s N] [--telemetry PATH]: the real-time ATC
// pipeline on the configured backends -- simulated stage and camera by default,
// "socketcan:IFACE" motors and "igtl:HOST:PORT" tracking when named -- with a
// live status line and telemetry written as it goes. Ctrl-C stops with the
// power off and the telemetry file complete. A fault latches the safe state
// until the operator types `a` (or `ack`) and Enter on stdin; the status line,
// a message on stderr and the summary say what latched, in words (the
// MotorFault names and the backend's reason). --sim-fault NAME raises one on
// the simulated stage.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <thread>

#include "atc/calibration/calibration_file.h"
#include "atc/common/error.h"
#include "atc/control/modes.h"
#include "atc/geometry/collision_world.h"
#include "atc/hw/igtl_live_view.h"
#include "atc/hw/socketcan_transport.h"
#include "atc/hw/technosoft_stage.h"
#include "atc/hw/tracking/igtl_tracker_source.h"
#include "atc/hw/tracking/simulated_camera.h"
#include "atc/kinematics/xyz_stage.h"
#include "atc/pipeline/atc_pipeline.h"
#include "atc/pipeline/home_trajectory.h"
#include "atc/pipeline/loop_runner.h"
#include "atc/pipeline/telemetry.h"

#include "command.h"
#include "run_config.h"
#include "run_homing.h"
#include "stage_config.h"
#include "status_line.h"
#include <poll.h>
#include <unistd.h>

namespace atc::app {
namespace {

namespace fs = std::filesystem;

pipeline::LoopRunner* g_runner = nullptr;
extern "C" void OnRunSignal(int) {
  if (g_runner != nullptr) g_runner->Stop();
}

struct RunArgs {
  std::string config;
  double duration_s = 0;
  std::string telemetry;
  int slicer_port = -1;  // -1: no live view.
  std::string slicer_bind = "127.0.0.1";
  std::string sim_fault;  // A MotorFault name; empty: none.
  double sim_fault_at_s = 0.5;
};

// The MotorFault bit that pipeline::MotorFaultNames() calls `name`.
std::uint32_t MotorFaultNamed(const std::string& name) {
  std::string names;
  for (int i = 0; i < 32; ++i) {
    const std::uint32_t bit = 1u << i;
    const std::string n = pipeline::MotorFaultNames(bit);
    if (n.rfind("bits 0x", 0) == 0) continue;  // No fault of that bit.
    if (n == name) return bit;
    names += (names.empty() ? "'" : ", '") + n + "'";
  }
  throw Error("--sim-fault '" + name + "': not a motor fault (one of " + names + ")");
}

// A scripted hand: home positions (t_s,x_mm,y_mm,z_mm, constraint frame),
// repeated after its last row, linearly interpolated.
class ScriptedHand {
 public:
  explicit ScriptedHand(const fs::path& path) {
    pipeline::HomeTrajectory t =
        pipeline::ReadHomeTrajectory(path, {.min_rows = 2, .strictly_increasing_time = true});
    times_ = std::move(t.t_s);
    points_ = std::move(t.home_K_mm);
  }
  Eigen::Vector3d At(double t) const {
    const double span = times_.back() - times_.front();
    double u = std::fmod(std::max(0.0, t), span) + times_.front();
    const auto it = std::upper_bound(times_.begin(), times_.end(), u);
    const std::size_t i = std::clamp<std::size_t>(it - times_.begin(), 1, times_.size() - 1);
    const double f = (u - times_[i - 1]) / (times_[i] - times_[i - 1]);
    return (1 - f) * points_[i - 1] + f * points_[i];
  }

 private:
  std::vector<double> times_;
  std::vector<Eigen::Vector3d> points_;
};

// The operator's acknowledge on stdin: a line "a" or "ack" (blanks around it
// ignored). Polled from the status thread with a timeout, so a terminal
// without input never blocks the status line or the shutdown.
class AckInput {
 public:
  /// Waits up to `timeout_ms` for input; returns the number of acknowledge
  /// lines read (other lines are reported and ignored).
  int Poll(int timeout_ms) {
    if (eof_) {
      ::poll(nullptr, 0, timeout_ms);
      return 0;
    }
    pollfd p{STDIN_FILENO, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return 0;
    char buf[256];
    const ssize_t n = ::read(STDIN_FILENO, buf, sizeof(buf));
    if (n <= 0) {
      eof_ = true;  // No operator input (stdin closed or /dev/null).
      return 0;
    }
    int acks = 0;
    for (ssize_t i = 0; i < n; ++i) {
      if (buf[i] != '\n') {
        if (line_.size() < 64) line_ += buf[i];
        continue;
      }
      std::string_view l = line_;
      while (!l.empty() && (l.front() == ' ' || l.front() == '\t')) l.remove_prefix(1);
      while (!l.empty() && (l.back() == ' ' || l.back() == '\t' || l.back() == '\r')) {
        l.remove_suffix(1);
      }
      if (l == "a" || l == "ack") {
        ++acks;
      } else if (!l.empty()) {
        std::fprintf(stderr,
                     "\natc run: ignored input '%.*s' (type a or ack + Enter to "
                     "acknowledge a fault)\n",
                     static_cast<int>(std::min<std::size_t>(l.size(), 40)), l.data());
      }
      line_.clear();
    }
    return acks;
  }

 private:
  bool eof_{false};
  std::string line_;
};

// A path of the run config, relative to the config's directory unless absolute.
fs::path Resolve(const fs::path& base, const std::string& p) {
  return fs::path(p).is_absolute() ? fs::path(p) : base / p;
}

// The calibration's part of a run: the pipeline's frames, the burr radius the
// controller uses, and the record the homing is checked against.
struct RunCalibration {
  pipeline::PipelineCalibration frames;
  double radius_mm{0.0};
  HomingRecord homing;
};

// Reads the optional calibration file; without one the frames are identities
// and the config's radius is used.
RunCalibration LoadRunCalibration(const RunConfig& cfg, const std::string& config_path,
                                  const fs::path& base) {
  RunCalibration out;
  out.radius_mm = cfg.radius_mm;
  if (!cfg.calibration) return out;
  const fs::path cal_path = Resolve(base, *cfg.calibration);
  const auto cal = calibration::ReadCalibrationFile(cal_path);
  // Silently taking one of two disagreeing radii could let a larger burr
  // than the controller's sphere into the constraints.
  const bool agree = !cfg.radius_mm_given || std::abs(cal.burr_radius_mm - cfg.radius_mm) <= 1e-3;
  ATC_THROW_UNLESS(agree, config_path << ": radius_mm = " << cfg.radius_mm
                                      << " mm but the calibration " << cal_path.string()
                                      << " has burr_radius_mm = " << cal.burr_radius_mm
                                      << ": remove radius_mm (the calibration's is used) or make "
                                         "them agree within 1 um");
  out.frames.X_CD = cal.X_CD;
  out.frames.p_DH_D = cal.p_DH_D;
  out.radius_mm = cal.burr_radius_mm;
  out.homing = {cal, cal_path.string()};
  return out;
}

// The motor backend, and its worst-case bus load for the status line.
struct RunMotors {
  std::unique_ptr<pipeline::MotorBus> bus;
  std::string bus_load{"bus n/a"};  // Simulated stage: no CAN traffic.
};

RunMotors MakeRunMotors(const RunConfig& cfg, const fs::path& base,
                        const kinematics::XyzStage& model, const SimulatedFault& sim_fault) {
  RunMotors out;
  switch (cfg.motors) {
    case MotorBackend::kSim:
      out.bus = MakeSimulatedStage(model.home_joints(), sim_fault);
      break;
    case MotorBackend::kSocketCan: {
      const StageConfig stage =
          cfg.stage_config ? ReadStageConfig(Resolve(base, *cfg.stage_config)) : StageConfig{};
      CheckLoopMatchesSync(cfg, stage.options.sync_period_s, stage.source);
      hw::SocketCanOptions so;
      so.interface = cfg.can_interface;
      auto stage_bus = std::make_unique<hw::TechnosoftStage>(
          std::make_unique<hw::SocketCanTransport>(so), stage.options);
      char load[48];
      std::snprintf(load, sizeof(load), "bus %.1f %%",
                    100.0 * stage_bus->bus_load().total_load_worst);
      out.bus_load = load;
      out.bus = std::move(stage_bus);
      break;
    }
  }
  return out;
}

// The tracker backend; the simulated camera follows a scripted hand, which it
// owns through `hand`.
struct RunTracker {
  std::unique_ptr<ScriptedHand> hand;
  std::unique_ptr<pipeline::TrackerSource> source;
};

RunTracker MakeRunTracker(const RunConfig& cfg, const fs::path& base,
                          const pipeline::PipelineCalibration& calibration, double t0) {
  RunTracker out;
  switch (cfg.tracker) {
    case TrackerBackend::kSim: {
      out.hand = std::make_unique<ScriptedHand>(Resolve(base, cfg.hand));
      hw::SimulatedCameraOptions co;
      co.rate_hz = cfg.camera.rate_hz;
      co.latency_s = cfg.camera.latency_s;
      co.position_noise_mm = cfg.camera.noise_mm;
      co.first_frame_s = t0;
      // With the block marker at the camera origin (K = W) and the stage axes along K's,
      // the marker orientation is R_KD = R_CD; its position puts the home on the path.
      const Eigen::Matrix3d R_KD = calibration.X_CD.rotation();
      const Eigen::Vector3d p_DH = calibration.p_DH_D;
      ScriptedHand* h = out.hand.get();
      out.source = std::make_unique<hw::SimulatedCamera>(
          co,
          [h, t0, R_KD, p_DH](pipeline::TrackedBody body,
                              double t) -> std::optional<geometry::RigidTransform> {
            if (body == pipeline::TrackedBody::kBone) return geometry::RigidTransform();
            return geometry::RigidTransform(R_KD, h->At(t - t0) - R_KD * p_DH);
          });
      break;
    }
    case TrackerBackend::kIgtl: {
      hw::IgtlTrackerOptions io;
      io.host = cfg.igtl_host;
      io.port = cfg.igtl_port;
      io.bodies = {{cfg.igtl_device, pipeline::TrackedBody::kDevice},
                   {cfg.igtl_bone, pipeline::TrackedBody::kBone}};
      io.loop_clock = [] { return pipeline::MonotonicSeconds(); };
      out.source = std::make_unique<hw::IgtlTrackerSource>(io);
      break;
    }
  }
  return out;
}

// What the loop thread publishes for the status line and the summary.
struct LiveCounters {
  std::atomic<long> ticks{0};
  std::atomic<long> powered{0};
  std::atomic<int> cause{0};
  std::atomic<bool> awaiting_ack{false};
  std::atomic<int> sam_state{0};  ///< pipeline::SamState (0 outside SAM).
  std::atomic<double> worst_latency_us{0};
  /// What latched (TickResult::latched_faults and fault_reason, a static string).
  std::atomic<std::uint32_t> latched_faults{pipeline::kFaultNone};
  std::atomic<const char*> fault_reason{""};
  std::atomic<bool> done{false};
};

// The Slicer live view (docs/slicer.md), when asked for: it listens before the
// drives are enabled, so a port in use refuses the run, and it only reads the
// newest tick.
std::unique_ptr<hw::IgtlLiveView> StartLiveView(const RunArgs& args,
                                                const geometry::TriangleMesh& mesh) {
  if (args.slicer_port < 0) return nullptr;
  hw::LiveViewOptions lv;
  lv.port = args.slicer_port;
  lv.bind_address = args.slicer_bind;
  auto view = std::make_unique<hw::IgtlLiveView>(lv, std::vector<geometry::TriangleMesh>{mesh});
  std::fprintf(stderr, "atc run: %s (docs/slicer.md)\n", view->Describe().c_str());
  return view;
}

// Runs the real-time loop on its own thread; the thread only updates atomics.
std::thread StartLoop(pipeline::LoopRunner& runner, pipeline::AtcPipeline& atc, LiveCounters& live,
                      hw::IgtlLiveView* live_view) {
  return std::thread([&runner, &atc, &live, live_view] {
    runner.Run(
        [&](double t) {
          const double late_us = 1e6 * (pipeline::MonotonicSeconds() - t);
          if (late_us > live.worst_latency_us.load()) live.worst_latency_us.store(late_us);
          const auto& r = atc.Tick(t);
          if (live_view != nullptr) live_view->Publish(r.record);
          live.ticks.fetch_add(1);
          live.powered.fetch_add(r.powered ? 1 : 0);
          live.cause.store(static_cast<int>(r.safe_cause));
          live.awaiting_ack.store(r.awaiting_acknowledge);
          live.latched_faults.store(r.latched_faults);
          live.fault_reason.store(r.fault_reason);
          live.sam_state.store(static_cast<int>(r.sam_state));
          return true;
        },
        [&](double t) { atc.EnterSafeState(pipeline::SafeCause::kDeadlineMiss, t); });
    live.done.store(true);
  });
}

// The live status line and the operator's acknowledge, from this thread, until
// the loop ends. A fault that latches is also said once on a line of its own,
// with what latched and what the operator has to do.
void ShowStatusUntilDone(pipeline::AtcPipeline& atc, const LiveCounters& live,
                         const std::string& bus_load, const pipeline::TelemetryWriter& telemetry) {
  AckInput ack_input;
  long last_ticks = 0;
  std::size_t last_width = 0;
  bool was_awaiting = false;
  auto last = std::chrono::steady_clock::now();
  while (!live.done.load()) {
    if (ack_input.Poll(200) > 0) {
      atc.AcknowledgeFaults();  // Thread-safe; the loop resets the drives at its next tick.
      std::fprintf(stderr, "\natc run: acknowledged by the operator\n");
      was_awaiting = false;  // A fault still present latches again and is said again.
    }
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(now - last).count();
    const long n = live.ticks.load();
    const auto c = static_cast<pipeline::SafeCause>(live.cause.load());
    const auto sam = static_cast<pipeline::SamState>(live.sam_state.load());
    const bool awaiting = live.awaiting_ack.load();
    const std::string fault =
        awaiting ? DescribeMotorFault(live.latched_faults.load(), live.fault_reason.load()) : "";
    if (awaiting && !was_awaiting) {
      std::fprintf(stderr,
                   "\natc run: safe state %s latched%s%s; the power stays off until you type a + "
                   "Enter here\n",
                   pipeline::ToString(c), fault.empty() ? "" : " by ", fault.c_str());
    }
    was_awaiting = awaiting;
    const std::string line = FormatStatusLine(
        {n, (n - last_ticks) / dt, live.worst_latency_us.load(), bus_load,
         c == pipeline::SafeCause::kNone, pipeline::ToString(c), telemetry.written(), awaiting,
         sam == pipeline::SamState::kInactive ? "" : ToString(sam), fault});
    // Blanks over what a longer previous line left (the fault and acknowledge parts).
    const int pad = static_cast<int>(last_width > line.size() ? last_width - line.size() : 0);
    std::fprintf(stderr, "\r%s%*s   ", line.c_str(), pad, "");
    last_width = line.size();
    last_ticks = n;
    last = now;
  }
}

// The run's summary on stdout: loop timing, power, telemetry, safe states.
void PrintRunSummary(const pipeline::LoopRunner& runner, const pipeline::AtcPipeline& atc,
                     const pipeline::TelemetryWriter& telemetry, const std::string& telemetry_path,
                     long powered, double t0) {
  const auto& st = runner.stats();
  std::fprintf(stderr, "\n");
  if (!st.notice.empty()) std::fprintf(stderr, "%s\n", st.notice.c_str());
  std::printf(
      "ticks %llu, deadline misses %llu, latency mean %.1f us p99 %.0f us max %.1f us, "
      "powered %ld, acknowledges %llu, telemetry %zu records (%zu dropped) in %s\n",
      static_cast<unsigned long long>(st.ticks),
      static_cast<unsigned long long>(st.deadline_misses), st.latency_mean_us,
      st.LatencyPercentileUs(0.99), st.latency_max_us, powered,
      static_cast<unsigned long long>(atc.acknowledges()), telemetry.written(), telemetry.dropped(),
      telemetry_path.c_str());
  const auto& safe = atc.safe_stats();
  for (int i = 1; i < pipeline::kNumSafeCauses; ++i) {
    if (safe.count[i] > 0) {
      const auto cause = static_cast<pipeline::SafeCause>(i);
      // A motor fault in words: every fault bit of the run, the first reason.
      const std::string what = cause == pipeline::SafeCause::kMotorFault
                                   ? DescribeMotorFault(safe.motor_faults, safe.first_fault_reason)
                                   : "";
      std::printf("  safe state %-16s %llu times, first at %.3f s%s%s\n", pipeline::ToString(cause),
                  static_cast<unsigned long long>(safe.count[i]), safe.first_time_s[i] - t0,
                  what.empty() ? "" : ": ", what.c_str());
    }
  }
  if (const pipeline::SemiAutomaticMode* sam = atc.semi_automatic()) {
    const pipeline::SamStatus& s = sam->status();
    std::printf("  SAM: %d stations, %lld cells milled, %lld skipped, last state %s\n", s.stations,
                static_cast<long long>(s.done_cells), static_cast<long long>(s.skipped_cells),
                pipeline::ToString(s.state));
  }
}

void Run(const RunArgs& args) {
  // Everything a user can get wrong in the file is rejected here, before any
  // other file is read or any hardware is opened.
  const RunConfig cfg = ReadRunConfig(args.config);
  const fs::path base = fs::path(args.config).parent_path();
  ATC_THROW_UNLESS(args.sim_fault.empty() || cfg.motors == MotorBackend::kSim,
                   "--sim-fault needs \"motors\": \"sim\"; "
                       << args.config << " names socketcan:" << cfg.can_interface);
  SimulatedFault sim_fault;
  if (!args.sim_fault.empty()) sim_fault.faults = MotorFaultNamed(args.sim_fault);

  geometry::TriangleMesh mesh;
  for (const std::string& c : cfg.constraints) {
    mesh.Append(geometry::LoadMesh(Resolve(base, c)).mesh);
  }
  const geometry::CollisionWorld world(mesh);

  const RunCalibration cal = LoadRunCalibration(cfg, args.config, base);
  CheckHomingRecord(cfg.motors == MotorBackend::kSim, cal.homing);
  kinematics::XyzStageOptions stage_kin;
  stage_kin.p_CH_C = cal.frames.X_CD * cal.frames.p_DH_D;
  const kinematics::XyzStage model(stage_kin);

  const double t0 = pipeline::MonotonicSeconds();
  sim_fault.at_s = t0 + args.sim_fault_at_s;
  RunMotors motors = MakeRunMotors(cfg, base, model, sim_fault);
  RunTracker tracker = MakeRunTracker(cfg, base, cal.frames, t0);

  pipeline::PipelineOptions po;
  po.mode = cfg.mode;
  po.controller.radius_mm = cal.radius_mm;
  ApplyChecks(cfg.checks, &po);
  po.prediction = cfg.prediction;
  po.sam = cfg.sam;
  pipeline::LoopOptions lo;
  lo.period_s = cfg.period_s;
  lo.duration_s = args.duration_s;
  // The telemetry path is relative to the working directory, like --telemetry.
  const std::string telemetry_path = !args.telemetry.empty() ? args.telemetry : cfg.telemetry;

  // Everything that can reject the configuration comes before the hardware is enabled.
  pipeline::AtcPipeline atc(&world, &model, motors.bus.get(), tracker.source.get(), cal.frames, po);
  pipeline::LoopRunner runner(lo);
  const std::unique_ptr<hw::IgtlLiveView> live_view = StartLiveView(args, mesh);
  pipeline::TelemetryWriter telemetry(telemetry_path);
  // Before the drives supervise the master's heartbeat: locking the pages
  // takes a while, and the heartbeat comes from the bus calls only.
  runner.LockMemory();
  motors.bus->Configure();
  motors.bus->Activate();
  HomeBeforeRun(*motors.bus, cfg.motors == MotorBackend::kSim, cal.homing, model.home_joints(),
                cfg.period_s);
  tracker.source->Start();
  atc.set_telemetry(&telemetry);
  LiveCounters live;
  std::thread loop = StartLoop(runner, atc, live, live_view.get());
  g_runner = &runner;
  std::signal(SIGINT, OnRunSignal);
  std::signal(SIGTERM, OnRunSignal);
  std::fprintf(stderr, "atc run: %s, %s, %s, %zu triangles, telemetry %s\n",
               std::string(control::ToString(po.mode)).c_str(), motors.bus->Describe().c_str(),
               tracker.source->Describe().c_str(), world.num_triangles(), telemetry_path.c_str());
  std::fprintf(stderr, "atc run: a fault keeps the power off until you type a + Enter here\n");
  ShowStatusUntilDone(atc, live, motors.bus_load, telemetry);
  loop.join();
  g_runner = nullptr;
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  motors.bus->Deactivate();  // Power off.
  tracker.source->Stop();
  telemetry.Stop();
  PrintRunSummary(runner, atc, telemetry, telemetry_path, live.powered.load(), t0);
}

void Setup(CLI::App& root) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = root.add_subcommand(
      "run", "Run the real-time ATC pipeline (simulated by default, CAN/OpenIGTLink when named)");
  cmd->add_option("--config", args->config, "Run config (JSON), e.g. datasets/hw/sim.json")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--duration-s", args->duration_s, "Stop after this many seconds (0: Ctrl-C)")
      ->check(CLI::Range(0.0, 1e7));
  cmd->add_option("--telemetry", args->telemetry, "Telemetry file (overrides the config)");
  cmd->add_option("--slicer-port", args->slicer_port,
                  "Serve a live view for 3D Slicer over OpenIGTLink on this TCP port "
                  "(18944 is OpenIGTLink's; 0 picks a free one; docs/slicer.md)")
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--slicer-bind", args->slicer_bind,
                  "Address the live view listens on (0.0.0.0 for another machine)")
      ->capture_default_str();
  cmd->add_option("--sim-fault", args->sim_fault,
                  "Simulated stage only: raise this motor fault once (a name as the status "
                  "line shows it, e.g. over-current, \"limit switch\"), to see and acknowledge it");
  cmd->add_option("--sim-fault-at-s", args->sim_fault_at_s,
                  "Seconds after the start when --sim-fault is raised")
      ->check(CLI::Range(0.0, 1e7))
      ->capture_default_str();
  cmd->callback([args] { Run(*args); });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
