// `atc run` says what latched: a motor fault raised on the simulated stage
// (--sim-fault) is named in words on the live status line, on the line that
// asks for the acknowledge, and in the end-of-run summary; the flag is
// refused for an unknown fault name and for the real stage, before anything
// starts.
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/file_io.h"

#include "utils/cli_runner.h"

namespace atc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

class RunFaultCli : public ::atc::testing::CliScratchTest {
 protected:
  RunFaultCli() : CliScratchTest("atc_run_fault", ATC_BINARY) {}
};

// stdin is /dev/null: nobody acknowledges, so the fault stays latched to the end.
TEST_F(RunFaultCli, AnInjectedFaultIsNamedOnTheStatusLineTheAckMessageAndTheSummary) {
  const auto r =
      Run("run --config datasets/hw/sim.json --duration-s 1.5 --sim-fault over-current "
          "--sim-fault-at-s 0.2 --telemetry '" +
          P("run.atctlm") + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("atc run: safe state motor_fault latched by over-current (injected "
                               "by --sim-fault); the power stays off until you type a + Enter "
                               "here\n"));
  EXPECT_THAT(r.err, HasSubstr("| power off | safe state motor_fault      | telemetry "));
  EXPECT_THAT(r.err, HasSubstr(" records | fault: over-current (injected by --sim-fault) | "
                               "acknowledge: a + Enter"));
  // The summary: every fault bit of the run and the reason, on the cause's row.
  const std::string row = "  safe state motor_fault      1 times, first at ";
  const std::size_t at = r.out.find(row);
  ASSERT_NE(at, std::string::npos) << r.out;
  const std::string rest = r.out.substr(at + row.size());
  EXPECT_GE(std::strtod(rest.c_str(), nullptr), 0.2) << rest;  // Not before it was raised.
  EXPECT_THAT(rest, HasSubstr(" s: over-current (injected by --sim-fault)\n"));
  EXPECT_THAT(r.out, HasSubstr("acknowledges 0,"));
}

TEST_F(RunFaultCli, AnUnknownFaultNameIsRefusedWithTheNamesBeforeAnythingStarts) {
  const auto r =
      Run("run --config datasets/hw/sim.json --duration-s 1 --sim-fault overcurrent "
          "--telemetry '" +
          P("run.atctlm") + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("--sim-fault 'overcurrent': not a motor fault (one of "
                               "'over-current', 'voltage', "));
  EXPECT_THAT(r.err, HasSubstr("'limit switch'"));
  EXPECT_THAT(r.err, Not(HasSubstr("atc run: homed")));
  EXPECT_FALSE(fs::exists(P("run.atctlm")));
}

TEST_F(RunFaultCli, SimFaultIsRefusedForTheRealStage) {
  WriteFileAtomically(P("can.json"), R"({"constraints": ["pocket.obj"], "motors": "socketcan:vcan9",
    "hand": "home.csv"})");
  const auto r = Run("run --config '" + P("can.json") + "' --sim-fault over-current");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("--sim-fault needs \"motors\": \"sim\"; " + P("can.json") +
                               " names socketcan:vcan9"));
}

}  // namespace
}  // namespace atc
