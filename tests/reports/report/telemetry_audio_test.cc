// The speed law as sound: pitch from zero crossings against rpm / 60000 * the
// reference frequency, silence when the spindle is off and in gaps, no jump
// in the waveform at a change of pitch, the WAV bytes read back by an
// independent parser, and the errors that name the file and the record.
#include "atc/reports/telemetry_audio.h"

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "utils/error_of.h"

namespace atc::reports {
namespace {

using ::atc::testing::ErrorOf;
using ::testing::HasSubstr;

// Ticks at 1 kHz from t0, rpm(t) and powered(t) given per tick.
template <typename Rpm, typename Powered>
std::vector<pipeline::TelemetryRecord> Ticks(double t0, double seconds, Rpm rpm, Powered on) {
  std::vector<pipeline::TelemetryRecord> r;
  const int n = static_cast<int>(std::lround(seconds * 1000.0));
  for (int i = 0; i < n; ++i) {
    pipeline::TelemetryRecord rec;
    rec.t_s = t0 + 1e-3 * i;
    rec.spindle_rpm = rpm(1e-3 * i);
    rec.powered = on(1e-3 * i) ? 1 : 0;
    r.push_back(rec);
  }
  return r;
}

// Frequency from the rising zero crossings in [a, b) seconds.
double MeasuredHz(const TelemetryAudio& audio, double a, double b) {
  const auto i0 = static_cast<std::size_t>(a * audio.sample_rate_hz);
  const auto i1 = static_cast<std::size_t>(b * audio.sample_rate_hz);
  std::vector<double> crossings;
  for (std::size_t i = i0 + 1; i < i1; ++i) {
    const double s0 = audio.samples[i - 1], s1 = audio.samples[i];
    if (s0 < 0 && s1 >= 0) crossings.push_back(static_cast<double>(i - 1) + (-s0) / (s1 - s0));
  }
  if (crossings.size() < 2) return 0.0;
  return (static_cast<double>(crossings.size()) - 1.0) * audio.sample_rate_hz /
         (crossings.back() - crossings.front());
}

int PeakAbs(const TelemetryAudio& audio, double a, double b) {
  int peak = 0;
  for (auto i = static_cast<std::size_t>(a * audio.sample_rate_hz);
       i < static_cast<std::size_t>(b * audio.sample_rate_hz); ++i)
    peak = std::max(peak, std::abs(static_cast<int>(audio.samples[i])));
  return peak;
}

TEST(TelemetryAudioTest, PitchFollowsTheCommandedRpm) {
  // The speed law's range: 60,000 rpm far from the constraint, 50,000 at it,
  // and a bone-frame-like clock far from zero.
  const auto records = Ticks(
      12345.0, 1.0, [](double t) { return t < 0.5 ? 60000.0 : 50000.0; },
      [](double) { return true; });
  TelemetryAudioOptions options;
  const TelemetryAudio audio = RenderSpindleAudio(records, options, "run.atctlm");
  EXPECT_EQ(audio.sample_rate_hz, 44100);
  EXPECT_NEAR(audio.duration_s, 1.0, 1e-9);
  EXPECT_EQ(audio.samples.size(), 44100u);
  EXPECT_NEAR(MeasuredHz(audio, 0.05, 0.45), 1000.0, 0.5);
  EXPECT_NEAR(MeasuredHz(audio, 0.55, 0.95), 1000.0 * 50000.0 / 60000.0, 0.5);
  EXPECT_NEAR(audio.max_frequency_hz, 1000.0, 1e-9);
  EXPECT_NEAR(PeakAbs(audio, 0.1, 0.4), 0.5 * 32767, 0.5 * 32767 * 0.01);

  options.hz_at_60krpm = 440.0;
  options.sample_rate_hz = 22050;
  const TelemetryAudio low = RenderSpindleAudio(records, options, "run.atctlm");
  EXPECT_NEAR(MeasuredHz(low, 0.05, 0.45), 440.0, 0.5);
  EXPECT_NEAR(MeasuredHz(low, 0.55, 0.95), 440.0 * 50000.0 / 60000.0, 0.5);
}

TEST(TelemetryAudioTest, SilentWhileOffAndFadesInsteadOfClicking) {
  // Power off from 0.3 to 0.6 s (maximum deflection), and rpm 0 from 0.8 s.
  const auto records = Ticks(
      0.0, 1.0, [](double t) { return t < 0.8 ? 60000.0 : 0.0; },
      [](double t) { return t < 0.3 || t >= 0.6; });
  TelemetryAudioOptions options;
  const TelemetryAudio audio = RenderSpindleAudio(records, options, "run.atctlm");
  const double fade = options.fade_s;
  EXPECT_EQ(PeakAbs(audio, 0.3 + fade + 2e-3, 0.6), 0);
  EXPECT_EQ(PeakAbs(audio, 0.8 + fade + 2e-3, 1.0), 0);
  EXPECT_GT(PeakAbs(audio, 0.1, 0.29), 16000);
  EXPECT_GT(PeakAbs(audio, 0.62, 0.78), 16000);
  EXPECT_NEAR(audio.tone_s, 0.3 + 0.2, 3e-3);
  // No sample-to-sample step larger than the steepest slope of the tone plus
  // the fade's: a click would be a jump of up to full amplitude.
  const double slope = 0.5 * 32767 * 2.0 * std::numbers::pi * 1000.0 / 44100.0;
  const double fade_step = 0.5 * 32767 / (fade * 44100.0);
  for (std::size_t i = 1; i < audio.samples.size(); ++i) {
    ASSERT_LE(std::abs(audio.samples[i] - audio.samples[i - 1]), slope + fade_step + 2.0)
        << "sample " << i;
  }
}

TEST(TelemetryAudioTest, PitchChangesWithoutAJumpInTheWaveform) {
  // The speed law ramps every tick; steps of 2,500 rpm each millisecond.
  const auto records = Ticks(
      0.0, 0.2, [](double t) { return 50000.0 + 2500.0 * (static_cast<int>(t * 1e3) % 5); },
      [](double) { return true; });
  const TelemetryAudio audio = RenderSpindleAudio(records, {}, "run.atctlm");
  const double slope = 0.5 * 32767 * 2.0 * std::numbers::pi * 1000.0 / 44100.0;
  for (std::size_t i = 200; i < audio.samples.size(); ++i) {
    ASSERT_LE(std::abs(audio.samples[i] - audio.samples[i - 1]), slope + 2.0) << "sample " << i;
  }
}

TEST(TelemetryAudioTest, GapsAreSilentNotHeld) {
  auto records = Ticks(
      5.0, 1.0, [](double) { return 60000.0; }, [](double) { return true; });
  // The ring dropped 0.3 s of records.
  records.erase(records.begin() + 300, records.begin() + 600);
  const TelemetryAudio audio = RenderSpindleAudio(records, {}, "run.atctlm");
  EXPECT_EQ(audio.gaps, 1u);
  EXPECT_EQ(PeakAbs(audio, 0.305, 0.599), 0);
  EXPECT_GT(PeakAbs(audio, 0.61, 0.9), 16000);
}

std::uint32_t U32(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + i]);
  return v;
}
std::uint16_t U16(const std::string& b, std::size_t at) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(b[at]) |
                                    (static_cast<unsigned char>(b[at + 1]) << 8));
}

TEST(TelemetryAudioTest, WavBytesFollowTheRiffLayout) {
  const std::vector<std::int16_t> samples{0, 1, -1, 32767, -32768};
  const std::string wav = EncodeWav(samples, 48000);
  ASSERT_EQ(wav.size(), 44u + 10u);
  EXPECT_EQ(wav.substr(0, 4), "RIFF");
  EXPECT_EQ(U32(wav, 4), wav.size() - 8);
  EXPECT_EQ(wav.substr(8, 8), "WAVEfmt ");
  EXPECT_EQ(U32(wav, 16), 16u);
  EXPECT_EQ(U16(wav, 20), 1);  // PCM
  EXPECT_EQ(U16(wav, 22), 1);  // mono
  EXPECT_EQ(U32(wav, 24), 48000u);
  EXPECT_EQ(U32(wav, 28), 96000u);
  EXPECT_EQ(U16(wav, 32), 2);
  EXPECT_EQ(U16(wav, 34), 16);
  EXPECT_EQ(wav.substr(36, 4), "data");
  EXPECT_EQ(U32(wav, 40), 10u);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    EXPECT_EQ(static_cast<std::int16_t>(U16(wav, 44 + 2 * i)), samples[i]) << i;
  }
}

TEST(TelemetryAudioTest, BadInputNamesTheFileAndTheRecord) {
  const auto on = [](double) { return true; };
  auto records = Ticks(
      0.0, 0.1, [](double) { return 60000.0; }, on);
  EXPECT_THAT(ErrorOf([&] { RenderSpindleAudio(std::span(records).first(1), {}, "one.atctlm"); }),
              HasSubstr("one.atctlm: 1 telemetry record(s)"));
  auto back = records;
  back[40].t_s = back[38].t_s;
  EXPECT_THAT(ErrorOf([&] { RenderSpindleAudio(back, {}, "back.atctlm"); }),
              HasSubstr("back.atctlm: record 40: t_s = 0.038 s goes back"));
  auto nan = records;
  nan[7].spindle_rpm = std::nan("");
  EXPECT_THAT(ErrorOf([&] { RenderSpindleAudio(nan, {}, "nan.atctlm"); }),
              HasSubstr("nan.atctlm: record 7: spindle_rpm"));
  TelemetryAudioOptions high;
  high.hz_at_60krpm = 30000.0;
  EXPECT_THAT(ErrorOf([&] { RenderSpindleAudio(records, high, "high.atctlm"); }),
              HasSubstr("high.atctlm: the tone would reach 30000 Hz"));
  TelemetryAudioOptions rate;
  rate.sample_rate_hz = 100;
  EXPECT_THAT(ErrorOf([&] { RenderSpindleAudio(records, rate, "x"); }),
              HasSubstr("sample_rate_hz = 100 must be in [8000, 192000]"));
  auto frozen = records;
  for (auto& r : frozen) r.t_s = 3.0;
  EXPECT_THAT(ErrorOf([&] { RenderSpindleAudio(frozen, {}, "frozen.atctlm"); }),
              HasSubstr("frozen.atctlm: the records' median interval is 0 s"));
}

}  // namespace
}  // namespace atc::reports
