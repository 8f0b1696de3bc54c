#pragma once
/// @file
/// The project's own, fully specified random variates, so that a simulated
/// run (an experiment's results.json) is bit-identical on every standard
/// library.
///
/// Why: the C++ standard specifies the engines (std::mt19937_64 is defined
/// bit for bit by [rand.predef]) but not the distributions. libstdc++, libc++
/// and MSVC turn the same engine output into different uniform integers,
/// uniform reals and normals, so a run seeded identically would give other
/// numbers on another toolchain.
///
/// What: the transforms below are, exactly, the ones libstdc++ (GCC 12) uses
/// for a 64-bit engine, written out as the project's own code. Choosing them
/// (rather than some other well-known transform) keeps every result computed
/// with libstdc++ so far unchanged. The tests compare them against the
/// std:: distributions on libstdc++ and against golden values everywhere.
///
///  - Canonical: generate_canonical<double, 53> with one 64-bit draw x:
///    double(x) (round to nearest) / 2^64, and 1 - 2^-53 if that rounds to 1.
///  - UniformReal(a, b): Canonical() * (b - a) + a.
///  - UniformInt(a, b): Lemire's nearly divisionless method on the 128-bit
///    product x * (b - a + 1), redrawing while its low half is below
///    2^64 mod (b - a + 1); the result is a + the high half.
///  - NormalSampler: Marsaglia's polar method. Two canonicals give
///    u = 2 c1 - 1, v = 2 c2 - 1, redrawn while s = u^2 + v^2 > 1 or s = 0;
///    m = sqrt(-2 ln(s) / s); the call returns v m and keeps u m for the
///    next call.
/// Everything is IEEE-754 double arithmetic in the order written, plus
/// std::sqrt (correctly rounded by IEEE-754) and std::log (glibc's is
/// correctly rounded in practice; a libm whose log differs in the last bit
/// changes a normal variate in its last bit). A target with fused
/// multiply-add must not contract u * u + v * v (-ffp-contract=off); the
/// x86-64 baseline has no FMA.

#include <cmath>
#include <cstdint>
#include <random>

namespace atc::random {

/// The engine: fully specified by the standard, 64-bit output.
using Engine = std::mt19937_64;

/// The canonical double of one 64-bit draw x (see the file comment).
inline double CanonicalFromBits(std::uint64_t x) {
  const double c = static_cast<double>(x) * 0x1.0p-64;  // Round x to nearest, then exact scaling.
  return c >= 1.0 ? 0x1.fffffffffffffp-1 : c;           // nextafter(1, 0).
}

/// A double in [0, 1) from one 64-bit draw.
inline double Canonical(Engine& engine) {
  static_assert(Engine::min() == 0 && Engine::max() == UINT64_MAX);
  return CanonicalFromBits(engine());
}

/// A double in [a, b) (b itself may appear by rounding), a < b.
inline double UniformReal(Engine& engine, double a, double b) {
  return Canonical(engine) * (b - a) + a;
}

/// An int uniform in [a, b], a <= b.
inline int UniformInt(Engine& engine, int a, int b) {
  // The range counted in 64 bits, as libstdc++ does for a 64-bit engine.
  const std::uint64_t range =
      static_cast<std::uint64_t>(static_cast<std::uint32_t>(b) - static_cast<std::uint32_t>(a)) +
      1u;
  // 64 x 64 -> 128-bit product from 32-bit halves: (high, low).
  auto multiply = [range](std::uint64_t x, std::uint64_t* low) {
    const std::uint64_t x0 = x & 0xffffffffu, x1 = x >> 32;
    const std::uint64_t r0 = range & 0xffffffffu, r1 = range >> 32;
    const std::uint64_t p00 = x0 * r0, p01 = x0 * r1, p10 = x1 * r0, p11 = x1 * r1;
    const std::uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffu) + (p10 & 0xffffffffu);
    *low = (mid << 32) | (p00 & 0xffffffffu);
    return p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
  };
  std::uint64_t low = 0;
  std::uint64_t high = multiply(engine(), &low);
  if (low < range) {
    const std::uint64_t threshold = (0 - range) % range;  // 2^64 mod range.
    while (low < threshold) high = multiply(engine(), &low);
  }
  return static_cast<int>(static_cast<std::uint32_t>(a) + static_cast<std::uint32_t>(high));
}

/// Normal variates N(mean, stddev^2) by the polar method; holds the second
/// value of each pair (see the file comment), so one sampler per stream.
class NormalSampler {
 public:
  explicit NormalSampler(double mean = 0.0, double stddev = 1.0) : mean_(mean), stddev_(stddev) {}

  double operator()(Engine& engine) {
    double z;
    if (saved_available_) {
      saved_available_ = false;
      z = saved_;
    } else {
      double u, v, s;
      do {
        u = 2.0 * Canonical(engine) - 1.0;
        v = 2.0 * Canonical(engine) - 1.0;
        s = u * u + v * v;
      } while (s > 1.0 || s == 0.0);
      const double m = std::sqrt(-2.0 * std::log(s) / s);
      saved_ = u * m;
      saved_available_ = true;
      z = v * m;
    }
    return z * stddev_ + mean_;
  }

  /// Forgets a held second value.
  void Reset() { saved_available_ = false; }

 private:
  double mean_;
  double stddev_;
  double saved_{0.0};
  bool saved_available_{false};
};

}  // namespace atc::random
