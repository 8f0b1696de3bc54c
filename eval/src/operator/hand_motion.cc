#include "atc/eval/operator/hand_motion.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "atc/common/error.h"
#include "atc/eval/operator/multisine_sin.h"

namespace atc::eval {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
// The drift spectrum is truncated at this multiple of its cutoff.
constexpr double kDriftSpan = 5.0;

// [0, 1) from the top 53 bits: the same on every standard library.
double Uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

}  // namespace

Multisine Multisine::BandLimited(double rms_mm, double f_lo_hz, double f_hi_hz, int components,
                                 std::mt19937_64& rng) {
  ATC_DEMAND(f_lo_hz > 0.0 && f_hi_hz > f_lo_hz && rms_mm >= 0.0 && components >= 1);
  Multisine m;
  m.rms_ = rms_mm;
  m.amplitude_ = rms_mm * std::sqrt(2.0 / components);
  for (int i = 0; i < components; ++i) {
    // Flat spectrum: the inverse CDF is linear.
    const double q = (i + Uniform01(rng)) / components;
    m.frequencies_.push_back(f_lo_hz + q * (f_hi_hz - f_lo_hz));
    m.phase_.push_back(kTwoPi * Uniform01(rng));
  }
  for (double f : m.frequencies_) m.omega_.push_back(kTwoPi * f);
  return m;
}

Multisine Multisine::LowPass2(double rms_mm, double cutoff_hz, int components,
                              std::mt19937_64& rng) {
  ATC_DEMAND(cutoff_hz > 0.0 && rms_mm >= 0.0 && components >= 1);
  // CDF of 1 / (1 + x^4) on x = f / f_c in [0, kDriftSpan] by the trapezoid rule
  // on a fine grid (construction only); inverted by linear interpolation.
  constexpr int kGrid = 4096;
  std::vector<double> cdf(kGrid + 1, 0.0);
  const double dx = kDriftSpan / kGrid;
  auto density = [](double x) { return 1.0 / (1.0 + x * x * x * x); };
  for (int k = 1; k <= kGrid; ++k) {
    cdf[k] = cdf[k - 1] + 0.5 * dx * (density((k - 1) * dx) + density(k * dx));
  }
  const double total = cdf[kGrid];
  Multisine m;
  m.rms_ = rms_mm;
  m.amplitude_ = rms_mm * std::sqrt(2.0 / components);
  for (int i = 0; i < components; ++i) {
    const double q = total * (i + Uniform01(rng)) / components;
    const auto it = std::lower_bound(cdf.begin(), cdf.end(), q);
    const int k = std::clamp(static_cast<int>(it - cdf.begin()), 1, kGrid);
    const double u = (q - cdf[k - 1]) / (cdf[k] - cdf[k - 1]);
    m.frequencies_.push_back(cutoff_hz * dx * (k - 1 + std::clamp(u, 0.0, 1.0)));
    m.phase_.push_back(kTwoPi * Uniform01(rng));
  }
  for (double f : m.frequencies_) m.omega_.push_back(kTwoPi * f);
  return m;
}

namespace {

// The components' sines into a block of the stack, then their sum in index
// order: the sines vectorise (SinFdlibm has no branches), the sum keeps the
// order of a plain loop. The AVX2 clone runs the same IEEE operations four
// lanes wide (no FMA), so both give the same bits.
constexpr std::size_t kSinBlock = 64;

template <typename Sines>
double SumOfSines(const double* omega, const double* phase, std::size_t n, double t_s,
                  Sines sines) noexcept {
  double sum = 0.0;
  double block[kSinBlock];
  for (std::size_t i0 = 0; i0 < n; i0 += kSinBlock) {
    const std::size_t m = std::min(kSinBlock, n - i0);
    sines(omega + i0, phase + i0, m, t_s, block);
    for (std::size_t i = 0; i < m; ++i) sum += block[i];
  }
  return sum;
}

void SinesDefault(const double* omega, const double* phase, std::size_t m, double t_s,
                  double* out) noexcept {
  for (std::size_t i = 0; i < m; ++i) out[i] = SinFdlibm(omega[i] * t_s + phase[i]);
}

#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2"))) void SinesAvx2(const double* omega, const double* phase,
                                               std::size_t m, double t_s, double* out) noexcept {
  for (std::size_t i = 0; i < m; ++i) out[i] = SinFdlibm(omega[i] * t_s + phase[i]);
}

bool HasAvx2() {
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
}
#endif

}  // namespace

double Multisine::operator()(double t_s) const noexcept {
  const std::size_t n = omega_.size();
#if defined(__x86_64__) && defined(__GNUC__)
  if (HasAvx2()) return amplitude_ * SumOfSines(omega_.data(), phase_.data(), n, t_s, SinesAvx2);
#endif
  return amplitude_ * SumOfSines(omega_.data(), phase_.data(), n, t_s, SinesDefault);
}

HandMotion::HandMotion(const OperatorProfile& profile, std::mt19937_64& rng) {
  profile.Validate();
  const double tremor_rms[3] = {profile.tremor_across_rms_mm, profile.tremor_across_rms_mm,
                                profile.tremor_along_rms_mm};
  const double drift_rms[3] = {profile.drift_across_rms_mm, profile.drift_across_rms_mm,
                               profile.drift_along_rms_mm};
  for (int axis = 0; axis < 3; ++axis) {
    tremor_[axis] = Multisine::BandLimited(tremor_rms[axis], profile.tremor_low_hz,
                                           profile.tremor_high_hz, kComponents, rng);
  }
  for (int axis = 0; axis < 3; ++axis) {
    drift_[axis] = Multisine::LowPass2(drift_rms[axis], profile.drift_cutoff_hz, kComponents, rng);
  }
}

Eigen::Vector3d HandMotion::TremorAt(double t_s) const noexcept {
  return {tremor_[0](t_s), tremor_[1](t_s), tremor_[2](t_s)};
}

Eigen::Vector3d HandMotion::DriftAt(double t_s) const noexcept {
  return {drift_[0](t_s), drift_[1](t_s), drift_[2](t_s)};
}

}  // namespace atc::eval
