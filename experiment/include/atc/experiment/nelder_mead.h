#pragma once
/// @file
/// A bounded Nelder-Mead simplex minimiser (Nelder and Mead, Comput. J. 7:308,
/// 1965; the coefficients of Lagarias et al., SIAM J. Optim. 9:112, 1998:
/// reflection 1, expansion 2, contraction 1/2, shrink 1/2), for objectives
/// without derivatives: `atc fit-operators` minimises the squared distance of
/// simulated table means from the paper's, each value a whole simulated
/// experiment.
///
/// Bounds: every point the simplex proposes is projected onto the box
/// [lower, upper] (per coordinate clamping) before it is evaluated, so the
/// objective never sees a point outside the box. A point the simplex proposes
/// twice (a projection onto a face often does) is looked up, not evaluated
/// again: evaluations are the expensive part. The method has no randomness;
/// with a deterministic objective the whole run is deterministic.
///
/// The objective may return +infinity for a point it cannot use (an
/// inconsistent operator profile); such a point ranks worst and the simplex
/// moves away from it. NaN is treated as +infinity.

#include <functional>
#include <string>
#include <vector>

namespace atc::experiment {

struct NelderMeadOptions {
  /// Objective evaluations at most (the start point included); >= 1.
  int max_evaluations{100};
  /// Converged when every vertex is within x_tolerance * (upper - lower) of
  /// the best vertex in every coordinate ...
  double x_tolerance{1e-6};
  /// ... and every vertex's value is within f_tolerance of the best's.
  double f_tolerance{1e-10};
  /// @throws atc::Error naming the field.
  void Validate() const;
};

/// One objective evaluation, in the order they ran.
struct NelderMeadEvaluation {
  std::vector<double> x;
  double f{0.0};  ///< +infinity when the objective could not use the point.
};

struct NelderMeadResult {
  std::vector<double> best_x;
  double best_f{0.0};
  int best_evaluation{0};  ///< Index into history.
  bool converged{false};   ///< The tolerances were met (else the budget ran out).
  /// "converged", "max_evaluations", or "stalled" (many steps without a new
  /// point and without meeting the tolerances; a discontinuous objective).
  std::string stop_reason;
  std::vector<NelderMeadEvaluation> history;
};

using NelderMeadObjective = std::function<double(const std::vector<double>& x)>;

/// Minimises `f` from `start` inside [lower, upper]. The initial simplex is
/// start and start + step[i] e_i for each coordinate i (start - step[i] e_i
/// when that leaves the box less; the vertex is then projected).
/// @param step per coordinate, > 0.
/// @throws atc::Error for mismatched sizes, an empty problem, lower > upper,
///   a start outside the box, a step <= 0 or non-finite, or a start at which
///   `f` is not finite (there is nothing to improve on).
NelderMeadResult MinimizeNelderMead(const NelderMeadObjective& f, const std::vector<double>& start,
                                    const std::vector<double>& lower,
                                    const std::vector<double>& upper,
                                    const std::vector<double>& step,
                                    const NelderMeadOptions& options);

}  // namespace atc::experiment
