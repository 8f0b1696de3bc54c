#pragma once
/// @file
/// Statistics across users of an experiment: a sample summary with a
/// Student-t confidence interval of the mean, and paired comparisons of two
/// modes (paired t test and Wilcoxon signed-rank test).
///
/// Where this differs from DeviationStats (fit/deviation_stats.h): that one
/// describes the points of one cloud (population moments, divisor n); this
/// one treats each value as one draw of a random quantity (one user x trial)
/// and estimates the mean of its distribution, so the SD is the sample SD
/// (divisor n - 1) and the interval comes from Student's t with n - 1 degrees
/// of freedom.
///
/// The conventions follow R (`t.test`, `wilcox.test(paired = TRUE)`) so that a
/// lab can check a table with R or scipy; the tests hold values computed by
/// both.

#include <span>

namespace atc::eval {

/// Mean, sample standard deviation and two-sided 95 % confidence interval of
/// the mean of a sample.
///
/// n = 0: every field but n is NaN. n = 1: mean is the value, sd and the
/// interval are NaN (one value carries no spread). A constant sample of n >= 2
/// has sd = 0 and a zero-width interval.
struct SampleSummary {
  int n{0};
  double mean{0};       ///< sum x / n.
  double sd{0};         ///< sqrt(sum (x - mean)^2 / (n - 1)).
  double ci95_low{0};   ///< mean - t_{0.975, n-1} sd / sqrt(n).
  double ci95_high{0};  ///< mean + t_{0.975, n-1} sd / sqrt(n).
};

/// Summarises `values` (two-pass for the SD).
/// @throws atc::Error when a value is not finite (names its index).
SampleSummary Summarize(std::span<const double> values);

/// The p-quantile of Student's t distribution with `dof` degrees of freedom
/// (not necessarily an integer): the t with P(T <= t) = p.
///
/// Computed by inverting the distribution function, written with the
/// regularized incomplete beta function, P(|T| > t) = I_{dof/(dof+t^2)}(dof/2,
/// 1/2) (Abramowitz and Stegun 26.7.1), with a safeguarded Newton iteration on
/// the tail probability; the relative error is below 1e-12 for dof in
/// [0.5, 1e6] and p in [1e-12, 1 - 1e-12] (tested against closed forms for
/// dof = 1, 2, 4 and against tabulated values). p = 0 gives -inf, p = 1 +inf.
/// @throws atc::Error when p is outside [0, 1] or dof is not positive and
/// finite.
double StudentTQuantile(double p, double dof);

/// The distribution function P(T <= t) of Student's t with `dof` degrees of
/// freedom (the function StudentTQuantile inverts).
/// @throws atc::Error when t is NaN or dof is not positive and finite.
double StudentTCdf(double t, double dof);

/// A paired comparison of two modes measured on the same units (for the
/// experiment: the same user and trial in both modes), with differences
/// d_i = a_i - b_i.
///
/// Paired t test (R `t.test(a, b, paired = TRUE)`): t = mean(d) / (sd(d) /
/// sqrt(n)) with n - 1 degrees of freedom, two-sided p. n < 2 gives t = p =
/// NaN. Constant differences (sd = 0) give t = +-inf and p = 0 when the mean
/// difference is not zero, and t = p = NaN when every difference is zero.
///
/// Wilcoxon signed-rank test (R `wilcox.test(a, b, paired = TRUE)`): zero
/// differences are dropped (Wilcoxon's convention); the others are ranked by
/// |d| with mid-ranks for ties; W is the sum of the ranks of the positive
/// differences (R's V). With m < 50 nonzero differences and no ties the
/// two-sided p is exact (the null distribution of W counted over all 2^m sign
/// patterns); otherwise (m >= 50, ties, or zeros dropped) it is the normal
/// approximation with the tie-corrected variance m(m+1)(2m+1)/24 -
/// sum(t^3 - t)/48 and a continuity correction of 0.5, as R does. m = 0 gives
/// W = 0 and p = NaN. p values are capped at 1.
struct PairedComparison {
  int n{0};                    ///< Number of pairs.
  double mean_difference{0};   ///< mean(a - b).
  double t{0};                 ///< Paired t statistic.
  double t_p_value{0};         ///< Two-sided p of the paired t test.
  double wilcoxon_w{0};        ///< Sum of ranks of the positive differences.
  double wilcoxon_p_value{0};  ///< Two-sided p of the signed-rank test.
};

/// Compares a and b pair by pair.
/// @throws atc::Error when the sizes differ or a value is not finite (names
/// the side and index).
PairedComparison ComparePaired(std::span<const double> a, std::span<const double> b);

}  // namespace atc::eval
