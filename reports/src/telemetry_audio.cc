#include "atc/reports/telemetry_audio.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <sstream>

#include "atc/common/error.h"

namespace atc::reports {
namespace {

// The WAV format stores sizes as 32-bit unsigned: the data chunk of a whole
// file (44 header bytes included) must stay under 4 GiB.
constexpr std::uint64_t kMaxWavBytes = 0xFFFFFFFFull;
constexpr std::uint64_t kWavHeaderBytes = 44;

// The length of one tick: the median interval between records, so that a
// single late record or a gap does not set it.
double MedianInterval(std::span<const pipeline::TelemetryRecord> records) {
  std::vector<double> dt;
  dt.reserve(records.size() - 1);
  for (std::size_t i = 1; i < records.size(); ++i)
    dt.push_back(records[i].t_s - records[i - 1].t_s);
  auto mid = dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2);
  std::nth_element(dt.begin(), mid, dt.end());
  return *mid;
}

void CheckRecords(std::span<const pipeline::TelemetryRecord> records, const std::string& source) {
  ATC_THROW_UNLESS(records.size() >= 2, source << ": " << records.size()
                                               << " telemetry record(s); the sound of the speed "
                                                  "law needs at least two ticks");
  for (std::size_t i = 0; i < records.size(); ++i) {
    const pipeline::TelemetryRecord& r = records[i];
    ATC_THROW_UNLESS(std::isfinite(r.t_s), source << ": record " << i << ": t_s is not finite");
    ATC_THROW_UNLESS(i == 0 || r.t_s >= records[i - 1].t_s,
                     source << ": record " << i << ": t_s = " << r.t_s
                            << " s goes back from the previous record's " << records[i - 1].t_s
                            << " s");
    ATC_THROW_UNLESS(std::isfinite(r.spindle_rpm) && r.spindle_rpm >= 0.0,
                     source << ": record " << i << ": spindle_rpm = " << r.spindle_rpm
                            << " must be finite and >= 0");
  }
}

bool ToneOn(const pipeline::TelemetryRecord& r) { return r.powered != 0 && r.spindle_rpm > 0.0; }

}  // namespace

void TelemetryAudioOptions::Validate() const {
  ATC_THROW_UNLESS(
      sample_rate_hz >= 8000 && sample_rate_hz <= 192000,
      "TelemetryAudioOptions: sample_rate_hz = " << sample_rate_hz << " must be in [8000, 192000]");
  ATC_THROW_UNLESS(
      std::isfinite(hz_at_60krpm) && hz_at_60krpm > 0.0,
      "TelemetryAudioOptions: hz_at_60krpm = " << hz_at_60krpm << " must be finite and > 0");
  ATC_THROW_UNLESS(std::isfinite(amplitude) && amplitude > 0.0 && amplitude <= 1.0,
                   "TelemetryAudioOptions: amplitude = " << amplitude << " must be in (0, 1]");
  ATC_THROW_UNLESS(std::isfinite(fade_s) && fade_s >= 0.0 && fade_s <= 1.0,
                   "TelemetryAudioOptions: fade_s = " << fade_s << " must be in [0, 1]");
  ATC_THROW_UNLESS(std::isfinite(max_gap_s) && max_gap_s > 0.0,
                   "TelemetryAudioOptions: max_gap_s = " << max_gap_s << " must be finite and > 0");
}

std::string TelemetryAudioOptions::Summary() const {
  std::ostringstream s;
  s << sample_rate_hz << " Hz, " << hz_at_60krpm << " Hz at 60000 rpm, amplitude " << amplitude
    << ", fade " << fade_s * 1e3 << " ms, gaps over " << max_gap_s * 1e3 << " ms silent";
  return s.str();
}

TelemetryAudio RenderSpindleAudio(std::span<const pipeline::TelemetryRecord> records,
                                  const TelemetryAudioOptions& options, const std::string& source) {
  options.Validate();
  CheckRecords(records, source);
  const double tick_s = MedianInterval(records);
  ATC_THROW_UNLESS(tick_s > 0.0, source << ": the records' median interval is " << tick_s
                                        << " s; the time stamps do not advance");
  double max_rpm = 0.0;
  for (const auto& r : records) {
    if (ToneOn(r)) max_rpm = std::max(max_rpm, r.spindle_rpm);
  }
  const double sr = options.sample_rate_hz;
  const double max_hz = options.hz_at_60krpm * max_rpm / 60000.0;
  ATC_THROW_UNLESS(max_hz < 0.5 * sr, source << ": the tone would reach " << max_hz << " Hz at "
                                             << max_rpm << " rpm, above the Nyquist frequency of "
                                             << 0.5 * sr
                                             << " Hz; lower --hz-at-60krpm or raise --sample-rate");

  TelemetryAudio audio;
  audio.sample_rate_hz = options.sample_rate_hz;
  audio.max_frequency_hz = max_hz;
  const double t0 = records.front().t_s;
  audio.duration_s = records.back().t_s - t0 + tick_s;
  const double n_real = std::ceil(audio.duration_s * sr);
  ATC_THROW_UNLESS(n_real * 2.0 + kWavHeaderBytes <= static_cast<double>(kMaxWavBytes),
                   source << ": " << audio.duration_s << " s at " << options.sample_rate_hz
                          << " Hz exceeds the WAV format's 4 GiB; lower --sample-rate");
  const auto n = static_cast<std::size_t>(n_real);
  audio.samples.resize(n);

  // The envelope moves by at most `step` per sample toward its target, so
  // power on and off fade over fade_s instead of clicking.
  const double step = options.fade_s > 0.0 ? 1.0 / (options.fade_s * sr) : 1.0;
  double envelope = 0.0;
  double phase = 0.0;  // Integrated, so a change of pitch never jumps the waveform.
  std::size_t k = 0;
  bool in_gap = false;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = t0 + static_cast<double>(i) / sr;
    while (k + 1 < records.size() && records[k + 1].t_s <= t) ++k;
    const pipeline::TelemetryRecord& r = records[k];
    // A record holds until the next one, but not across a gap: after max_gap_s
    // without a record nothing is known about the spindle.
    const double next = k + 1 < records.size() ? records[k + 1].t_s : t0 + audio.duration_s;
    const bool gap = next - r.t_s > options.max_gap_s && t - r.t_s > tick_s;
    if (gap && !in_gap) ++audio.gaps;
    in_gap = gap;
    const bool on = ToneOn(r) && !gap;
    const double target = on ? 1.0 : 0.0;
    envelope =
        envelope < target ? std::min(target, envelope + step) : std::max(target, envelope - step);
    if (on) audio.tone_s += 1.0 / sr;
    const double hz = options.hz_at_60krpm * r.spindle_rpm / 60000.0;
    const double value = options.amplitude * envelope * std::sin(phase);
    audio.samples[i] = static_cast<std::int16_t>(std::lround(32767.0 * value));
    phase = std::fmod(phase + 2.0 * std::numbers::pi * hz / sr, 2.0 * std::numbers::pi);
  }
  return audio;
}

std::string EncodeWav(std::span<const std::int16_t> samples, int sample_rate_hz) {
  const std::uint64_t data_bytes = 2ull * samples.size();
  ATC_THROW_UNLESS(data_bytes + kWavHeaderBytes <= kMaxWavBytes,
                   "EncodeWav: " << samples.size() << " samples exceed the WAV format's 4 GiB");
  ATC_THROW_UNLESS(sample_rate_hz > 0, "EncodeWav: sample rate " << sample_rate_hz << " Hz");
  std::string out;
  out.reserve(static_cast<std::size_t>(kWavHeaderBytes + data_bytes));
  auto u32 = [&out](std::uint32_t v) {
    for (int b = 0; b < 4; ++b) out.push_back(static_cast<char>((v >> (8 * b)) & 0xFF));
  };
  auto u16 = [&out](std::uint16_t v) {
    out.push_back(static_cast<char>(v & 0xFF));
    out.push_back(static_cast<char>(v >> 8));
  };
  const auto rate = static_cast<std::uint32_t>(sample_rate_hz);
  out += "RIFF";
  u32(static_cast<std::uint32_t>(36 + data_bytes));
  out += "WAVEfmt ";
  u32(16);        // PCM format chunk size.
  u16(1);         // PCM.
  u16(1);         // Mono.
  u32(rate);      // Samples per second.
  u32(rate * 2);  // Bytes per second.
  u16(2);         // Block align: one 16-bit sample.
  u16(16);        // Bits per sample.
  out += "data";
  u32(static_cast<std::uint32_t>(data_bytes));
  for (const std::int16_t s : samples) u16(static_cast<std::uint16_t>(s));
  return out;
}

}  // namespace atc::reports
