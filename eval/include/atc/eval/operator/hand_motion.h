#pragma once
/// @file
/// Involuntary hand motion of the simulated surgeon, in the tool frame T
/// (z_T along the shaft from the burr toward the handle, x_T and y_T across):
/// physiological tremor in a band (default 8-12 Hz) and low-frequency drift
/// (2nd-order low-pass, default cutoff 1 Hz), each with its own per-axis rms
/// across and along the shaft (operator_profile.h).
///
/// Each axis is a random-phase multisine x(t) = a sum_i sin(2 pi f_i t + phi_i)
/// with n components of equal amplitude a = sigma sqrt(2 / n). The frequencies
/// are drawn from the target power spectrum by stratified inverse-CDF sampling
/// (one per 1/n quantile, jittered), the phases uniformly. Why a multisine and
/// not a filtered white-noise recursion:
///  - x(t) is a pure function of time, so the series can be sampled at 1 kHz or
///    at any other rate (or randomly accessed) and always shows the same
///    realisation, with the duration known up front;
///  - the ensemble rms is exactly sigma and the spectrum has no power outside
///    the band (a recursion's statistics would depend on the step size);
///  - with n = 64 the amplitude distribution is Gaussian to a good approximation
///    (central limit), as is measured tremor.
/// Spectra: tremor flat in [f_lo, f_hi] and zero outside; drift |H(f)|^2 =
/// 1 / (1 + (f / f_c)^4) (white noise through a 2nd-order Butterworth low-pass)
/// on [0, 5 f_c], zero above (the truncation drops 0.24 % of the power; the
/// rms is renormalised to sigma). Of the drift power, 78 % lies below f_c.
///
/// Determinism: every random number comes from the std::mt19937_64 passed in,
/// converted to [0, 1) by the top 53 bits (not std::uniform_real_distribution,
/// whose algorithm differs between standard libraries). The number of draws
/// does not depend on the profile, so for one seed the amplitudes only scale
/// the signals: an ablation (e.g. tremor off) keeps the same drift.

#include <random>
#include <vector>

#include <Eigen/Core>

#include "atc/eval/operator/operator_profile.h"

namespace atc::eval {

/// One random-phase multisine signal (mm).
class Multisine {
 public:
  /// The zero signal.
  Multisine() = default;

  /// Flat spectrum in [f_lo_hz, f_hi_hz], ensemble rms `rms_mm`.
  /// @pre 0 < f_lo < f_hi, rms >= 0, components >= 1 (ATC_DEMAND).
  static Multisine BandLimited(double rms_mm, double f_lo_hz, double f_hi_hz, int components,
                               std::mt19937_64& rng);

  /// 2nd-order Butterworth low-pass spectrum with cutoff `cutoff_hz`, truncated
  /// at 5 cutoff_hz, ensemble rms `rms_mm`.
  static Multisine LowPass2(double rms_mm, double cutoff_hz, int components, std::mt19937_64& rng);

  /// x(t) in mm, with the sine of multisine_sin.h. noexcept, no allocation.
  double operator()(double t_s) const noexcept;
  /// The ensemble rms (the time rms over a long window tends to it).
  double rms_mm() const { return rms_; }
  const std::vector<double>& frequencies_hz() const { return frequencies_; }

 private:
  std::vector<double> frequencies_;
  std::vector<double> omega_;  // 2 pi f
  std::vector<double> phase_;
  double amplitude_{0.0};
  double rms_{0.0};
};

/// Tremor and drift on the three tool axes of one operator.
class HandMotion {
 public:
  /// Number of multisine components per axis and signal.
  static constexpr int kComponents = 64;

  /// No motion.
  HandMotion() = default;
  /// Draws the realisation from `rng` (6 x kComponents x 2 numbers).
  /// @throws atc::Error when the profile is invalid.
  HandMotion(const OperatorProfile& profile, std::mt19937_64& rng);

  /// Tremor displacement in the tool frame T (mm). noexcept, no allocation.
  Eigen::Vector3d TremorAt(double t_s) const noexcept;
  /// Drift displacement in the tool frame T (mm).
  Eigen::Vector3d DriftAt(double t_s) const noexcept;
  /// Tremor + drift in T (mm).
  Eigen::Vector3d At(double t_s) const noexcept { return TremorAt(t_s) + DriftAt(t_s); }

  /// Per-axis signals: index 0, 1 across the shaft (x_T, y_T), 2 along (z_T).
  const Multisine& tremor(int axis) const { return tremor_[axis]; }
  const Multisine& drift(int axis) const { return drift_[axis]; }

 private:
  Multisine tremor_[3];
  Multisine drift_[3];
};

}  // namespace atc::eval
