#pragma once
/// @file
/// The sine of the operator's multisines (hand_motion.h): a branch-free port of
/// fdlibm's (Sun Microsystems, 1993; the basis of FreeBSD's and musl's libm)
/// argument reduction by pi/2 and its sine and cosine kernels on [-pi/4, pi/4].
///
/// Why not std::sin: the hand model sums 384 sines per simulated tick, which
/// made libm's sine a fifth of a trial's time (docs/performance.md). This one
/// has no branches and no calls, so the compiler vectorises a loop of it, and it
/// gives the same bits on every C library (libm's last bit differs between
/// implementations). Accuracy: within 1 ulp of the true sine for |x| up to
/// 2^19 pi / 2 (tested against long double, multisine_sin_test); the multisines'
/// arguments stay below 10^5 for any trial. Exactness across machines: only
/// IEEE double additions and multiplications (no FMA contraction is possible,
/// see the note at SinFdlibm), so every build on x86-64 gives the same bits.
///
/// @pre |x| <= 2^19 pi / 2 (about 8.2e5); larger arguments lose accuracy
/// gradually (the reduction keeps 33 + 33 + 53 bits of pi / 2).

#include <bit>
#include <cstdint>

namespace atc::eval {

/// sin(x), see the file comment. Inline so that a loop over it vectorises.
/// The translation units calling it are compiled without -ffp-contract=fast
/// reaching an FMA (x86-64 baseline and AVX2 have no FMA instructions), so the
/// scalar, SSE2 and AVX2 paths round alike.
inline double SinFdlibm(double x) noexcept {
  // pi / 2 in three parts: 33 bits, the next 33 bits, and the rest.
  constexpr double kInvPio2 = 6.36619772367581382433e-01;
  constexpr double kPio2_1 = 1.57079632673412561417e+00;
  constexpr double kPio2_2 = 6.07710050630396597660e-11;
  constexpr double kPio2_2t = 2.02226624879595063154e-21;
  // Round to nearest by the 1.5 * 2^52 shift (no SSE4.1 round needed); the
  // low bits of the shifted value's pattern are the quadrant.
  constexpr double kShift = 0x1.8p52;
  const double shifted = x * kInvPio2 + kShift;
  const std::uint64_t quadrant = std::bit_cast<std::uint64_t>(shifted);
  const double fn = shifted - kShift;
  // Cody-Waite reduction (fdlibm's e_rem_pio2.c, second round always): fn
  // has at most 20 bits, so fn * kPio2_1 and fn * kPio2_2 are exact.
  const double r0 = x - fn * kPio2_1;
  const double w0 = fn * kPio2_2;
  const double r = r0 - w0;
  const double w = fn * kPio2_2t - ((r0 - r) - w0);
  const double y0 = r - w;         // reduced argument, |y0| <= pi / 4 + tiny
  const double y1 = (r - y0) - w;  // its tail
  const double z = y0 * y0;
  // fdlibm's k_sin.c.
  constexpr double kS1 = -1.66666666666666324348e-01;
  constexpr double kS2 = 8.33333333332248946124e-03;
  constexpr double kS3 = -1.98412698298579493134e-04;
  constexpr double kS4 = 2.75573137070700676789e-06;
  constexpr double kS5 = -2.50507602534068634195e-08;
  constexpr double kS6 = 1.58969099521155010221e-10;
  const double v = z * y0;
  const double rs = kS2 + z * (kS3 + z * (kS4 + z * (kS5 + z * kS6)));
  const double s = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * kS1);
  // fdlibm's k_cos.c (FreeBSD's revision, without the branch for large x).
  constexpr double kC1 = 4.16666666666666019037e-02;
  constexpr double kC2 = -1.38888888888741095749e-03;
  constexpr double kC3 = 2.48015872894767294178e-05;
  constexpr double kC4 = -2.75573143513906633035e-07;
  constexpr double kC5 = 2.08757232129817482790e-09;
  constexpr double kC6 = -1.13596475577881948265e-11;
  const double zz = z * z;
  const double rc = z * (kC1 + z * (kC2 + z * kC3)) + zz * zz * (kC4 + z * (kC5 + z * kC6));
  const double hz = 0.5 * z;
  const double one_hz = 1.0 - hz;
  const double c = one_hz + (((1.0 - one_hz) - hz) + (z * rc - y0 * y1));
  // Quadrant n: sin, cos, -sin, -cos. Selected by bit masks: a conditional
  // here becomes a branch (mispredicted half the time) and stops the
  // vectorisation.
  const std::uint64_t pick_cos = 0 - (quadrant & 1u);
  const std::uint64_t sign = (quadrant & 2u) << 62;
  const std::uint64_t bits =
      (std::bit_cast<std::uint64_t>(c) & pick_cos) | (std::bit_cast<std::uint64_t>(s) & ~pick_cos);
  return std::bit_cast<double>(bits ^ sign);
}

}  // namespace atc::eval
