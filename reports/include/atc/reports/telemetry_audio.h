#pragma once
// The speed law as sound (paper Sec. 2.6): the surgeon hears the spindle slow
// from 60,000 to 50,000 rpm over the last 4 mm before a constraint and stop at
// maximum deflection. `atc telemetry wav` renders the commanded spindle speed
// of a telemetry file as a tone whose pitch follows the rpm, so that a user
// study can replay what the operator heard, tick by tick.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "atc/pipeline/telemetry.h"

namespace atc::reports {

struct TelemetryAudioOptions {
  /// Samples per second of the WAV file.
  int sample_rate_hz{44100};
  /// Tone frequency at 60,000 rpm; the pitch is proportional to the rpm. The
  /// default is the spindle's own rotation frequency (60,000 rpm = 1 kHz).
  double hz_at_60krpm{1000.0};
  /// Peak amplitude, as a fraction of full scale.
  double amplitude{0.5};
  /// Linear fade at power on and off: a tone that starts or stops within one
  /// sample clicks, which a listener would hear as an event that did not happen.
  double fade_s{0.002};
  /// Records further apart than this (the telemetry ring dropped some, or the
  /// loop stalled) are a gap, rendered as silence rather than a held tone.
  double max_gap_s{0.05};

  /// @throws atc::Error naming the field and its valid range.
  void Validate() const;
  std::string Summary() const;
};

struct TelemetryAudio {
  std::vector<std::int16_t> samples;  ///< Mono, 16-bit PCM.
  int sample_rate_hz{0};
  double duration_s{0};        ///< From the first record to one tick after the last.
  double tone_s{0};            ///< Time with the spindle powered (the tone on).
  double max_frequency_hz{0};  ///< Highest tone frequency rendered.
  std::size_t gaps{0};         ///< Gaps longer than max_gap_s, rendered as silence.
};

/// Renders the commanded spindle speed of `records` (a tick's rpm holds until
/// the next record) as a phase-continuous sine; silence while the spindle is
/// not powered (`powered == 0` or rpm 0) and in gaps. `source` names the file
/// in errors.
/// @throws atc::Error naming `source` and the record for fewer than two
///         records, a time that goes backwards or is not finite, an rpm that
///         is negative or not finite, a tone above the Nyquist frequency, or
///         a duration beyond the WAV format's 4 GiB.
TelemetryAudio RenderSpindleAudio(std::span<const pipeline::TelemetryRecord> records,
                                  const TelemetryAudioOptions& options, const std::string& source);

/// The RIFF/WAVE bytes of mono 16-bit PCM samples (little-endian, as the
/// format defines it).
std::string EncodeWav(std::span<const std::int16_t> samples, int sample_rate_hz);

}  // namespace atc::reports
