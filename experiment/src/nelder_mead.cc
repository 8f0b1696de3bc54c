// Bounded Nelder-Mead; see nelder_mead.h for the method and its choices.
#include "atc/experiment/nelder_mead.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "atc/common/error.h"

namespace atc::experiment {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

using Point = std::vector<double>;

// The objective behind the box projection, the cache and the budget. Once the
// budget is spent a new point yields +infinity and sets exhausted(); the
// caller stops at the end of its step and takes the best from the history.
class BoundedObjective {
 public:
  BoundedObjective(const NelderMeadObjective& f, const Point& lower, const Point& upper,
                   int max_evaluations, std::vector<NelderMeadEvaluation>* history)
      : f_(f), lower_(lower), upper_(upper), max_(max_evaluations), history_(history) {}

  // Projects x onto the box in place and returns its value.
  double operator()(Point& x) {
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::clamp(x[i], lower_[i], upper_[i]);
    if (const auto it = cache_.find(x); it != cache_.end()) return it->second;
    if (static_cast<int>(history_->size()) >= max_) {
      exhausted_ = true;
      return kInf;
    }
    double v = f_(x);
    if (std::isnan(v)) v = kInf;
    history_->push_back({x, v});
    cache_.emplace(x, v);
    return v;
  }
  bool exhausted() const { return exhausted_; }

 private:
  const NelderMeadObjective& f_;
  const Point& lower_;
  const Point& upper_;
  int max_;
  std::vector<NelderMeadEvaluation>* history_;
  std::map<Point, double> cache_;
  bool exhausted_{false};
};

void CheckProblem(const Point& start, const Point& lower, const Point& upper, const Point& step) {
  const std::size_t n = start.size();
  ATC_THROW_UNLESS(n > 0, "Nelder-Mead: no coordinates to minimise over");
  ATC_THROW_UNLESS(lower.size() == n && upper.size() == n && step.size() == n,
                   "Nelder-Mead: start has " << n << " coordinates, lower " << lower.size()
                                             << ", upper " << upper.size() << ", step "
                                             << step.size());
  for (std::size_t i = 0; i < n; ++i) {
    ATC_THROW_UNLESS(std::isfinite(lower[i]) && std::isfinite(upper[i]) && lower[i] <= upper[i],
                     "Nelder-Mead: coordinate " << i << ": bounds [" << lower[i] << ", " << upper[i]
                                                << "] are not a finite interval");
    ATC_THROW_UNLESS(start[i] >= lower[i] && start[i] <= upper[i],
                     "Nelder-Mead: coordinate " << i << ": start " << start[i] << " outside ["
                                                << lower[i] << ", " << upper[i] << "]");
    ATC_THROW_UNLESS(std::isfinite(step[i]) && step[i] > 0.0, "Nelder-Mead: coordinate "
                                                                  << i << ": step " << step[i]
                                                                  << " is not a positive number");
  }
}

// a + t (b - a), coordinate-wise.
Point Along(const Point& a, const Point& b, double t) {
  Point out(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) out[i] = a[i] + t * (b[i] - a[i]);
  return out;
}

struct Simplex {
  std::vector<Point> x;
  std::vector<double> f;

  void Sort() {
    std::vector<std::size_t> order(x.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    // Stable: ties keep their older vertex first, so the run is deterministic.
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return f[a] < f[b]; });
    std::vector<Point> xs;
    std::vector<double> fs;
    for (std::size_t k : order) {
      xs.push_back(x[k]);
      fs.push_back(f[k]);
    }
    x = std::move(xs);
    f = std::move(fs);
  }

  bool Converged(const Point& lower, const Point& upper, const NelderMeadOptions& o) const {
    for (std::size_t v = 1; v < x.size(); ++v) {
      if (!(std::abs(f[v] - f[0]) <= o.f_tolerance)) return false;
      for (std::size_t i = 0; i < x[v].size(); ++i) {
        if (std::abs(x[v][i] - x[0][i]) > o.x_tolerance * (upper[i] - lower[i])) return false;
      }
    }
    return true;
  }
};

Simplex InitialSimplex(const Point& start, const Point& lower, const Point& upper,
                       const Point& step, BoundedObjective& eval) {
  Simplex s;
  Point x0 = start;
  const double f0 = eval(x0);
  ATC_THROW_UNLESS(std::isfinite(f0), "Nelder-Mead: the objective is not finite at the start");
  s.x.push_back(x0);
  s.f.push_back(f0);
  for (std::size_t i = 0; i < start.size(); ++i) {
    Point v = start;
    // Step toward the side with more room, so the projection shortens it least.
    const bool up = upper[i] - start[i] >= start[i] - lower[i];
    v[i] += up ? step[i] : -step[i];
    const double fv = eval(v);
    s.x.push_back(v);
    s.f.push_back(fv);
  }
  return s;
}

// One Nelder-Mead step on a sorted simplex (Lagarias et al. 1998, Sec. 2).
void Step(Simplex& s, BoundedObjective& eval) {
  const std::size_t n = s.x.size() - 1;
  Point centroid(s.x[0].size(), 0.0);
  for (std::size_t v = 0; v < n; ++v) {
    for (std::size_t i = 0; i < centroid.size(); ++i) centroid[i] += s.x[v][i] / double(n);
  }
  const Point& worst = s.x[n];
  Point xr = Along(centroid, worst, -1.0);
  const double fr = eval(xr);
  if (fr < s.f[0]) {
    Point xe = Along(centroid, worst, -2.0);
    const double fe = eval(xe);
    if (fe < fr) {
      s.x[n] = xe, s.f[n] = fe;
    } else {
      s.x[n] = xr, s.f[n] = fr;
    }
    return;
  }
  if (fr < s.f[n - 1]) {
    s.x[n] = xr, s.f[n] = fr;
    return;
  }
  // Contraction: outside when the reflection beat the worst, else inside.
  const bool outside = fr < s.f[n];
  Point xc = Along(centroid, worst, outside ? -0.5 : 0.5);
  const double fc = eval(xc);
  if (outside ? fc <= fr : fc < s.f[n]) {
    s.x[n] = xc, s.f[n] = fc;
    return;
  }
  for (std::size_t v = 1; v <= n; ++v) {
    s.x[v] = Along(s.x[0], s.x[v], 0.5);
    s.f[v] = eval(s.x[v]);
  }
}

}  // namespace

void NelderMeadOptions::Validate() const {
  ATC_THROW_UNLESS(max_evaluations >= 1,
                   "Nelder-Mead: field 'max_evaluations': expected >= 1, got " << max_evaluations);
  ATC_THROW_UNLESS(
      std::isfinite(x_tolerance) && x_tolerance >= 0.0,
      "Nelder-Mead: field 'x_tolerance': expected a finite number >= 0, got " << x_tolerance);
  ATC_THROW_UNLESS(
      std::isfinite(f_tolerance) && f_tolerance >= 0.0,
      "Nelder-Mead: field 'f_tolerance': expected a finite number >= 0, got " << f_tolerance);
}

NelderMeadResult MinimizeNelderMead(const NelderMeadObjective& f, const std::vector<double>& start,
                                    const std::vector<double>& lower,
                                    const std::vector<double>& upper,
                                    const std::vector<double>& step,
                                    const NelderMeadOptions& options) {
  options.Validate();
  CheckProblem(start, lower, upper, step);
  NelderMeadResult result;
  BoundedObjective eval(f, lower, upper, options.max_evaluations, &result.history);
  Simplex s = InitialSimplex(start, lower, upper, step, eval);
  // Every step either evaluates a new point or shrinks the simplex toward its
  // best vertex, so the loop ends; the cap only guards against a simplex whose
  // points are all cached while its values stay apart (a discontinuous f).
  const long max_steps = 1000L + 100L * options.max_evaluations;
  result.stop_reason = "max_evaluations";
  for (long k = 0; !eval.exhausted(); ++k) {
    s.Sort();
    if (s.Converged(lower, upper, options)) {
      result.converged = true;
      result.stop_reason = "converged";
      break;
    }
    if (k == max_steps) {
      result.stop_reason = "stalled";
      break;
    }
    Step(s, eval);
  }
  // The best of what was evaluated (the simplex may hold placeholders of
  // points the spent budget did not evaluate).
  for (std::size_t k = 0; k < result.history.size(); ++k) {
    if (result.history[k].f < result.history[result.best_evaluation].f)
      result.best_evaluation = static_cast<int>(k);
  }
  result.best_x = result.history[result.best_evaluation].x;
  result.best_f = result.history[result.best_evaluation].f;
  return result;
}

}  // namespace atc::experiment
