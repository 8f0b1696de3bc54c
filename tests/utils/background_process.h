#pragma once
// A command-line test's program in the background, every wait on it bounded:
// the fault tests start `mpirun ... atc`, find one rank's atc process, kill
// it and wait for mpirun. A process still running when the test ends (a
// failed assertion, a hang) is killed with everything it started, so no test
// leaves processes behind or waits forever.

#include <chrono>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/types.h>

namespace atc::testing {

/// The processes below `root` (children, their children, ...), read from /proc.
std::vector<pid_t> DescendantsOf(pid_t root);

/// The MPI rank of a process started by mpirun (OMPI_COMM_WORLD_RANK in its
/// environment), or -1 when it has none (not yet exec'd, or not a rank).
int WorldRankOf(pid_t pid);

/// True while `pid` runs (neither ended nor a zombie).
bool IsRunning(pid_t pid);

/// Polls until `pid` no longer runs or `limit` passes; true when it ended.
bool WaitUntilGone(pid_t pid, std::chrono::seconds limit);

/// `program` with `args` started by SpawnInBackground (output to `log`).
class BackgroundProcess {
 public:
  BackgroundProcess(const std::string& program, const std::vector<std::string>& args,
                    const std::filesystem::path& log);
  /// Kills the process and its descendants when it has not ended.
  ~BackgroundProcess();
  BackgroundProcess(const BackgroundProcess&) = delete;
  BackgroundProcess& operator=(const BackgroundProcess&) = delete;

  pid_t pid() const { return pid_; }
  /// The exit code (128 + the signal when one ended it) once the process has
  /// ended; nullopt while it runs. Does not block.
  std::optional<int> Poll();
  /// Polls until the process ends or `limit` passes (then nullopt).
  std::optional<int> Wait(std::chrono::seconds limit);
  /// Polls `condition` until it holds (true) or the process ends or `limit`
  /// passes (false).
  bool WaitUntil(const std::function<bool()>& condition, std::chrono::seconds limit);
  /// The pid of the descendant running `executable` as MPI rank `rank`,
  /// waiting up to `limit` for it to start; -1 when it did not (or the
  /// process ended first).
  pid_t RankPid(const std::filesystem::path& executable, int rank, std::chrono::seconds limit);

 private:
  pid_t pid_;
  std::optional<int> code_;
};

/// Runs `mpirun -n <ranks> <program> <args>` (mpirun at `mpirun`, the
/// arguments of MpirunArguments) in the background, output to `log`, and
/// waits up to `limit` for it: success when it exited 0; otherwise a failure
/// that says it still ran, or its exit code and the log.
::testing::AssertionResult MpirunSucceedsWithin(const std::string& mpirun, int ranks,
                                                const std::string& program,
                                                const std::vector<std::string>& args,
                                                const std::filesystem::path& log,
                                                std::chrono::seconds limit);

}  // namespace atc::testing
