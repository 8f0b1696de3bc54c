#include "atc/eval/digitize/digitizer.h"

#include <cmath>
#include <numbers>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/eval/milling/test_trajectories.h"

#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc::eval {
namespace {

HandNoiseOptions NoHandNoise() {
  HandNoiseOptions n;
  n.tremor_lateral_rms = n.tremor_axial_rms = n.drift_lateral_rms = n.drift_axial_rms = 0.0;
  return n;
}

// A cleanly milled pocket: no hand noise, 1 mm stroke spacing, so the floor is
// z = -15 plus scallops of at most r - sqrt(r^2 - 0.5^2) = 0.0505 mm. Two
// layers only: the material above the burr's reach stays as a lid, which the
// probes (starting 3 mm above the floor) never meet.
const DexelBlock& CleanPocket() {
  static const DexelBlock* block = [] {
    PocketRasterOptions o;
    o.stroke_spacing = 1.0;
    o.layers = 2;
    o.speed = 120.0;  // 0.12 mm steps: fewer capsules, the same exact sweep
    o.noise = NoHandNoise();
    auto rng = testing::MakeRng(1);
    auto* b = new DexelBlock(DexelBlockOptions{});
    MillTrajectory(GeneratePocketRaster(o, rng), b);
    return b;
  }();
  return *block;
}

const DexelBlock& CleanHemisphere() {
  static const DexelBlock* block = [] {
    HemisphereMillingOptions o;
    o.finish_spacing = 0.5;
    o.speed = 120.0;
    o.noise = NoHandNoise();
    auto rng = testing::MakeRng(2);
    auto* b = new DexelBlock(DexelBlockOptions{});
    MillTrajectory(GenerateHemisphereMilling(o, rng), b);
    return b;
  }();
  return *block;
}

TEST(DigitizerTest, OptionsValidateNamesTheField) {
  DigitizerOptions o;
  o.max_points = 100;
  EXPECT_THAT(::atc::testing::ErrorOf([&] { o.Validate(); }), ::testing::HasSubstr("max_points"));
  o = DigitizerOptions{};
  o.noise_sigma = -0.1;
  EXPECT_THROW(o.Validate(), Error);
  o = DigitizerOptions{};
  o.standoff = 0.0;
  EXPECT_THROW(o.Validate(), Error);
  EXPECT_NO_THROW(DigitizerOptions{}.Validate());
  HemisphereOptions h;
  h.max_polar_angle = 2.0;
  EXPECT_THROW(Hemisphere{h}, Error);
  PocketFloorOptions f;
  f.margin = 15.0;
  EXPECT_THROW(PocketFloor{f}, Error);
}

TEST(DigitizerTest, PocketFloorPointsLieOnTheMilledFloorPlusNoise) {
  const DexelBlock& block = CleanPocket();
  const PocketFloor floor;
  auto rng = testing::MakeRng(7);
  DigitizerOptions o;
  o.max_points = 2000;  // the count range itself is tested below
  const DigitizedCloud cloud = Digitize(block, floor, o, rng);
  ASSERT_GE(cloud.requested, 1200);
  ASSERT_LE(cloud.requested, 3500);
  ASSERT_EQ(static_cast<int>(cloud.points_K.size()), cloud.requested);
  EXPECT_EQ(cloud.misses, 0);
  EXPECT_EQ(cloud.started_inside, 0);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d m2 = Eigen::Vector3d::Zero();
  const std::size_t n = cloud.points_K.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& c = cloud.contact_points_K[i];
    // On the milled floor: between the nominal plane and the scallop tops.
    const double dev = cloud.ContactDeviation(i);
    EXPECT_GE(dev, -1e-5);
    EXPECT_LE(dev, 0.0505 + 1e-4);
    // Away from the walls, along the nominal normal of the drawn position.
    EXPECT_LE(std::abs(c.x()), 12.0 + 1e-9);
    EXPECT_LE(std::abs(c.y()), 12.0 + 1e-9);
    EXPECT_NEAR(c.x(), cloud.nominal[i].p_K.x(), 1e-12);
    EXPECT_NEAR(c.y(), cloud.nominal[i].p_K.y(), 1e-12);
    const Eigen::Vector3d e = cloud.points_K[i] - c;
    mean += e;
    m2 += e.cwiseProduct(e);
  }
  mean /= static_cast<double>(n);
  const Eigen::Vector3d sigma = (m2 / static_cast<double>(n) - mean.cwiseProduct(mean)).cwiseSqrt();
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(mean[a], 0.0, 4.0 * 0.15 / std::sqrt(static_cast<double>(n))) << "axis " << a;
    // The sample std of n >= 1200 normals is within ~2% (1 sigma) of 0.15.
    EXPECT_NEAR(sigma[a], 0.15, 0.15 * 0.08) << "axis " << a;
  }
}

TEST(DigitizerTest, HalfSpherePointsLieOnTheMilledSphereUpToThePolarLimit) {
  const DexelBlock& block = CleanHemisphere();
  const Hemisphere sphere;  // up to 85 degrees
  DigitizerOptions o;
  o.noise_sigma = 0.0;
  o.min_points = o.max_points = 1500;
  auto rng = testing::MakeRng(8);
  const DigitizedCloud cloud = Digitize(block, sphere, o, rng);
  ASSERT_EQ(static_cast<int>(cloud.points_K.size()), cloud.requested);
  double max_polar = 0.0;
  double max_dev = -1.0;
  for (std::size_t i = 0; i < cloud.points_K.size(); ++i) {
    const Eigen::Vector3d& c = cloud.contact_points_K[i];
    EXPECT_EQ(c, cloud.points_K[i]);  // sigma = 0
    const Eigen::Vector3d u = (cloud.nominal[i].p_K).normalized();
    max_polar = std::max(max_polar, std::acos(std::clamp(-u.z(), -1.0, 1.0)));
    // The contact lies on the probe line through the nominal point.
    EXPECT_LT((c - cloud.nominal[i].p_K).cross(cloud.nominal[i].n_K).norm(), 1e-9);
    const double dev = cloud.ContactDeviation(i);
    // Burr centre kept within R - r: no overcut; finishing scallops are small.
    EXPECT_GE(dev, -1e-5);
    max_dev = std::max(max_dev, dev);
  }
  EXPECT_LE(max_polar, 85.0 * std::numbers::pi / 180.0 + 1e-12);
  EXPECT_GT(max_polar, 84.0 * std::numbers::pi / 180.0);
  EXPECT_LT(max_dev, 0.05);
}

TEST(DigitizerTest, ReproducibleFromTheSeed) {
  const DexelBlock& block = CleanPocket();
  const PocketFloor floor;
  DigitizerOptions o;
  o.min_points = 300;
  o.max_points = 400;
  auto rng_a = testing::MakeRng(42);
  auto rng_b = testing::MakeRng(42);
  auto rng_c = testing::MakeRng(43);
  const DigitizedCloud a = Digitize(block, floor, o, rng_a);
  const DigitizedCloud b = Digitize(block, floor, o, rng_b);
  const DigitizedCloud c = Digitize(block, floor, o, rng_c);
  ASSERT_EQ(a.points_K.size(), b.points_K.size());
  for (std::size_t i = 0; i < a.points_K.size(); ++i) EXPECT_EQ(a.points_K[i], b.points_K[i]);
  EXPECT_TRUE(a.points_K.size() != c.points_K.size() || a.points_K[0] != c.points_K[0]);
}

TEST(DigitizerTest, CountIsDrawnPerTrialOrFixed) {
  // The count is drawn before any probing; an unmilled block answers every
  // probe at once (it starts in material), so only the count is exercised.
  DexelBlockOptions bo;
  bo.resolution = 0.5;
  const DexelBlock solid(bo);
  const PocketFloor floor;
  auto rng = testing::MakeRng(9);
  DigitizerOptions o;
  o.max_attempts_per_point = 1;
  int lo = 1 << 30;
  int hi = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const DigitizedCloud cloud = Digitize(solid, floor, o, rng);
    const int n = cloud.requested;
    EXPECT_EQ(cloud.attempts, n);
    lo = std::min(lo, n);
    hi = std::max(hi, n);
    EXPECT_GE(n, 1200);
    EXPECT_LE(n, 3500);
  }
  EXPECT_GT(hi - lo, 1000) << "the count must vary between trials";
  o.min_points = o.max_points = 500;
  o.max_attempts_per_point = 4;
  EXPECT_EQ(Digitize(CleanPocket(), floor, o, rng).points_K.size(), 500u);
}

TEST(DigitizerTest, FailedProbesAreCountedNotHidden) {
  // An unmilled block: every probe towards the pocket floor starts in material.
  const DexelBlock solid(DexelBlockOptions{});
  DigitizerOptions o;
  o.min_points = o.max_points = 50;
  auto rng = testing::MakeRng(10);
  const DigitizedCloud inside = Digitize(solid, PocketFloor{}, o, rng);
  EXPECT_EQ(inside.points_K.size(), 0u);
  EXPECT_EQ(inside.started_inside, 50 * o.max_attempts_per_point);
  EXPECT_EQ(inside.attempts, inside.started_inside);
  // A block elsewhere: every probe misses.
  DexelBlockOptions far;
  far.X_KB = geometry::RigidTransform::Translation({100.0, 0.0, -30.0});
  far.size = {10.0, 10.0, 10.0};
  const DigitizedCloud missed = Digitize(DexelBlock(far), PocketFloor{}, o, rng);
  EXPECT_EQ(missed.points_K.size(), 0u);
  EXPECT_EQ(missed.misses, 50 * o.max_attempts_per_point);
}

TEST(DigitizerTest, DexelModeStaysCloseToExact) {
  const DexelBlock& block = CleanHemisphere();
  DigitizerOptions o;
  o.noise_sigma = 0.0;
  o.min_points = o.max_points = 400;
  auto rng_a = testing::MakeRng(11);
  auto rng_b = testing::MakeRng(11);
  const DigitizedCloud exact = Digitize(block, Hemisphere{}, o, rng_a);
  o.probe_mode = ProbeMode::kDexel;
  const DigitizedCloud dexel = Digitize(block, Hemisphere{}, o, rng_b);
  ASSERT_EQ(exact.points_K.size(), dexel.points_K.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < exact.points_K.size(); ++i) {
    worst = std::max(worst, (exact.points_K[i] - dexel.points_K[i]).norm());
  }
  EXPECT_LT(worst, 0.1);
}

}  // namespace
}  // namespace atc::eval
