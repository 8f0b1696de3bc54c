#include "utils/background_process.h"

#include <csignal>
#include <fstream>
#include <map>
#include <sstream>
#include <system_error>
#include <thread>

#include <sys/wait.h>

#include "utils/cli_runner.h"

namespace atc::testing {
namespace {

namespace fs = std::filesystem;

// The parent of every process, from the fourth field of /proc/<pid>/stat
// (after the command name, which may itself hold spaces and parentheses).
std::map<pid_t, pid_t> ParentsOfAll() {
  std::map<pid_t, pid_t> parent;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string stat = ReadFileOrEmpty(entry.path() / "stat");
    const std::size_t close = stat.rfind(')');
    if (close == std::string::npos) continue;  // Ended while listed.
    std::istringstream rest(stat.substr(close + 1));
    char state = 0;
    pid_t ppid = 0;
    if (rest >> state >> ppid) parent[static_cast<pid_t>(std::stol(name))] = ppid;
  }
  return parent;
}

}  // namespace

std::vector<pid_t> DescendantsOf(pid_t root) {
  const std::map<pid_t, pid_t> parent = ParentsOfAll();
  std::vector<pid_t> found{root};
  for (std::size_t i = 0; i < found.size(); ++i) {
    for (const auto& [pid, ppid] : parent) {
      if (ppid == found[i]) found.push_back(pid);
    }
  }
  found.erase(found.begin());
  return found;
}

int WorldRankOf(pid_t pid) {
  const std::string environ = ReadFileOrEmpty(fs::path("/proc") / std::to_string(pid) / "environ");
  const std::string key = "OMPI_COMM_WORLD_RANK=";
  std::istringstream vars(environ);
  for (std::string var; std::getline(vars, var, '\0');) {
    if (var.rfind(key, 0) == 0) return std::stoi(var.substr(key.size()));
  }
  return -1;
}

bool IsRunning(pid_t pid) {
  const std::string stat = ReadFileOrEmpty(fs::path("/proc") / std::to_string(pid) / "stat");
  const std::size_t close = stat.rfind(')');
  if (close == std::string::npos || close + 2 >= stat.size()) return false;
  const char state = stat[close + 2];
  return state != 'Z' && state != 'X';
}

bool WaitUntilGone(pid_t pid, std::chrono::seconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (IsRunning(pid)) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

BackgroundProcess::BackgroundProcess(const std::string& program,
                                     const std::vector<std::string>& args,
                                     const std::filesystem::path& log)
    : pid_(SpawnInBackground(program, args, log)) {}

BackgroundProcess::~BackgroundProcess() {
  if (pid_ <= 0 || Poll().has_value()) return;
  // Children first: killed mpirun would leave its ranks running.
  for (const pid_t p : DescendantsOf(pid_)) ::kill(p, SIGKILL);
  ::kill(pid_, SIGKILL);
  int status = 0;
  ::waitpid(pid_, &status, 0);
}

std::optional<int> BackgroundProcess::Poll() {
  if (code_ || pid_ <= 0) return code_;
  int status = 0;
  const pid_t r = ::waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    code_ = WIFEXITED(status) ? WEXITSTATUS(status)
                              : (WIFSIGNALED(status) ? 128 + WTERMSIG(status) : -1);
  } else if (r < 0) {
    code_ = -1;  // Not our child any more: nothing to wait for.
  }
  return code_;
}

std::optional<int> BackgroundProcess::Wait(std::chrono::seconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!Poll() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return code_;
}

bool BackgroundProcess::WaitUntil(const std::function<bool()>& condition,
                                  std::chrono::seconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!Poll() && std::chrono::steady_clock::now() < deadline) {
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

pid_t BackgroundProcess::RankPid(const std::filesystem::path& executable, int rank,
                                 std::chrono::seconds limit) {
  std::error_code ec;
  const fs::path wanted = fs::canonical(executable, ec);
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!Poll() && std::chrono::steady_clock::now() < deadline) {
    for (const pid_t p : DescendantsOf(pid_)) {
      // The exe link changes at exec: a forked launcher child is not yet the rank.
      const fs::path exe = fs::read_symlink(fs::path("/proc") / std::to_string(p) / "exe", ec);
      if (!ec && exe == wanted && WorldRankOf(p) == rank) return p;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return -1;
}

::testing::AssertionResult MpirunSucceedsWithin(const std::string& mpirun, int ranks,
                                                const std::string& program,
                                                const std::vector<std::string>& args,
                                                const std::filesystem::path& log,
                                                std::chrono::seconds limit) {
  BackgroundProcess job(mpirun, MpirunArguments(ranks, program, args), log);
  const std::optional<int> code = job.Wait(limit);
  if (!code.has_value()) {
    return ::testing::AssertionFailure() << "mpirun still running after " << limit.count() << " s";
  }
  if (*code != 0) {
    return ::testing::AssertionFailure() << "mpirun exited " << *code << ":\n"
                                         << ReadFileOrEmpty(log);
  }
  return ::testing::AssertionSuccess();
}

}  // namespace atc::testing
