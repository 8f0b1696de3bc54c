#include "utils/brute_force.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>

#include "utils/golden_section.h"

namespace atc::testing {
namespace {

double PointSegmentDistance(const Eigen::Vector3d& q, const Eigen::Vector3d& a,
                            const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0 ? (q - a).dot(ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (q - (a + t * ab)).norm();
}

Eigen::Vector3d ClosestPoint(const Eigen::Vector3d& q, const geometry::Triangle& t) {
  const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a).normalized();
  const Eigen::Vector3d foot = q - n.dot(q - t.a) * n;
  // Inside test by signed sub-areas.
  const double s0 = (t.b - t.a).cross(foot - t.a).dot(n);
  const double s1 = (t.c - t.b).cross(foot - t.b).dot(n);
  const double s2 = (t.a - t.c).cross(foot - t.c).dot(n);
  if (s0 >= 0 && s1 >= 0 && s2 >= 0) return foot;
  const Eigen::Vector3d* e[3][2] = {{&t.a, &t.b}, {&t.b, &t.c}, {&t.c, &t.a}};
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_p = t.a;
  for (auto& edge : e) {
    const Eigen::Vector3d ab = *edge[1] - *edge[0];
    double u = std::clamp((q - *edge[0]).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    const Eigen::Vector3d p = *edge[0] + u * ab;
    const double d = (q - p).norm();
    if (d < best) {
      best = d;
      best_p = p;
    }
  }
  return best_p;
}

}  // namespace

double PointTriangleDistance(const Eigen::Vector3d& q, const geometry::Triangle& t) {
  const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a).normalized();
  const Eigen::Vector3d foot = q - n.dot(q - t.a) * n;
  const double s0 = (t.b - t.a).cross(foot - t.a).dot(n);
  const double s1 = (t.c - t.b).cross(foot - t.b).dot(n);
  const double s2 = (t.a - t.c).cross(foot - t.c).dot(n);
  if (s0 >= 0 && s1 >= 0 && s2 >= 0) return std::abs(n.dot(q - t.a));
  return std::min({PointSegmentDistance(q, t.a, t.b), PointSegmentDistance(q, t.b, t.c),
                   PointSegmentDistance(q, t.c, t.a)});
}

namespace {

// Golden-section search for the minimiser of a convex function on [0, 1].
// With `slope` (a bound on |f'|) it stops as soon as the minimum provably
// exceeds `bound`, returning nullopt: the minimiser stays in [a, b], so
// f_min >= f(x) - slope * (b - a) for either probe x. `kPruneMargin` keeps
// rounding from ever pruning a minimum that reaches `bound`.
constexpr double kPruneMargin = 1e-9;

template <typename F>
std::optional<double> ArgMinConvex(const F& f, double slope = 0.0,
                                   double bound = std::numeric_limits<double>::infinity()) {
  // About 58 steps shrink [0, 1] below 1e-12; the cap is never reached.
  const std::optional<Bracket> br = GoldenSection(
      f, 0.0, 1.0, 1e-12, 1000,
      [&](double f_best, double width) { return f_best - slope * width > bound + kPruneMargin; });
  if (!br) return std::nullopt;
  double best = 0.5 * (br->lo + br->hi);
  if (f(0.0) <= f(best)) best = 0.0;
  if (f(1.0) <= f(best)) best = 1.0;
  return best;
}

// The distance from l + s (p - l) to t has slope at most |p - l| in s (the
// distance to a set is 1-Lipschitz in the point).
double PrunedSegmentTriangleDistance(const Eigen::Vector3d& l, const Eigen::Vector3d& p,
                                     const geometry::Triangle& t, double bound) {
  auto f = [&](double s) { return PointTriangleDistance(l + s * (p - l), t); };
  const std::optional<double> s = ArgMinConvex(f, (p - l).norm(), bound);
  return s ? f(*s) : std::numeric_limits<double>::infinity();
}

// Lower bound of the distance from the segment l -> l + d to a triangle
// inside the sphere (centre, radius), len2 = |d|^2. Plain arithmetic: it runs
// for every triangle of every query (and under the sanitizers Eigen's small
// expressions are calls).
double SegmentSphereLowerBound(const Eigen::Vector3d& l, const Eigen::Vector3d& d, double len2,
                               const Eigen::Vector3d& centre, double radius) {
  const double cx = centre.x() - l.x(), cy = centre.y() - l.y(), cz = centre.z() - l.z();
  const double u =
      len2 > 0 ? std::clamp((cx * d.x() + cy * d.y() + cz * d.z()) / len2, 0.0, 1.0) : 0.0;
  const double ex = cx - u * d.x(), ey = cy - u * d.y(), ez = cz - u * d.z();
  return std::sqrt(ex * ex + ey * ey + ez * ez) - radius;
}

// The same for the point q.
double PointSphereLowerBound(const Eigen::Vector3d& q, const Eigen::Vector3d& centre,
                             double radius) {
  const double ex = centre.x() - q.x(), ey = centre.y() - q.y(), ez = centre.z() - q.z();
  return std::sqrt(ex * ex + ey * ey + ez * ez) - radius;
}

}  // namespace

double SegmentTriangleDistance(const Eigen::Vector3d& l, const Eigen::Vector3d& p,
                               const geometry::Triangle& t) {
  return PrunedSegmentTriangleDistance(l, p, t, std::numeric_limits<double>::infinity());
}

double FirstContact(const Eigen::Vector3d& l, const Eigen::Vector3d& p, double r,
                    const geometry::Triangle& t) {
  auto f = [&](double s) { return PointTriangleDistance(l + s * (p - l), t); };
  if (f(0.0) <= r) return 0.0;
  // Locate the minimiser (none when the minimum provably stays above r),
  // then bisect the (monotone) descent before it.
  const std::optional<double> s_min = ArgMinConvex(f, (p - l).norm(), r);
  if (!s_min || f(*s_min) > r) return 2.0;
  double a = 0.0, b = *s_min;
  for (int i = 0; i < 200 && b - a > 1e-15; ++i) {
    const double mid = 0.5 * (a + b);
    if (f(mid) <= r) {
      b = mid;
    } else {
      a = mid;
    }
  }
  return b;
}

std::vector<geometry::Triangle> TrianglesOf(const geometry::TriangleMesh& mesh) {
  std::vector<geometry::Triangle> t;
  t.reserve(mesh.num_triangles());
  for (std::size_t i = 0; i < mesh.num_triangles(); ++i) t.push_back(mesh.triangle(i));
  return t;
}

BruteForce::BruteForce(std::vector<geometry::Triangle> triangles) : tris_(std::move(triangles)) {
  for (const auto& t : tris_) {
    const Eigen::Vector3d c = (t.a + t.b + t.c) / 3.0;
    centre_.push_back(c);
    radius_.push_back(std::max({(t.a - c).norm(), (t.b - c).norm(), (t.c - c).norm()}));
  }
}

double BruteForce::Distance(const Eigen::Vector3d& q, double cap) const {
  double best = cap;
  for (std::size_t i = 0; i < tris_.size(); ++i) {
    if (PointSphereLowerBound(q, centre_[i], radius_[i]) > best) continue;
    best = std::min(best, PointTriangleDistance(q, tris_[i]));
  }
  return best;
}

double BruteForce::SegmentDistance(const Eigen::Vector3d& l, const Eigen::Vector3d& p,
                                   double cap) const {
  // Nearest candidates first, so that `best` falls early and prunes the rest.
  std::vector<std::pair<double, std::size_t>> candidates;
  const Eigen::Vector3d d = p - l;
  const double len2 = d.squaredNorm();
  for (std::size_t i = 0; i < tris_.size(); ++i) {
    const double lower = SegmentSphereLowerBound(l, d, len2, centre_[i], radius_[i]);
    if (lower <= cap) candidates.emplace_back(lower, i);
  }
  std::sort(candidates.begin(), candidates.end());
  double best = cap;
  for (const auto& [lower, i] : candidates) {
    if (lower > best) break;
    best = std::min(best, PrunedSegmentTriangleDistance(l, p, tris_[i], best));
  }
  return best;
}

double BruteForce::FirstContact(const Eigen::Vector3d& l, const Eigen::Vector3d& p,
                                double r) const {
  double best = 2.0;
  const Eigen::Vector3d d = p - l;
  const double len2 = d.squaredNorm();
  for (std::size_t i = 0; i < tris_.size(); ++i) {
    // A triangle whose bounding sphere stays beyond r is never reached.
    if (SegmentSphereLowerBound(l, d, len2, centre_[i], radius_[i]) > r + kPruneMargin) continue;
    best = std::min(best, atc::testing::FirstContact(l, p, r, tris_[i]));
  }
  return best;
}

std::vector<Eigen::Vector3d> BruteForce::TouchNormals(const Eigen::Vector3d& q, double band) const {
  std::vector<Eigen::Vector3d> out;
  for (std::size_t i = 0; i < tris_.size(); ++i) {
    if (PointSphereLowerBound(q, centre_[i], radius_[i]) > band) continue;
    const Eigen::Vector3d c = ClosestPoint(q, tris_[i]);
    const double d = (q - c).norm();
    if (d <= band && d > 0) out.push_back((q - c) / d);
  }
  return out;
}

}  // namespace atc::testing
