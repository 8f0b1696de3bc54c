#include "utils/cli_runner.h"

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <utility>

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fcntl.h>
#include <spawn.h>
#include <unistd.h>

extern char** environ;

namespace atc::testing {
namespace fs = std::filesystem;

std::string ReadFileOrEmpty(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

CliResult RunProgram(const std::string& program, const std::vector<std::string>& args,
                     const std::vector<std::string>& env) {
  static std::atomic<int> counter{0};
  const fs::path base = fs::temp_directory_path() / ("atc-cli-run-" + std::to_string(::getpid()) +
                                                     "-" + std::to_string(counter++));
  const std::string out = base.string() + ".out", err = base.string() + ".err";
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  std::vector<std::string> argv_s{program};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_s = env;
  std::vector<char*> envp;
  for (auto& e : env_s) envp.push_back(e.data());
  envp.push_back(nullptr);
  pid_t pid = 0;
  CliResult r;
  const int rc = posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(),
                             env.empty() ? environ : envp.data());
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    ADD_FAILURE() << "cannot start " << program;
    return r;
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = ReadFileOrEmpty(out);
  r.err = ReadFileOrEmpty(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

std::vector<std::string> SplitArguments(const std::string& fragment) {
  std::vector<std::string> words;
  std::string word;
  bool in_word = false;
  char quote = 0;
  for (const char c : fragment) {
    if (quote != 0) {
      if (c == quote) {
        quote = 0;
      } else {
        word += c;
      }
    } else if (c == '\'' || c == '"') {
      quote = c;
      in_word = true;
    } else if (c == ' ' || c == '\t' || c == '\n') {
      if (in_word) words.push_back(word);
      word.clear();
      in_word = false;
    } else {
      word += c;
      in_word = true;
    }
  }
  EXPECT_EQ(quote, 0) << "unbalanced quote in: " << fragment;
  if (in_word) words.push_back(word);
  return words;
}

CliResult RunCommandLine(const std::string& program, const std::string& fragment) {
  return RunProgram(program, SplitArguments(fragment));
}

std::string FindMpirun() {
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path != nullptr ? path : "");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / "mpirun";
    if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return {};
}

std::vector<std::string> MpirunArguments(int ranks, const std::string& program,
                                         const std::vector<std::string>& args) {
  std::vector<std::string> all{"--allow-run-as-root", "--oversubscribe", "-n",
                               std::to_string(ranks), program};
  all.insert(all.end(), args.begin(), args.end());
  return all;
}

CliResult RunUnderMpirun(int ranks, const std::string& program,
                         const std::vector<std::string>& args) {
  const std::string mpirun = FindMpirun();
  if (mpirun.empty()) {
    ADD_FAILURE() << "mpirun not found on PATH";
    return {};
  }
  return RunProgram(mpirun, MpirunArguments(ranks, program, args));
}

pid_t SpawnInBackground(const std::string& program, const std::vector<std::string>& args,
                        const std::filesystem::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(program.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(program.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

std::filesystem::path MakeTestScratchDir(const std::string& prefix) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir =
      fs::temp_directory_path() /
      (prefix + "_" + std::string(info ? info->name() : "none") + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

CliScratchTest::CliScratchTest(std::string prefix, std::string program)
    : prefix_(std::move(prefix)), program_(std::move(program)) {}

void CliScratchTest::SetUp() { dir_ = MakeTestScratchDir(prefix_); }

void CliScratchTest::TearDown() {
  if (!dir_.empty()) fs::remove_all(dir_);
}

CliResult CliScratchTest::Run(const std::string& fragment) const {
  return RunCommandLine(program_, fragment);
}

std::string CliScratchTest::P(const std::string& name) const { return (dir_ / name).string(); }

void MpirunScratchTest::SetUp() {
#ifdef ATC_TEST_SANITIZED
  GTEST_SKIP() << "OpenMPI's runtime leaks at exit, which LeakSanitizer reports";
#endif
  CliScratchTest::SetUp();
}

}  // namespace atc::testing
