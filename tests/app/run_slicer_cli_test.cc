// `atc run --slicer-port`: the simulated run serves the live view and says
// where; a port that is already taken refuses the run before the drives are
// enabled and before a telemetry file is created.
#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/socket.h>

#include "utils/cli_runner.h"
#include <arpa/inet.h>
#include <netinet/in.h>
#include <unistd.h>

namespace atc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class RunSlicerCli : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = ::atc::testing::MakeTestScratchDir("atc_run_slicer"); }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(RunSlicerCli, SimulatedRunServesTheLiveView) {
  const fs::path tlm = dir_ / "run.atctlm";
  const auto r = ::atc::testing::RunCommandLine(
      ATC_BINARY,
      "run --config datasets/hw/sim.json --duration-s 0.5 --slicer-port 0 --telemetry '" +
          tlm.string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("atc run: Slicer live view on 127.0.0.1:"));
  EXPECT_TRUE(fs::exists(tlm));
}

TEST_F(RunSlicerCli, ABusyPortRefusesTheRunBeforeAnythingStarts) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = 0;
  ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  ASSERT_EQ(::listen(fd, 1), 0);
  socklen_t len = sizeof(addr);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  const int port = ntohs(addr.sin_port);

  const fs::path tlm = dir_ / "run.atctlm";
  const auto r = ::atc::testing::RunCommandLine(
      ATC_BINARY, "run --config datasets/hw/sim.json --duration-s 0.5 --slicer-port " +
                      std::to_string(port) + " --telemetry '" + tlm.string() + "'");
  ::close(fd);
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("cannot listen on 127.0.0.1:" + std::to_string(port)));
  EXPECT_FALSE(fs::exists(tlm));
  EXPECT_FALSE(fs::exists(tlm.string() + ".partial"));
}

}  // namespace
}  // namespace atc
