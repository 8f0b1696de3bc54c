#include "atc/control/modes.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "atc/common/error.h"

namespace atc::control {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

std::string NormalisedWord(std::string_view text) {
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.front()))) {
    text.remove_prefix(1);
  }
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) {
    text.remove_suffix(1);
  }
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Pattern coordinates (x, y) at full amplitude, mm.
void Pattern(const SmoothingOscillatorOptions& o, double t_s, double* x, double* y) {
  const double w = kTwoPi * o.frequency_hz;
  const double A = o.amplitude_mm;
  switch (o.pattern) {
    case OscillationPattern::kCircle:
      *x = A * std::cos(w * t_s);
      *y = A * std::sin(w * t_s);
      return;
    case OscillationPattern::kFigureEight:
      *x = A * std::sin(w * t_s);
      *y = A * std::sin(2.0 * w * t_s);
      return;
    case OscillationPattern::kLissajous:
      *x = A * std::sin(o.lissajous_a * w * t_s + o.lissajous_phase_rad);
      *y = A * std::sin(o.lissajous_b * w * t_s);
      return;
  }
  *x = 0.0;
  *y = 0.0;
}

double PeakSpeed(const SmoothingOscillatorOptions& o) {
  const double Aw = o.amplitude_mm * kTwoPi * o.frequency_hz;
  switch (o.pattern) {
    case OscillationPattern::kCircle:
      return Aw;
    case OscillationPattern::kFigureEight:
      // |(cos wt, 2 cos 2wt)| peaks at t = 0.
      return std::sqrt(5.0) * Aw;
    case OscillationPattern::kLissajous: {
      // No closed form for a general phase: sample one base period densely
      // (the error of the sampled maximum is far below the margin that matters).
      const int n = 2048 * std::max(o.lissajous_a, o.lissajous_b);
      double peak = 0.0;
      for (int i = 0; i < n; ++i) {
        const double s = kTwoPi * i / n;
        const double vx = o.lissajous_a * std::cos(o.lissajous_a * s + o.lissajous_phase_rad);
        const double vy = o.lissajous_b * std::cos(o.lissajous_b * s);
        peak = std::max(peak, std::hypot(vx, vy));
      }
      return peak * Aw;
    }
  }
  return 0.0;
}

}  // namespace

std::vector<std::string> ModeNames() {
  return std::vector<std::string>(kModeNames.begin(), kModeNames.end());
}

// kModeNames is indexed by the modes' values.
static_assert(static_cast<std::size_t>(Mode::kPcm) == 0 &&
              static_cast<std::size_t>(Mode::kSam) + 1 == kNumModes);

Mode ParseMode(std::string_view text) {
  const std::string word = NormalisedWord(text);
  std::string accepted;  // "PCM, EM, SM or SAM".
  for (std::size_t i = 0; i < kNumModes; ++i) {
    if (word == NormalisedWord(kModeNames[i])) return static_cast<Mode>(i);
    accepted += i == 0 ? "" : i + 1 == kNumModes ? " or " : ", ";
    accepted += kModeNames[i];
  }
  ATC_THROW_UNLESS(
      false, "unknown control mode '" << std::string(text) << "' (expected " << accepted << ")");
  return Mode::kPcm;
}

std::string_view ToString(Mode mode) noexcept {
  const auto i = static_cast<std::size_t>(mode);
  return i < kNumModes ? kModeNames[i] : "unknown";
}

void PcmPowerOptions::Validate() const {
  ATC_THROW_UNLESS(std::isfinite(contact_tolerance_mm) && contact_tolerance_mm >= 0.0,
                   "PcmPowerOptions: contact_tolerance_mm = " << contact_tolerance_mm
                                                              << " must be finite and >= 0");
  ATC_THROW_UNLESS(
      std::isfinite(release_band_mm) && release_band_mm >= 0.0 && release_band_mm <= 5.0,
      "PcmPowerOptions: release_band_mm = " << release_band_mm << " must be in [0, 5]");
}

PcmPowerGate::PcmPowerGate(const PcmPowerOptions& options) : options_(options) {
  options_.Validate();
}

bool PcmPowerGate::Update(double clearance_mm) noexcept {
  // Written so that NaN counts as touching: !(x > limit) holds for NaN.
  if (!(clearance_mm > options_.contact_tolerance_mm)) {
    touching_ = true;
  } else if (touching_ && clearance_mm > options_.contact_tolerance_mm + options_.release_band_mm) {
    touching_ = false;
  }
  return touching_;
}

OscillationPattern ParseOscillationPattern(std::string_view text) {
  const std::string word = NormalisedWord(text);
  if (word == "circle") return OscillationPattern::kCircle;
  if (word == "figure-eight" || word == "figure_eight") return OscillationPattern::kFigureEight;
  if (word == "lissajous") return OscillationPattern::kLissajous;
  ATC_THROW_UNLESS(false, "unknown oscillation pattern '"
                              << std::string(text)
                              << "' (expected circle, figure-eight or lissajous)");
  return OscillationPattern::kCircle;
}

std::string_view ToString(OscillationPattern pattern) noexcept {
  switch (pattern) {
    case OscillationPattern::kCircle:
      return "circle";
    case OscillationPattern::kFigureEight:
      return "figure-eight";
    case OscillationPattern::kLissajous:
      return "lissajous";
  }
  return "unknown";
}

void SmoothingOscillatorOptions::Validate() const {
  const auto pattern_ok = pattern == OscillationPattern::kCircle ||
                          pattern == OscillationPattern::kFigureEight ||
                          pattern == OscillationPattern::kLissajous;
  ATC_THROW_UNLESS(pattern_ok, "SmoothingOscillatorOptions: pattern = "
                                   << static_cast<int>(pattern) << " is not a known pattern");
  ATC_THROW_UNLESS(
      std::isfinite(amplitude_mm) && amplitude_mm >= 0.0,
      "SmoothingOscillatorOptions: amplitude_mm = " << amplitude_mm << " must be finite and >= 0");
  ATC_THROW_UNLESS(
      std::isfinite(frequency_hz) && frequency_hz > 0.0,
      "SmoothingOscillatorOptions: frequency_hz = " << frequency_hz << " must be finite and > 0");
  ATC_THROW_UNLESS(
      lissajous_a >= 1 && lissajous_a <= 16,
      "SmoothingOscillatorOptions: lissajous_a = " << lissajous_a << " must be in [1, 16]");
  ATC_THROW_UNLESS(
      lissajous_b >= 1 && lissajous_b <= 16,
      "SmoothingOscillatorOptions: lissajous_b = " << lissajous_b << " must be in [1, 16]");
  ATC_THROW_UNLESS(std::isfinite(lissajous_phase_rad),
                   "SmoothingOscillatorOptions: lissajous_phase_rad = " << lissajous_phase_rad
                                                                        << " must be finite");
  ATC_THROW_UNLESS(
      std::isfinite(fade_in_s) && fade_in_s >= 0.0,
      "SmoothingOscillatorOptions: fade_in_s = " << fade_in_s << " must be finite and >= 0");
  ATC_THROW_UNLESS(std::isfinite(max_speed_mm_per_s) && max_speed_mm_per_s > 0.0,
                   "SmoothingOscillatorOptions: max_speed_mm_per_s = "
                       << max_speed_mm_per_s << " must be finite and > 0");
  ATC_THROW_UNLESS(reference_direction_K.allFinite() && reference_direction_K.norm() > 1e-9,
                   "SmoothingOscillatorOptions: reference_direction_K = ("
                       << reference_direction_K.transpose() << ") must be finite and non-zero");
  const double peak = PeakSpeed(*this);
  ATC_THROW_UNLESS(peak <= max_speed_mm_per_s,
                   "SmoothingOscillatorOptions: peak path speed "
                       << peak << " mm/s of the " << ToString(pattern) << " with amplitude_mm = "
                       << amplitude_mm << " and frequency_hz = " << frequency_hz
                       << " exceeds max_speed_mm_per_s = " << max_speed_mm_per_s);
}

SmoothingOscillator::SmoothingOscillator(const SmoothingOscillatorOptions& options)
    : options_(options) {
  options_.Validate();
  options_.reference_direction_K.normalize();
}

double SmoothingOscillator::PeakSpeedMmPerS() const noexcept { return PeakSpeed(options_); }

Eigen::Vector3d SmoothingOscillator::Offset(double t_s,
                                            const Eigen::Vector3d& shaft_axis_unit) const noexcept {
  const double norm = shaft_axis_unit.norm();
  if (!(t_s > 0.0) || !std::isfinite(t_s) || !std::isfinite(norm) || norm < 1e-12) {
    return Eigen::Vector3d::Zero();
  }
  const Eigen::Vector3d n = shaft_axis_unit / norm;
  // In-plane basis from the reference direction; continuous in n as long as
  // the shaft stays away from the reference (sin 8 deg ~ 0.14).
  Eigen::Vector3d e1 = options_.reference_direction_K - options_.reference_direction_K.dot(n) * n;
  if (e1.norm() < 0.14) {
    int axis = 0;
    n.cwiseAbs().minCoeff(&axis);
    const Eigen::Vector3d fallback = Eigen::Vector3d::Unit(axis);
    e1 = fallback - fallback.dot(n) * n;
  }
  e1.normalize();
  const Eigen::Vector3d e2 = n.cross(e1);
  double x = 0.0;
  double y = 0.0;
  Pattern(options_, t_s, &x, &y);
  double scale = 1.0;
  if (t_s < options_.fade_in_s) {
    const double tau = t_s / options_.fade_in_s;
    scale = tau * tau * (3.0 - 2.0 * tau);  // smoothstep: zero slope at both ends
  }
  return scale * (x * e1 + y * e2);
}

}  // namespace atc::control
