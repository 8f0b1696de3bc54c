#include "atc/eval/operator/multisine_sin.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace atc::eval {
namespace {

// Distance of `value` from the long double reference, in ulps of the double
// nearest the reference (the oracle: x87 extended precision, 64-bit mantissa,
// so its own error is far below a double ulp).
double UlpError(double value, long double reference) {
  const double nearest = static_cast<double>(reference);
  const double ulp = std::nextafter(std::abs(nearest), std::numeric_limits<double>::infinity()) -
                     std::abs(nearest);
  return static_cast<double>(std::abs(static_cast<long double>(value) - reference) / ulp);
}

TEST(MultisineSin, WithinOneUlpOfLongDoubleOverTheMultisinesRange) {
  static_assert(std::numeric_limits<long double>::digits >= 64, "needs an extended long double");
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  double worst = 0.0;
  // The multisines' arguments: omega t + phase, up to 2 pi 12 Hz x 1000 s.
  for (const double range : {1.0, 10.0, 1e3, 1e5, 8e5}) {
    for (int i = 0; i < 200000; ++i) {
      const double x = range * (2.0 * uniform(rng) - 1.0);
      worst = std::max(worst, UlpError(SinFdlibm(x), sinl(static_cast<long double>(x))));
    }
  }
  EXPECT_LE(worst, 1.0);
}

TEST(MultisineSin, ExactAtQuadrantsAndSymmetric) {
  EXPECT_EQ(SinFdlibm(0.0), 0.0);
  EXPECT_EQ(SinFdlibm(M_PI / 2), 1.0);
  EXPECT_EQ(SinFdlibm(-M_PI / 2), -1.0);
  EXPECT_EQ(SinFdlibm(3 * M_PI / 2), -1.0);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uniform(-1e4, 1e4);
  for (int i = 0; i < 10000; ++i) {
    const double x = uniform(rng);
    EXPECT_EQ(SinFdlibm(-x), -SinFdlibm(x)) << x;
  }
}

// Near multiples of pi / 2, where the reduction cancels most: the arguments
// closest to k pi / 2 among the doubles next to it.
TEST(MultisineSin, AccurateNextToMultiplesOfHalfPi) {
  double worst = 0.0;
  for (int k = 1; k < 200000; k += 7) {
    double x = static_cast<double>(k * 1.5707963267948966192313216916397514L);
    for (int step = 0; step < 3; ++step) {
      worst = std::max(worst, UlpError(SinFdlibm(x), sinl(static_cast<long double>(x))));
      x = std::nextafter(x, 1e300);
    }
  }
  EXPECT_LE(worst, 1.0);
}

}  // namespace
}  // namespace atc::eval
