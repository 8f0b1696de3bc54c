// The vectorised row kernel of the dexel cut against its scalar loop: every
// output (new top, capsule interval, general flag, count) must agree bit for
// bit, so that the material removal does not depend on the CPU it runs on.
#include "milling/dexel_kernel.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace atc::eval::internal {
namespace {

constexpr float kInfF = std::numeric_limits<float>::infinity();

struct RowOutput {
  std::vector<float> top_hi, lo, hi;
  std::vector<std::int32_t> general;
  int num_general{0};
};

template <typename Kernel>
RowOutput RunRow(Kernel kernel, const ColumnKernel& k, float qx0, float h, float qy, float az,
                 const std::vector<float>& top_lo, const std::vector<float>& top_hi) {
  const int n = static_cast<int>(top_lo.size());
  RowOutput out;
  out.top_hi = top_hi;
  out.lo.assign(n, 0.0f);
  out.hi.assign(n, 0.0f);
  out.general.assign(n, -7);
  out.num_general = kernel(k, qx0, h, qy, az, n, top_lo.data(), out.top_hi.data(), out.lo.data(),
                           out.hi.data(), out.general.data());
  return out;
}

void ExpectBitIdentical(const std::vector<float>& a, const std::vector<float>& b, const char* what,
                        int row) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t c = 0; c < a.size(); ++c) {
    ASSERT_EQ(std::bit_cast<std::uint32_t>(a[c]), std::bit_cast<std::uint32_t>(b[c]))
        << what << " row " << row << " column " << c << ": " << a[c] << " vs " << b[c];
  }
}

// Capsules of the kinds the cut meets: short chained steps with tremor in z,
// pure plunges, horizontal moves (the 1e-12 slope), long jumps.
Eigen::Vector3d RandomStep(int kind, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  switch (kind % 4) {
    case 0:
      return {0.015 * u(rng), 0.015 * u(rng), 0.002 * u(rng)};
    case 1:
      return {0.0, 0.0, 0.05 * u(rng)};
    case 2:
      return {0.02 * u(rng), 0.02 * u(rng), 0.0};
    default:
      return {3.0 * u(rng), 3.0 * u(rng), 2.0 * u(rng)};
  }
}

TEST(DexelKernel, Avx2RowIsBitIdenticalToScalarRow) {
  if (!HasAvx2()) GTEST_SKIP() << "this CPU has no AVX2: CutRow runs the scalar loop only";
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const float h = 0.05f;
  int rows = 0;
  int touched = 0;
  int general = 0;
  for (int capsule = 0; capsule < 400; ++capsule) {
    const Eigen::Vector3d a{25.0 + u(rng), 25.0 + u(rng), 20.0 + u(rng)};
    const Eigen::Vector3d b = a + RandomStep(capsule, rng);
    const double r = capsule % 5 == 0 ? 1.0 : 2.5;
    const ColumnKernel k = MakeColumnKernel(a, b, r);
    for (int row = 0; row < 12; ++row) {
      // Row segments of 1..130 columns (not only whole vector widths), across
      // and beyond the shadow.
      const int n = 1 + static_cast<int>(rng() % 130);
      const float qy = static_cast<float>(3.2 * u(rng));
      const float qx0 = static_cast<float>(-3.5 + 0.5 * u(rng));
      const float az = static_cast<float>(a.z());
      std::vector<float> top_lo(n), top_hi(n);
      for (int c = 0; c < n; ++c) {
        // Tops above, inside and below the capsule; empty columns; a lower
        // interval end above the capsule (an overhang); exact ties.
        const int what = static_cast<int>(rng() % 6);
        const float z = az + static_cast<float>(3.0 * u(rng));
        top_hi[c] = what == 0 ? -kInfF : z;
        top_lo[c] = what == 0 ? -kInfF : what == 1 ? z - 0.001f : what == 2 ? az : 0.0f;
        if (what == 3) top_hi[c] = az;
      }
      const RowOutput s = RunRow(CutRowScalar, k, qx0, h, qy, az, top_lo, top_hi);
      const RowOutput v = RunRow(CutRowAvx2, k, qx0, h, qy, az, top_lo, top_hi);
      ExpectBitIdentical(v.top_hi, s.top_hi, "top_hi", rows);
      ExpectBitIdentical(v.lo, s.lo, "lo", rows);
      ExpectBitIdentical(v.hi, s.hi, "hi", rows);
      ASSERT_EQ(v.general, s.general) << "row " << rows;
      ASSERT_EQ(v.num_general, s.num_general) << "row " << rows;
      for (int c = 0; c < n; ++c) touched += v.top_hi[c] != top_hi[c];
      general += s.num_general;
      ++rows;
    }
  }
  // The inputs exercised both the in-place cut and the general flag.
  EXPECT_GT(touched, 1000);
  EXPECT_GT(general, 1000);
}

// The dispatching CutRow gives the scalar loop's answer too.
TEST(DexelKernel, CutRowMatchesScalarRow) {
  const Eigen::Vector3d a(10.0, 10.0, 5.0);
  const Eigen::Vector3d b(10.01, 9.995, 4.999);
  const ColumnKernel k = MakeColumnKernel(a, b, 2.5);
  const int n = 101;
  std::vector<float> top_lo(n, 0.0f), top_hi(n, 4.0f);
  const RowOutput s = RunRow(CutRowScalar, k, -2.5f, 0.05f, 0.3f, 5.0f, top_lo, top_hi);
  const RowOutput d = RunRow(CutRow, k, -2.5f, 0.05f, 0.3f, 5.0f, top_lo, top_hi);
  ExpectBitIdentical(d.top_hi, s.top_hi, "top_hi", 0);
  ExpectBitIdentical(d.lo, s.lo, "lo", 0);
  ExpectBitIdentical(d.hi, s.hi, "hi", 0);
  EXPECT_EQ(d.general, s.general);
  int lowered = 0;
  for (int c = 0; c < n; ++c) lowered += s.top_hi[c] < 4.0f;
  EXPECT_GT(lowered, 50);  // the burr's bottom (z 2.5) reaches below the tops at 4
}

// The row skip of DexelBlock::Cut is exact only if RowFloor is at or below
// the interval bottom the kernel computes for every column of the row. Checked
// on the capsules of RandomStep and on the ones hardest for single precision:
// nearly vertical axes (|u_xy| down to 1e-7, where the cylinder's chord is
// scaled by 1 / |u_xy|), long jumps, small and large radii, far from z = 0;
// every column of each row through the shadow, at 0.01 mm spacing.
TEST(DexelKernel, RowFloorIsBelowEveryColumnOfTheRow) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int columns = 0;
  double tightest = std::numeric_limits<double>::infinity();
  for (int capsule = 0; capsule < 600; ++capsule) {
    const double z0 = capsule % 3 == 0 ? 480.0 : 20.0;
    const Eigen::Vector3d a{25.0 + u(rng), 25.0 + u(rng), z0 + u(rng)};
    Eigen::Vector3d w = RandomStep(capsule, rng);
    if (capsule % 7 == 5) {
      const double tilt = std::pow(10.0, -7.0 + 5.0 * (0.5 + 0.5 * u(rng)));
      w = Eigen::Vector3d(tilt * u(rng), tilt * u(rng), 0.05 * (u(rng) < 0 ? -1 : 1));
    }
    if (capsule % 11 == 3) w = Eigen::Vector3d(4.0 * u(rng), 4.0 * u(rng), 2.0 * u(rng));
    const Eigen::Vector3d b = a + w;
    const double r = capsule % 5 == 0 ? 0.5 : capsule % 5 == 1 ? 5.0 : 2.5;
    const ColumnKernel k = MakeColumnKernel(a, b, r);
    const RowFloor row_floor(a, b, r);
    const float az = static_cast<float>(a.z());
    const double reach = r + std::abs(w.x()) + std::abs(w.y());
    const int n = static_cast<int>(2.0 * reach / 0.01) + 2;
    std::vector<float> lo(n), hi(n);
    for (int row = 0; row < 40; ++row) {
      const double qy = reach * u(rng);
      const float qx0 = static_cast<float>(-reach);
      ColumnIntervalsRow(k, qx0, 0.01f, static_cast<float>(qy), n, lo.data(), hi.data());
      const double floor = row_floor.At(a.y() + qy);
      for (int c = 0; c < n; ++c) {
        if (!(lo[c] <= hi[c])) continue;
        const float z = lo[c] + az;  // as CutRow adds it
        ASSERT_GE(double{z}, floor) << "capsule " << capsule << " row " << row << " column " << c;
        tightest = std::min(tightest, double{z} - floor);
        ++columns;
      }
    }
  }
  EXPECT_GT(columns, 100000);
  // Not vacuous: somewhere the bound comes within its margin of the bottom.
  EXPECT_LT(tightest, 0.2);
}

// RowMaxTop against a plain loop, with empty columns, NaNs and every length.
TEST(DexelKernel, RowMaxTopIsTheHighestTop) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(-5.0f, 5.0f);
  for (int n = 0; n < 40; ++n) {
    std::vector<float> top(n);
    for (float& t : top) {
      const int what = static_cast<int>(rng() % 5);
      t = what == 0 ? -kInfF : what == 1 ? std::numeric_limits<float>::quiet_NaN() : u(rng);
    }
    float expected = -kInfF;
    for (float t : top) expected = t > expected ? t : expected;
    EXPECT_EQ(std::bit_cast<std::uint32_t>(RowMaxTop(top.data(), n)),
              std::bit_cast<std::uint32_t>(expected))
        << "n " << n;
  }
}

}  // namespace
}  // namespace atc::eval::internal
