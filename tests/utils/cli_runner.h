#pragma once
// Running the built `atc` binary from the command-line tests: one runner for
// every test directory, stdin from /dev/null (so `atc run`'s operator input
// never waits on the test's terminal), stdout and stderr captured whole;
// the same under mpirun, and in the background for the tests that signal it;
// and the fixture of a command-line test that writes its inputs to a scratch
// directory.

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/types.h>

// OpenMPI's runtime leaks at exit, which LeakSanitizer reports: the mpirun
// tests skip themselves when ATC_TEST_SANITIZED is defined.
#if defined(__SANITIZE_ADDRESS__)
#define ATC_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define ATC_TEST_SANITIZED 1
#endif
#endif

namespace atc::testing {

/// Exit code (-1 when the process did not exit normally), stdout, stderr.
struct CliResult {
  int code{-1};
  std::string out;
  std::string err;
};

/// Runs `program` with `args` (no shell: each element is one argument) in the
/// current directory; `env`, when non-empty, replaces the environment.
CliResult RunProgram(const std::string& program, const std::vector<std::string>& args,
                     const std::vector<std::string>& env = {});

/// Splits a command-line fragment into arguments as a POSIX shell would for
/// words, single quotes and double quotes (no expansion, no redirection):
/// "eval plane 'a b.csv' --json" -> {"eval", "plane", "a b.csv", "--json"}.
std::vector<std::string> SplitArguments(const std::string& fragment);

/// RunProgram(program, SplitArguments(fragment)).
CliResult RunCommandLine(const std::string& program, const std::string& fragment);

/// The path of mpirun on PATH; empty when there is none.
std::string FindMpirun();

/// The arguments of mpirun that run `program` with `args` on `ranks` ranks,
/// as root and oversubscribed (a CI container may have fewer cores than ranks).
std::vector<std::string> MpirunArguments(int ranks, const std::string& program,
                                         const std::vector<std::string>& args);

/// RunProgram of `mpirun -n <ranks> <program> <args>` (mpirun from PATH, as
/// root and oversubscribed: a CI container may have fewer cores than ranks).
CliResult RunUnderMpirun(int ranks, const std::string& program,
                         const std::vector<std::string>& args);

/// Starts `program` with `args` in the background, stdout and stderr to
/// `log`; the caller waits for (or signals) the returned process.
pid_t SpawnInBackground(const std::string& program, const std::vector<std::string>& args,
                        const std::filesystem::path& log);

/// A fresh scratch directory for one test: <tmp>/<prefix>_<test name>_<pid>.
std::filesystem::path MakeTestScratchDir(const std::string& prefix);

/// A whole file, or "" when it cannot be opened: for files that may vanish
/// while read (a process's /proc entries) and for outputs a run may not have
/// written. Product code reads with atc::ReadFileToString, which throws.
std::string ReadFileOrEmpty(const std::filesystem::path& path);

/// Fixture of a command-line test: each test gets a fresh scratch directory
/// dir_ (MakeTestScratchDir(prefix)), removed after it; P(name) is the path of
/// a file in it and Run(fragment) is RunCommandLine(program, fragment).
class CliScratchTest : public ::testing::Test {
 protected:
  CliScratchTest(std::string prefix, std::string program);
  void SetUp() override;
  void TearDown() override;

  CliResult Run(const std::string& fragment) const;
  std::string P(const std::string& name) const;

  std::filesystem::path dir_;

 private:
  std::string prefix_;
  std::string program_;
};

/// CliScratchTest of a test that runs `program` under mpirun: skipped under
/// the sanitizers (ATC_TEST_SANITIZED), whose leak check OpenMPI's runtime
/// fails at exit.
class MpirunScratchTest : public CliScratchTest {
 protected:
  using CliScratchTest::CliScratchTest;
  void SetUp() override;
};

}  // namespace atc::testing
