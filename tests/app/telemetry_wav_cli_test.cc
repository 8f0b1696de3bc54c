// Runs the built `atc telemetry wav` on telemetry files written by the
// pipeline's own writer: the WAV's length and rate, and the refusals (not a
// telemetry file, a tone above Nyquist, a bad option) naming what is wrong.
#include <cstdint>
#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/file_io.h"
#include "atc/pipeline/telemetry.h"

#include "utils/cli_runner.h"

namespace atc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class TelemetryWavCli : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = ::atc::testing::MakeTestScratchDir("atc_telemetry_wav"); }
  void TearDown() override { fs::remove_all(dir_); }

  // Half a second at 1 kHz: 60,000 rpm, then power off for the last 0.1 s.
  fs::path WriteTelemetry() {
    const fs::path path = dir_ / "run.atctlm";
    pipeline::TelemetryWriter writer(path);
    for (int i = 0; i < 500; ++i) {
      pipeline::TelemetryRecord r;
      r.t_s = 100.0 + 1e-3 * i;
      r.spindle_rpm = i < 400 ? 60000.0 : 0.0;
      r.powered = i < 400 ? 1 : 0;
      EXPECT_TRUE(writer.Push(r));
    }
    writer.Stop();
    return path;
  }

  ::atc::testing::CliResult Atc(const std::string& args) {
    return ::atc::testing::RunCommandLine(ATC_BINARY, args);
  }

  fs::path dir_;
};

TEST_F(TelemetryWavCli, WritesTheSpeedLawAsAWavFile) {
  const fs::path tlm = WriteTelemetry();
  const fs::path wav = dir_ / "rpm.wav";
  const auto r =
      Atc("telemetry wav '" + tlm.string() + "' --out '" + wav.string() + "' --sample-rate 8000");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("0.500 s at 8000 Hz, tone 0.400 s (up to 1000.0 Hz)"));
  const std::string bytes = ReadFileToString(wav);
  ASSERT_EQ(bytes.size(), 44u + 2u * 4000u);
  EXPECT_EQ(bytes.substr(0, 4), "RIFF");
  EXPECT_EQ(bytes.substr(8, 4), "WAVE");
  // The last 0.1 s minus the fade is silence.
  for (std::size_t i = 44 + 2 * 3300; i < bytes.size(); ++i) ASSERT_EQ(bytes[i], '\0') << i;
}

TEST_F(TelemetryWavCli, RefusesWhatItCannotRender) {
  const fs::path tlm = WriteTelemetry();
  const fs::path wav = dir_ / "rpm.wav";
  const std::string paths = "'" + tlm.string() + "' --out '" + wav.string() + "'";

  auto r = Atc("telemetry wav " + paths + " --hz-at-60krpm 30000");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr(tlm.string() + ": the tone would reach 30000 Hz"));
  EXPECT_THAT(r.err, HasSubstr("raise --sample-rate"));
  EXPECT_FALSE(fs::exists(wav));

  r = Atc("telemetry wav " + paths + " --amplitude 2");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("amplitude = 2 must be in (0, 1]"));

  const fs::path text = dir_ / "not-telemetry.atctlm";
  WriteFileAtomically(text, "t_s,x_mm\n0,1\n");
  r = Atc("telemetry wav '" + text.string() + "' --out '" + wav.string() + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr(text.string()));
  EXPECT_FALSE(fs::exists(wav));

  r = Atc("telemetry wav '" + tlm.string() + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("--out"));
}

}  // namespace
}  // namespace atc
