// Plan primitives fitted to digitized points ("fit": {"points_csv": FILE}):
// synthetic points on a known point, line, plane or sphere, exact and noisy,
// and every degenerate input's message.
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/datasets/plan.h"

#include "utils/cli_runner.h"
#include "utils/error_of.h"
#include "utils/points_csv.h"

namespace atc::datasets {
namespace {

namespace fs = std::filesystem;
using ::atc::testing::ErrorOf;
using ::atc::testing::PointsCsv;
using ::testing::HasSubstr;
using Points = std::vector<Eigen::Vector3d>;

// Two unit vectors perpendicular to n and to each other.
std::pair<Eigen::Vector3d, Eigen::Vector3d> Basis(const Eigen::Vector3d& n) {
  const Eigen::Vector3d u = n.unitOrthogonal();
  return {u, n.cross(u).normalized()};
}

// Points on a plane through p with normal n, plus noise of `sigma` along n.
Points OnPlane(const Eigen::Vector3d& p, const Eigen::Vector3d& n, int count, double sigma,
               unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(-20, 20);
  std::normal_distribution<double> noise(0, sigma > 0 ? sigma : 1);
  const auto [u, v] = Basis(n);
  Points pts;
  for (int i = 0; i < count; ++i) {
    pts.push_back(p + uni(rng) * u + uni(rng) * v + (sigma > 0 ? noise(rng) : 0.0) * n);
  }
  return pts;
}

// Points on a sphere's cap about +z up to `polar_deg`, plus radial noise.
Points OnSphere(const Eigen::Vector3d& c, double r, int count, double polar_deg, double sigma,
                unsigned seed = 2) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> cos_polar(std::cos(polar_deg * M_PI / 180), 1.0);
  std::uniform_real_distribution<double> azimuth(0, 2 * M_PI);
  std::normal_distribution<double> noise(0, sigma > 0 ? sigma : 1);
  Points pts;
  for (int i = 0; i < count; ++i) {
    const double z = cos_polar(rng), a = azimuth(rng), s = std::sqrt(1 - z * z);
    const Eigen::Vector3d dir(s * std::cos(a), s * std::sin(a), z);
    pts.push_back(c + (r + (sigma > 0 ? noise(rng) : 0.0)) * dir);
  }
  return pts;
}

class PlanFitTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = atc::testing::MakeTestScratchDir("atc-plan-fit");
    fs::create_directories(dir_ / "pts");
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes pts/<name>.csv and returns its path relative to the plan.
  std::string Write(const std::string& name, const Points& pts) {
    WriteFileAtomically(dir_ / "pts" / (name + ".csv"), PointsCsv(pts));
    return "pts/" + name + ".csv";
  }

  // A plan of `primitives` (JSON array items) and a box, so the mesh is never
  // empty; loaded from <dir_>/plan.json.
  Plan Load(const std::string& primitives, PlanOptions options = {}) {
    WriteFileAtomically(dir_ / "plan.json", PlanText(primitives));
    return LoadPlan(dir_ / "plan.json", options);
  }
  static std::string PlanText(const std::string& primitives) {
    return R"({"name": "fit", "title": "Fit", "frame": "K", "protected": "-",
               "meshes": {"constraint": "c"},
               "primitives": [)" +
           primitives +
           R"(, {"type": "box", "min_mm": [100, 100, 100], "max_mm": [101, 101, 101]}]})";
  }
  std::string ErrorOfLoad(const std::string& primitives, PlanOptions options = {}) {
    return ErrorOf([&] { Load(primitives, options); });
  }

  fs::path dir_;
};

TEST_F(PlanFitTest, PlaneRecoversAnExactPlaneAndTheHintPicksTheSide) {
  const Eigen::Vector3d p0(3, -4, 7), n0 = Eigen::Vector3d(1, 2, 3).normalized();
  const std::string csv = Write("top", OnPlane(p0, n0, 50, 0));
  for (double sign : {1.0, -1.0}) {
    const Eigen::Vector3d hint = sign * (n0 + 0.5 * Basis(n0).first);  // Off by 26.6 deg.
    const Plan plan =
        Load(R"({"type": "plane", "name": "top", "fit": {"points_csv": ")" + csv +
             R"("}, "normal": [)" + std::to_string(hint.x()) + "," + std::to_string(hint.y()) +
             "," + std::to_string(hint.z()) + R"(], "size_mm": [10, 10]})");
    ASSERT_EQ(plan.fits.size(), 1u);
    const PlanFit& fit = plan.fits[0];
    EXPECT_EQ(fit.type, "plane");
    EXPECT_EQ(fit.name, "top");
    EXPECT_EQ(fit.points, 50u);
    EXPECT_EQ(fit.csv_path, dir_ / "pts" / "top.csv");
    EXPECT_LT((fit.direction - sign * n0).norm(), 1e-9);
    EXPECT_LT(std::abs((fit.point_mm - p0).dot(n0)), 1e-9);
    EXPECT_LT(fit.rms_mm, 1e-9);
    EXPECT_LT(fit.max_mm, 1e-9);
    // The built region lies on the fitted plane and faces the hint's side.
    const auto& mesh = plan.meshes[0].mesh;
    int on_plane = 0;
    for (const auto& f : mesh.faces) {
      const Eigen::Vector3d a = mesh.vertices[f[0]], b = mesh.vertices[f[1]],
                            c = mesh.vertices[f[2]];
      if (std::abs((a - p0).dot(n0)) > 1e-6) continue;  // The box's face.
      ++on_plane;
      EXPECT_LT(std::abs((b - p0).dot(n0)), 1e-9);
      EXPECT_GT((b - a).cross(c - a).dot(sign * n0), 0);
    }
    EXPECT_GT(on_plane, 0);
  }
}

TEST_F(PlanFitTest, PlaneWithNoiseHasAnRmsCloseToTheNoise) {
  const double sigma = 0.05;
  const Eigen::Vector3d n0 = Eigen::Vector3d(0, 1, 1).normalized();
  const std::string csv = Write("noisy", OnPlane({1, 2, 3}, n0, 4000, sigma));
  const Plan plan = Load(R"({"type": "plane", "fit": {"points_csv": ")" + csv +
                         R"("}, "normal": "+z", "point_mm": [1, 2, 30], "radius_mm": 5})");
  const PlanFit& fit = plan.fits.at(0);
  // Sample rms of 4000 normal draws: within 3 % of sigma far beyond 6 std.
  EXPECT_NEAR(fit.rms_mm, sigma, 0.1 * sigma);
  EXPECT_GT(fit.max_mm, 2 * sigma);
  EXPECT_LT(std::acos(std::min(1.0, fit.direction.dot(n0))), 0.01);
  // A given point_mm is projected onto the fitted plane: the disk's centre.
  const auto& mesh = plan.meshes[0].mesh;
  const Eigen::Vector3d given(1, 2, 30);
  const Eigen::Vector3d centre = given - (given - fit.point_mm).dot(fit.direction) * fit.direction;
  double worst = 0, farthest = 0;
  for (const auto& v : mesh.vertices) {
    if (v.x() > 50) continue;  // The box.
    worst = std::max(worst, std::abs((v - fit.point_mm).dot(fit.direction)));
    farthest = std::max(farthest, (v - centre).norm());
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_NEAR(farthest, 5.0, 1e-9);
}

TEST_F(PlanFitTest, SphereRecoversAnExactCapAndANoisyOne) {
  const Eigen::Vector3d c0(3, -2, 5);
  const double r0 = 12.5;
  const std::string exact = Write("cap", OnSphere(c0, r0, 200, 60, 0));
  Plan plan = Load(R"({"type": "sphere", "name": "head", "fit": {"points_csv": ")" + exact +
                   R"("}, "cap": {"axis": "+z", "max_polar_deg": 90}})");
  PlanFit fit = plan.fits.at(0);
  EXPECT_LT((fit.point_mm - c0).norm(), 1e-9);
  EXPECT_NEAR(fit.radius_mm, r0, 1e-9);
  EXPECT_FALSE(fit.radius_fixed);
  EXPECT_LT(fit.max_mm, 1e-9);

  const double sigma = 0.05;
  const std::string noisy = Write("noisy", OnSphere(c0, r0, 4000, 80, sigma));
  plan = Load(R"({"type": "sphere", "fit": {"points_csv": ")" + noisy + R"("}})");
  fit = plan.fits.at(0);
  EXPECT_NEAR(fit.rms_mm, sigma, 0.1 * sigma);
  EXPECT_NEAR(fit.radius_mm, r0, 0.02);
  EXPECT_LT((fit.point_mm - c0).norm(), 0.05);
}

TEST_F(PlanFitTest, SphereWithAFixedRadiusFitsOnlyTheCentre) {
  // Points of a sphere of radius 10 placed symmetrically about the centre:
  // with the radius fixed at 11 the centre stays and every residual is -1.
  const Eigen::Vector3d c0(1, 2, 3);
  Points pts;
  for (int axis = 0; axis < 3; ++axis) {
    for (double s : {-1.0, 1.0}) pts.push_back(c0 + 10 * s * Eigen::Vector3d::Unit(axis));
  }
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d d((k & 1) ? 1 : -1, (k & 2) ? 1 : -1, (k & 4) ? 1 : -1);
    pts.push_back(c0 + 10 * d.normalized());
  }
  const std::string csv = Write("ball", pts);
  const Plan plan = Load(R"({"type": "sphere", "fit": {"points_csv": ")" + csv +
                         R"("}, "radius_mm": 11, "subdivisions": 1})");
  const PlanFit& fit = plan.fits.at(0);
  EXPECT_TRUE(fit.radius_fixed);
  EXPECT_EQ(fit.radius_mm, 11.0);
  EXPECT_LT((fit.point_mm - c0).norm(), 1e-9);
  EXPECT_NEAR(fit.rms_mm, 1.0, 1e-9);
  EXPECT_NEAR(fit.max_mm, 1.0, 1e-9);
}

TEST_F(PlanFitTest, LineAndPointFitsAreUsableByLaterPrimitives) {
  const Eigen::Vector3d d0 = Eigen::Vector3d(2, -1, 2).normalized(), p0(5, 5, 5);
  Points on_line;
  for (double t : {-3.0, -1.0, 0.5, 4.0}) on_line.push_back(p0 + t * d0);
  const std::string forward = Write("forward", on_line);
  const std::string backward = Write("backward", {on_line.rbegin(), on_line.rend()});
  const std::string divot = Write("divot", {{1, 1, 1}, {1.2, 1, 1}, {1, 1.4, 1}});
  const Plan plan =
      Load(R"({"type": "line", "name": "fwd", "fit": {"points_csv": ")" + forward + R"("}},
         {"type": "line", "name": "bwd", "fit": {"points_csv": ")" +
           backward + R"("}},
         {"type": "point", "name": "d", "fit": {"points_csv": ")" +
           divot + R"("}},
         {"type": "plane", "point_mm": "d", "normal": "fwd", "radius_mm": 2})");
  ASSERT_EQ(plan.fits.size(), 3u);
  EXPECT_LT((plan.fits[0].direction - d0).norm(), 1e-9);  // First point to last.
  EXPECT_LT((plan.fits[1].direction + d0).norm(), 1e-9);
  EXPECT_LT(plan.fits[0].max_mm, 1e-9);
  EXPECT_LT(std::abs((plan.fits[0].point_mm - p0).cross(d0).norm()), 1e-9);
  const PlanFit& point = plan.fits[2];
  EXPECT_LT((point.point_mm - Eigen::Vector3d(1.2 / 3 + 2.0 / 3, 1.4 / 3 + 2.0 / 3, 1)).norm(),
            1e-12);
  // Brute-force oracle of the residuals: distances to the mean.
  double sum = 0, max = 0;
  for (const Eigen::Vector3d& q :
       {Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(1.2, 1, 1), Eigen::Vector3d(1, 1.4, 1)}) {
    const double dist = (q - point.point_mm).norm();
    sum += dist * dist;
    max = std::max(max, dist);
  }
  EXPECT_NEAR(point.rms_mm, std::sqrt(sum / 3), 1e-12);
  EXPECT_NEAR(point.max_mm, max, 1e-12);
  // The plane uses the fitted point and line: its disk is centred on the mean.
  double worst = 0;
  for (const auto& v : plan.meshes[0].mesh.vertices) {
    if ((v - point.point_mm).norm() < 2.5) {
      worst = std::max(worst, std::abs((v - point.point_mm).dot(d0)));
    }
  }
  EXPECT_LT(worst, 1e-9);
}

TEST_F(PlanFitTest, NoisyLineAndPointHaveTheRmsOfTheirNoise) {
  // Isotropic noise of sigma per axis (the paper's pointer: 0.15 mm): the
  // distance to a line has rms sigma * sqrt(2) (two axes across it), to the
  // mean point sigma * sqrt(3).
  const double sigma = 0.15;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, sigma);
  std::uniform_real_distribution<double> along(-30, 30);
  const Eigen::Vector3d d0 = Eigen::Vector3d(1, 1, -2).normalized(), p0(-4, 8, 2);
  const auto jitter = [&] { return Eigen::Vector3d(noise(rng), noise(rng), noise(rng)); };
  Points line, divot;
  for (int i = 0; i < 4000; ++i) {
    line.push_back(p0 + along(rng) * d0 + jitter());
    divot.push_back(p0 + jitter());
  }
  const Plan plan = Load(R"({"type": "line", "name": "l", "fit": {"points_csv": ")" +
                         Write("line", line) + R"("}},
      {"type": "point", "name": "d", "fit": {"points_csv": ")" +
                         Write("divot", divot) + R"("}})");
  const PlanFit& l = plan.fits.at(0);
  EXPECT_NEAR(l.rms_mm, sigma * std::sqrt(2.0), 0.1 * sigma);
  EXPECT_GT(l.direction.dot(line.back() - line.front()), 0);
  EXPECT_GT(std::abs(l.direction.dot(d0)), std::cos(0.001));
  const PlanFit& d = plan.fits.at(1);
  EXPECT_NEAR(d.rms_mm, sigma * std::sqrt(3.0), 0.1 * sigma);
  EXPECT_LT((d.point_mm - p0).norm(), 0.02);  // 6 std of the mean of 4000 draws.
}

TEST_F(PlanFitTest, DegenerateInputsNameThePlanThePrimitiveAndTheCsv) {
  const std::string plan_file = (dir_ / "plan.json").string();
  const auto expect = [&](const std::string& primitive, const std::string& csv,
                          const std::string& what) {
    const std::string e = ErrorOfLoad(primitive);
    EXPECT_THAT(e, HasSubstr(plan_file)) << e;
    EXPECT_THAT(e, HasSubstr("primitives[0]")) << e;
    EXPECT_THAT(e, HasSubstr(csv)) << e;
    EXPECT_THAT(e, HasSubstr(what)) << e;
  };
  const std::string two = Write("two", {{0, 0, 0}, {1, 0, 0}});
  expect(R"({"type": "plane", "name": "p", "fit": {"points_csv": ")" + two +
             R"("}, "normal": "+z", "size_mm": [1, 1]})",
         "two.csv", "(plane 'p')");
  expect(R"({"type": "plane", "fit": {"points_csv": ")" + two +
             R"("}, "normal": "+z", "size_mm": [1, 1]})",
         "two.csv", "2 point(s), a plane needs at least 3");
  const std::string collinear = Write("collinear", {{0, 0, 0}, {1, 1, 1}, {3, 3, 3}, {-2, -2, -2}});
  expect(R"({"type": "plane", "name": "p", "fit": {"points_csv": ")" + collinear +
             R"("}, "normal": "+z", "size_mm": [1, 1]})",
         "collinear.csv", "collinear");
  const std::string flat = Write("flat", OnPlane({0, 0, 1}, {0, 0, 1}, 20, 0));
  expect(R"({"type": "sphere", "name": "s", "fit": {"points_csv": ")" + flat + R"("}})", "flat.csv",
         "(sphere 's')");
  expect(R"({"type": "sphere", "name": "s", "fit": {"points_csv": ")" + flat + R"("}})", "flat.csv",
         "coplanar");
  expect(R"({"type": "sphere", "name": "s", "fit": {"points_csv": ")" + two + R"("}})", "two.csv",
         "a sphere needs at least 4");
  const std::string same = Write("same", {{1, 2, 3}, {1, 2, 3}, {1, 2, 3}});
  expect(R"({"type": "line", "name": "l", "fit": {"points_csv": ")" + same + R"("}})", "same.csv",
         "(line 'l')");
  expect(R"({"type": "line", "name": "l", "fit": {"points_csv": ")" + same + R"("}})", "same.csv",
         "the points coincide");
  // The fitted normal is +z; a hint along x leaves the side ambiguous.
  expect(R"({"type": "plane", "fit": {"points_csv": ")" + flat +
             R"("}, "normal": [1, 0, 0.05], "size_mm": [1, 1]})",
         "flat.csv", "ambiguous");
  // A malformed row: the CSV reader names the file and the line.
  WriteFileAtomically(dir_ / "pts" / "bad.csv", "x_mm,y_mm,z_mm\n1,2,3\n4,5,x\n");
  expect(R"({"type": "point", "name": "q", "fit": {"points_csv": "pts/bad.csv"}})", "bad.csv:3",
         "(point 'q')");
  WriteFileAtomically(dir_ / "pts" / "short.csv", "x_mm,y_mm,z_mm\n1,2,3\n4,5\n");
  expect(R"({"type": "point", "name": "q", "fit": {"points_csv": "pts/short.csv"}})", "short.csv:3",
         "fit.points_csv");
  WriteFileAtomically(dir_ / "pts" / "nan.csv", "x_mm,y_mm,z_mm\n1,2,nan\n");
  expect(R"({"type": "point", "name": "q", "fit": {"points_csv": "pts/nan.csv"}})", "nan.csv:2",
         "fit.points_csv");
  WriteFileAtomically(dir_ / "pts" / "cols.csv", "x,y,z\n1,2,3\n");
  expect(R"({"type": "point", "name": "q", "fit": {"points_csv": "pts/cols.csv"}})", "cols.csv",
         "missing column 'x_mm'");
  WriteFileAtomically(dir_ / "pts" / "huge.csv", "x_mm,y_mm,z_mm\n1,2,3\n1e300,0,0\n");
  expect(R"({"type": "point", "name": "q", "fit": {"points_csv": "pts/huge.csv"}})", "huge.csv:3",
         "a coordinate beyond +-1e+06 mm");
  expect(R"({"type": "point", "name": "q", "fit": {"points_csv": "pts/absent.csv"}})", "absent.csv",
         "no such file");
}

TEST_F(PlanFitTest, FitFieldsAreCheckedAgainstTheGeometricOnes) {
  const std::string pts = Write("four", OnSphere({0, 0, 0}, 5, 10, 90, 0));
  EXPECT_THAT(ErrorOfLoad(R"({"type": "sphere", "centre_mm": [0, 0, 0], "fit": {"points_csv": ")" +
                          pts + R"("}})"),
              HasSubstr("give either 'centre_mm' or 'fit'"));
  EXPECT_THAT(ErrorOfLoad(R"({"type": "point", "name": "a", "at_mm": [0, 0, 0], "fit": {
                                "points_csv": ")" +
                          pts + R"("}})"),
              HasSubstr("primitives[0].at_mm"));
  EXPECT_THAT(ErrorOfLoad(R"({"type": "line", "name": "a", "fit": {"points_csv": ")" + pts +
                          R"(", "accuracy": 1}})"),
              HasSubstr("primitives[0].fit.accuracy"));
  // The plane's normal stays required: it is the side hint.
  EXPECT_THAT(ErrorOfLoad(R"({"type": "plane", "fit": {"points_csv": ")" + pts +
                          R"("}, "size_mm": [1, 1]})"),
              HasSubstr("normal"));
}

TEST_F(PlanFitTest, ParsePlanWithoutABaseDirOpensNoFile) {
  const std::string csv = Write("p", OnPlane({0, 0, 0}, {0, 0, 1}, 5, 0));
  const std::string text = PlanText(R"({"type": "plane", "fit": {"points_csv": ")" + csv +
                                    R"("}, "normal": "+z", "size_mm": [1, 1]})");
  EXPECT_THAT(ErrorOf([&] { ParsePlan(text, "text.json"); }),
              HasSubstr("text.json: field 'primitives[0].fit.points_csv' (plane): fit.points_csv "
                        "needs a plan file: use LoadPlan / atc plan FILE"));
  PlanOptions options;
  options.base_dir = dir_;
  EXPECT_EQ(ParsePlan(text, "text.json", options).fits.at(0).points, 5u);
}

TEST_F(PlanFitTest, PointsFilesMustBeRegularAndBounded) {
  EXPECT_THAT(ErrorOfLoad(R"({"type": "point", "name": "z", "fit": {"points_csv": "/dev/zero"}})"),
              HasSubstr("/dev/zero: not a regular file"));
  EXPECT_THAT(ErrorOfLoad(R"({"type": "point", "name": "z", "fit": {"points_csv": "pts"}})"),
              HasSubstr("not a regular file"));
  const std::string csv = Write("many", OnPlane({0, 0, 0}, {0, 0, 1}, 20, 0));
  PlanOptions small;
  small.max_points_file_bytes = 100;
  EXPECT_THAT(
      ErrorOfLoad(R"({"type": "point", "name": "z", "fit": {"points_csv": ")" + csv + R"("}})",
                  small),
      HasSubstr("larger than the limit of 100 bytes"));
  PlanOptions few;
  few.max_points = 10;
  EXPECT_THAT(
      ErrorOfLoad(R"({"type": "point", "name": "z", "fit": {"points_csv": ")" + csv + R"("}})",
                  few),
      HasSubstr("20 points, more than the limit of 10"));
}

TEST(PlanOptionsTest, ValidateRefusesZeroLimits) {
  PlanOptions options;
  EXPECT_EQ(ErrorOf([&] { options.Validate(); }), "no error");
  options.max_points = 0;
  EXPECT_THAT(ErrorOf([&] { ParsePlan("{}", "x.json", options); }),
              HasSubstr("PlanOptions::max_points"));
  options = PlanOptions{};
  options.max_points_file_bytes = 0;
  EXPECT_THAT(ErrorOf([&] { options.Validate(); }), HasSubstr("max_points_file_bytes"));
  options = PlanOptions{};
  options.max_triangles = 0;
  EXPECT_THAT(ErrorOf([&] { options.Validate(); }), HasSubstr("max_triangles"));
}

TEST_F(PlanFitTest, ReadmeListsTheFitsOnlyWhenThereAreAny) {
  const std::string csv = Write("top", OnPlane({0, 0, 2}, {0, 0, 1}, 10, 0));
  const Plan plan = Load(R"({"type": "plane", "name": "top", "fit": {"points_csv": ")" + csv +
                         R"("}, "normal": "+z", "size_mm": [4, 4]})");
  const std::string readme = PlanReadme(plan, "plan.json");
  EXPECT_THAT(readme, HasSubstr("## Fitted primitives"));
  EXPECT_THAT(readme, HasSubstr("| plane 'top' | `pts/top.csv` | 10 | 0.000 | 0.000 | centroid "));
  EXPECT_THAT(readme, HasSubstr("normal 0.000000, 0.000000, 1.000000 |"));
  const Plan plain = Load(R"({"type": "plane", "normal": "+z", "point_mm": [0, 0, 2],
                              "size_mm": [4, 4]})");
  EXPECT_THAT(PlanReadme(plain, "plan.json"), ::testing::Not(HasSubstr("Fitted")));
}

}  // namespace
}  // namespace atc::datasets
