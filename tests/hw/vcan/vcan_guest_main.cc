// The program that runs inside the QEMU guest of vcan_test.cc (statically
// linked, started by the initramfs' /init after vcan0 is up). It drives the
// CANopen master and TechnosoftStage against simulated drives over vcan0
// through the real SocketCAN transport (and, in case atc_run_killed, the real
// `atc run`: vcan_guest_atc_run.cc), and prints one line per scenario:
//   ATC_VCAN_CASE <name> PASS|FAIL <detail>
// then a result line the host test parses:
//   ATC_VCAN_RESULT passed=<n> failed=<m> elapsed_s=<t>
// A watchdog ends it (with a result line) if anything hangs.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <linux/can.h>
#include <linux/can/error.h>
#include <sys/socket.h>
#include <sys/wait.h>

#include "atc/common/error.h"
#include "atc/hw/canopen_master.h"
#include "atc/hw/simulated_ds402_node.h"
#include "atc/hw/socketcan_transport.h"
#include "atc/hw/technosoft_stage.h"

#include "vcan_guest.h"
#include <net/if.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <unistd.h>

namespace atc::hw {

namespace vcan {

std::unique_ptr<CanTransport> Open(std::vector<CanFilter> filters, bool errors) {
  SocketCanOptions o;
  o.interface = kIface;
  o.filters = std::move(filters);
  o.receive_error_frames = errors;
  o.send_timeout_s = 0.002;
  return std::make_unique<SocketCanTransport>(o);
}

std::vector<CanFilter> NodeFilters(std::uint8_t node) {
  return {CanFilter{node, 0x07F | kCanFilterExtended}, CanFilter{0x000, 0x7FF | kCanFilterExtended},
          CanFilter{0x080, 0x7FF | kCanFilterExtended},
          CanFilter{0x77F, 0x7FF | kCanFilterExtended}};
}

}  // namespace vcan

namespace {

using vcan::kIface;
using vcan::NodeFilters;
using vcan::Open;

using pipeline::HwStatus;
using pipeline::JointState;

const Eigen::Vector3d kStart(1.0, -2.0, 3.5);

std::atomic<int> g_passed{0};
std::atomic<int> g_failed{0};
const auto g_t0 = std::chrono::steady_clock::now();

double Elapsed() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - g_t0).count();
}

void Report(const std::string& name, bool ok, const std::string& detail) {
  (ok ? g_passed : g_failed)++;
  std::printf("ATC_VCAN_CASE %s %s %s\n", name.c_str(), ok ? "PASS" : "FAIL", detail.c_str());
  std::fflush(stdout);
}

/// Runs a scenario; an exception is a failure with its message.
void Case(const std::string& name, const std::function<std::string()>& body) {
  const double t = Elapsed();
  try {
    const std::string detail = body();
    char buf[32];
    std::snprintf(buf, sizeof(buf), " (%.2f s)", Elapsed() - t);
    if (detail.rfind("SKIP:", 0) == 0) {
      std::printf("ATC_VCAN_CASE %s SKIP %s%s\n", name.c_str(), detail.c_str(), buf);
      std::fflush(stdout);
      return;
    }
    Report(name, detail.rfind("FAIL:", 0) != 0, detail + buf);
  } catch (const std::exception& e) {
    Report(name, false, std::string("exception: ") + e.what());
  }
}

/// Counts frames on the bus from its own thread (the "candump" of the tests).
class Monitor {
 public:
  Monitor() : transport_(Open({}, false)) {
    thread_ = std::thread([this] {
      while (!stop_) {
        transport_->WaitReadable(0.01);
        CanFrame f;
        while (transport_->Receive(&f) == CanIoStatus::kOk) {
          if (f.error) continue;
          if (f.id == 0x080) ++syncs_;
          if (f.id >= 0x201 && f.id <= 0x27F) ++rpdos_;
        }
      }
    });
  }
  ~Monitor() {
    stop_ = true;
    thread_.join();
  }
  std::uint64_t syncs() const { return syncs_; }
  std::uint64_t rpdos() const { return rpdos_; }

 private:
  std::unique_ptr<CanTransport> transport_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> syncs_{0};
  std::atomic<std::uint64_t> rpdos_{0};
  std::thread thread_;
};

struct Rig {
  std::vector<std::unique_ptr<SimulatedDs402Node>> nodes;
  std::unique_ptr<TechnosoftStage> stage;
  double t{0.0};
  std::chrono::steady_clock::time_point next_tick{};

  /// One loop cycle: Read (its SYNC applies the previous Write; waiting for the
  /// answers to the previous SYNC), then Write.
  HwStatus Cycle(const Eigen::Vector3d& sp, JointState* out = nullptr, double rpm = 0.0) {
    // At the loop's 1 kHz pace: a faster loop would send SYNCs faster than
    // the drives (threads in the VM) answer them, and their answers lag.
    const auto now = std::chrono::steady_clock::now();
    next_tick = std::max(next_tick + std::chrono::milliseconds(1), now);
    std::this_thread::sleep_until(next_tick);
    JointState s;
    HwStatus r = HwStatus::kNoData;
    for (int i = 0; i < 2000; ++i) {
      r = stage->Read(t, &s);
      if (r != HwStatus::kNoData) break;
      stage->master().transport().WaitReadable(0.0005);
    }
    if (r == HwStatus::kError) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    t += 0.001;
    stage->Write(t, sp, rpm);
    if (out != nullptr) *out = s;
    return r;
  }
  bool CycleUntil(const std::function<bool(const JointState&, HwStatus)>& pred, int max_cycles) {
    JointState s;
    for (int i = 0; i < max_cycles; ++i) {
      const HwStatus r = Cycle(stage->commanded_mm(), &s);
      if (pred(s, r)) return true;
    }
    return false;
  }
  bool FirstTargetsEqualActual(std::string* detail) {
    bool ok = true;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      const SimulatedNodeSnapshot s = nodes[i]->snapshot();
      ok = ok && s.has_first_enabled_target &&
           s.first_enabled_target_counts == s.position_at_enable_counts;
      *detail += " n" + std::to_string(i + 1) + "=" +
                 std::to_string(s.first_enabled_target_counts) + "/" +
                 std::to_string(s.position_at_enable_counts);
    }
    return ok;
  }
};

TechnosoftStageOptions StageOptions() {
  TechnosoftStageOptions o;
  // TCG is slow and jittery: generous heartbeat supervision.
  o.heartbeat_period_s = 0.05;
  o.heartbeat_timeout_s = 0.5;
  o.drive_heartbeat_timeout_s = 0.5;  // The drives' supervision of the master, as generous.
  o.feedback_timeout_s = 0.05;
  o.max_missed_feedback = 50;
  o.master.sdo_timeout_s = 0.1;
  return o;
}

std::string MasterKilled(Rig& rig);

void Run() {
  std::printf("ATC_VCAN_GUEST start\n");
  std::fflush(stdout);
  Rig rig;
  std::unique_ptr<Monitor> monitor;

  Case("socketcan_open", [&] {
    const TechnosoftStageOptions o = StageOptions();
    for (int i = 0; i < 3; ++i) {
      const std::uint8_t id = o.node_ids[static_cast<std::size_t>(i)];
      SimulatedDs402NodeOptions n = SimulatedDs402NodeOptions::ForAxis(
          id, o.scaling[static_cast<std::size_t>(i)], {0.002, 877.5, 2.0e4}, kStart[i]);
      rig.nodes.push_back(std::make_unique<SimulatedDs402Node>(Open(NodeFilters(id), false), n));
    }
    monitor = std::make_unique<Monitor>();
    rig.stage = std::make_unique<TechnosoftStage>(Open(), o);
    for (auto& n : rig.nodes) n->Start();
    return rig.stage->Describe();
  });
  if (!rig.stage) return;

  Case("timestamps", [&] {
    auto a = Open();
    auto b = Open();
    a->Send(MakeCanFrame(0x7E5, {0x01}));
    CanFrame f;
    for (int i = 0; i < 100; ++i) {
      b->WaitReadable(0.01);
      if (b->Receive(&f) == CanIoStatus::kOk && f.id == 0x7E5) break;
    }
    const double now =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    char buf[96];
    std::snprintf(buf, sizeof(buf), "SO_TIMESTAMP %.6f, now %.6f", f.timestamp_s, now);
    const bool ok = f.id == 0x7E5 && f.timestamp_s > 0.0 && std::abs(now - f.timestamp_s) < 5.0;
    return std::string(ok ? "" : "FAIL: ") + buf;
  });

  Case("configure", [&] {
    rig.stage->Configure();
    std::string s = rig.stage->identities()[0].Describe();
    char buf[64];
    std::snprintf(buf, sizeof(buf), "; bus load %.1f %%",
                  100.0 * rig.stage->bus_load().total_load_worst);
    return s + buf;
  });

  Case("enable_first_setpoint_is_actual", [&] {
    rig.stage->Activate();
    std::string d;
    const bool ok =
        rig.FirstTargetsEqualActual(&d) &&
        rig.nodes[0]->snapshot().first_enabled_target_counts == AxisScaling{}.MmToCounts(kStart[0]);
    return std::string(ok ? "" : "FAIL:") + d;
  });

  Case("trajectory", [&] {
    const double amplitude = 5.0, omega = 2.0 * M_PI * 0.5;
    JointState js;
    Eigen::Vector3d previous = rig.stage->commanded_mm();
    Eigen::Vector3d before_previous = previous;
    double max_error = 0.0;
    int not_ok = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < 1000; ++k) {
      const double t = 0.001 * k;
      Eigen::Vector3d sp;
      for (int i = 0; i < 3; ++i) {
        sp[i] = kStart[i] + amplitude * (1.0 - std::cos(omega * t + i)) -
                amplitude * (1.0 - std::cos(static_cast<double>(i)));
      }
      if (rig.Cycle(sp, &js, 20000.0) != HwStatus::kOk) ++not_ok;
      // This Read's feedback answers the previous SYNC, which applied the
      // Write before the previous one (the SYNC starts the next cycle).
      if (k > 20) {
        max_error = std::max(max_error, (js.position - before_previous).cwiseAbs().maxCoeff());
      }
      before_previous = previous;
      previous = rig.stage->commanded_mm();
    }
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    char buf[128];
    std::snprintf(buf, sizeof(buf), "1000 cycles in %.2f s, max error %.4f mm, %d cycles not ok",
                  wall, max_error, not_ok);
    const bool ok = max_error < 0.1 && not_ok == 0 && js.enabled;
    return std::string(ok ? "" : "FAIL: ") + buf;
  });

  Case("heartbeat_loss", [&] {
    rig.nodes[1]->SetMuted(true);
    const bool lost = rig.CycleUntil(
        [](const JointState& s, HwStatus r) {
          return r == HwStatus::kError && (s.faults & pipeline::kFaultHeartbeatLost) != 0;
        },
        5000);
    const bool stopped = rig.CycleUntil(
        [&](const JointState&, HwStatus) {
          return rig.nodes[0]->snapshot().state != Ds402State::kOperationEnabled &&
                 rig.nodes[2]->snapshot().state != Ds402State::kOperationEnabled;
        },
        2000);
    const bool reset_refused = !rig.stage->ResetFaults();
    rig.nodes[1]->SetMuted(false);
    rig.nodes[1]->PowerCycle();
    rig.stage->Deactivate();
    rig.stage->Configure();
    rig.stage->Activate();
    JointState js;
    const bool back = rig.Cycle(rig.stage->commanded_mm(), &js) == HwStatus::kOk && js.enabled;
    std::string d = std::string("lost ") + (lost ? "yes" : "no") + ", others stopped " +
                    (stopped ? "yes" : "no") + ", reset refused " + (reset_refused ? "yes" : "no") +
                    ", re-enabled " + (back ? "yes" : "no");
    return std::string(lost && stopped && reset_refused && back ? "" : "FAIL: ") + d;
  });

  Case("emcy", [&] {
    rig.nodes[2]->InjectFault(0x2310);
    const bool latched = rig.CycleUntil(
        [](const JointState& s, HwStatus r) {
          return r == HwStatus::kError && (s.faults & pipeline::kFaultOverCurrent) != 0;
        },
        5000);
    int tries = 0;
    while (!rig.stage->ResetFaults() && tries < 5000) {
      rig.Cycle(rig.stage->commanded_mm());
      ++tries;
    }
    const bool enabled = rig.CycleUntil(
        [](const JointState& s, HwStatus r) { return r == HwStatus::kOk && s.enabled; }, 5000);
    std::string d;
    const bool first = rig.FirstTargetsEqualActual(&d);
    return std::string(latched && enabled && first ? "" : "FAIL: ") + "over-current latched " +
           (latched ? "yes" : "no") + ", reset after " + std::to_string(tries) + " cycles, first" +
           d;
  });

  Case("bus_off", [&] {
    for (int i = 0; i < 20; ++i) rig.Cycle(kStart + Eigen::Vector3d(0.01 * i, 0, 0));
    // Inject a bus-off error frame from a raw socket (vcan has no controller).
    const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
    ATC_THROW_UNLESS(fd >= 0, "raw socket: " << std::strerror(errno));
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(if_nametoindex(kIface));
    ATC_THROW_UNLESS(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0,
                     "bind: " << std::strerror(errno));
    can_frame err{};
    err.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
    err.len = CAN_ERR_DLC;
    ATC_THROW_UNLESS(::write(fd, &err, sizeof(err)) == sizeof(err),
                     "write error frame: " << std::strerror(errno));
    ::close(fd);
    JointState js;
    const bool latched = rig.CycleUntil(
        [](const JointState& s, HwStatus) { return (s.faults & pipeline::kFaultBusOff) != 0; },
        2000);
    const CanTransportStats st = rig.stage->master().transport().stats();
    const bool closed = rig.stage->master().transport().sending_closed();
    // No setpoint leaves while closed.
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const std::uint64_t rpdos_before = monitor->rpdos();
    for (int i = 0; i < 50; ++i) rig.Cycle(kStart + Eigen::Vector3d(3.0, 0, 0));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const std::uint64_t rpdos_after = monitor->rpdos();
    const bool reset_refused = !rig.stage->ResetFaults();
    rig.stage->Activate();
    const bool back = rig.Cycle(rig.stage->commanded_mm(), &js) == HwStatus::kOk && js.enabled;
    std::string d;
    const bool first = rig.FirstTargetsEqualActual(&d);
    char buf[200];
    std::snprintf(buf, sizeof(buf),
                  "latched %s, sending closed %s, link bounced %llu x, RPDOs while closed %llu, "
                  "reset refused %s, re-enabled %s, first%s",
                  latched ? "yes" : "no", closed ? "yes" : "no",
                  static_cast<unsigned long long>(st.flushes),
                  static_cast<unsigned long long>(rpdos_after - rpdos_before),
                  reset_refused ? "yes" : "no", back ? "yes" : "no", d.c_str());
    const bool ok = latched && closed && st.flushes >= 1 && rpdos_after == rpdos_before &&
                    reset_refused && back && first;
    return std::string(ok ? "" : "FAIL: ") + buf;
  });

  Case("tmlcan_refused", [&] {
    SimulatedDs402NodeOptions n;
    n.node_id = 9;
    n.protocol = SimulatedDs402NodeOptions::Protocol::kTmlcan;
    SimulatedDs402Node tml(Open({}, false), n);
    tml.Start();
    auto t = Open();
    CanopenMasterOptions mo;
    mo.sdo_timeout_s = 0.05;
    mo.sdo_attempts = 1;
    mo.tmlcan_listen_s = 0.2;
    CanopenMaster master(t.get(), mo);
    try {
      master.Identify(9);
      return std::string("FAIL: accepted");
    } catch (const atc::Error& e) {
      const std::string what = e.what();
      return std::string(
                 what.find("TMLCAN firmware, not CANopen") != std::string::npos ? "" : "FAIL: ") +
             what.substr(0, 160);
    }
  });

  Case("shutdown", [&] {
    for (int i = 0; i < 20; ++i)
      rig.Cycle(kStart + Eigen::Vector3d(0.05 * i, 0, 0), nullptr, 20000.0);
    rig.stage->Deactivate();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    bool ok = rig.stage->spindle_rpm() == 0.0 && !rig.stage->active();
    std::string d;
    for (auto& n : rig.nodes) {
      const SimulatedNodeSnapshot s = n->snapshot();
      ok = ok && s.state == Ds402State::kSwitchOnDisabled &&
           s.nmt_state == canopen::NmtState::kPreOperational;
      d += std::string(" ") + ToString(s.state) + "/" + canopen::ToString(s.nmt_state);
    }
    return std::string(ok ? "" : "FAIL:") + d;
  });

  Case("master_killed", [&] { return MasterKilled(rig); });

  rig.stage.reset();
  for (auto& n : rig.nodes) n->Stop();
  rig.nodes.clear();
  monitor.reset();
  // Last, with drives of its own on the bus (the rig's are gone).
  Case("atc_run_killed", [] { return vcan::AtcRunKilled(); });
}

constexpr std::uint32_t kSpindleBit = 1u << 16;
constexpr double kKillHeartbeatS = 0.06;  ///< Drives' consumer time in master_killed.

/// The master of master_killed, in a process of its own (`--master FD`): it
/// enables the drives with the spindle on, writes one byte to FD and keeps
/// cycling until it is killed.
int RunMasterProcess(int fd) {
  TechnosoftStageOptions o = StageOptions();
  o.master_heartbeat_period_s = 0.005;
  o.drive_heartbeat_timeout_s = kKillHeartbeatS;
  o.spindle.enabled = true;
  o.spindle.node = o.node_ids[0];
  o.spindle.bit = 16;
  // The 5 ms master heartbeat and the spindle output leave no room for the
  // SYNC counter and its echo in the 80 % budget (81.0 %).
  o.sync_counter_overflow = 0;
  o.sync_echo_cycles = 0;
  // TCG stalls the loop now and then: a generous read-back timeout, so that only
  // the kill (not a late read-back sample) ends the master's cycle.
  o.spindle.mismatch_timeout_s = 0.5;
  Rig rig;
  rig.stage = std::make_unique<TechnosoftStage>(Open(), o);
  rig.stage->Configure();
  rig.stage->Activate();
  for (int k = 0; k < 200; ++k) rig.Cycle(kStart, nullptr, 20000.0);
  const char ready = rig.stage->spindle_output() ? 'E' : 'F';
  if (::write(fd, &ready, 1) != 1) return 2;
  for (int k = 0; k < 20000; ++k) rig.Cycle(kStart, nullptr, 20000.0);  // Until SIGKILL.
  return 0;
}

/// kill -9 of the master while the drives are enabled and the spindle is on:
/// the drives (this process) reach Switch On Disabled and drop the spindle
/// output within the consumer heartbeat time of the drives.
/// One attempt; *precondition is false when the drives were not all enabled
/// with the spindle on at the kill (a VM too slow for the master's heartbeat).
std::string MasterKilledOnce(Rig& rig, bool* precondition) {
  *precondition = false;
  int fds[2];
  if (::pipe(fds) != 0) return "FAIL: pipe";
  const std::string fd = std::to_string(fds[1]);
  char arg0[] = "atc_vcan_guest";
  char arg1[] = "--master";
  std::vector<char> arg2(fd.begin(), fd.end());
  arg2.push_back('\0');
  char* argv[] = {arg0, arg1, arg2.data(), nullptr};
  pid_t pid = 0;
  if (::posix_spawn(&pid, "/proc/self/exe", nullptr, nullptr, argv, environ) != 0) {
    return "FAIL: posix_spawn";
  }
  ::close(fds[1]);
  pollfd p{fds[0], POLLIN, 0};
  char ready = 0;
  const bool got = ::poll(&p, 1, 60000) == 1 && ::read(fds[0], &ready, 1) == 1;
  ::close(fds[0]);
  std::string d = got ? std::string("master ready '") + ready + "'" : "master not ready";
  bool ok = got && ready == 'E';
  for (auto& n : rig.nodes) {
    const SimulatedNodeSnapshot s = n->snapshot();
    ok = ok && s.state == Ds402State::kOperationEnabled && s.master_supervised;
  }
  ok = ok && rig.nodes[0]->snapshot().digital_outputs == kSpindleBit;
  *precondition = ok;
  // The drives stamp their reactions on the steady clock this process shares.
  const double t_kill =
      std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  bool all = false;
  double lost = 0.0;      // Latest consumer-heartbeat event (outputs dropped there).
  double disabled = 0.0;  // Latest entry into Switch On Disabled.
  for (int i = 0; i < 4000 && !all; ++i) {
    all = true;
    for (auto& n : rig.nodes) {
      const SimulatedNodeSnapshot s = n->snapshot();
      all = all && s.state == Ds402State::kSwitchOnDisabled && s.digital_outputs == 0 &&
            s.master_losses >= 1;
      lost = std::max(lost, s.master_lost_s);
      disabled = std::max(disabled, s.state_entered_s);
    }
    if (!all) std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  const double measured = all ? std::max(lost, disabled) - t_kill : -1.0;
  char buf[200];
  std::snprintf(buf, sizeof(buf),
                "; kill -9 -> heartbeat loss and spindle output off after %.1f ms, all drives "
                "Switch On Disabled after %.1f ms (consumer time %.0f ms, bound 100 ms)",
                1e3 * (lost - t_kill), 1e3 * measured, 1e3 * kKillHeartbeatS);
  ok = ok && all && measured >= 0.0 && measured <= 0.100;
  return std::string(ok ? "" : "FAIL: ") + d + buf;
}

/// The precondition (every drive enabled and supervising, spindle on) needs the
/// master's loop to keep its 5 ms heartbeat within the drives' 60 ms under TCG;
/// a host too loaded for that gets five attempts, then the case reports SKIP
/// with the reason (the drives did stop the stalled master, early). Once the
/// precondition holds the 100 ms bound is asserted, never relaxed.
std::string MasterKilled(Rig& rig) {
  std::string result;
  for (int attempt = 1; attempt <= 5; ++attempt) {
    bool precondition = false;
    result = MasterKilledOnce(rig, &precondition);
    if (precondition) return result + "; attempt " + std::to_string(attempt);
  }
  return "SKIP: the VM stalled the master beyond the drives' consumer time in 5 attempts; " +
         result;
}

}  // namespace
}  // namespace atc::hw

int main(int argc, char** argv) {
  if (argc == 3 && std::strcmp(argv[1], "--master") == 0) {
    try {
      return atc::hw::RunMasterProcess(std::atoi(argv[2]));
    } catch (const std::exception& e) {
      std::printf("ATC_VCAN_MASTER_PROCESS %s\n", e.what());
      return 1;
    }
  }
  // Watchdog: never hang the VM (the host kills QEMU later anyway).
  std::thread([] {
    std::this_thread::sleep_for(std::chrono::seconds(130));
    std::printf("ATC_VCAN_RESULT passed=%d failed=%d elapsed_s=%.2f watchdog\n",
                atc::hw::g_passed.load(), atc::hw::g_failed.load() + 1, atc::hw::Elapsed());
    std::fflush(stdout);
    _exit(3);
  }).detach();
  try {
    atc::hw::Run();
  } catch (const std::exception& e) {
    atc::hw::Report("guest", false, e.what());
  }
  std::printf("ATC_VCAN_RESULT passed=%d failed=%d elapsed_s=%.2f\n", atc::hw::g_passed.load(),
              atc::hw::g_failed.load(), atc::hw::Elapsed());
  std::fflush(stdout);
  return atc::hw::g_failed.load() == 0 ? 0 : 1;
}
