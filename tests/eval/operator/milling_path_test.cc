#include "atc/eval/operator/milling_path.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc::eval {
namespace {

using ::atc::testing::ErrorOf;
using Eigen::Vector3d;
using ::testing::HasSubstr;
constexpr double kPi = std::numbers::pi;

MillingTaskOptions Pocket() { return MillingTaskOptions{}; }
MillingTaskOptions Sphere() {
  MillingTaskOptions t;
  t.geometry = TaskGeometry::kHalfSphere;
  return t;
}

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * std::uniform_real_distribution<double>(0.0, 1.0)(rng);
}

// Distance from q to segment ab.
double SegmentDistance(const Vector3d& q, const Vector3d& a, const Vector3d& b) {
  const Vector3d d = b - a;
  const double u = std::clamp((q - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (a + u * d - q).norm();
}

TEST(MillingPath, ArcLengthAndSampling) {
  MillingPath path(Vector3d(0, 0, 0), Vector3d(0, 0, 2));
  path.LineTo(Vector3d(3, 0, 0), Vector3d::UnitZ(), PathSegmentKind::kRough, 0);
  path.LineTo(Vector3d(3, 0, 0), Vector3d::UnitX(), PathSegmentKind::kRough, 0);  // dropped
  path.LineTo(Vector3d(3, 4, 0), Vector3d::UnitX(), PathSegmentKind::kFinish, 2);
  ASSERT_EQ(path.num_segments(), 2);
  EXPECT_EQ(path.num_layers(), 3);
  EXPECT_DOUBLE_EQ(path.length_mm(), 7.0);
  EXPECT_DOUBLE_EQ(path.arc_length_mm(1), 3.0);
  const PathSample a = path.Sample(1.5);
  EXPECT_TRUE(testing::CompareMatrices(a.p_K, Vector3d(1.5, 0, 0), 1e-15));
  EXPECT_TRUE(testing::CompareMatrices(a.tangent_K, Vector3d::UnitX(), 1e-15));
  EXPECT_EQ(a.kind, PathSegmentKind::kRough);
  const PathSample b = path.Sample(5.0);
  EXPECT_TRUE(testing::CompareMatrices(b.p_K, Vector3d(3, 2, 0), 1e-15));
  EXPECT_TRUE(testing::CompareMatrices(b.shaft_K, Vector3d(1, 0, 1).normalized(), 1e-15));
  EXPECT_EQ(b.kind, PathSegmentKind::kFinish);
  EXPECT_EQ(b.layer, 2);
  EXPECT_TRUE(testing::CompareMatrices(path.Sample(-1.0).p_K, Vector3d::Zero(), 0));
  EXPECT_TRUE(testing::CompareMatrices(path.Sample(99.0).p_K, Vector3d(3, 4, 0), 0));
  EXPECT_TRUE(testing::CompareMatrices(path.Sample(NAN).p_K, Vector3d::Zero(), 0));
}

TEST(MillingPath, HintedSamplingMatchesBinarySearch) {
  const MillingPath path = PlanMillingPath(Sphere(), OperatorProfile{});
  auto rng = testing::MakeRng(7);
  int hint = 0;
  double s = 0.0;
  for (int i = 0; i < 20000; ++i) {
    // Mostly monotone small steps, sometimes a jump anywhere.
    s = i % 97 == 0 ? Uniform(rng, -1.0, path.length_mm() + 1.0) : s + Uniform(rng, 0.0, 0.4);
    const PathSample hinted = path.Sample(s, &hint);
    const PathSample plain = path.Sample(s);
    ASSERT_TRUE(testing::CompareMatrices(hinted.p_K, plain.p_K, 1e-12)) << s;
    ASSERT_EQ(hinted.kind, plain.kind);
    ASSERT_EQ(hint, hinted.segment);
  }
}

TEST(PocketRaster, LayersFromTopToFloorMinusPush) {
  const OperatorProfile p;  // depth of cut 2.5, stock 1.2, push 0.5
  const std::vector<double> z = PocketLayerCentreZ(Pocket(), p);
  const std::vector<double> expected = {0.0, -2.5, -5.0, -7.5, -10.0, -11.3, -13.0};
  ASSERT_EQ(z.size(), expected.size());
  for (std::size_t i = 0; i < z.size(); ++i) EXPECT_NEAR(z[i], expected[i], 1e-12) << i;
  // The rule for other parameters: steps <= depth of cut, stock layer, final at floor - push.
  for (double d : {1.0, 2.0, 3.3, 7.0}) {
    for (double push : {0.0, 0.75, 1.5}) {
      OperatorProfile q;
      q.depth_of_cut_mm = d;
      q.push_mm = push;
      const std::vector<double> zz = PocketLayerCentreZ(Pocket(), q);
      ASSERT_GE(zz.size(), 2u);
      EXPECT_NEAR(zz.back(), -15.0 + 2.5 - push, 1e-12);
      EXPECT_NEAR(zz[zz.size() - 2], -15.0 + 1.2 + 2.5, 1e-12);
      EXPECT_LE(zz[0], 2.5 - d + 1e-12);
      for (std::size_t i = 1; i + 1 < zz.size(); ++i) {
        EXPECT_GT(zz[i - 1] - zz[i], 0.0);
        EXPECT_LE(zz[i - 1] - zz[i], d + 1e-12);
      }
    }
  }
}

// The strokes (segments along x) of one layer, in order.
struct Stroke {
  double y, x0, x1, z;
};
std::map<int, std::vector<Stroke>> StrokesByLayer(const MillingPath& path) {
  std::map<int, std::vector<Stroke>> out;
  for (int i = 0; i < path.num_segments(); ++i) {
    const Vector3d& a = path.vertices()[i].p_K;
    const Vector3d& b = path.vertices()[i + 1].p_K;
    const bool cut =
        path.kind(i) == PathSegmentKind::kRough || path.kind(i) == PathSegmentKind::kFinish;
    if (cut && std::abs(a.y() - b.y()) < 1e-12 && std::abs(a.z() - b.z()) < 1e-12 &&
        std::abs(a.x() - b.x()) > 1e-9) {
      out[path.layer(i)].push_back({a.y(), a.x(), b.x(), a.z()});
    }
  }
  return out;
}

TEST(PocketRaster, FinalLayerCoversTheFloorWithStrokeSpacing) {
  for (const std::string& name : OperatorProfileNames()) {
    const OperatorProfile p = MakeOperatorProfile(name);
    const MillingPath path = PlanMillingPath(Pocket(), p);
    const auto strokes = StrokesByLayer(path);
    const int final_layer = path.num_layers() - 1;
    ASSERT_EQ(static_cast<int>(strokes.size()), path.num_layers()) << name;
    const std::vector<Stroke>& fin = strokes.at(final_layer);
    const double e = 15.0 - 2.5 + p.push_mm;
    std::vector<double> ys;
    for (std::size_t j = 0; j < fin.size(); ++j) {
      EXPECT_NEAR(fin[j].z, -15.0 + 2.5 - p.push_mm, 1e-12);
      EXPECT_NEAR(std::min(fin[j].x0, fin[j].x1), -e, 1e-12);
      EXPECT_NEAR(std::max(fin[j].x0, fin[j].x1), e, 1e-12);
      if (j > 0) {  // alternating directions
        EXPECT_LT((fin[j].x1 - fin[j].x0) * (fin[j - 1].x1 - fin[j - 1].x0), 0.0);
      }
      ys.push_back(fin[j].y);
    }
    std::sort(ys.begin(), ys.end());
    EXPECT_NEAR(ys.front(), -e, 1e-12);
    EXPECT_NEAR(ys.back(), e, 1e-12);
    for (std::size_t j = 1; j < ys.size(); ++j) {
      const double gap = ys[j] - ys[j - 1];
      if (j + 1 < ys.size()) {
        EXPECT_NEAR(gap, p.stroke_spacing_mm, 1e-9) << name;
      } else {
        EXPECT_GT(gap, 0.0);
        EXPECT_LE(gap, p.stroke_spacing_mm + 1e-9);
      }
    }
    // Every layer has the same raster.
    for (const auto& [layer, s] : strokes) EXPECT_EQ(s.size(), fin.size()) << layer;
    // Coverage: every floor point of the nominal pocket is within s/2 of a stroke.
    auto rng = testing::MakeRng(11);
    for (int k = 0; k < 2000; ++k) {
      const Vector3d q{Uniform(rng, -e, e), Uniform(rng, -e, e), fin[0].z};
      double best = 1e9;
      for (const Stroke& st : fin) {
        best = std::min(
            best, SegmentDistance(q, Vector3d(st.x0, st.y, st.z), Vector3d(st.x1, st.y, st.z)));
      }
      ASSERT_LE(best, 0.5 * p.stroke_spacing_mm + 1e-9) << q.transpose();
    }
  }
}

TEST(PocketRaster, EntersFromAboveStaysInsideThePushAndLeavesUpward) {
  const OperatorProfile p;
  const MillingTaskOptions task = Pocket();
  const MillingPath path = PlanMillingPath(task, p);
  const auto& v = path.vertices();
  const double clear_z = task.burr_radius_mm + task.clearance_mm;
  EXPECT_NEAR(v.front().p_K.z(), clear_z, 1e-12);
  EXPECT_EQ(path.kind(0), PathSegmentKind::kApproach);
  EXPECT_NEAR(v[1].p_K.x(), v[0].p_K.x(), 1e-12);  // vertical entry
  EXPECT_NEAR(v[1].p_K.y(), v[0].p_K.y(), 1e-12);
  EXPECT_LT(v[1].p_K.z(), v[0].p_K.z());
  EXPECT_LE(std::abs(v[0].p_K.x()), 12.5 + 1e-12);  // enters inside the nominal pocket
  EXPECT_EQ(path.kind(path.num_segments() - 1), PathSegmentKind::kRetract);
  EXPECT_NEAR(v.back().p_K.z(), clear_z, 1e-12);
  const double e = 12.5 + p.push_mm;
  for (const PathVertex& pv : v) {
    EXPECT_LE(std::abs(pv.p_K.x()), e + 1e-12);
    EXPECT_LE(std::abs(pv.p_K.y()), e + 1e-12);
    EXPECT_GE(pv.p_K.z(), -12.5 - p.push_mm - 1e-12);
    EXPECT_TRUE(testing::CompareMatrices(pv.shaft_K, Vector3d::UnitZ(), 0));
  }
  // Depth only ever increases while cutting (layers top down, no lifts).
  for (int i = 0; i + 1 < path.num_segments(); ++i) {
    if (path.kind(i) != PathSegmentKind::kRetract) {
      EXPECT_LE(v[i + 1].p_K.z(), v[i].p_K.z() + 1e-12);
    }
    EXPECT_LE(path.layer(i), path.layer(i + 1));
  }
}

MillingTaskOptions Slab() {
  MillingTaskOptions t;
  t.geometry = TaskGeometry::kOsteotomySlab;
  t.slab_half_thickness_mm = 5.0;
  t.slab_section_radius_mm = 15.7;
  return t;
}

TEST(SlabRaster, LayersFromTheTopOfTheSectionToBelowIt) {
  const OperatorProfile p;
  const std::vector<double> z = SlabLayerCentreZ(Slab(), p);
  const double R = 15.7, r = 2.5;
  ASSERT_GE(z.size(), 2u);
  EXPECT_NEAR(z.front(), R + r - p.depth_of_cut_mm, 1e-12);
  EXPECT_NEAR(z.back(), -R - p.push_mm, 1e-12);
  for (std::size_t i = 0; i + 2 < z.size(); ++i) {
    EXPECT_NEAR(z[i] - z[i + 1], p.depth_of_cut_mm, 1e-12);
  }
  EXPECT_GT(z[z.size() - 2], -R);
  EXPECT_LE(z[z.size() - 2] - z.back(), p.depth_of_cut_mm + 1e-12);
}

// The burr centre stays inside the pushed slab, enters and leaves from above
// with the shaft up, and the burr's sphere along the cutting segments reaches
// every point of both cut planes inside the section (brute force over the
// segments): the faces are milled by the burr's sides.
TEST(SlabRaster, StaysInThePushedSlabAndReachesBothCutPlanes) {
  const OperatorProfile p;
  const MillingTaskOptions task = Slab();
  const MillingPath path = PlanMillingPath(task, p);
  const auto& v = path.vertices();
  const double a = 5.0, r = 2.5, R = 15.7;
  EXPECT_EQ(path.kind(0), PathSegmentKind::kApproach);
  EXPECT_NEAR(v.front().p_K.z(), R + r + task.clearance_mm, 1e-12);
  EXPECT_NEAR(v.front().p_K.x(), 0.0, 1e-12);  // in the middle of the slot
  EXPECT_NEAR(v[1].p_K.x(), 0.0, 1e-12);       // vertical entry
  EXPECT_LT(v[1].p_K.z(), v[0].p_K.z());
  EXPECT_EQ(path.kind(path.num_segments() - 1), PathSegmentKind::kRetract);
  EXPECT_NEAR(v.back().p_K.z(), v.front().p_K.z(), 1e-12);
  for (const PathVertex& pv : v) {
    EXPECT_LE(std::abs(pv.p_K.x()), a - r + p.push_mm + 1e-12);
    EXPECT_TRUE(testing::CompareMatrices(pv.shaft_K, Vector3d::UnitZ(), 0));
  }
  std::mt19937_64 rng(5);
  int checked = 0;
  for (int k = 0; k < 600; ++k) {
    const double y = Uniform(rng, -R, R), z = Uniform(rng, -R, R);
    if (y * y + z * z > R * R) continue;
    for (const double x : {-a, a}) {
      const Vector3d q(x, y, z);
      double best = 1e9;
      for (int i = 0; i < path.num_segments(); ++i) {
        if (path.kind(i) == PathSegmentKind::kRough || path.kind(i) == PathSegmentKind::kFinish) {
          best = std::min(best, SegmentDistance(q, v[i].p_K, v[i + 1].p_K));
        }
      }
      EXPECT_LE(best, r) << q.transpose();
      ++checked;
    }
  }
  EXPECT_GT(checked, 800);
}

TEST(HalfSphereSpiral, ShellsGrowToTheFinalShellBeyondThePush) {
  const OperatorProfile p;
  const std::vector<double> rho = SphereShellCentreRadii(Sphere(), p);
  const std::vector<double> expected = {1.3, 3.8, 6.3, 8.8, 11.3, 13.0};
  ASSERT_EQ(rho.size(), expected.size());
  for (std::size_t i = 0; i < rho.size(); ++i) EXPECT_NEAR(rho[i], expected[i], 1e-12) << i;
}

struct Spherical {
  double polar, azimuth;  // azimuth unwrapped along the path
};

TEST(HalfSphereSpiral, FinalShellCoversTheBowlToTheRimWithStrokeSpacing) {
  for (const std::string& name : OperatorProfileNames()) {
    const OperatorProfile p = MakeOperatorProfile(name);
    const MillingPath path = PlanMillingPath(Sphere(), p);
    const double rho = 15.0 - 2.5 + p.push_mm;
    std::vector<Vector3d> fin;
    for (int i = 0; i < path.num_segments(); ++i) {
      if (path.kind(i) != PathSegmentKind::kFinish) continue;
      if (fin.empty()) fin.push_back(path.vertices()[i].p_K);
      fin.push_back(path.vertices()[i + 1].p_K);
    }
    ASSERT_GT(fin.size(), 100u);
    double z_max = -1e9, z_min = 1e9;
    for (const Vector3d& c : fin) {
      ASSERT_NEAR(c.norm(), rho, 1e-9);
      z_max = std::max(z_max, c.z());
      z_min = std::min(z_min, c.z());
    }
    EXPECT_NEAR(z_max, 0.0, 1e-12);            // reaches the rim
    EXPECT_NEAR(z_min, -rho, 1e-12);           // and the pole
    EXPECT_NEAR(fin.front().z(), 0.0, 1e-12);  // rim to pole by default
    EXPECT_NEAR(fin.back().z(), -rho, 1e-12);

    // Coverage of the milled surface (radius R + push) by the path's contact
    // points: every surface point within s/2 (+ vertex spacing) along the surface.
    const double surface = rho + 2.5;
    auto rng = testing::MakeRng(5);
    double worst = 0.0;
    for (int k = 0; k < 3000; ++k) {
      Vector3d u = testing::RandomUnitVector(rng);
      u.z() = -std::abs(u.z());
      if (k < 200) u = Vector3d(std::cos(k * 0.0314), std::sin(k * 0.0314), 0.0);  // rim
      double best = kPi;
      for (const Vector3d& c : fin)
        best = std::min(best, std::acos(std::clamp(u.dot(c) / rho, -1.0, 1.0)));
      worst = std::max(worst, surface * best);
    }
    EXPECT_LE(worst, 0.5 * p.stroke_spacing_mm + 0.2) << name;
    EXPECT_GE(worst, 0.5 * p.stroke_spacing_mm - 0.3) << name;  // not denser than asked

    // Turn spacing: one azimuth turn later the polar angle is s / (rho + r) less.
    std::vector<Spherical> sph;
    double unwrapped = 0.0;
    for (std::size_t i = 0; i + 1 < fin.size(); ++i) {  // the pole itself has no azimuth
      const double a = std::atan2(fin[i].y(), fin[i].x());
      if (!sph.empty()) {
        double d = a - std::remainder(sph.back().azimuth, 2.0 * kPi);
        d = std::remainder(d, 2.0 * kPi);
        unwrapped += d;
      }
      sph.push_back({std::acos(std::clamp(-fin[i].z() / rho, -1.0, 1.0)), unwrapped});
    }
    const double per_turn = p.stroke_spacing_mm / surface;
    int checked = 0;
    for (std::size_t i = 0; i < sph.size(); ++i) {
      const double target = sph[i].azimuth + 2.0 * kPi;
      if (sph[i].azimuth < 2.0 * kPi - 1e-9 || target > sph.back().azimuth) continue;
      auto it = std::lower_bound(sph.begin(), sph.end(), target,
                                 [](const Spherical& s, double a) { return s.azimuth < a; });
      const Spherical& b = *it;
      const Spherical& a = *(it - 1);
      const double polar =
          a.polar + (b.polar - a.polar) * (target - a.azimuth) / (b.azimuth - a.azimuth);
      ASSERT_NEAR(sph[i].polar - polar, per_turn, 1e-6) << name << " at " << i;
      ++checked;
    }
    EXPECT_GT(checked, 100);
  }
}

TEST(HalfSphereSpiral, ShaftTiltsTowardTheNormalAsConfigured) {
  for (double blend : {0.0, 0.3, 0.6}) {
    OperatorProfile p;
    p.shaft_normal_blend = blend;
    const MillingPath path = PlanMillingPath(Sphere(), p);
    const double rim_tilt = std::atan2(blend, 1.0 - blend);
    for (int i = 0; i < path.num_segments(); ++i) {
      const PathVertex& v = path.vertices()[i + 1];
      ASSERT_NEAR(v.shaft_K.norm(), 1.0, 1e-12);
      ASSERT_GT(v.shaft_K.z(), 0.0);
      if (path.kind(i) != PathSegmentKind::kFinish) continue;
      ASSERT_TRUE(testing::CompareMatrices(v.shaft_K, HalfSphereShaft(v.p_K, blend), 1e-15));
      const double tilt = std::acos(v.shaft_K.z());
      // The shaft leans from vertical toward the sphere centre, never past it.
      if (std::abs(v.p_K.z()) < 1e-9) {
        EXPECT_NEAR(tilt, rim_tilt, 1e-9);
      }
      const Vector3d inward = -v.p_K.normalized();
      EXPECT_LE(tilt, std::acos(std::clamp(inward.z(), -1.0, 1.0)) + 1e-9);
      // In the plane of the vertical and the normal.
      EXPECT_NEAR(v.shaft_K.dot(Vector3d::UnitZ().cross(inward)), 0.0, 1e-12);
    }
  }
  EXPECT_TRUE(testing::CompareMatrices(HalfSphereShaft(Vector3d(0, 0, -12.5), 0.4),
                                       Vector3d::UnitZ(), 1e-15));
}

TEST(HalfSphereSpiral, EntersFromAboveStaysInsideThePushAndCanStartAtThePole) {
  for (bool from_pole : {false, true}) {
    OperatorProfile p;
    p.spiral_from_pole = from_pole;
    const MillingTaskOptions task = Sphere();
    const MillingPath path = PlanMillingPath(task, p);
    const auto& v = path.vertices();
    const double clear_z = task.burr_radius_mm + task.clearance_mm;
    EXPECT_NEAR(v.front().p_K.z(), clear_z, 1e-12);
    EXPECT_EQ(path.kind(0), PathSegmentKind::kApproach);
    EXPECT_NEAR(v[1].p_K.x(), v[0].p_K.x(), 1e-12);
    EXPECT_NEAR(v[1].p_K.y(), v[0].p_K.y(), 1e-12);
    EXPECT_NEAR(v.back().p_K.z(), clear_z, 1e-12);
    EXPECT_EQ(path.kind(path.num_segments() - 1), PathSegmentKind::kRetract);
    const double limit = 15.0 - 2.5 + p.push_mm;
    double max_radius = 0.0;
    for (int i = 0; i < path.num_segments(); ++i) {
      const Vector3d& a = v[i + 1].p_K;
      if (a.z() < 0.0) max_radius = std::max(max_radius, a.norm());
      // Curved (cutting) parts are fine polylines; lifts and descents are straight.
      const bool cut =
          path.kind(i) == PathSegmentKind::kRough || path.kind(i) == PathSegmentKind::kFinish;
      if (cut) {
        EXPECT_LE(path.arc_length_mm(i + 1) - path.arc_length_mm(i), task.max_segment_mm + 1e-9)
            << i;
      }
    }
    EXPECT_NEAR(max_radius, limit, 1e-9);
    // The final shell starts at the pole when asked.
    for (int i = 0; i < path.num_segments(); ++i) {
      if (path.kind(i) == PathSegmentKind::kFinish) {
        EXPECT_NEAR(v[i].p_K.z(), from_pole ? -limit : 0.0, 1e-9);
        break;
      }
    }
  }
}

// Vertices (end points of the segments) of one layer, in path order.
std::vector<Vector3d> LayerVertices(const MillingPath& path, int layer, PathSegmentKind kind) {
  std::vector<Vector3d> out;
  for (int i = 0; i < path.num_segments(); ++i) {
    if (path.layer(i) == layer && path.kind(i) == kind) out.push_back(path.vertices()[i + 1].p_K);
  }
  return out;
}

// A second finishing pass repeats the final layer (pocket: the same strokes,
// back the other way; sphere: the same shell in the same order) and leaves the
// path up to the end of the first pass unchanged.
TEST(PlanMillingPath, ExtraFinishingPassRepeatsTheFinalLayer) {
  for (MillingTaskOptions task : {Pocket(), Sphere()}) {
    const MillingPath one = PlanMillingPath(task, OperatorProfile{});
    task.finishing_passes = 2;
    const MillingPath two = PlanMillingPath(task, OperatorProfile{});
    const int last = one.num_layers() - 1;
    ASSERT_EQ(two.num_layers(), one.num_layers() + 1);
    // Unchanged up to the last finishing segment of the first pass.
    int end_one = 0;
    while (end_one < one.num_segments() && one.kind(end_one) != PathSegmentKind::kRetract) {
      ++end_one;
    }
    ASSERT_LT(end_one, two.num_segments());
    for (int i = 0; i < end_one; ++i) {
      ASSERT_EQ(two.kind(i), one.kind(i)) << i;
      ASSERT_EQ(two.layer(i), one.layer(i)) << i;
      ASSERT_EQ((two.vertices()[i + 1].p_K - one.vertices()[i + 1].p_K).norm(), 0.0) << i;
    }
    std::vector<Vector3d> first = LayerVertices(one, last, PathSegmentKind::kFinish);
    std::vector<Vector3d> second = LayerVertices(two, last + 1, PathSegmentKind::kFinish);
    ASSERT_FALSE(first.empty());
    if (task.geometry == TaskGeometry::kCuboidPocket) {
      // Back the other way: the second pass visits the first's vertices in
      // reverse order (its first vertex is where the first pass ended).
      first.pop_back();
      std::reverse(first.begin(), first.end());
    }
    ASSERT_EQ(second.size(), first.size());
    for (std::size_t i = 0; i < first.size(); ++i) {
      EXPECT_LT((second[i] - first[i]).norm(), 1e-12) << i;
    }
    // Nothing else is added: the pass, its transit (sphere) and the retract.
    for (int i = end_one; i < two.num_segments(); ++i) {
      EXPECT_TRUE(two.layer(i) == last + 1 || two.kind(i) == PathSegmentKind::kRetract) << i;
    }
  }
  MillingTaskOptions bad = Pocket();
  bad.finishing_passes = 0;
  EXPECT_THAT(ErrorOf([&] { PlanMillingPath(bad, OperatorProfile{}); }),
              HasSubstr("'finishing_passes' = 0"));
}

TEST(PlanMillingPath, RejectsStrokesWiderThanTheBurrAndBadTasks) {
  OperatorProfile p;
  p.stroke_spacing_mm = 5.5;
  EXPECT_THAT(ErrorOf([&] { PlanMillingPath(Pocket(), p); }),
              HasSubstr("stroke_spacing_mm = 5.5 exceeds the burr diameter 5"));
  MillingTaskOptions t = Sphere();
  t.sphere_radius_mm = 4.0;
  EXPECT_THROW(PlanMillingPath(t, OperatorProfile{}), Error);
  t = Pocket();
  t.max_segment_mm = 0.0;
  EXPECT_THAT(ErrorOf([&] { PlanMillingPath(t, OperatorProfile{}); }),
              HasSubstr("'max_segment_mm' = 0"));
}

}  // namespace
}  // namespace atc::eval
