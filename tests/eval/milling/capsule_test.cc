#include "atc/eval/milling/capsule.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "eval/milling/capsule_oracle.h"
#include "utils/test_meshes.h"

namespace atc::eval {
namespace {

using testing::OracleCapsule;
using testing::OracleLineCapsule;

// Compares the closed form with the numeric oracle on one line/capsule pair.
void ExpectMatchesOracle(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Capsule& c) {
  const LineInterval iv = IntersectLineCapsule(o, d, c);
  const auto ref = OracleLineCapsule(o, d, OracleCapsule{c.p_start, c.p_end, c.radius});
  if (!ref) {
    if (!iv.empty()) {
      // Only a near-tangent line may disagree: then the interval is tiny.
      EXPECT_LT(iv.s_max - iv.s_min, 1e-4) << "o=" << o.transpose() << " d=" << d.transpose();
    }
    return;
  }
  ASSERT_FALSE(iv.empty()) << "o=" << o.transpose() << " d=" << d.transpose()
                           << " ref=" << ref->first << "," << ref->second;
  // The crossing of a grazing line is ill-conditioned along s (ds ~ eps * 2r /
  // chord); below a 1e-5 mm chord only the presence is compared.
  if (ref->second - ref->first < 1e-5) return;
  const double tol = 1e-7;
  EXPECT_NEAR(iv.s_min, ref->first, tol) << "o=" << o.transpose() << " d=" << d.transpose();
  EXPECT_NEAR(iv.s_max, ref->second, tol) << "o=" << o.transpose() << " d=" << d.transpose();
}

TEST(CapsuleTest, RandomLinesMatchNumericOracle) {
  auto rng = testing::MakeRng(11);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::uniform_real_distribution<double> r(0.2, 3.0);
  for (int trial = 0; trial < 3000; ++trial) {
    Capsule c{{u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, r(rng)};
    // Every fourth capsule is short, as the 1 kHz steps are.
    if (trial % 4 == 0) c.p_end = c.p_start + 0.02 * testing::RandomUnitVector(rng);
    const Eigen::Vector3d o{u(rng), u(rng), u(rng)};
    const Eigen::Vector3d d = testing::RandomUnitVector(rng);
    ExpectMatchesOracle(o, d, c);
  }
}

TEST(CapsuleTest, DegenerateCasesMatchNumericOracle) {
  auto rng = testing::MakeRng(12);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  for (int trial = 0; trial < 500; ++trial) {
    const Eigen::Vector3d a{u(rng), u(rng), u(rng)};
    const Eigen::Vector3d o{u(rng), u(rng), 10.0};
    // Pure plunge seen by a vertical line (a = 0 branch).
    ExpectMatchesOracle(o, -z, Capsule{a, a + Eigen::Vector3d(0, 0, -1.5), 2.5});
    // Horizontal step (the discriminant that cancels in the naive form).
    ExpectMatchesOracle(o, -z, Capsule{a, a + Eigen::Vector3d(0.015, 0.0, 0.0), 2.5});
    ExpectMatchesOracle(o, -z, Capsule{a, a + Eigen::Vector3d(-0.3, 0.7, 0.0), 2.5});
    // Zero length: a sphere.
    ExpectMatchesOracle(o, -z, Capsule{a, a, 2.5});
    // Nearly vertical axis and a line parallel to a tilted axis.
    ExpectMatchesOracle(o, -z, Capsule{a, a + Eigen::Vector3d(1e-10, 0.0, 1.0), 2.5});
    const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
    ExpectMatchesOracle(o, axis, Capsule{a, a + 2.0 * axis, 2.5});
  }
}

TEST(CapsuleTest, TangentLineIsNotDropped) {
  // A vertical line exactly r from the axis of a horizontal capsule touches it.
  const Capsule c{{0, 0, 0}, {1, 0, 0}, 2.0};
  const LineInterval iv = IntersectLineCapsule({0.5, 2.0 - 1e-12, 5.0}, {0, 0, -1}, c);
  ASSERT_FALSE(iv.empty());
  EXPECT_NEAR(iv.s_min, 5.0, 1e-5);
  EXPECT_NEAR(iv.s_max, 5.0, 1e-5);
  EXPECT_TRUE(IntersectLineCapsule({0.5, 2.0 + 1e-9, 5.0}, {0, 0, -1}, c).empty());
}

TEST(CapsuleTest, ContainsAgreesWithInterval) {
  auto rng = testing::MakeRng(13);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int trial = 0; trial < 1000; ++trial) {
    const Capsule c{{u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, 1.5};
    const Eigen::Vector3d o{u(rng), u(rng), u(rng)};
    const Eigen::Vector3d d = testing::RandomUnitVector(rng);
    const LineInterval iv = IntersectLineCapsule(o, d, c);
    if (iv.empty() || iv.s_max - iv.s_min < 1e-3) continue;
    EXPECT_TRUE(CapsuleContains(c, o + (iv.s_min + 1e-6) * d));
    EXPECT_TRUE(CapsuleContains(c, o + (iv.s_max - 1e-6) * d));
    EXPECT_TRUE(CapsuleContains(c, o + 0.5 * (iv.s_min + iv.s_max) * d));
    EXPECT_FALSE(CapsuleContains(c, o + (iv.s_min - 1e-6) * d));
    EXPECT_FALSE(CapsuleContains(c, o + (iv.s_max + 1e-6) * d));
  }
}

}  // namespace
}  // namespace atc::eval
