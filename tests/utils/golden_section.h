#pragma once
/// @file
/// Golden-section search, the one-dimensional minimiser of the test oracles
/// (brute_force.cc, eval/milling/capsule_oracle.h). It needs only function
/// values, no derivative or closed form, which is what keeps those oracles
/// independent of the library code they check.

#include <algorithm>
#include <optional>

namespace atc::testing {

/// A bracket [lo, hi] that holds the minimiser.
struct Bracket {
  double lo;
  double hi;
};

/// Narrows [lo, hi] around the minimiser of `f`, which must be unimodal there
/// (the oracles' distances are convex), until the bracket is at most `tol`
/// wide or `max_iterations` have run. Before every step `give_up(f_best,
/// width)` is asked, with f_best the smaller of the two probes and width the
/// bracket's: returning true ends the search with nullopt (a caller that
/// knows a bound on |f'| uses it to stop once the minimum provably exceeds
/// what it looks for). On ties the left part is kept; either keeps the
/// minimiser of a convex f.
template <typename F, typename GiveUp>
std::optional<Bracket> GoldenSection(const F& f, double lo, double hi, double tol,
                                     int max_iterations, const GiveUp& give_up) {
  constexpr double kInvPhi = 0.6180339887498949;  // (sqrt(5) - 1) / 2
  double x1 = hi - kInvPhi * (hi - lo);
  double x2 = lo + kInvPhi * (hi - lo);
  double f1 = f(x1);
  double f2 = f(x2);
  for (int it = 0; it < max_iterations && hi - lo > tol; ++it) {
    if (give_up(std::min(f1, f2), hi - lo)) return std::nullopt;
    if (f1 <= f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - kInvPhi * (hi - lo);
      f1 = f(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + kInvPhi * (hi - lo);
      f2 = f(x2);
    }
  }
  return Bracket{lo, hi};
}

/// GoldenSection without an early end.
template <typename F>
Bracket GoldenSection(const F& f, double lo, double hi, double tol, int max_iterations) {
  return *GoldenSection(f, lo, hi, tol, max_iterations, [](double, double) { return false; });
}

}  // namespace atc::testing
