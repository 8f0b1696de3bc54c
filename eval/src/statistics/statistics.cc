#include "atc/eval/statistics.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <vector>

#include "atc/common/error.h"

namespace atc::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Stirling's series remainder lgamma(x) - ((x - 1/2) log x - x + log(2 pi)/2)
// for x >= 20, where the first five terms leave an error below 1e-19.
double StirlingRemainder(double x) {
  const double r = 1.0 / (x * x);
  return (1.0 / 12 - r * (1.0 / 360 - r * (1.0 / 1260 - r * (1.0 / 1680 - r / 1188)))) / x;
}

// log B(a, b). The plain difference of lgamma values loses about
// lgamma(a) * eps for large a (at dof = 1e6, a relative 1e-9 in the t tail),
// so for a large argument the ratio Gamma(q + p) / Gamma(q) is written with
// Stirling's series, whose large terms cancel analytically (log1p).
double LogBeta(double a, double b) {
  const double p = std::min(a, b);
  const double q = std::max(a, b);
  if (q < 20) return std::lgamma(p) + std::lgamma(q) - std::lgamma(p + q);
  // log Gamma(q + p) - log Gamma(q).
  const double log_ratio = (q - 0.5) * std::log1p(p / q) + p * std::log(q + p) - p +
                           StirlingRemainder(q + p) - StirlingRemainder(q);
  return std::lgamma(p) - log_ratio;
}

// Continued fraction of the incomplete beta function (modified Lentz), which
// converges for x < (a + 1) / (a + b + 2) (Numerical Recipes 6.4). For large
// a and x near 1 (the t tail at many degrees of freedom) both x's rounding and
// the fraction's own rounding are amplified by about a (at dof = 1e6, a
// relative 4e-11 in double), so x comes in long double and the fraction runs
// in long double (x86-64: 64-bit mantissa); measured against mpmath, the tail
// at dof = 1e6 is then within a relative 5e-14.
double BetaContinuedFraction(double a_in, double b_in, long double x) {
  using Real = long double;
  const Real a = a_in;
  const Real b = b_in;
  constexpr Real kTiny = 1e-300L;
  constexpr Real kEps = std::numeric_limits<Real>::epsilon();
  constexpr int kMaxIterations = 1000000;
  auto guard = [](Real v) { return std::abs(v) < kTiny ? kTiny : v; };
  Real c = 1;
  Real d = 1 / guard(1 - (a + b) * x / (a + 1));
  Real h = d;
  for (int m = 1; m <= kMaxIterations; ++m) {
    const Real m2 = 2 * m;
    Real aa = m * (b - m) * x / ((a - 1 + m2) * (a + m2));
    d = 1 / guard(1 + aa * d);
    c = guard(1 + aa / c);
    h *= d * c;
    aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + 1 + m2));
    d = 1 / guard(1 + aa * d);
    c = guard(1 + aa / c);
    const Real delta = d * c;
    h *= delta;
    if (std::abs(delta - 1) < kEps) return static_cast<double>(h);
  }
  ATC_DEMAND(false && "incomplete beta continued fraction did not converge");
  return kNaN;
}

// Regularized incomplete beta I_x(a, b), with y = 1 - x given separately so
// that neither loses digits when it is small.
double IncompleteBeta(double a, double b, long double x, long double y) {
  if (x <= 0) return 0.0;
  if (y <= 0) return 1.0;
  const long double log_x = x > 0.5L ? std::log1p(-y) : std::log(x);
  const long double log_y = y > 0.5L ? std::log1p(-x) : std::log(y);
  const double front = static_cast<double>(std::exp(a * log_x + b * log_y - LogBeta(a, b)));
  if (x < (a + 1.0) / (a + b + 2.0)) return front * BetaContinuedFraction(a, b, x) / a;
  return 1.0 - front * BetaContinuedFraction(b, a, y) / b;
}

// P(T > t) for t >= 0: I_{dof/(dof+t^2)}(dof/2, 1/2) / 2 (A&S 26.7.1). x and
// y in long double: at many degrees of freedom x is close to 1 and its
// rounding would be amplified by dof / 2.
double UpperTail(double t, double dof) {
  if (std::isinf(t)) return 0.0;
  const long double s = static_cast<long double>(t) / std::sqrt(static_cast<long double>(dof));
  long double x = 0;
  long double y = 0;
  if (s > 1e150L) {  // s^2 would overflow a double-range computation.
    x = 1 / s / s;
    y = 1;
  } else {
    x = 1 / (1 + s * s);
    y = s * s / (1 + s * s);
  }
  return 0.5 * IncompleteBeta(0.5 * dof, 0.5, x, y);
}

// Density of Student's t.
double Density(double t, double dof) {
  const double s = t / std::sqrt(dof);
  return std::exp(-LogBeta(0.5 * dof, 0.5) - 0.5 * std::log(dof) -
                  0.5 * (dof + 1.0) * std::log1p(s * s));
}

// The t >= 0 with P(T > t) = q, for 0 < q < 1/2: Newton's method on
// log P(T > t) (nearly linear in t for the normal-like centre and in log t
// for heavy tails), kept inside a bracket that bisection shrinks whenever a
// Newton step would leave it.
double InverseUpperTail(double q, double dof) {
  double lo = 0.0;
  double hi = 1.0;
  while (UpperTail(hi, dof) > q) {
    lo = hi;
    hi *= 2.0;
    if (std::isinf(hi)) return kInf;
  }
  const double log_q = std::log(q);
  double t = 0.5 * (lo + hi);
  for (int i = 0; i < 400; ++i) {
    const double tail = UpperTail(t, dof);
    if (tail > q) {
      lo = t;
    } else if (tail < q) {
      hi = t;
    } else {
      return t;
    }
    // d log(tail) / dt = -density / tail.
    const double step = (std::log(tail) - log_q) * tail / Density(t, dof);
    double next = t + step;
    if (!(next > lo && next < hi)) {
      next = (lo > 0 && hi > 4 * lo) ? std::sqrt(lo * hi) : 0.5 * (lo + hi);
    }
    if (std::abs(next - t) <= 1e-15 * t || hi - lo <= 4e-16 * hi) return next;
    t = next;
  }
  return t;
}

void CheckDof(double dof) {
  ATC_THROW_UNLESS(std::isfinite(dof) && dof > 0,
                   "Student t: degrees of freedom must be positive and finite, got " << dof);
}

// Sum of all 2^m sign patterns' W = k, k = 0 .. m(m+1)/2 (the null
// distribution of the signed-rank statistic without ties, times 2^m). Exact
// in double: the counts stay below 2^53 for m < 53.
std::vector<double> SignedRankCounts(int m) {
  const int max_w = m * (m + 1) / 2;
  std::vector<double> counts(static_cast<std::size_t>(max_w) + 1, 0.0);
  counts[0] = 1.0;
  for (int rank = 1; rank <= m; ++rank) {
    for (int k = rank * (rank + 1) / 2; k >= rank; --k) counts[k] += counts[k - rank];
  }
  return counts;
}

struct SignedRanks {
  int m{0};            // Nonzero differences.
  double w_plus{0};    // Sum of the ranks of the positive ones.
  double tie_term{0};  // sum (t^3 - t) over groups of tied |d|.
  bool has_ties{false};
};

SignedRanks RankDifferences(const std::vector<double>& d) {
  std::vector<double> nonzero;
  for (double v : d) {
    if (v != 0) nonzero.push_back(v);
  }
  std::sort(nonzero.begin(), nonzero.end(),
            [](double x, double y) { return std::abs(x) < std::abs(y); });
  SignedRanks r;
  r.m = static_cast<int>(nonzero.size());
  for (std::size_t i = 0; i < nonzero.size();) {
    std::size_t j = i;
    while (j < nonzero.size() && std::abs(nonzero[j]) == std::abs(nonzero[i])) ++j;
    const double group = static_cast<double>(j - i);
    const double mid_rank = 0.5 * static_cast<double>(i + 1 + j);  // Ranks i+1 .. j.
    for (std::size_t k = i; k < j; ++k) {
      if (nonzero[k] > 0) r.w_plus += mid_rank;
    }
    if (group > 1) {
      r.has_ties = true;
      r.tie_term += group * group * group - group;
    }
    i = j;
  }
  return r;
}

double WilcoxonPValue(const SignedRanks& r, bool zeros_dropped) {
  const double m = r.m;
  if (r.m == 0) return kNaN;
  const double centre = m * (m + 1) / 4;
  if (r.m < 50 && !r.has_ties && !zeros_dropped) {
    const std::vector<double> counts = SignedRankCounts(r.m);
    const int w = static_cast<int>(std::lround(r.w_plus));
    double tail = 0;  // P(W <= w) or P(W >= w), whichever is the smaller side.
    if (r.w_plus > centre) {
      for (std::size_t k = static_cast<std::size_t>(w); k < counts.size(); ++k) tail += counts[k];
    } else {
      for (int k = 0; k <= w; ++k) tail += counts[static_cast<std::size_t>(k)];
    }
    return std::min(1.0, 2.0 * std::ldexp(tail, -r.m));
  }
  const double sigma = std::sqrt(m * (m + 1) * (2 * m + 1) / 24 - r.tie_term / 48);
  double z = r.w_plus - centre;
  z -= (z > 0 ? 0.5 : (z < 0 ? -0.5 : 0.0));
  z /= sigma;
  return std::min(1.0, std::erfc(std::abs(z) / std::numbers::sqrt2));
}

void CheckFinite(std::span<const double> values, const char* what) {
  for (std::size_t i = 0; i < values.size(); ++i) {
    ATC_THROW_UNLESS(std::isfinite(values[i]),
                     what << " " << i << " is not finite (" << values[i] << ")");
  }
}

}  // namespace

double StudentTCdf(double t, double dof) {
  CheckDof(dof);
  ATC_THROW_UNLESS(!std::isnan(t), "Student t distribution function: t is NaN");
  return t < 0 ? UpperTail(-t, dof) : 1.0 - UpperTail(t, dof);
}

double StudentTQuantile(double p, double dof) {
  CheckDof(dof);
  ATC_THROW_UNLESS(p >= 0 && p <= 1, "Student t quantile: p must be in [0, 1], got " << p);
  if (p == 0) return -kInf;
  if (p == 1) return kInf;
  if (p == 0.5) return 0.0;
  // 1 - p is exact for p >= 1/2 (Sterbenz), so the smaller tail loses nothing.
  return p < 0.5 ? -InverseUpperTail(p, dof) : InverseUpperTail(1.0 - p, dof);
}

SampleSummary Summarize(std::span<const double> values) {
  CheckFinite(values, "value");
  SampleSummary s;
  s.n = static_cast<int>(values.size());
  s.mean = s.sd = s.ci95_low = s.ci95_high = kNaN;
  if (s.n == 0) return s;
  double sum = 0;
  for (double v : values) sum += v;
  s.mean = sum / s.n;
  if (s.n < 2) return s;
  double squares = 0;
  for (double v : values) squares += (v - s.mean) * (v - s.mean);
  s.sd = std::sqrt(squares / (s.n - 1));
  const double half_width = StudentTQuantile(0.975, s.n - 1) * s.sd / std::sqrt(s.n);
  s.ci95_low = s.mean - half_width;
  s.ci95_high = s.mean + half_width;
  return s;
}

PairedComparison ComparePaired(std::span<const double> a, std::span<const double> b) {
  ATC_THROW_UNLESS(a.size() == b.size(),
                   "paired comparison: " << a.size() << " values of a but " << b.size() << " of b");
  CheckFinite(a, "paired comparison: a value");
  CheckFinite(b, "paired comparison: b value");
  std::vector<double> d(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  const SampleSummary s = Summarize(d);
  PairedComparison c;
  c.n = s.n;
  c.mean_difference = s.mean;
  c.t = c.t_p_value = kNaN;
  if (c.n >= 2 && s.sd > 0) {
    c.t = s.mean / (s.sd / std::sqrt(c.n));
    c.t_p_value = std::min(1.0, 2.0 * UpperTail(std::abs(c.t), c.n - 1));
  } else if (c.n >= 2 && s.mean != 0) {
    c.t = s.mean > 0 ? kInf : -kInf;
    c.t_p_value = 0.0;
  }
  const SignedRanks ranks = RankDifferences(d);
  c.wilcoxon_w = ranks.w_plus;
  c.wilcoxon_p_value = WilcoxonPValue(ranks, ranks.m < c.n);
  return c;
}

}  // namespace atc::eval
