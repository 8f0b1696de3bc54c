// Relations that snap a plan's plane or line to earlier primitives
// ("parallel_to", "perpendicular_to", "through", "offset_mm"), declared and
// as constrained least-squares fits, each against an independent oracle: a
// brute-force search over a fine grid of the parameters the relations leave
// free, or a closed form. Also the pointer's accuracy column (weighted fits
// against replicated points and the closed-form weighted mean) and every bad
// input's message.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/file_io.h"
#include "atc/datasets/plan.h"

#include "utils/cli_runner.h"
#include "utils/error_of.h"

namespace atc::datasets {
namespace {

namespace fs = std::filesystem;
using ::atc::testing::ErrorOf;
using Eigen::Vector3d;
using ::testing::HasSubstr;
using Points = std::vector<Vector3d>;

std::string Vec(const Vector3d& v) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), "[%.17g, %.17g, %.17g]", v.x(), v.y(), v.z());
  return buf;
}

// Points scattered over a 40 x 40 mm patch of the plane through p with
// normal n, with normal noise of sigma along n.
Points OnPlane(const Vector3d& p, const Vector3d& n, int count, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(-20, 20);
  std::normal_distribution<double> noise(0, 1);
  const Vector3d u = n.unitOrthogonal(), v = n.cross(u).normalized();
  Points pts;
  for (int i = 0; i < count; ++i)
    pts.push_back(p + uni(rng) * u + uni(rng) * v + sigma * noise(rng) * n);
  return pts;
}

// Points along the line through p with direction d, with isotropic noise.
Points OnLine(const Vector3d& p, const Vector3d& d, int count, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> along(-25, 25);
  std::normal_distribution<double> noise(0, 1);
  Points pts;
  for (int i = 0; i < count; ++i) {
    pts.push_back(p + along(rng) * d + sigma * Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  return pts;
}

Vector3d Centroid(const Points& pts) {
  Vector3d c = Vector3d::Zero();
  for (const auto& p : pts) c += p;
  return c / static_cast<double>(pts.size());
}

// Sums of squared distances: to the plane through c with normal n, and to
// the line through c along d.
double PlaneSse(const Points& pts, const Vector3d& c, const Vector3d& n) {
  double s = 0;
  for (const auto& p : pts) s += std::pow(n.dot(p - c), 2);
  return s;
}
double LineSse(const Points& pts, const Vector3d& c, const Vector3d& d) {
  double s = 0;
  for (const auto& p : pts) s += ((p - c) - (p - c).dot(d) * d).squaredNorm();
  return s;
}

// The brute-force oracles: the unit direction minimising `sse` over a grid
// of 0.01 deg on the circle perpendicular to b, or of 0.1 deg on the sphere.
Vector3d BestOnCircle(const Vector3d& b, const std::function<double(const Vector3d&)>& sse) {
  const Vector3d u = b.unitOrthogonal(), v = b.cross(u).normalized();
  Vector3d best = u;
  for (int i = 0; i < 18000; ++i) {
    const double a = M_PI * i / 18000;
    const Vector3d d = std::cos(a) * u + std::sin(a) * v;
    if (sse(d) < sse(best)) best = d;
  }
  return best;
}
Vector3d BestOnSphere(const std::function<double(const Vector3d&)>& sse) {
  Vector3d best = Vector3d::UnitZ();
  double best_sse = sse(best);
  for (int i = 0; i <= 900; ++i) {
    const double polar = M_PI / 2 * i / 900;  // A hemisphere: +-d is one answer.
    for (int j = 0; j < 3600; ++j) {
      const double az = 2 * M_PI * j / 3600;
      const Vector3d d(std::sin(polar) * std::cos(az), std::sin(polar) * std::sin(az),
                       std::cos(polar));
      const double s = sse(d);
      if (s < best_sse) best_sse = s, best = d;
    }
  }
  return best;
}

double AngleDeg(const Vector3d& a, const Vector3d& b) {
  return std::acos(std::min(1.0, std::abs(a.normalized().dot(b.normalized())))) * 180 / M_PI;
}

class PlanRelationsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = atc::testing::MakeTestScratchDir("atc-plan-relations");
    fs::create_directories(dir_ / "pts");
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes pts/<name>.csv (with an accuracy_mm column when given) and
  // returns its path relative to the plan.
  std::string Write(const std::string& name, const Points& pts,
                    const std::vector<double>& accuracy = {}) {
    std::string s = accuracy.empty() ? "x_mm,y_mm,z_mm\n" : "x_mm,y_mm,z_mm,accuracy_mm\n";
    char buf[160];
    for (std::size_t i = 0; i < pts.size(); ++i) {
      std::snprintf(buf, sizeof(buf), "%.17g,%.17g,%.17g", pts[i].x(), pts[i].y(), pts[i].z());
      s += buf;
      if (!accuracy.empty()) s += "," + std::to_string(accuracy[i]);
      s += "\n";
    }
    WriteFileAtomically(dir_ / "pts" / (name + ".csv"), s);
    return "pts/" + name + ".csv";
  }
  static std::string Fit(const std::string& csv) {
    return R"("fit": {"points_csv": ")" + csv + R"("})";
  }

  // A plan of `primitives` and a far-away box (so the mesh is never empty).
  Plan Load(const std::string& primitives) {
    WriteFileAtomically(dir_ / "plan.json",
                        R"({"name": "rel", "title": "R", "frame": "K", "protected": "-",
                            "meshes": {"constraint": "c"}, "primitives": [)" +
                            primitives +
                            R"(, {"type": "box", "min_mm": [100, 100, 100],
                                  "max_mm": [101, 101, 101]}]})");
    return LoadPlan(dir_ / "plan.json");
  }
  std::string ErrorOfLoad(const std::string& primitives) {
    return ErrorOf([&] { Load(primitives); });
  }
  // The vertices of the plan's first mesh that are not the box's.
  static Points PlaneVertices(const Plan& plan) {
    Points v;
    for (const auto& x : plan.meshes[0].mesh.vertices) {
      if (x.x() < 50) v.push_back(x);
    }
    return v;
  }

  fs::path dir_;
  // A reference plane and line the tests relate to.
  const Vector3d n_ref_ = Vector3d(1, 2, 3).normalized(), p_ref_{2, -1, 4};
  const Vector3d d_ref_ = Vector3d(-2, 1, 1).normalized(), q_ref_{0, 3, -2};
  std::string References() const {
    return R"({"type": "plane", "name": "flat", "point_mm": )" + Vec(p_ref_) + R"(, "normal": )" +
           Vec(n_ref_) + R"(, "size_mm": [10, 10]},
              {"type": "line", "name": "axis", "through_mm": )" +
           Vec(q_ref_) + R"(, "direction": )" + Vec(d_ref_) + "}";
  }
};

TEST_F(PlanRelationsTest, PlaneParallelToAPlaneFitsOnlyItsOffset) {
  // Points of a plane tilted 4 deg from the reference: only the offset is
  // fitted, the least-squares one is the mean of n . p (closed form), and a
  // 1-micrometre grid of offsets finds no better.
  const Vector3d tilted = (n_ref_ + 0.07 * n_ref_.unitOrthogonal()).normalized();
  const Points pts = OnPlane(p_ref_ + 6 * n_ref_, tilted, 60, 0.05, 11);
  const Plan plan = Load(References() + R"(, {"type": "plane", "name": "cut", )" +
                         Fit(Write("cut", pts)) + R"(, "parallel_to": "flat", "radius_mm": 5})");
  const PlanFit& fit = plan.fits.at(0);
  EXPECT_LT((fit.direction - n_ref_).norm(), 1e-12);  // Without a hint: the reference's sign.
  double mean = 0;
  for (const auto& p : pts) mean += n_ref_.dot(p);
  mean /= static_cast<double>(pts.size());
  EXPECT_NEAR(n_ref_.dot(fit.point_mm), mean, 1e-9);
  double best = 0, best_sse = 1e300;
  for (double t = mean - 2; t <= mean + 2; t += 1e-3) {
    double s = 0;
    for (const auto& p : pts) s += std::pow(n_ref_.dot(p) - t, 2);
    if (s < best_sse) best_sse = s, best = t;
  }
  EXPECT_NEAR(n_ref_.dot(fit.point_mm), best, 1e-3);
  double sum = 0, max = 0;
  for (const auto& p : pts) {
    const double d = n_ref_.dot(p) - mean;
    sum += d * d;
    max = std::max(max, std::abs(d));
  }
  EXPECT_NEAR(fit.rms_mm, std::sqrt(sum / static_cast<double>(pts.size())), 1e-9);
  EXPECT_NEAR(fit.max_mm, max, 1e-9);
  EXPECT_EQ(fit.relations, "parallel to plane 'flat'");
  EXPECT_THAT(DescribeFit(fit), HasSubstr("(constrained parallel to plane 'flat')"));
  for (const auto& v : PlaneVertices(plan)) {
    if ((v - p_ref_).dot(n_ref_) > 1) {
      EXPECT_NEAR(n_ref_.dot(v), mean, 1e-9);
    }
  }
}

TEST_F(PlanRelationsTest, PlaneFitsWithOneFreeNormalAngleMatchAGridOfThatAngle) {
  // Perpendicular to a plane, or parallel to a line: the normal turns in the
  // plane perpendicular to the reference's direction (a 2-D eigenproblem).
  for (const auto& [relation, b] :
       {std::pair<std::string, Vector3d>{R"("perpendicular_to": "flat")", n_ref_},
        std::pair<std::string, Vector3d>{R"("parallel_to": "axis")", d_ref_}}) {
    // The true plane contains b, tilted 3 deg out of that by the noise-free
    // part, so the constraint matters.
    const Vector3d in = b.unitOrthogonal();
    const Vector3d n_true = (b.cross(in).normalized() + 0.05 * b).normalized();
    const Points pts = OnPlane({1, 2, 3}, n_true, 50, 0.1, 12);
    const Plan plan =
        Load(References() + R"(, {"type": "plane", "name": "p", )" + Fit(Write("p", pts)) + ", " +
             relation + R"(, "normal": )" + Vec(n_true) + R"(, "radius_mm": 5})");
    const PlanFit& fit = plan.fits.at(0);
    EXPECT_LT(std::abs(fit.direction.dot(b)), 1e-12) << relation;
    EXPECT_GT(fit.direction.dot(n_true), 0) << relation;
    EXPECT_LT((fit.point_mm - Centroid(pts)).norm(), 1e-9) << relation;
    const Vector3d c = Centroid(pts);
    const auto sse = [&](const Vector3d& n) { return PlaneSse(pts, c, n); };
    const Vector3d grid = BestOnCircle(b, sse);
    EXPECT_LE(sse(fit.direction), sse(grid) * (1 + 1e-12)) << relation;
    EXPECT_LT(AngleDeg(fit.direction, grid), 0.011) << relation;
    EXPECT_NEAR(fit.rms_mm, std::sqrt(sse(fit.direction) / 50), 1e-9) << relation;
  }
}

TEST_F(PlanRelationsTest, PlaneThroughAPointTakesTheNormalOfTheScatterAboutIt) {
  const Vector3d n_true = Vector3d(0.2, -0.3, 1).normalized();
  const Points pts = OnPlane({0, 0, 1}, n_true, 40, 0.1, 13);
  const Vector3d q(3, 1, 1.8);  // Off the points' plane: the fit must still pass through it.
  const Plan plan =
      Load(R"({"type": "point", "name": "divot", "at_mm": )" + Vec(q) + R"(}, {"type": "plane", )" +
           Fit(Write("p", pts)) + R"(, "through": "divot", "normal": "+z", "size_mm": [4, 4]})");
  const PlanFit& fit = plan.fits.at(0);
  EXPECT_LT((fit.point_mm - q).norm(), 1e-12);
  const auto sse = [&](const Vector3d& n) { return PlaneSse(pts, q, n); };
  const Vector3d grid = BestOnSphere(sse);
  EXPECT_LE(sse(fit.direction), sse(grid) * (1 + 1e-12));
  EXPECT_LT(AngleDeg(fit.direction, grid), 0.15);
  EXPECT_GT(fit.direction.z(), 0);
  EXPECT_EQ(fit.relations, "through point 'divot'");
  for (const auto& v : PlaneVertices(plan)) EXPECT_NEAR((v - q).dot(fit.direction), 0, 1e-9);
}

TEST_F(PlanRelationsTest, PlanePerpendicularToALineThroughAPointNeedsNoFitAndOffsetsSnap) {
  // Declared planes snapped to their references: the normal along the line,
  // through the point; at an offset from a parallel plane; perpendicular to a
  // plane and parallel to a line at once (the normal their cross product).
  const Plan plan = Load(References() + R"(,
      {"type": "point", "name": "q", "at_mm": [5, 5, 5]},
      {"type": "plane", "name": "a", "perpendicular_to": "axis", "through": "q", "radius_mm": 2},
      {"type": "plane", "name": "b", "parallel_to": "flat", "offset_mm": -3.5, "normal": )" +
                         Vec(-n_ref_) + R"(, "point_mm": [0, 0, 0], "radius_mm": 2},
      {"type": "plane", "name": "c", "parallel_to": "axis", "perpendicular_to": "flat",
       "point_mm": [0, 0, 0], "radius_mm": 2},
      {"type": "plane", "name": "c2", "parallel_to": "c", "through": "q", "radius_mm": 2})");
  EXPECT_TRUE(plan.fits.empty());
  // Each disk's vertices: by distance from its own centre and plane.
  const Vector3d q(5, 5, 5);
  const Vector3d b_centre =
      Vector3d::Zero() - (n_ref_.dot(Vector3d::Zero() - p_ref_) + 3.5) * n_ref_;
  const Vector3d c_normal = d_ref_.cross(n_ref_).normalized();
  int on_a = 0, on_b = 0, on_c = 0, on_c2 = 0;
  for (const auto& v : PlaneVertices(plan)) {
    if ((v - q).norm() <= 2 + 1e-9 && std::abs((v - q).dot(d_ref_)) < 1e-9) ++on_a;
    if ((v - b_centre).norm() <= 2 + 1e-9 && std::abs((v - b_centre).dot(n_ref_)) < 1e-9) ++on_b;
    if (v.norm() <= 2 + 1e-9 && std::abs(v.dot(c_normal)) < 1e-9) ++on_c;
    if ((v - q).norm() <= 2 + 1e-9 && std::abs((v - q).dot(c_normal)) < 1e-9) ++on_c2;
  }
  // A disk of 64 segments has 65 vertices or more (its lattice).
  EXPECT_GE(on_a, 65);
  EXPECT_GE(on_b, 65);
  EXPECT_GE(on_c, 65);
  EXPECT_GE(on_c2, 65);
  EXPECT_NEAR(n_ref_.dot(b_centre - p_ref_), -3.5, 1e-12);
}

TEST_F(PlanRelationsTest, LineFitsMatchTheirOracles) {
  // Parallel to a line: the direction is the reference's, the point the
  // centroid (closed form: it minimises the distances for any direction).
  const Points near = OnLine({4, 4, 4}, (d_ref_ + Vector3d(0.03, 0, 0)).normalized(), 40, 0.1, 14);
  // Parallel to a plane / perpendicular to a line: one free angle. Through
  // a point: the direction of largest scatter about it.
  const Vector3d along_flat = n_ref_.unitOrthogonal();
  const Points in_flat = OnLine({1, 0, 0}, (along_flat + 0.05 * n_ref_).normalized(), 40, 0.1, 15);
  const Vector3d across_axis = d_ref_.unitOrthogonal();
  const Points across = OnLine({0, 1, 0}, (across_axis + 0.05 * d_ref_).normalized(), 40, 0.1, 16);
  const Points rays = OnLine({2, 2, 2}, Vector3d(1, 1, 0).normalized(), 40, 0.1, 17);
  const Vector3d q(2.5, 2.3, 2.2);
  const Plan plan = Load(References() + R"(, {"type": "point", "name": "q", "at_mm": )" + Vec(q) +
                         R"(},
      {"type": "line", "name": "l1", "parallel_to": "axis", )" +
                         Fit(Write("l1", near)) + R"(},
      {"type": "line", "name": "l2", "parallel_to": "flat", )" +
                         Fit(Write("l2", in_flat)) + R"(},
      {"type": "line", "name": "l3", "perpendicular_to": "axis", )" +
                         Fit(Write("l3", across)) + R"(},
      {"type": "line", "name": "l4", "through": "q", )" +
                         Fit(Write("l4", rays)) + R"(},
      {"type": "line", "name": "l5", "perpendicular_to": "flat", )" +
                         Fit(Write("l5", near)) + "}");
  ASSERT_EQ(plan.fits.size(), 5u);
  const PlanFit& l1 = plan.fits[0];
  EXPECT_LT((l1.direction - d_ref_).norm(), 1e-12);
  EXPECT_LT((l1.point_mm - Centroid(near)).norm(), 1e-9);
  EXPECT_NEAR(l1.rms_mm, std::sqrt(LineSse(near, Centroid(near), d_ref_) / 40), 1e-9);
  for (int k : {1, 2}) {
    const PlanFit& l = plan.fits[k];
    const Points& pts = k == 1 ? in_flat : across;
    const Vector3d b = k == 1 ? n_ref_ : d_ref_;
    const Vector3d c = Centroid(pts);
    const auto sse = [&](const Vector3d& d) { return LineSse(pts, c, d); };
    const Vector3d grid = BestOnCircle(b, sse);
    EXPECT_LT(std::abs(l.direction.dot(b)), 1e-12) << k;
    EXPECT_LE(sse(l.direction), sse(grid) * (1 + 1e-12)) << k;
    EXPECT_LT(AngleDeg(l.direction, grid), 0.011) << k;
    EXPECT_GT(l.direction.dot(pts.back() - pts.front()), 0) << k;  // First point to last.
  }
  const PlanFit& l4 = plan.fits[3];
  EXPECT_LT((l4.point_mm - q).norm(), 1e-12);
  const auto sse4 = [&](const Vector3d& d) { return LineSse(rays, q, d); };
  const Vector3d grid4 = BestOnSphere(sse4);
  EXPECT_LE(sse4(l4.direction), sse4(grid4) * (1 + 1e-12));
  EXPECT_LT(AngleDeg(l4.direction, grid4), 0.15);
  EXPECT_LT((plan.fits[4].direction - n_ref_).norm(), 1e-12);
  EXPECT_EQ(plan.fits[4].relations, "perpendicular to plane 'flat'");
}

TEST_F(PlanRelationsTest, ExactPointsOnAConstrainedPrimitiveFitWithoutResidual) {
  // A plane through a divot perpendicular to a fitted flat, and a declared
  // line through the divot parallel to the fitted axis: later primitives see
  // the fitted ones.
  const Vector3d q(1, 2, 3), n_flat = Vector3d(0, 0.6, 0.8);
  const Vector3d n_cut = n_flat.unitOrthogonal();
  Points cut;
  for (const auto& p : OnPlane(q, n_cut, 30, 0, 18)) cut.push_back(p);
  const Plan plan = Load(R"({"type": "plane", "name": "flat", )" +
                         Fit(Write("flat", OnPlane({0, 0, 0}, n_flat, 30, 0, 19))) +
                         R"(, "normal": [0, 0, 1], "size_mm": [4, 4]},
      {"type": "point", "name": "q", "at_mm": )" +
                         Vec(q) + R"(},
      {"type": "plane", "name": "cut", "through": "q", "perpendicular_to": "flat", )" +
                         Fit(Write("cut", cut)) + R"(, "normal": )" + Vec(n_cut) +
                         R"(, "size_mm": [4, 4]},
      {"type": "line", "name": "l", "through": "q", "perpendicular_to": "cut"})");
  ASSERT_EQ(plan.fits.size(), 2u);
  EXPECT_LT((plan.fits[1].direction - n_cut).norm(), 1e-9);
  EXPECT_LT(plan.fits[1].max_mm, 1e-9);
  EXPECT_EQ(plan.fits[1].relations, "perpendicular to plane 'flat', through point 'q'");
}

TEST_F(PlanRelationsTest, WeightedFitsEqualFitsOfReplicatedPoints) {
  // Accuracies 1, 0.5 and 0.25 mm weigh 1, 4 and 16: the same as the point
  // repeated that often without weights (an independent oracle for every fit).
  std::mt19937 rng(20);
  std::uniform_int_distribution<int> pick(0, 2);
  const double accuracy[3] = {1.0, 0.5, 0.25};
  const int copies[3] = {1, 4, 16};
  const auto weigh = [&](const Points& pts, std::vector<double>* acc, Points* replicated) {
    for (const auto& p : pts) {
      const int k = pick(rng);
      acc->push_back(accuracy[k]);
      for (int c = 0; c < copies[k]; ++c) replicated->push_back(p);
    }
  };
  Points plane_pts = OnPlane({0, 0, 1}, Vector3d(0.1, 0.2, 1).normalized(), 30, 0.2, 21), plane_rep;
  Points line_pts = OnLine({1, 1, 1}, Vector3d(1, 0, 0.2).normalized(), 30, 0.2, 22), line_rep;
  Points sphere_pts, sphere_rep;
  std::normal_distribution<double> g(0, 1);
  for (int i = 0; i < 30; ++i) {
    const Vector3d d = Vector3d(g(rng), g(rng), std::abs(g(rng))).normalized();
    sphere_pts.push_back(Vector3d(1, 2, 3) + (10 + 0.2 * g(rng)) * d);
  }
  std::vector<double> plane_acc, line_acc, sphere_acc;
  weigh(plane_pts, &plane_acc, &plane_rep);
  weigh(line_pts, &line_acc, &line_rep);
  weigh(sphere_pts, &sphere_acc, &sphere_rep);
  const auto fits = [&](const std::string& plane, const std::string& line,
                        const std::string& sphere) {
    return Load(R"({"type": "plane", "name": "p", )" + Fit(plane) +
                R"(, "normal": "+z", "size_mm": [4, 4]},
        {"type": "line", "name": "l", )" +
                Fit(line) + R"(}, {"type": "line", "name": "m", "parallel_to": "p", )" + Fit(line) +
                R"(}, {"type": "sphere", )" + Fit(sphere) + "}")
        .fits;
  };
  const std::vector<PlanFit> weighted =
      fits(Write("pw", plane_pts, plane_acc), Write("lw", line_pts, line_acc),
           Write("sw", sphere_pts, sphere_acc));
  const std::vector<PlanFit> replicated =
      fits(Write("pr", plane_rep), Write("lr", line_rep), Write("sr", sphere_rep));
  ASSERT_EQ(weighted.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_TRUE(weighted[i].weighted) << i;
    EXPECT_FALSE(replicated[i].weighted) << i;
    EXPECT_THAT(DescribeFit(weighted[i]), HasSubstr("weighted by accuracy_mm")) << i;
    EXPECT_LT((weighted[i].point_mm - replicated[i].point_mm).norm(), 1e-9) << i;
    EXPECT_LT((weighted[i].direction - replicated[i].direction).norm(), 1e-9) << i;
    EXPECT_NEAR(weighted[i].radius_mm, replicated[i].radius_mm, 1e-9) << i;
  }
  // The weights changed the answer: the unweighted fit differs.
  const PlanFit plain = Load(R"({"type": "plane", "name": "p", )" + Fit(Write("pu", plane_pts)) +
                             R"(, "normal": "+z", "size_mm": [4, 4]})")
                            .fits.at(0);
  EXPECT_GT((plain.point_mm - weighted[0].point_mm).norm(), 1e-3);
  EXPECT_FALSE(plain.weighted);
  EXPECT_THAT(DescribeFit(plain), ::testing::Not(HasSubstr("weighted")));
}

TEST_F(PlanRelationsTest, WeightedPointAndOffsetAreTheClosedFormWeightedMeans) {
  const Points pts = {{0, 0, 0}, {3, 0, 1}, {0, 6, -2}, {1, 1, 5}};
  const std::vector<double> acc = {0.1, 0.3, 0.2, 1.5};
  Vector3d sum = Vector3d::Zero();
  double ws = 0, offset = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double w = 1 / (acc[i] * acc[i]);
    sum += w * pts[i];
    offset += w * n_ref_.dot(pts[i]);
    ws += w;
  }
  const std::string csv = Write("w", pts, acc);
  const Plan plan = Load(References() + R"(, {"type": "point", "name": "q", )" + Fit(csv) +
                         R"(}, {"type": "plane", "parallel_to": "flat", )" + Fit(csv) +
                         R"(, "size_mm": [4, 4]})");
  EXPECT_LT((plan.fits.at(0).point_mm - sum / ws).norm(), 1e-12);
  EXPECT_NEAR(n_ref_.dot(plan.fits.at(1).point_mm), offset / ws, 1e-12);
  // The residuals stay plain distances: to the weighted mean.
  double max = 0;
  for (const auto& p : pts) max = std::max(max, (p - sum / ws).norm());
  EXPECT_NEAR(plan.fits.at(0).max_mm, max, 1e-12);
}

TEST_F(PlanRelationsTest, BadAccuraciesNameTheFileAndLine) {
  for (const auto& [value, what] : {std::pair<std::string, std::string>{"0", "accuracy_mm = 0"},
                                    {"-0.2", "accuracy_mm = -0.2"},
                                    {"1e-9", "accuracy_mm = 1e-09"},
                                    {"1e300", "accuracy_mm = 1e+300"}}) {
    WriteFileAtomically(dir_ / "pts" / "acc.csv",
                        "x_mm,y_mm,z_mm,accuracy_mm\n0,0,0,0.2\n1,0,0," + value + "\n");
    const std::string e =
        ErrorOfLoad(R"({"type": "point", "name": "q", "fit": {"points_csv": "pts/acc.csv"}})");
    EXPECT_THAT(e, HasSubstr("acc.csv:3: " + what + ": expected a finite accuracy > 0")) << e;
    EXPECT_THAT(e, HasSubstr("(point 'q')")) << e;
  }
  WriteFileAtomically(dir_ / "pts" / "acc.csv", "x_mm,y_mm,z_mm,accuracy_mm\n0,0,0,nan\n");
  EXPECT_THAT(
      ErrorOfLoad(R"({"type": "point", "name": "q", "fit": {"points_csv": "pts/acc.csv"}})"),
      HasSubstr("acc.csv:2"));
}

TEST_F(PlanRelationsTest, BadRelationsNameThePrimitiveAndTheField) {
  const std::string plan_file = (dir_ / "plan.json").string();
  const std::string line_csv = Write("line", OnLine({0, 0, 0}, {1, 0, 0}, 10, 0, 23));
  const std::string flat_csv = Write("flat", OnPlane({0, 0, 0}, {0, 0, 1}, 10, 0, 24));
  const auto expect = [&](const std::string& primitive, const std::string& where,
                          const std::string& what) {
    const std::string e = ErrorOfLoad(References() + R"(,
        {"type": "point", "name": "q", "at_mm": [0, 0, 0]},
        {"type": "box", "name": "bx", "min_mm": [20, 20, 20], "max_mm": [21, 21, 21]},
        {"type": "line", "name": "nl", "through_mm": [0, 0, 0], "direction": )" +
                                      Vec(n_ref_) + "}, " + primitive);
    EXPECT_THAT(e, HasSubstr(plan_file + ": field 'primitives[5]." + where)) << e;
    EXPECT_THAT(e, HasSubstr(what)) << e;
  };
  const std::string plane = R"({"type": "plane", "name": "p", "size_mm": [1, 1], )";
  expect(plane + R"("parallel_to": "flat", "perpendicular_to": "flat"})",
         "perpendicular_to' (plane 'p'): ",
         "names 'flat' as 'parallel_to' does: a plane cannot be both parallel and perpendicular");
  expect(plane + R"("parallel_to": "flat", "perpendicular_to": "axis"})",
         "perpendicular_to' (plane 'p')", "contradicts or repeats 'parallel_to'");
  expect(plane + R"("parallel_to": "nl", "perpendicular_to": "flat", "point_mm": "q"})",
         "perpendicular_to' (plane 'p')", "leaves the normal undefined");
  expect(plane + R"("through": "q", "normal": "+z", )" + Fit(line_csv) + "}", "fit' (plane 'p')",
         "the points are collinear with the 'through' point");
  expect(plane + R"("offset_mm": 2, "point_mm": "q", "normal": "+z"})", "offset_mm' (plane 'p')",
         "needs 'parallel_to' naming a plane");
  expect(plane + R"("offset_mm": 2, "parallel_to": "axis", "normal": "+z", "point_mm": "q"})",
         "offset_mm' (plane 'p')", "needs 'parallel_to' naming a plane");
  expect(plane + R"("offset_mm": 2, "parallel_to": "flat", "through": "q"})",
         "offset_mm' (plane 'p')", "give one of the two");
  expect(plane + R"("offset_mm": 2, "parallel_to": "flat", )" + Fit(flat_csv) + "}",
         "fit' (plane 'p')", "nothing is left to fit");
  expect(plane + R"("parallel_to": "later", "point_mm": "q"})", "parallel_to' (plane 'p')",
         "unknown plane or line 'later' (references resolve to earlier primitives only");
  expect(plane + R"("parallel_to": "p", "point_mm": "q"})", "parallel_to' (plane 'p')",
         "'p' is this primitive itself");
  expect(plane + R"("parallel_to": "q", "point_mm": "q"})", "parallel_to' (plane 'p')",
         "'q' is a point, expected a plane or line");
  expect(plane + R"("through": "bx", "normal": "+z"})", "through' (plane 'p')",
         "'bx' is a box, expected a point");
  expect(plane + R"("perpendicular_to": "flat", "point_mm": "q", "normal": )" + Vec(n_ref_) + "}",
         "normal' (plane 'p')", "its projection is undefined");
  expect(plane + R"("parallel_to": "flat", "point_mm": "q", "normal": )" +
             Vec(n_ref_.unitOrthogonal()) + "}",
         "normal' (plane 'p')", "which sign is meant is ambiguous");
  expect(plane + R"("parallel_to": "flat", "point_mm": "q", "transform": {}})",
         "transform' (plane 'p')", "give no 'transform'");
  expect(R"({"type": "line", "name": "l", "through": "q", "direction": "+x", "offset_mm": 1})",
         "offset_mm' (line 'l')", "a line takes no offset");
  expect(
      R"({"type": "line", "name": "l", "parallel_to": "axis", "from_mm": "q", "to_mm": [1, 1, 1]})",
      "from_mm' (line 'l')", "not by from_mm + to_mm");
  expect(R"({"type": "line", "name": "l", "parallel_to": "axis", "through": "q", )" +
             Fit(line_csv) + "}",
         "fit' (line 'l')", "fix the line completely");
  expect(R"({"type": "line", "name": "l", "perpendicular_to": "flat", "parallel_to": "axis"})",
         "perpendicular_to' (line 'l')", "contradicts or repeats");
  expect(
      R"({"type": "line", "name": "l", "through": "q", )" + Fit(Write("at_q", {{0, 0, 0}})) + "}",
      "fit' (line 'l')", "the points coincide with the 'through' point");
  expect(
      R"({"type": "sphere", "name": "s", "centre_mm": [0, 0, 0], "radius_mm": 1, "through": "q"})",
      "through' (sphere 's')", "a sphere takes no relations");
  expect(R"({"type": "point", "name": "r", "at_mm": [0, 0, 0], "parallel_to": "flat"})",
         "parallel_to' (point 'r')", "a point takes no relations");
}

// The shipped example: the floor lies 8 mm below the fitted top, the wall is
// perpendicular to it through the digitized divot.
TEST(PlanRelationsExampleTest, PointerCutSnapsToItsFits) {
  const Plan plan = LoadPlan("datasets/plans/examples/pointer_cut.json");
  ASSERT_EQ(plan.fits.size(), 4u);
  const PlanFit& top = plan.fits[0];
  const PlanFit& entry = plan.fits[1];
  const PlanFit& edge = plan.fits[2];
  const PlanFit& wall = plan.fits[3];
  EXPECT_TRUE(top.weighted);
  EXPECT_FALSE(entry.weighted);
  EXPECT_LT(std::abs(edge.direction.dot(top.direction)), 1e-12);
  EXPECT_LT(std::abs(wall.direction.dot(top.direction)), 1e-12);
  EXPECT_LT((wall.point_mm - entry.point_mm).norm(), 1e-12);
  EXPECT_TRUE(wall.through);
  EXPECT_THAT(DescribeFit(wall), HasSubstr("through "));
  // Vertices of the floor: 8 mm below the top along its normal, within 10 mm
  // of the divot's projection.
  int floor = 0;
  for (const auto& v : plan.meshes.at(0).mesh.vertices) {
    const double h = (v - top.point_mm).dot(top.direction);
    if (std::abs(h + 8) < 1e-9) ++floor;
  }
  EXPECT_GE(floor, 4);
}

}  // namespace
}  // namespace atc::datasets
