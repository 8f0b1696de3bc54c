#include "atc/eval/statistics.h"

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/test_meshes.h"

namespace atc::eval {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

struct QuantileCase {
  double p;
  double dof;
  double t;
};

// Reference quantiles computed with mpmath 1.3 at 40 significant digits
// (findroot on mpmath.betainc(dof/2, 1/2, 0, dof/(dof+t^2), regularized=True)/2
// = min(p, 1-p)), printed to 20 digits. scipy 1.10's stats.t.ppf was checked
// too, but it is off by up to 1e-9 relative at small dof, so it is no oracle.
constexpr QuantileCase kMpmathQuantiles[] = {
    {0.975, 0.5, 164.5576734804882408},    {0.9995, 0.5, 411396.46252626201053},
    {0.6, 0.5, 0.39797542678479058738},    {1e-12, 0.5, -1.0284911563163400532e+23},
    {0.995, 1, 63.656741162871524447},     {1e-06, 1, -318309.88618274348839},
    {0.975, 2, 4.3026527297494617894},     {0.975, 3, 3.1824463052837084359},
    {0.995, 3, 5.8409093097333554113},     {1e-06, 3, -103.2994677804193443},
    {0.975, 4, 2.7764451051977934898},     {0.975, 5, 2.5705818356363147828},
    {0.9995, 5, 6.8688266258812751318},    {1e-12, 5, -393.95695957760377025},
    {0.975, 7.5, 2.3330396268649740266},   {1e-06, 7.5, -13.052169759815302842},
    {0.975, 10, 2.2281388519862742245},    {0.995, 10, 3.1692726726169507118},
    {0.6, 10, 0.26018482949208017615},     {0.975, 30, 2.0422724563012378878},
    {0.6, 30, 0.25560536495191271444},     {1e-12, 30, -11.39721752331141119},
    {0.975, 100, 1.9839715185235518946},   {0.9995, 100, 3.3904913111642636132},
    {1e-12, 100, -8.0258255944932530634},  {0.975, 1000, 1.9623390808264081039},
    {1e-12, 1000, -7.1242289253144091385}, {0.975, 1e4, 1.9602012398906258778},
    {0.9995, 1e4, 3.2914999659416356914},  {0.975, 1e6, 1.9599663568141066553},
    {0.6, 1e6, 0.253347170537841622},      {1e-12, 1e6, -7.034572608411256618},
};

TEST(StudentTQuantile, MatchesHighPrecisionReference) {
  for (const QuantileCase& c : kMpmathQuantiles) {
    EXPECT_NEAR(StudentTQuantile(c.p, c.dof), c.t, 1e-12 * std::abs(c.t))
        << "p = " << c.p << ", dof = " << c.dof;
  }
}

// Closed forms of the quantile: dof = 1 is Cauchy, tan(pi (p - 1/2)); dof = 2
// is (2p - 1) / sqrt(2 p (1 - p)); dof = 4 is 2 sign(p - 1/2) sqrt(q - 1) with
// q = cos(acos(sqrt(a)) / 3) / sqrt(a), a = 4 p (1 - p) (Hill 1970; Shaw
// 2006, "Sampling Student's T distribution").
TEST(StudentTQuantile, MatchesClosedFormsForOneTwoAndFourDof) {
  for (double p = 0.0005; p < 1.0; p += 0.0123) {
    const double cauchy = std::tan(std::numbers::pi * (p - 0.5));
    EXPECT_NEAR(StudentTQuantile(p, 1), cauchy, 1e-12 * std::max(1.0, std::abs(cauchy))) << p;
    const double two = (2 * p - 1) / std::sqrt(2 * p * (1 - p));
    EXPECT_NEAR(StudentTQuantile(p, 2), two, 1e-12 * std::max(1.0, std::abs(two))) << p;
    const double a = 4 * p * (1 - p);
    const double q = std::cos(std::acos(std::sqrt(a)) / 3) / std::sqrt(a);
    const double four = (p < 0.5 ? -2 : 2) * std::sqrt(q - 1);
    EXPECT_NEAR(StudentTQuantile(p, 4), four, 1e-11 * std::max(1.0, std::abs(four))) << p;
  }
}

// Printed critical values t_{0.975, dof} to three decimals (NIST/SEMATECH
// e-Handbook of Statistical Methods, table 1.3.6.7.2).
TEST(StudentTQuantile, MatchesPrintedTable) {
  const double table[][2] = {{1, 12.706}, {2, 4.303},  {3, 3.182},  {5, 2.571},  {8, 2.306},
                             {10, 2.228}, {20, 2.086}, {30, 2.042}, {100, 1.984}};
  for (const auto& row : table) EXPECT_NEAR(StudentTQuantile(0.975, row[0]), row[1], 5e-4);
}

TEST(StudentTQuantile, InvertsTheDistributionFunctionAndIsOdd) {
  for (double dof : {0.7, 1.0, 3.0, 9.0, 25.0, 400.0}) {
    // Dyadic p, so that 1 - p is exact and the quantile must be exactly odd.
    for (double p : {0x1p-30, 0x1p-7, 0.1875, 0.4375, 0.5, 0.5625, 0.8125, 1 - 0x1p-7}) {
      const double t = StudentTQuantile(p, dof);
      EXPECT_NEAR(StudentTCdf(t, dof), p, 1e-12 * std::min(p, 1 - p)) << p << " " << dof;
      EXPECT_EQ(StudentTQuantile(1 - p, dof), -t) << p << " " << dof;
    }
  }
  EXPECT_EQ(StudentTQuantile(0, 3), -INFINITY);
  EXPECT_EQ(StudentTQuantile(1, 3), INFINITY);
  EXPECT_EQ(StudentTCdf(INFINITY, 3), 1.0);
  EXPECT_EQ(StudentTCdf(-INFINITY, 3), 0.0);
}

TEST(StudentTQuantile, RejectsBadArguments) {
  EXPECT_THAT([] { StudentTQuantile(1.5, 3); }, ThrowsMessage<Error>(HasSubstr("p must be")));
  EXPECT_THAT([] { StudentTQuantile(NAN, 3); }, ThrowsMessage<Error>(HasSubstr("p must be")));
  EXPECT_THAT([] { StudentTQuantile(0.9, 0); }, ThrowsMessage<Error>(HasSubstr("degrees")));
  EXPECT_THAT([] { StudentTQuantile(0.9, INFINITY); }, ThrowsMessage<Error>(HasSubstr("degrees")));
  EXPECT_THAT([] { StudentTCdf(NAN, 3); }, ThrowsMessage<Error>(HasSubstr("NaN")));
}

TEST(Summarize, SampleSdAndStudentInterval) {
  // Reference: scipy 1.10, np.std(v, ddof=1) and
  // stats.t.interval(0.95, 4, loc=mean, scale=stats.sem(v)).
  const std::vector<double> v = {0.12, 0.15, 0.11, 0.19, 0.14};
  const SampleSummary s = Summarize(v);
  EXPECT_EQ(s.n, 5);
  EXPECT_NEAR(s.mean, 0.142, 1e-15);
  EXPECT_NEAR(s.sd, 0.031144823004794875, 1e-15);
  EXPECT_NEAR(s.ci95_low, 0.10332859454451776, 1e-12);
  EXPECT_NEAR(s.ci95_high, 0.18067140545548227, 1e-12);
}

TEST(Summarize, SmallAndConstantSamples) {
  const SampleSummary empty = Summarize({});
  EXPECT_EQ(empty.n, 0);
  EXPECT_TRUE(std::isnan(empty.mean));
  EXPECT_TRUE(std::isnan(empty.sd));
  const std::vector<double> one = {0.3};
  const SampleSummary single = Summarize(one);
  EXPECT_EQ(single.mean, 0.3);
  EXPECT_TRUE(std::isnan(single.sd));
  EXPECT_TRUE(std::isnan(single.ci95_low));
  EXPECT_TRUE(std::isnan(single.ci95_high));
  const std::vector<double> constant = {0.25, 0.25, 0.25};
  const SampleSummary flat = Summarize(constant);
  EXPECT_EQ(flat.sd, 0.0);
  EXPECT_EQ(flat.ci95_low, 0.25);
  EXPECT_EQ(flat.ci95_high, 0.25);
  const std::vector<double> bad = {0.1, INFINITY};
  EXPECT_THAT([&] { Summarize(bad); }, ThrowsMessage<Error>(HasSubstr("value 1")));
}

// R's help page of wilcox.test, paired example (Hollander and Wolfe 1973, p.
// 29): R prints V = 40, p-value = 0.03906 (exact, 20/512); t.test(x, y,
// paired = TRUE) prints t = 3.0354, df = 8, p-value = 0.01618. The digits
// below are scipy 1.10 (ttest_rel, wilcoxon(method="exact")) and mpmath.
TEST(ComparePaired, HollanderWolfeExactExample) {
  const std::vector<double> x = {1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30};
  const std::vector<double> y = {0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29};
  const PairedComparison c = ComparePaired(x, y);
  EXPECT_EQ(c.n, 9);
  EXPECT_NEAR(c.mean_difference, 0.43188888888888893, 1e-15);
  EXPECT_NEAR(c.t, 3.03537541564859141, 1e-13);
  EXPECT_NEAR(c.t_p_value, 0.0161766274349080983, 1e-15);
  EXPECT_EQ(c.wilcoxon_w, 40);
  EXPECT_EQ(c.wilcoxon_p_value, 20.0 / 512);
}

// Student's sleep data (R `sleep`, Cushny and Peebles 1905): R prints
// t = -4.0621, df = 9, p-value = 0.002833 and, for wilcox.test(paired = TRUE),
// V = 0, p-value = 0.009091 with warnings about ties and zeroes (normal
// approximation). Digits: mpmath (t test), scipy 1.10 wilcoxon(zero_method=
// "wilcox", correction=True, method="approx").
TEST(ComparePaired, SleepDataWithTiesAndZeroUsesNormalApproximation) {
  const std::vector<double> g1 = {0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0};
  const std::vector<double> g2 = {1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4};
  const PairedComparison c = ComparePaired(g1, g2);
  EXPECT_EQ(c.n, 10);
  EXPECT_NEAR(c.mean_difference, -1.58, 1e-15);
  EXPECT_NEAR(c.t, -4.06212768338203651, 1e-13);
  EXPECT_NEAR(c.t_p_value, 0.00283289019738427105, 1e-15);
  EXPECT_EQ(c.wilcoxon_w, 0);
  EXPECT_NEAR(c.wilcoxon_p_value, 0.0090906980159250542, 1e-15);
}

// 60 pairs rounded to 1e-3 (numpy default_rng(7)), so several |d| tie.
// Reference: scipy 1.10 ttest_rel / wilcoxon(method="approx",
// correction=True); mpmath for the t test.
TEST(ComparePaired, SixtyPairsWithTies) {
  const std::vector<double> a = {
      0.3,   0.315, 0.286, 0.255, 0.277, 0.25,  0.303, 0.367, 0.275, 0.269, 0.324, 0.318,
      0.305, 0.253, 0.299, 0.335, 0.233, 0.277, 0.205, 0.236, 0.208, 0.288, 0.237, 0.314,
      0.308, 0.291, 0.174, 0.273, 0.298, 0.306, 0.223, 0.276, 0.251, 0.26,  0.353, 0.26,
      0.298, 0.344, 0.271, 0.294, 0.306, 0.303, 0.239, 0.304, 0.368, 0.223, 0.343, 0.306,
      0.268, 0.4,   0.338, 0.24,  0.304, 0.329, 0.291, 0.334, 0.297, 0.333, 0.372, 0.266};
  const std::vector<double> b = {
      0.274, 0.309, 0.262, 0.271, 0.274, 0.236, 0.256, 0.313, 0.295, 0.273, 0.285, 0.358,
      0.299, 0.236, 0.241, 0.294, 0.223, 0.268, 0.193, 0.17,  0.201, 0.277, 0.206, 0.298,
      0.294, 0.304, 0.154, 0.266, 0.243, 0.266, 0.204, 0.236, 0.241, 0.208, 0.333, 0.222,
      0.317, 0.314, 0.302, 0.335, 0.295, 0.31,  0.214, 0.217, 0.373, 0.222, 0.317, 0.271,
      0.253, 0.386, 0.297, 0.204, 0.315, 0.311, 0.27,  0.346, 0.269, 0.339, 0.323, 0.24};
  const PairedComparison c = ComparePaired(a, b);
  EXPECT_EQ(c.n, 60);
  EXPECT_NEAR(c.mean_difference, 0.0175, 1e-15);
  EXPECT_NEAR(c.t, 5.33843202606697214, 1e-12);
  EXPECT_NEAR(c.t_p_value, 1.56904010206999707e-6, 1e-18);
  EXPECT_EQ(c.wilcoxon_w, 1533);
  EXPECT_NEAR(c.wilcoxon_p_value, 5.4649644079440465e-06, 1e-18);
}

// Differences +-k, k = 1..n, negative where k - 1 is divisible by `every`.
std::vector<double> SignedIntegers(int n, int every) {
  std::vector<double> d;
  for (int i = 0; i < n; ++i) d.push_back((i % every == 0 ? -1.0 : 1.0) * (i + 1));
  return d;
}

// Reference: scipy 1.10 wilcoxon(d, method="exact") for n = 30 and 49 and
// method="approx", correction=True for n = 50 (where R switches too).
TEST(ComparePaired, ExactBelowFiftyNormalFromFifty) {
  const std::vector<double> zeros(50, 0.0);
  const std::vector<double> d30 = SignedIntegers(30, 3);
  const PairedComparison c30 = ComparePaired(d30, std::span(zeros).first(30));
  EXPECT_EQ(c30.wilcoxon_w, 320);
  EXPECT_NEAR(c30.wilcoxon_p_value, 0.07324407435953617, 1e-15);
  const std::vector<double> d49 = SignedIntegers(49, 4);
  const PairedComparison c49 = ComparePaired(d49, std::span(zeros).first(49));
  EXPECT_EQ(c49.wilcoxon_w, 900);
  EXPECT_NEAR(c49.wilcoxon_p_value, 0.003682032080742914, 1e-16);
  const std::vector<double> d50 = SignedIntegers(50, 4);
  const PairedComparison c50 = ComparePaired(d50, zeros);
  EXPECT_EQ(c50.wilcoxon_w, 950);
  EXPECT_NEAR(c50.wilcoxon_p_value, 0.0025968401273038957, 1e-16);
}

// Brute force: the exact two-sided p is the share of the 2^m sign patterns of
// the ranks whose W lies at least as far from the centre on the same side,
// doubled.
TEST(ComparePaired, ExactPValueMatchesEnumerationOfSignPatterns) {
  auto rng = atc::testing::MakeRng(17);
  std::normal_distribution<double> g(0.2, 1.0);
  for (int m = 1; m <= 12; ++m) {
    std::vector<double> a(m);
    std::vector<double> b(m);
    for (int i = 0; i < m; ++i) {
      a[i] = g(rng);
      b[i] = g(rng);
    }
    const PairedComparison c = ComparePaired(a, b);
    double w = 0;  // W+ by counting: rank of |d_i| = 1 + number of smaller |d|.
    for (int i = 0; i < m; ++i) {
      if (a[i] - b[i] <= 0) continue;
      int rank = 1;
      for (int j = 0; j < m; ++j) rank += std::abs(a[j] - b[j]) < std::abs(a[i] - b[i]);
      w += rank;
    }
    ASSERT_EQ(c.wilcoxon_w, w);
    std::uint64_t below = 0;
    std::uint64_t above = 0;
    for (std::uint64_t signs = 0; signs < (std::uint64_t{1} << m); ++signs) {
      int sum = 0;
      for (int r = 1; r <= m; ++r) sum += (signs >> (r - 1) & 1) ? r : 0;
      below += sum <= w;
      above += sum >= w;
    }
    const double p = std::min(1.0, 2.0 * std::min(below, above) / std::ldexp(1.0, m));
    EXPECT_DOUBLE_EQ(c.wilcoxon_p_value, p) << "m = " << m;
  }
}

TEST(ComparePaired, SwappingTheModesMirrorsTheStatistics) {
  const std::vector<double> x = {1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30};
  const std::vector<double> y = {0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29};
  const PairedComparison xy = ComparePaired(x, y);
  const PairedComparison yx = ComparePaired(y, x);
  EXPECT_DOUBLE_EQ(yx.t, -xy.t);
  EXPECT_DOUBLE_EQ(yx.t_p_value, xy.t_p_value);
  EXPECT_EQ(yx.wilcoxon_w, 9 * 10 / 2 - xy.wilcoxon_w);
  EXPECT_DOUBLE_EQ(yx.wilcoxon_p_value, xy.wilcoxon_p_value);
}

TEST(ComparePaired, DegenerateSamples) {
  const std::vector<double> a = {1.0, 2.0, 3.0};
  const std::vector<double> shifted = {0.5, 1.5, 2.5};
  const PairedComparison constant = ComparePaired(a, shifted);
  EXPECT_EQ(constant.t, INFINITY);
  EXPECT_EQ(constant.t_p_value, 0.0);
  EXPECT_EQ(constant.wilcoxon_w, 6);  // Ties: ranks 2, 2, 2, normal approximation.
  EXPECT_GT(constant.wilcoxon_p_value, 0.0);
  const PairedComparison same = ComparePaired(a, a);
  EXPECT_TRUE(std::isnan(same.t));
  EXPECT_TRUE(std::isnan(same.t_p_value));
  EXPECT_EQ(same.wilcoxon_w, 0);
  EXPECT_TRUE(std::isnan(same.wilcoxon_p_value));
  const std::vector<double> one_a = {1.0};
  const std::vector<double> one_b = {0.0};
  const PairedComparison single = ComparePaired(one_a, one_b);
  EXPECT_EQ(single.n, 1);
  EXPECT_TRUE(std::isnan(single.t));
  EXPECT_EQ(single.wilcoxon_w, 1);
  EXPECT_EQ(single.wilcoxon_p_value, 1.0);  // Exact: P(W >= 1) = 1/2, doubled.
}

TEST(ComparePaired, RejectsMismatchedOrNonFiniteInput) {
  const std::vector<double> a = {1.0, 2.0};
  const std::vector<double> b = {1.0};
  EXPECT_THAT([&] { ComparePaired(a, b); },
              ThrowsMessage<Error>(HasSubstr("2 values of a but 1 of b")));
  const std::vector<double> c = {1.0, NAN};
  EXPECT_THAT([&] { ComparePaired(a, c); },
              ThrowsMessage<Error>(HasSubstr("b value 1 is not finite")));
}

}  // namespace
}  // namespace atc::eval
