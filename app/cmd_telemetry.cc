// atc telemetry csv FILE --out OUT.csv: converts a telemetry file written by
// the pipeline (complete or .partial) into CSV, codes also as names and time
// also from the run's start; `atc telemetry info FILE` prints a summary
// (ticks, duration, rate, worst tick and interval, power, safe-state causes);
// `atc telemetry wav FILE --out OUT.wav` renders the commanded spindle speed
// as a tone whose pitch follows the rpm (the speed law as the operator hears it).
#include <cstdio>
#include <string>

#include "atc/common/file_io.h"
#include "atc/pipeline/atc_pipeline.h"
#include "atc/pipeline/telemetry.h"
#include "atc/reports/telemetry_audio.h"

#include "command.h"
#include "telemetry_text.h"

namespace atc::app {
namespace {

void SetupWav(CLI::App& cmd) {
  struct Args {
    std::string file, out;
    reports::TelemetryAudioOptions options;
  };
  auto a = std::make_shared<Args>();
  CLI::App* wav = cmd.add_subcommand(
      "wav", "Render the commanded spindle speed as sound (pitch follows rpm; silent when off)");
  wav->add_option("FILE", a->file, "Telemetry file")->required()->check(CLI::ExistingFile);
  wav->add_option("--out", a->out, "Output WAV file (mono, 16-bit PCM)")->required();
  wav->add_option("--sample-rate", a->options.sample_rate_hz, "Samples per second")
      ->capture_default_str();
  wav->add_option("--hz-at-60krpm", a->options.hz_at_60krpm,
                  "Tone frequency at 60,000 rpm (pitch proportional to rpm)")
      ->capture_default_str();
  wav->add_option("--amplitude", a->options.amplitude, "Peak amplitude, fraction of full scale")
      ->capture_default_str();
  wav->callback([a] {
    const auto records = pipeline::ReadTelemetry(a->file);
    const reports::TelemetryAudio audio = reports::RenderSpindleAudio(records, a->options, a->file);
    WriteFileAtomically(a->out, reports::EncodeWav(audio.samples, audio.sample_rate_hz));
    std::printf("wrote %s: %.3f s at %d Hz, tone %.3f s (up to %.1f Hz), %zu gap(s) silent\n",
                a->out.c_str(), audio.duration_s, audio.sample_rate_hz, audio.tone_s,
                audio.max_frequency_hz, audio.gaps);
  });
}

void Setup(CLI::App& root) {
  CLI::App* cmd = root.add_subcommand("telemetry", "Read telemetry files of the ATC pipeline");
  cmd->require_subcommand(1);
  auto file = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  CLI::App* csv = cmd->add_subcommand("csv", "Convert a telemetry file to CSV");
  csv->add_option("FILE", *file, "Telemetry file (.atctlm or .partial)")
      ->required()
      ->check(CLI::ExistingFile);
  csv->add_option("--out", *out, "Output CSV")->required();
  csv->callback([file, out] {
    const auto records = pipeline::ReadTelemetry(*file);
    WriteNamedTelemetryCsv(records, *out);
    std::printf("wrote %zu records to %s\n", records.size(), out->c_str());
  });
  CLI::App* home = cmd->add_subcommand(
      "home", "Extract the home trajectory (t_s,x_mm,y_mm,z_mm) for `atc replay`");
  home->add_option("FILE", *file, "Telemetry file")->required()->check(CLI::ExistingFile);
  home->add_option("--out", *out, "Output CSV (the input format of atc replay)")->required();
  home->callback([file, out] {
    const auto records = pipeline::ReadTelemetry(*file);
    std::string csv = "t_s,x_mm,y_mm,z_mm\n";
    char line[160];
    std::size_t rows = 0;
    for (const auto& r : records) {
      // Ticks without a pose (stale or hidden tracker) carry no home position.
      if (r.safe_cause == static_cast<std::uint8_t>(pipeline::SafeCause::kStaleTracker) ||
          r.safe_cause == static_cast<std::uint8_t>(pipeline::SafeCause::kInvalidPose)) {
        continue;
      }
      std::snprintf(line, sizeof(line), "%.6f,%.9g,%.9g,%.9g\n", r.t_s, r.home_K[0], r.home_K[1],
                    r.home_K[2]);
      csv += line;
      ++rows;
    }
    WriteFileAtomically(*out, csv);
    std::printf("wrote %zu home positions to %s\n", rows, out->c_str());
  });
  SetupWav(*cmd);
  CLI::App* info = cmd->add_subcommand("info", "Summarise a telemetry file");
  info->add_option("FILE", *file, "Telemetry file")->required()->check(CLI::ExistingFile);
  info->callback([file] {
    const auto records = pipeline::ReadTelemetry(*file);
    std::printf("file:           %s\n%s", file->c_str(), TelemetrySummary(records).c_str());
  });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
