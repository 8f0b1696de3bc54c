#include "atc/control/modes.h"

#include <cmath>
#include <cstddef>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/alloc_counter.h"
#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc::control {
namespace {

using ::atc::testing::ErrorOf;
using ::testing::HasSubstr;

constexpr double kPi = std::numbers::pi;

TEST(Mode, ParseIsCaseInsensitiveAndRoundTrips) {
  EXPECT_EQ(ParseMode("PCM"), Mode::kPcm);
  EXPECT_EQ(ParseMode("pcm"), Mode::kPcm);
  EXPECT_EQ(ParseMode(" Em "), Mode::kEm);
  EXPECT_EQ(ParseMode("sM"), Mode::kSm);
  EXPECT_EQ(ParseMode(" sam"), Mode::kSam);
  for (Mode m : {Mode::kPcm, Mode::kEm, Mode::kSm, Mode::kSam}) {
    EXPECT_EQ(ParseMode(ToString(m)), m);
  }
  EXPECT_EQ(ToString(Mode::kSm), "SM");
  EXPECT_EQ(ToString(Mode::kSam), "SAM");
}

// The one list of the names: every mode once, indexed by its value.
TEST(Mode, NamesListEveryModeByItsValue) {
  EXPECT_EQ(ModeNames(), (std::vector<std::string>{"PCM", "EM", "SM", "SAM"}));
  for (std::size_t i = 0; i < kNumModes; ++i) {
    const Mode m = static_cast<Mode>(i);
    EXPECT_EQ(ToString(m), kModeNames[i]);
    EXPECT_EQ(ParseMode(kModeNames[i]), m);
  }
}

TEST(Mode, UnknownTextNamesTheAcceptedValues) {
  for (const char* bad : {"", "XM", "evasive", "PCM2"}) {
    const std::string e = ErrorOf([&] { ParseMode(bad); });
    EXPECT_THAT(e, HasSubstr("'" + std::string(bad) + "'"));
    EXPECT_THAT(e, HasSubstr("expected PCM, EM, SM or SAM"));
  }
}

TEST(OscillationPattern, ParseAndToString) {
  EXPECT_EQ(ParseOscillationPattern("Circle"), OscillationPattern::kCircle);
  EXPECT_EQ(ParseOscillationPattern("figure_eight"), OscillationPattern::kFigureEight);
  for (auto p : {OscillationPattern::kCircle, OscillationPattern::kFigureEight,
                 OscillationPattern::kLissajous}) {
    EXPECT_EQ(ParseOscillationPattern(ToString(p)), p);
  }
  EXPECT_THROW(ParseOscillationPattern("square"), Error);
}

TEST(SmoothingOscillator, DefaultCircleRadiusPeriodAndSpeed) {
  const SmoothingOscillator osc;
  EXPECT_NEAR(osc.PeakSpeedMmPerS(), 2.0 * kPi * 1.25 * 10.0, 1e-12);  // 78.5 mm/s
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  double peak_speed = 0.0;
  for (int i = 0; i < 1000; ++i) {
    const double t = 0.2 + i * 1e-4;
    const Eigen::Vector3d o = osc.Offset(t, n);
    ASSERT_NEAR(o.norm(), 1.25, 1e-12);
    ASSERT_NEAR(o.dot(n), 0.0, 1e-15);
    ASSERT_TRUE(atc::testing::CompareMatrices(o, osc.Offset(t + 0.1, n), 1e-9));  // 10 Hz
    peak_speed = std::max(peak_speed, (osc.Offset(t + 1e-6, n) - o).norm() / 1e-6);
  }
  EXPECT_NEAR(peak_speed, osc.PeakSpeedMmPerS(), 1e-3);
  // With the default reference (x of D) the circle starts on +x.
  EXPECT_TRUE(atc::testing::CompareMatrices(osc.Offset(1.0, n), Eigen::Vector3d(1.25, 0, 0), 1e-9));
}

TEST(SmoothingOscillator, PerpendicularToAnyShaftAxis) {
  for (auto pattern : {OscillationPattern::kCircle, OscillationPattern::kFigureEight,
                       OscillationPattern::kLissajous}) {
    const SmoothingOscillator osc({.pattern = pattern});
    auto rng = atc::testing::MakeRng(31);
    std::uniform_real_distribution<double> t(0.1, 10.0);
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d n = atc::testing::RandomUnitVector(rng);
      const Eigen::Vector3d o = osc.Offset(t(rng), 3.0 * n);  // not normalised on purpose
      ASSERT_NEAR(o.dot(n), 0.0, 1e-12);
      ASSERT_LE(o.norm(), std::sqrt(2.0) * 1.25 + 1e-12);
      ASSERT_TRUE(o.allFinite());
    }
    // Shaft exactly along the reference direction: the fallback axis is used.
    const Eigen::Vector3d o = osc.Offset(0.37, Eigen::Vector3d::UnitX());
    EXPECT_NEAR(o.x(), 0.0, 1e-15);
    EXPECT_GT(o.norm(), 0.0);
  }
}

TEST(SmoothingOscillator, PatternsAndTheirPeakSpeeds) {
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  for (auto pattern : {OscillationPattern::kFigureEight, OscillationPattern::kLissajous}) {
    const SmoothingOscillator osc({.pattern = pattern, .amplitude_mm = 1.0, .frequency_hz = 5.0});
    double peak = 0.0;
    double max_x = 0.0;
    double max_y = 0.0;
    for (int i = 0; i < 20000; ++i) {
      const double t = 1.0 + i * 1e-5;  // one 0.2 s period
      const Eigen::Vector3d o = osc.Offset(t, n);
      max_x = std::max(max_x, std::abs(o.x()));
      max_y = std::max(max_y, std::abs(o.y()));
      peak = std::max(peak, (osc.Offset(t + 1e-7, n) - o).norm() / 1e-7);
    }
    EXPECT_NEAR(max_x, 1.0, 1e-3);
    EXPECT_NEAR(max_y, 1.0, 1e-3);
    EXPECT_NEAR(peak, osc.PeakSpeedMmPerS(), 0.01 * osc.PeakSpeedMmPerS());
  }
  const SmoothingOscillator eight({.pattern = OscillationPattern::kFigureEight});
  EXPECT_NEAR(eight.PeakSpeedMmPerS(), std::sqrt(5.0) * 2.0 * kPi * 12.5, 1e-9);
  // Figure-eight: y = A sin(2wt) crosses zero twice per x cycle.
  const Eigen::Vector3d quarter = eight.Offset(1.025, n);
  EXPECT_NEAR(quarter.x(), 1.25, 1e-9);
  EXPECT_NEAR(quarter.y(), 0.0, 1e-9);
}

TEST(SmoothingOscillator, FadesInFromZeroAndIsZeroBeforeTheStart) {
  const SmoothingOscillator osc;
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  EXPECT_EQ(osc.Offset(0.0, n).norm(), 0.0);
  EXPECT_EQ(osc.Offset(-1.0, n).norm(), 0.0);
  EXPECT_NEAR(osc.Offset(0.05, n).norm(), 0.5 * 1.25, 1e-12);  // smoothstep(0.5) = 0.5
  EXPECT_NEAR(osc.Offset(0.1, n).norm(), 1.25, 1e-12);
  // No step larger than the stage can make per 1 ms cycle (0.8775 mm).
  double max_step = 0.0;
  for (int i = 0; i < 300; ++i) {
    max_step = std::max(max_step, (osc.Offset((i + 1) * 1e-3, n) - osc.Offset(i * 1e-3, n)).norm());
  }
  EXPECT_LT(max_step, 0.1);
  const SmoothingOscillator abrupt({.fade_in_s = 0.0});
  EXPECT_NEAR(abrupt.Offset(1e-9, n).norm(), 1.25, 1e-9);
}

TEST(SmoothingOscillator, DegenerateAxisGivesZero) {
  const SmoothingOscillator osc;
  EXPECT_EQ(osc.Offset(1.0, Eigen::Vector3d::Zero()).norm(), 0.0);
  EXPECT_EQ(osc.Offset(1.0, Eigen::Vector3d(std::nan(""), 0, 1)).norm(), 0.0);
  EXPECT_EQ(osc.Offset(std::nan(""), Eigen::Vector3d::UnitZ()).norm(), 0.0);
}

TEST(SmoothingOscillator, ValidateNamesTheField) {
  const auto expect_error = [](const SmoothingOscillatorOptions& o, const char* text) {
    EXPECT_THAT(ErrorOf([&] { o.Validate(); }), HasSubstr(text));
    EXPECT_THROW(SmoothingOscillator{o}, Error);
  };
  expect_error({.amplitude_mm = -0.5}, "amplitude_mm = -0.5");
  expect_error({.frequency_hz = -10.0}, "frequency_hz = -10");
  expect_error({.pattern = OscillationPattern::kLissajous, .lissajous_a = 0}, "lissajous_a = 0");
  expect_error({.lissajous_b = 17}, "lissajous_b = 17");
  expect_error({.fade_in_s = -0.1}, "fade_in_s = -0.1");
  expect_error({.max_speed_mm_per_s = 0.0}, "max_speed_mm_per_s = 0");
  expect_error({.reference_direction_K = Eigen::Vector3d::Zero()}, "reference_direction_K");
  // 20 mm at 10 Hz would need 1257 mm/s, beyond the stage's 877.5 mm/s.
  expect_error({.amplitude_mm = 20.0}, "exceeds max_speed_mm_per_s = 877.5");
  EXPECT_NO_THROW(SmoothingOscillatorOptions{}.Validate());
}

// Amplitude 0 is the "no oscillation" ablation: a valid option whose offset is
// zero at every time and for every pattern.
TEST(SmoothingOscillator, ZeroAmplitudeIsValidAndGivesNoOffset) {
  for (const auto pattern : {OscillationPattern::kCircle, OscillationPattern::kFigureEight,
                             OscillationPattern::kLissajous}) {
    const SmoothingOscillator osc({.pattern = pattern, .amplitude_mm = 0.0});
    EXPECT_EQ(osc.PeakSpeedMmPerS(), 0.0);
    for (int i = 0; i < 500; ++i) {
      EXPECT_EQ(osc.Offset(i * 1.7e-3, Eigen::Vector3d(0.2, -0.1, 1.0)).norm(), 0.0);
    }
  }
}

TEST(SmoothingOscillator, OffsetNoAlloc) {
  const SmoothingOscillator osc({.pattern = OscillationPattern::kLissajous});
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  atc::testing::AllocationCounter counter;
  for (int i = 0; i < 1000; ++i) {
    sum += osc.Offset(i * 1e-3, Eigen::Vector3d(0.1, 0.0, 1.0));
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_TRUE(sum.allFinite());
}

}  // namespace
}  // namespace atc::control

namespace atc::control {
namespace {

// A clearance hovering at the threshold (tremor 0.02 mm at 10 Hz plus noise,
// sampled at 1 kHz) switches the power off once and never back on inside the
// band; the power goes off at every sample at or below the threshold.
TEST(PcmPowerGate, HysteresisStopsChatterButNeverDelaysPowerOff) {
  PcmPowerGate gate;
  const double tol = gate.options().contact_tolerance_mm;
  const double band = gate.options().release_band_mm;
  auto rng = atc::testing::MakeRng(5);
  std::normal_distribution<double> noise(0.0, 0.005);
  int switches = 0, single_threshold_switches = 0;
  bool last = gate.touching(), last_single = false;
  for (int i = 0; i < 5000; ++i) {
    const double clearance = 0.02 * std::sin(2 * kPi * 10 * i * 1e-3) + noise(rng);
    const bool touching = gate.Update(clearance);
    if (clearance <= tol) {
      EXPECT_TRUE(touching) << i;
    }
    const bool single = clearance <= tol;
    switches += touching != last ? 1 : 0;
    single_threshold_switches += single != last_single ? 1 : 0;
    last = touching;
    last_single = single;
  }
  EXPECT_EQ(switches, 1);
  EXPECT_GT(single_threshold_switches, 50);  // What the band prevents.
  // Power comes back once the hand moves beyond the band, and not before.
  EXPECT_TRUE(gate.Update(tol + 0.99 * band));
  EXPECT_FALSE(gate.Update(tol + 1.01 * band));
  EXPECT_FALSE(gate.Update(tol + 0.5 * band));  // Inside the band from above: stays on.
  EXPECT_TRUE(gate.Update(std::nan("")));       // Unknown clearance: off.
  gate.Reset();
  EXPECT_FALSE(gate.touching());
}

TEST(PcmPowerGate, RejectsBadOptions) {
  PcmPowerOptions o;
  o.release_band_mm = -0.1;
  EXPECT_THROW(PcmPowerGate{o}, atc::Error);
  o = {};
  o.contact_tolerance_mm = NAN;
  EXPECT_THAT(ErrorOf([&] { PcmPowerGate gate(o); }), HasSubstr("contact_tolerance_mm"));
}

}  // namespace
}  // namespace atc::control
