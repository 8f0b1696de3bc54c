// The bounded Nelder-Mead minimiser against analytic functions: an interior
// quadratic minimum, a quadratic whose minimum lies outside the box (checked
// against a brute-force grid), Rosenbrock's valley, an objective with an
// infeasible region, the box never left, the budget, no point evaluated
// twice, bit-identical reruns and the refusals.
#include "atc/experiment/nelder_mead.h"

#include <cmath>
#include <limits>
#include <set>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/error_of.h"

namespace atc::experiment {
namespace {

using ::testing::HasSubstr;
using V = std::vector<double>;

constexpr double kInf = std::numeric_limits<double>::infinity();

// Wraps f: records every call and fails the test for a point outside the box.
struct Checked {
  V lower, upper;
  NelderMeadObjective f;
  int calls{0};
  double operator()(const V& x) {
    ++calls;
    for (std::size_t i = 0; i < x.size(); ++i) {
      EXPECT_GE(x[i], lower[i]) << "coordinate " << i;
      EXPECT_LE(x[i], upper[i]) << "coordinate " << i;
    }
    return f(x);
  }
};

NelderMeadResult Minimize(Checked& c, const V& start, const V& step, int max_evaluations,
                          double x_tolerance = 1e-9) {
  NelderMeadOptions o;
  o.max_evaluations = max_evaluations;
  o.x_tolerance = x_tolerance;
  o.f_tolerance = 1e-14;
  return MinimizeNelderMead([&c](const V& x) { return c(x); }, start, c.lower, c.upper, step, o);
}

double Quadratic(const V& x) {
  return (x[0] - 1.0) * (x[0] - 1.0) + 4.0 * (x[1] + 0.5) * (x[1] + 0.5);
}

TEST(NelderMead, FindsTheInteriorMinimumOfAQuadratic) {
  Checked c{{-2.0, -2.0}, {3.0, 2.0}, Quadratic};
  const auto r = Minimize(c, {2.5, 1.5}, {0.5, 0.5}, 500);
  EXPECT_TRUE(r.converged) << r.stop_reason;
  EXPECT_EQ(r.stop_reason, "converged");
  EXPECT_NEAR(r.best_x[0], 1.0, 1e-4);
  EXPECT_NEAR(r.best_x[1], -0.5, 1e-4);
  EXPECT_LT(r.best_f, 1e-8);
  EXPECT_EQ(static_cast<int>(r.history.size()), c.calls);
  EXPECT_EQ(r.history.front().x, (V{2.5, 1.5}));  // The start is evaluation 0.
}

// f's unconstrained minimum (3, -1) is outside [0, 2] x [0, 2]: the bounded
// minimum lies on the box, at the grid's best point up to the grid spacing.
TEST(NelderMead, FindsTheMinimumOnTheBoundAsABruteForceGridDoes) {
  auto f = [](const V& x) {
    return (x[0] - 3.0) * (x[0] - 3.0) + 2.0 * (x[1] + 1.0) * (x[1] + 1.0) + x[0] * x[1];
  };
  double grid_best = kInf;
  V grid_x;
  const int n = 400;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      const V x{2.0 * i / n, 2.0 * j / n};
      if (f(x) < grid_best) grid_best = f(x), grid_x = x;
    }
  }
  Checked c{{0.0, 0.0}, {2.0, 2.0}, f};
  const auto r = Minimize(c, {0.5, 1.5}, {0.2, 0.2}, 500);
  EXPECT_LE(r.best_f, grid_best + 1e-9);
  EXPECT_NEAR(r.best_x[0], grid_x[0], 2.0 / n);
  EXPECT_NEAR(r.best_x[1], grid_x[1], 2.0 / n);
  EXPECT_DOUBLE_EQ(r.best_x[0], 2.0);  // On the face x = 2.
}

TEST(NelderMead, FollowsRosenbrocksValleyToItsMinimum) {
  auto rosenbrock = [](const V& x) {
    return 100.0 * (x[1] - x[0] * x[0]) * (x[1] - x[0] * x[0]) + (1.0 - x[0]) * (1.0 - x[0]);
  };
  Checked c{{-5.0, -5.0}, {5.0, 5.0}, rosenbrock};
  const auto r = Minimize(c, {-1.2, 1.0}, {0.1, 0.1}, 3000, 1e-10);
  EXPECT_TRUE(r.converged) << r.stop_reason << " after " << r.history.size();
  EXPECT_NEAR(r.best_x[0], 1.0, 1e-3);
  EXPECT_NEAR(r.best_x[1], 1.0, 2e-3);
  EXPECT_LT(r.best_f, 1e-6);
}

TEST(NelderMead, StaysInTheBoxAndEvaluatesNoPointTwice) {
  // A minimum in the corner makes the simplex push against two faces.
  auto f = [](const V& x) { return x[0] + x[1] + 0.1 * x[2] * x[2]; };
  Checked c{{0.0, 0.0, -1.0}, {1.0, 1.0, 1.0}, f};
  const auto r = Minimize(c, {0.9, 0.8, 0.5}, {0.3, 0.3, 0.3}, 400);
  std::set<V> seen;
  for (const auto& e : r.history) EXPECT_TRUE(seen.insert(e.x).second) << "a point twice";
  EXPECT_NEAR(r.best_x[0], 0.0, 1e-6);
  EXPECT_NEAR(r.best_x[1], 0.0, 1e-6);
  EXPECT_NEAR(r.best_x[2], 0.0, 1e-3);
}

TEST(NelderMead, SpendsAtMostTheBudgetAndReturnsTheBestEvaluated) {
  Checked c{{-2.0, -2.0}, {3.0, 2.0}, Quadratic};
  const auto r = Minimize(c, {2.5, 1.5}, {0.5, 0.5}, 7);
  EXPECT_EQ(r.history.size(), 7u);
  EXPECT_EQ(c.calls, 7);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.stop_reason, "max_evaluations");
  std::size_t best = 0;
  for (std::size_t k = 0; k < r.history.size(); ++k) {
    EXPECT_DOUBLE_EQ(r.history[k].f, Quadratic(r.history[k].x));
    if (r.history[k].f < r.history[best].f) best = k;
  }
  EXPECT_EQ(r.best_evaluation, static_cast<int>(best));
  EXPECT_EQ(r.best_x, r.history[best].x);
  EXPECT_LE(r.best_f, r.history.front().f);
  // A budget of one is the start alone.
  Checked one{{-2.0, -2.0}, {3.0, 2.0}, Quadratic};
  const auto r1 = Minimize(one, {2.5, 1.5}, {0.5, 0.5}, 1);
  EXPECT_EQ(r1.history.size(), 1u);
  EXPECT_EQ(r1.best_x, (V{2.5, 1.5}));
}

TEST(NelderMead, IsBitIdenticalWhenRunTwice) {
  auto f = [](const V& x) {
    return std::cos(3.0 * x[0]) + (x[1] - 0.3) * (x[1] - 0.3) + x[0] * x[0];
  };
  Checked a{{-2.0, -2.0}, {2.0, 2.0}, f}, b{{-2.0, -2.0}, {2.0, 2.0}, f};
  const auto ra = Minimize(a, {1.0, 1.0}, {0.25, 0.25}, 60);
  const auto rb = Minimize(b, {1.0, 1.0}, {0.25, 0.25}, 60);
  ASSERT_EQ(ra.history.size(), rb.history.size());
  for (std::size_t k = 0; k < ra.history.size(); ++k) {
    EXPECT_EQ(ra.history[k].x, rb.history[k].x) << k;
    EXPECT_EQ(ra.history[k].f, rb.history[k].f) << k;
  }
}

TEST(NelderMead, MovesAwayFromPointsTheObjectiveCannotUse) {
  // Infinite (and NaN) above the line x + y = 1; the minimum of the rest is
  // on that line at (0.5, 0.5).
  auto f = [](const V& x) {
    if (x[0] + x[1] > 1.0) return x[0] > 0.9 ? std::nan("") : kInf;
    return (x[0] - 1.0) * (x[0] - 1.0) + (x[1] - 1.0) * (x[1] - 1.0);
  };
  Checked c{{0.0, 0.0}, {2.0, 2.0}, f};
  const auto r = Minimize(c, {0.1, 0.1}, {0.2, 0.2}, 400);
  EXPECT_TRUE(std::isfinite(r.best_f));
  EXPECT_LE(r.best_x[0] + r.best_x[1], 1.0);
  EXPECT_NEAR(r.best_x[0], 0.5, 0.02);
  EXPECT_NEAR(r.best_x[1], 0.5, 0.02);
  EXPECT_NEAR(r.best_f, 0.5, 1e-3);
}

TEST(NelderMead, RefusesIllPosedProblems) {
  auto f = [](const V& x) { return x[0] * x[0]; };
  NelderMeadOptions o;
  auto error = [&](const V& start, const V& lo, const V& hi, const V& step, auto objective) {
    return ::atc::testing::ErrorOf([&] { MinimizeNelderMead(objective, start, lo, hi, step, o); });
  };
  EXPECT_THAT(error({}, {}, {}, {}, f), HasSubstr("no coordinates"));
  EXPECT_THAT(error({3.0}, {0.0}, {2.0}, {0.1}, f), HasSubstr("start 3 outside [0, 2]"));
  EXPECT_THAT(error({1.0}, {2.0}, {0.0}, {0.1}, f), HasSubstr("not a finite interval"));
  EXPECT_THAT(error({1.0}, {0.0}, {kInf}, {0.1}, f), HasSubstr("not a finite interval"));
  EXPECT_THAT(error({1.0}, {0.0}, {2.0}, {0.0}, f), HasSubstr("step 0"));
  EXPECT_THAT(error({1.0}, {0.0}, {2.0}, {0.1, 0.1}, f), HasSubstr("step 2"));
  EXPECT_THAT(error({1.0}, {0.0}, {2.0}, {0.1}, [](const V&) { return kInf; }),
              HasSubstr("not finite at the start"));
  o.max_evaluations = 0;
  EXPECT_THAT(error({1.0}, {0.0}, {2.0}, {0.1}, f), HasSubstr("max_evaluations"));
}

}  // namespace
}  // namespace atc::experiment
