// The project's own random variates (atc/common/random.h): identical to
// libstdc++'s distributions on libstdc++, and fixed golden values everywhere.

#include "atc/common/random.h"

#include <cstdint>
#include <cstring>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace atc::random {
namespace {

std::uint64_t Bits(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

// The engine is the standard's: [rand.predef] fixes its 10000th output.
TEST(RandomTest, EngineIsTheStandardMt19937_64) {
  Engine e;
  e.discard(9999);
  EXPECT_EQ(e(), 9981545732273789042ull);
}

TEST(RandomTest, CanonicalIsTheTopOfOneDrawAndBelowOne) {
  Engine a(7), b(7);
  for (int i = 0; i < 10000; ++i) {
    const std::uint64_t x = b();
    const double c = Canonical(a);
    // Oracle: long double holds every 64-bit integer exactly on x86; the
    // double rounding of x / 2^64 equals rounding x itself, then scaling.
    const double expected = std::ldexp(static_cast<double>(x), -64);
    ASSERT_EQ(Bits(c), Bits(expected >= 1.0 ? std::nextafter(1.0, 0.0) : expected));
    ASSERT_LT(c, 1.0);
    ASSERT_GE(c, 0.0);
  }
}

TEST(RandomTest, CanonicalOfTheLargestDrawsIsTheLargestDoubleBelowOne) {
  // 2^64 - 1 .. 2^64 - 2^10 round to 2^64 as doubles: clamped below 1.
  EXPECT_EQ(CanonicalFromBits(UINT64_MAX), std::nextafter(1.0, 0.0));
  EXPECT_EQ(CanonicalFromBits(UINT64_MAX - 1000), std::nextafter(1.0, 0.0));
  EXPECT_EQ(CanonicalFromBits(0), 0.0);
  EXPECT_EQ(CanonicalFromBits(1ull << 63), 0.5);
  EXPECT_EQ(CanonicalFromBits(1), 0x1.0p-64);
}

// Golden values: seed 20261220, computed with this header on libstdc++ 12
// (where they equal the std:: distributions, see below). Any change here
// changes every simulated run.
TEST(RandomTest, GoldenValues) {
  Engine e(20261220);
  const double canon[] = {0x1.c233ef6d20d28p-4, 0x1.062ec8d8cbb2dp-1, 0x1.cc60d992d22c7p-4,
                          0x1.18ac0478a52abp-2};
  for (double v : canon) EXPECT_EQ(Bits(Canonical(e)), Bits(v));
  const double ureal[] = {-0x1.37664ae63de2fp+3, -0x1.37dcbdc488a6ep+2, -0x1.73a48fe765p-6,
                          -0x1.a935cfab16ae8p+2};
  for (double v : ureal) EXPECT_EQ(Bits(UniformReal(e, -12.0, 12.0)), Bits(v));
  for (int v : {2492, 3023, 2825, 3289}) EXPECT_EQ(UniformInt(e, 1200, 3500), v);
  for (int v : {-1, -4, -2, -3}) EXPECT_EQ(UniformInt(e, -7, 3), v);
  NormalSampler n(0.0, 0.15);
  const double normal[] = {0x1.a11cc418b14adp-3, 0x1.649d3b8adf8b1p-5, -0x1.5025bd83a0a93p-4,
                           -0x1.03febd78f3c4ep-11, 0x1.67a1be5b9f752p-9};
  for (double v : normal) EXPECT_EQ(Bits(n(e)), Bits(v));
  EXPECT_EQ(e(), 14468980492648680662ull);  // Same number of draws consumed.
}

TEST(RandomTest, UniformIntStaysInRangeAtTheEdges) {
  Engine e(3);
  for (int i = 0; i < 1000; ++i) EXPECT_EQ(UniformInt(e, 5, 5), 5);
  int lo = std::numeric_limits<int>::max(), hi = std::numeric_limits<int>::min();
  for (int i = 0; i < 20000; ++i) {
    const int v = UniformInt(e, -3, 4);
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  EXPECT_EQ(lo, -3);
  EXPECT_EQ(hi, 4);
}

TEST(RandomTest, NormalMomentsAreStandard) {
  Engine e(11);
  NormalSampler n(2.0, 0.5);
  double sum = 0, sum2 = 0;
  const int count = 200000;
  for (int i = 0; i < count; ++i) {
    const double z = (n(e) - 2.0) / 0.5;
    sum += z;
    sum2 += z * z;
  }
  // Standard errors: 1/sqrt(n) = 0.0022 for the mean, sqrt(2/n) = 0.0032
  // for the variance; 5 sigma bounds.
  EXPECT_NEAR(sum / count, 0.0, 0.012);
  EXPECT_NEAR(sum2 / count, 1.0, 0.016);
}

#if defined(__GLIBCXX__)
// On libstdc++ the project's transforms are, bit for bit, the std:: ones, so
// runs computed with std:: distributions before keep their numbers.
TEST(RandomTest, EqualsLibstdcxxDistributions) {
  for (std::uint64_t seed : {1ull, 42ull, 1000003ull * 3 + 7}) {
    Engine a(seed), b(seed);
    for (int i = 0; i < 20000; ++i) {
      ASSERT_EQ(Bits(Canonical(a)), Bits(std::generate_canonical<double, 53>(b)));
    }
    std::uniform_real_distribution<double> ur(-12.0, 12.0), uc(std::cos(1.48), 1.0);
    for (int i = 0; i < 20000; ++i) {
      ASSERT_EQ(Bits(UniformReal(a, -12.0, 12.0)), Bits(ur(b)));
      ASSERT_EQ(Bits(UniformReal(a, std::cos(1.48), 1.0)), Bits(uc(b)));
    }
    for (auto [lo, hi] :
         {std::pair{1200, 3500}, std::pair{-7, 3}, std::pair{5, 5},
          std::pair{0, std::numeric_limits<int>::max()},
          std::pair{std::numeric_limits<int>::min(), 0},
          std::pair{std::numeric_limits<int>::min(), std::numeric_limits<int>::max()}}) {
      std::uniform_int_distribution<int> ui(lo, hi);
      for (int i = 0; i < 5000; ++i) ASSERT_EQ(UniformInt(a, lo, hi), ui(b)) << lo << " " << hi;
    }
    NormalSampler n(0.0, 1.0), m(-1.5, 0.15);
    std::normal_distribution<double> sn(0.0, 1.0), sm(-1.5, 0.15);
    for (int i = 0; i < 20001; ++i) {  // Odd: ends with a held second value.
      ASSERT_EQ(Bits(n(a)), Bits(sn(b)));
      ASSERT_EQ(Bits(m(a)), Bits(sm(b)));
    }
    ASSERT_EQ(a, b);  // Same engine state: the same draws were consumed.
  }
}
#endif

}  // namespace
}  // namespace atc::random
