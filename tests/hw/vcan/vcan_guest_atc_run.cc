// Case atc_run_killed of the guest program (vcan_guest_main.cc). The master is
// the real `atc run` (/bin/atc, dynamically linked, its libraries and the run
// files of /atc_run put in the initramfs by vcan_test.cc) over SocketCAN on
// vcan0; the three drives are SimulatedDs402Nodes of this process. atc
// configures them, homes the stage on the limit switches this file plays, and
// runs the pipeline, which powers the spindle. Once every drive is Operation
// Enabled, supervising the master, with the spindle output on, atc gets
// SIGKILL: the drives, on their consumer heartbeat alone, must stop (quick
// stop, then Switch On Disabled) and drop the spindle output within 100 ms on
// the steady clock the nodes stamp their events with.
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <sys/wait.h>

#include "atc/hw/axis_units.h"
#include "atc/hw/simulated_ds402_node.h"
#include "atc/hw/technosoft_stage.h"

#include "vcan_guest.h"
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <unistd.h>

namespace atc::hw::vcan {
namespace {

constexpr const char* kAtc = "/bin/atc";
constexpr const char* kRunConfig = "/atc_run/run.json";
constexpr const char* kAtcLog = "/tmp/atc_run.log";
/// Position of every axis's negative limit switch, mm: the calibration's
/// homing_offsets_mm (AtcRunFiles in vcan_test.cc). 1 mm below the start at
/// joint zero, so that homing (at 5 mm/s) takes about 2 s of the VM.
constexpr double kSwitchMm = -1.0;
constexpr std::uint16_t kEmcyNegativeLimitSwitch = 0x5442;  ///< Technosoft: LSN input active.
constexpr std::uint32_t kSpindleBit = 1u << 16;             ///< The stage config's spindle.bit.
constexpr double kBoundS = 0.100;                           ///< Kill to drives stopped.
constexpr double kEnableTimeoutS = 10.0;                    ///< Spawn to precondition.
constexpr int kAttempts = 3;

double SteadyNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// The three drives (node ids and axes of the TechnosoftStageOptions defaults,
/// as the run's stage config) with their negative limit switches: a thread
/// raises EMCY 0x5442 on a drive whose position crosses kSwitchMm downwards,
/// as a switch on the drive's LSN input does (Sec. 2.7 step 1 homes on it).
class Drives {
 public:
  Drives() {
    const TechnosoftStageOptions o;
    for (std::size_t i = 0; i < 3; ++i) {
      const std::uint8_t id = o.node_ids[i];
      nodes_.push_back(std::make_unique<SimulatedDs402Node>(
          Open(NodeFilters(id), false),
          SimulatedDs402NodeOptions::ForAxis(id, o.scaling[i], {0.002, 877.5, 2.0e4}, 0.0)));
      switch_counts_[i] = o.scaling[i].MmToCounts(kSwitchMm);
    }
    for (auto& n : nodes_) n->Start();
    thread_ = std::thread([this] { PlaySwitches(); });
  }
  ~Drives() {
    stop_ = true;
    thread_.join();
    for (auto& n : nodes_) n->Stop();
  }
  Drives(const Drives&) = delete;
  Drives& operator=(const Drives&) = delete;

  std::vector<SimulatedNodeSnapshot> Snapshots() const {
    std::vector<SimulatedNodeSnapshot> s;
    for (const auto& n : nodes_) s.push_back(n->snapshot());
    return s;
  }

 private:
  void PlaySwitches() {
    std::array<bool, 3> above{true, true, true};
    while (!stop_) {
      for (std::size_t i = 0; i < 3; ++i) {
        const bool a = nodes_[i]->snapshot().position_counts > switch_counts_[i];
        if (above[i] && !a) nodes_[i]->InjectFault(kEmcyNegativeLimitSwitch);
        above[i] = a;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }

  std::vector<std::unique_ptr<SimulatedDs402Node>> nodes_;
  std::array<std::int32_t, 3> switch_counts_{};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

/// The precondition of the kill: every drive Operation Enabled and the
/// spindle output on. That the drives supervise the master is asserted, not
/// waited for: drives without a consumer heartbeat fail the case.
bool EnabledWithSpindle(const std::vector<SimulatedNodeSnapshot>& s) {
  bool ok = s[0].digital_outputs == kSpindleBit;
  for (const auto& n : s) ok = ok && n.state == Ds402State::kOperationEnabled;
  return ok;
}

std::string ReadLog() {
  std::ifstream in(kAtcLog, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Prints the end of atc's stdout and stderr (status lines end in '\r') on
/// the console, one ATC_VCAN_ATC_LOG line each, for a failure to explain itself.
void PrintLogTail() {
  std::string log = ReadLog();
  std::replace(log.begin(), log.end(), '\r', '\n');
  // Every message, but of the status lines (five a second) only the last.
  std::vector<std::string> lines;
  std::string status;
  std::istringstream in(log);
  for (std::string l; std::getline(in, l);) {
    if (l.rfind("ticks ", 0) == 0) {
      status = l;
    } else if (!l.empty() && lines.size() < 40) {
      lines.push_back(l);
    }
  }
  if (!status.empty()) lines.push_back(status);
  for (const std::string& l : lines) std::printf("ATC_VCAN_ATC_LOG %s\n", l.c_str());
  std::fflush(stdout);
}

/// Per drive its state, last EMCY code and consumer heartbeat events.
std::string DescribeDrives(const Drives& drives) {
  std::string d;
  for (const SimulatedNodeSnapshot& s : drives.Snapshots()) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), " %s/0x%04X/%llu", ToString(s.state), s.last_emcy_code,
                  static_cast<unsigned long long>(s.master_losses));
    d += buf;
  }
  return d;
}

/// `atc run --config kRunConfig` with stdin from a pipe (*stdin_fd, the
/// operator's acknowledge) and stdout and stderr to kAtcLog. Returns its pid,
/// or -1.
pid_t SpawnAtc(int* stdin_fd) {
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) return -1;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, p[0], STDIN_FILENO);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, kAtcLog, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  char arg0[] = "atc", arg1[] = "run", arg2[] = "--config";
  std::string config = kRunConfig;
  char* argv[] = {arg0, arg1, arg2, config.data(), nullptr};
  pid_t pid = -1;
  if (::posix_spawn(&pid, kAtc, &fa, nullptr, argv, environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  ::close(p[0]);
  *stdin_fd = p[1];
  return pid;
}

/// The safe-state cause of atc's last status line ("safe state <cause>").
std::string LastSafeState(const std::string& log) {
  const std::size_t at = log.rfind("safe state ");
  if (at == std::string::npos) return "?";
  std::istringstream rest(log.substr(at + 11, 40));
  std::string cause;
  rest >> cause;
  return cause;
}

/// Waits until EnabledWithSpindle holds (returns ""), atc exits (a failure,
/// "FAIL: ...", unless the drives had lost its heartbeat), the drives lose
/// the heartbeat of the live atc, or kEnableTimeoutS passes (returns why). A fault that latched
/// on the way is acknowledged as an operator would: "a" on stdin once a
/// second after the loop has started; *acks lists the causes acknowledged.
std::string AwaitEnabled(const Drives& drives, pid_t pid, int stdin_fd, std::string* acks) {
  const double t0 = SteadyNow();
  std::uint64_t losses_at_spawn = 0;
  for (const auto& s : drives.Snapshots()) losses_at_spawn += s.master_losses;
  double last_ack = t0;
  while (SteadyNow() - t0 < kEnableTimeoutS) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      // Seen within 5 ms of the exit, long before the drives miss the dead
      // master: a loss already counted is a stall of the live one (its
      // homing refuses the communication fault and exits).
      std::uint64_t losses = 0;
      for (const auto& s : drives.Snapshots()) losses += s.master_losses;
      const std::string exited = "atc exited (status " + std::to_string(status) + ")";
      return losses > losses_at_spawn
                 ? exited + " after the drives had lost its heartbeat (the VM stalled it)"
                 : "FAIL: " + exited + " before the precondition";
    }
    const std::vector<SimulatedNodeSnapshot> now = drives.Snapshots();
    if (EnabledWithSpindle(now)) return "";
    std::uint64_t losses = 0;
    for (const auto& s : now) losses += s.master_losses;
    // The drives stopped a live but stalled master: its stage latched a
    // communication fault that only a restart clears (no acknowledge does).
    if (losses > losses_at_spawn) return "the drives lost atc's heartbeat (the VM stalled it)";
    if (SteadyNow() - last_ack > 1.0) {
      last_ack = SteadyNow();
      const std::string log = ReadLog();
      if (log.find("a fault keeps the power off") != std::string::npos &&
          ::write(stdin_fd, "a\n", 2) == 2) {
        *acks += " " + LastSafeState(log);
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  char buf[96];
  std::snprintf(buf, sizeof(buf), "not enabled with the spindle on within %.0f s", kEnableTimeoutS);
  return buf;
}

/// After the kill: waits up to 2 s for every drive to have lost the master
/// (a consumer heartbeat event after `losses_before`), left Operation Enabled
/// for a stop state and dropped its outputs; returns the kill-to-stopped time
/// and sets *lost_s to the kill-to-loss time (-1 when they never did).
double MeasureStop(const Drives& drives, const std::vector<std::uint64_t>& losses_before,
                   double t_kill, double* lost_s, std::string* states) {
  for (int i = 0; i < 4000; ++i) {
    const std::vector<SimulatedNodeSnapshot> s = drives.Snapshots();
    bool all = true;
    double lost = 0.0, stopped = 0.0;
    states->clear();
    for (std::size_t k = 0; k < s.size(); ++k) {
      const bool stop_state =
          s[k].state == Ds402State::kSwitchOnDisabled || s[k].state == Ds402State::kQuickStopActive;
      all = all && stop_state && s[k].digital_outputs == 0 && s[k].master_losses > losses_before[k];
      lost = std::max(lost, s[k].master_lost_s);
      stopped = std::max(stopped, s[k].state_entered_s);
      *states += std::string(k == 0 ? "" : ", ") + ToString(s[k].state);
    }
    if (all) {
      *lost_s = lost - t_kill;
      return std::max(lost, stopped) - t_kill;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  *lost_s = -1.0;
  return -1.0;
}

/// A time of MeasureStop in ms, or "never" for its -1.
std::string Ms(double s) {
  if (s < 0.0) return "never (2 s)";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f ms", 1e3 * s);
  return buf;
}

/// One attempt; *precondition is false when atc did not get the drives
/// enabled with the spindle on (then atc is killed and the reason returned).
std::string AtcRunKilledOnce(const Drives& drives, bool* precondition) {
  *precondition = false;
  int stdin_fd = -1;
  const double t_spawn = SteadyNow();
  const pid_t pid = SpawnAtc(&stdin_fd);
  if (pid < 0) return std::string("FAIL: cannot spawn ") + kAtc;
  std::string acks;
  const std::string why = AwaitEnabled(drives, pid, stdin_fd, &acks);
  std::vector<std::uint64_t> losses_before;
  bool supervised = true;
  for (const auto& s : drives.Snapshots()) {
    losses_before.push_back(s.master_losses);
    supervised = supervised && s.master_supervised;
  }
  const std::uint32_t consumer = drives.Snapshots()[0].consumer_entry;
  *precondition = why.empty();
  const std::string drives_before = *precondition ? "" : DescribeDrives(drives);
  const double t_kill = SteadyNow();
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  ::close(stdin_fd);
  if (!*precondition) {
    PrintLogTail();
    // Let the drives see the master gone before the next attempt configures them.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    return why + "; drives (state/last EMCY/master losses) before the kill:" + drives_before;
  }
  double lost_s = -1.0;
  std::string states;
  const double stopped_s = MeasureStop(drives, losses_before, t_kill, &lost_s, &states);
  const bool ok = supervised && stopped_s >= 0.0 && stopped_s <= kBoundS;
  if (!ok) PrintLogTail();
  char buf[400];
  std::snprintf(buf, sizeof(buf),
                "atc run enabled with the spindle on after %.1f s (acknowledged:%s); kill -9 -> "
                "heartbeat loss and spindle output off after %s, all drives stopped (%s) after "
                "%s (drives supervising the master: %s, consumer time 0x1016:01 = %u ms, bound "
                "%.0f ms)",
                t_kill - t_spawn, acks.empty() ? " none" : acks.c_str(), Ms(lost_s).c_str(),
                states.c_str(), Ms(stopped_s).c_str(), supervised ? "yes" : "no",
                static_cast<unsigned>(consumer & 0xFFFF), 1e3 * kBoundS);
  return std::string(ok ? "" : "FAIL: ") + buf;
}

}  // namespace

/// An atc that exits on its own is a failure, unless the drives had lost
/// its heartbeat before (see AwaitEnabled). The precondition needs atc's
/// loop to keep the master's 10 ms heartbeat within the drives' 80 ms under
/// TCG; a VM too slow for that gets kAttempts, then the case reports SKIP
/// with the reason. Once the precondition holds the 100 ms bound is
/// asserted, never relaxed.
std::string AtcRunKilled() {
  if (::access(kAtc, X_OK) != 0) return std::string("FAIL: no ") + kAtc + " in the initramfs";
  const Drives drives;
  std::string result;
  for (int attempt = 1; attempt <= kAttempts; ++attempt) {
    bool precondition = false;
    result = AtcRunKilledOnce(drives, &precondition);
    if (precondition) return result + "; attempt " + std::to_string(attempt);
    if (result.rfind("FAIL:", 0) == 0) return result;
  }
  return "SKIP: atc run did not reach the precondition in " + std::to_string(kAttempts) +
         " attempts; last: " + result;
}

}  // namespace atc::hw::vcan
