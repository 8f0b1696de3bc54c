#include "atc/control/speed_law.h"

#include <cmath>
#include <limits>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/alloc_counter.h"
#include "utils/error_of.h"

namespace atc::control {
namespace {

using ::testing::HasSubstr;

TEST(SpeedLaw, PaperValues) {
  const SpeedLaw law;
  EXPECT_DOUBLE_EQ(law.Rpm(100.0), 60000.0);
  EXPECT_DOUBLE_EQ(law.Rpm(4.0), 60000.0);
  EXPECT_DOUBLE_EQ(law.Rpm(3.0), 57500.0);
  EXPECT_DOUBLE_EQ(law.Rpm(2.0), 55000.0);
  EXPECT_NEAR(law.Rpm(1e-9), 50000.0, 1e-4);
  // At and beyond the maximum deflection the power is off.
  EXPECT_DOUBLE_EQ(law.Rpm(0.0), 0.0);
  EXPECT_DOUBLE_EQ(law.Rpm(-0.5), 0.0);
  EXPECT_DOUBLE_EQ(law.Rpm(-std::numeric_limits<double>::infinity()), 0.0);
  EXPECT_DOUBLE_EQ(law.Rpm(std::nan("")), 0.0);
  EXPECT_DOUBLE_EQ(law.Rpm(std::numeric_limits<double>::infinity()), 60000.0);
}

TEST(SpeedLaw, MonotoneAndContinuousInsideTheWorkspace) {
  const SpeedLaw law({.max_rpm = 30000.0, .min_rpm = 12000.0, .ramp_mm = 2.5});
  double previous = law.Rpm(1e-12);
  EXPECT_NEAR(previous, 12000.0, 1e-6);
  for (int i = 1; i <= 1000; ++i) {
    const double margin = 5.0 * i / 1000.0;
    const double rpm = law.Rpm(margin);
    ASSERT_GE(rpm, previous);
    // Slope of the ramp bounds every step: (30000 - 12000) / 2.5 rpm per mm.
    ASSERT_LE(rpm - previous, 7200.0 * 0.005 + 1e-9);
    previous = rpm;
  }
  EXPECT_DOUBLE_EQ(law.Rpm(2.5), 30000.0);
}

TEST(SpeedLaw, ValidateNamesTheField) {
  const auto expect_error = [](const SpeedLawOptions& o, const char* text) {
    EXPECT_THAT(::atc::testing::ErrorOf([&] { o.Validate(); }), HasSubstr(text));
    EXPECT_THROW(SpeedLaw{o}, Error);
  };
  expect_error({.max_rpm = 0.0}, "max_rpm = 0");
  expect_error({.max_rpm = 60000.0, .min_rpm = 70000.0}, "min_rpm = 70000");
  expect_error({.min_rpm = -1.0}, "min_rpm = -1");
  expect_error({.ramp_mm = 0.0}, "ramp_mm = 0");
  expect_error({.ramp_mm = std::nan("")}, "ramp_mm");
  EXPECT_NO_THROW(SpeedLawOptions{}.Validate());
  // A ramp to zero is allowed.
  EXPECT_NO_THROW(SpeedLaw({.min_rpm = 0.0}));
}

TEST(SpeedLaw, RpmNoAlloc) {
  const SpeedLaw law;
  double sink = 0.0;
  atc::testing::AllocationCounter counter;
  for (int i = -100; i < 1000; ++i) sink += law.Rpm(0.01 * i);
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_GT(sink, 0.0);
}

}  // namespace
}  // namespace atc::control
