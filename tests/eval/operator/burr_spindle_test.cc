#include "atc/eval/operator/burr_spindle.h"

#include <cmath>
#include <random>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/alloc_counter.h"
#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc::eval {
namespace {

using ::testing::HasSubstr;

// The time of the first step end at which cutting() == want, stepping dt.
double FirstTime(BurrSpindle& s, double dt, double command, bool want, double limit = 2.0) {
  while (s.time_s() < limit) {
    if (s.Step(dt, command) == want) return s.time_s();
  }
  return -1.0;
}

TEST(BurrSpindle, DefaultIsTheNotesDelayModel) {
  const BurrSpindleOptions o;
  EXPECT_EQ(o.spin_up_s, 0.05);
  EXPECT_EQ(o.spin_down_s, 0.05);
  EXPECT_EQ(o.dead_time_s, 0.05);
  BurrSpindle s(o);
  EXPECT_EQ(s.tau_up_s(), 0.0);
  EXPECT_EQ(s.tau_down_s(), 0.0);
  EXPECT_FALSE(s.cutting());
  // Power on at rest: cutting exactly t_su later (1 ms steps).
  EXPECT_NEAR(FirstTime(s, 1e-3, 60000.0, true), 0.050, 1e-9);
  EXPECT_EQ(s.actual_rpm(), 60000.0);
  // Power off at speed: still cutting for t_sd.
  s.Reset(60000.0);
  EXPECT_TRUE(s.cutting());
  EXPECT_NEAR(FirstTime(s, 1e-3, 0.0, false), 0.050, 1e-9);
  // With a pure delay the actual rpm is the command 50 ms ago.
  s.Reset(0.0);
  for (int i = 0; i < 30; ++i) s.Step(1e-3, 60000.0);
  for (int i = 0; i < 30; ++i) {
    s.Step(1e-3, 0.0);
    EXPECT_EQ(s.actual_rpm(), i + 31 < 50 ? 0.0 : 60000.0) << i;
  }
}

TEST(BurrSpindle, FirstOrderLagHitsTheTimings) {
  for (double dead : {0.0, 0.02}) {
    BurrSpindleOptions o;
    o.dead_time_s = dead;
    o.spin_up_s = 0.05;
    o.spin_down_s = 0.08;
    BurrSpindle s(o);
    EXPECT_NEAR(s.tau_up_s(), (0.05 - dead) / std::log(2.0), 1e-15);
    EXPECT_NEAR(s.tau_down_s(), (0.08 - dead) / std::log(2.0), 1e-15);
    const double dt = 1e-4;
    EXPECT_NEAR(FirstTime(s, dt, 60000.0, true), 0.05, dt + 1e-12) << dead;
    // rpm follows w(t) = w_nom (1 - exp(-(t - d) / tau)) exactly.
    s.Reset(0.0);
    for (int i = 1; i <= 2000; ++i) {
      s.Step(dt, 60000.0);
      const double t = i * dt;
      const double expected =
          t <= dead ? 0.0 : 60000.0 * (1.0 - std::exp(-(t - dead) / s.tau_up_s()));
      ASSERT_NEAR(s.actual_rpm(), expected, 1e-6) << t;
    }
    s.Reset(60000.0);
    EXPECT_NEAR(FirstTime(s, dt, 0.0, false), 0.08, dt + 1e-12) << dead;
  }
}

TEST(BurrSpindle, ShortPowerCutsAndTheWarningSpeed) {
  BurrSpindleOptions lag;
  lag.dead_time_s = 0.0;  // first order only
  BurrSpindle s(lag);
  s.Reset(60000.0);
  // A 20 ms cut: 60 k * exp(-20 / 72) = 45 k rpm, still cutting throughout.
  for (int i = 0; i < 20; ++i) EXPECT_TRUE(s.Step(1e-3, 0.0));
  EXPECT_NEAR(s.actual_rpm(), 60000.0 * std::exp(-0.02 / s.tau_down_s()), 1e-6);
  for (int i = 0; i < 200; ++i) EXPECT_TRUE(s.Step(1e-3, 60000.0));
  // Sec. 2.6: the acoustic warning lowers the speed to 50 k rpm; the burr still cuts.
  for (int i = 0; i < 1000; ++i) EXPECT_TRUE(s.Step(1e-3, 50000.0));
  EXPECT_NEAR(s.actual_rpm(), 50000.0, 1.0);
  // With the pure delay, the same 20 ms cut stops the cutting for 20 ms, 50 ms later.
  BurrSpindle d;
  d.Reset(60000.0);
  std::vector<bool> cutting;
  for (int i = 0; i < 20; ++i) cutting.push_back(d.Step(1e-3, 0.0));
  for (int i = 0; i < 100; ++i) cutting.push_back(d.Step(1e-3, 60000.0));
  for (int i = 0; i < 120; ++i) EXPECT_EQ(cutting[i], i + 1 < 50 || i + 1 >= 70) << i;
}

TEST(BurrSpindle, StateDoesNotDependOnTheStepSize) {
  BurrSpindleOptions o;
  o.dead_time_s = 0.013;
  o.spin_up_s = 0.06;
  o.spin_down_s = 0.045;
  auto rng = testing::MakeRng(3);
  std::vector<double> commands;
  std::uniform_int_distribution<int> pick(0, 3);
  const double levels[4] = {0.0, 50000.0, 60000.0, 20000.0};
  for (int i = 0; i < 400; ++i) commands.push_back(levels[pick(rng)]);
  // Each command is held for 4 ms; step 4 ms, 1 ms and 0.25 ms.
  std::vector<double> rpm[3];
  const int substeps[3] = {1, 4, 16};
  for (int k = 0; k < 3; ++k) {
    BurrSpindle s(o);
    for (double c : commands) {
      for (int j = 0; j < substeps[k]; ++j) s.Step(4e-3 / substeps[k], c);
      rpm[k].push_back(s.actual_rpm());
    }
  }
  for (std::size_t i = 0; i < commands.size(); ++i) {
    ASSERT_NEAR(rpm[1][i], rpm[0][i], 1e-6 * 60000.0) << i;
    ASSERT_NEAR(rpm[2][i], rpm[0][i], 1e-6 * 60000.0) << i;
  }
}

TEST(BurrSpindle, RpmStaysBetweenItsInputs) {
  // Property: the actual rpm is always within [min, max] of the commands seen
  // and the initial state, and bad inputs count as 0 / no step.
  BurrSpindleOptions o;
  o.dead_time_s = 0.01;
  BurrSpindle s(o);
  auto rng = testing::MakeRng(8);
  std::uniform_real_distribution<double> rpm(0.0, 70000.0), dt(1e-5, 5e-3);
  double hi = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const double c = rpm(rng);
    hi = std::max(hi, c);
    s.Step(dt(rng), c);
    ASSERT_GE(s.actual_rpm(), 0.0);
    ASSERT_LE(s.actual_rpm(), hi);
  }
  const double t = s.time_s();
  s.Step(-1.0, 1.0);
  s.Step(NAN, 1.0);
  EXPECT_EQ(s.time_s(), t);
  s.Reset(60000.0);
  for (int i = 0; i < 1000; ++i) s.Step(1e-3, NAN);
  EXPECT_LT(s.actual_rpm(), 1.0);
  EXPECT_FALSE(s.cutting());
}

TEST(BurrSpindle, HistoryOverflowIsCountedNotFatal) {
  BurrSpindle s;  // 50 ms dead time
  for (int i = 0; i < 20000; ++i) s.Step(1e-5, i % 2 == 0 ? 60000.0 : 0.0);
  EXPECT_GT(s.history_overflows(), 0);
  BurrSpindle ok;
  for (int i = 0; i < 20000; ++i) ok.Step(1e-3, i % 2 == 0 ? 60000.0 : 0.0);
  EXPECT_EQ(ok.history_overflows(), 0);
}

TEST(BurrSpindle, StepNoAlloc) {
  BurrSpindle s;
  int cutting = 0;
  testing::AllocationCounter counter;
  for (int i = 0; i < 10000; ++i) cutting += s.Step(1e-3, (i / 100) % 2 ? 60000.0 : 0.0);
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_GT(cutting, 0);
}

TEST(BurrSpindle, OptionsAreValidated) {
  auto error = [](const BurrSpindleOptions& o) {
    return ::atc::testing::ErrorOf([&] { BurrSpindle s(o); });
  };
  BurrSpindleOptions o;
  o.cutting_threshold_rpm = 60000.0;
  EXPECT_THAT(error(o), HasSubstr("'cutting_threshold_rpm' = 60000"));
  o = {};
  o.dead_time_s = 0.06;
  EXPECT_THAT(error(o), HasSubstr("'spin_up_s' = 0.05 must be in [dead_time_s = 0.06"));
  o = {};
  o.spin_down_s = -1.0;
  EXPECT_THAT(error(o), HasSubstr("'spin_down_s'"));
  o = {};
  o.nominal_rpm = NAN;
  EXPECT_THAT(error(o), HasSubstr("'nominal_rpm'"));
}

}  // namespace
}  // namespace atc::eval
