// The burr radius has one validity range (common/burr.h): every reader and
// Options struct that takes a radius accepts (0, kMaxBurrRadiusMm] and refuses
// the next double above it, naming its field. The run config's "radius_mm"
// is checked in tests/app/run_config_test.cc.
#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/calibration/calibration_file.h"
#include "atc/common/burr.h"
#include "atc/common/error.h"
#include "atc/control/position_controller.h"
#include "atc/eval/milling/test_trajectories.h"
#include "atc/eval/operator/milling_path.h"
#include "atc/experiment/experiment.h"

#include "utils/error_of.h"

namespace atc {
namespace {

using ::atc::testing::ErrorOf;
using ::testing::HasSubstr;

const double kAbove = std::nextafter(kMaxBurrRadiusMm, std::numeric_limits<double>::infinity());

TEST(BurrRadius, EveryValidatorUsesTheOneRange) {
  EXPECT_EQ(BurrRadiusRange().Text(), "in (0, 10]");
  const struct {
    const char* what;
    std::function<void(double)> check;
    const char* field;
  } validators[] = {
      {"controller",
       [](double r) {
         control::PositionControllerOptions o;
         o.radius_mm = r;
         o.Validate();
       },
       "PositionControllerOptions: field 'radius_mm'"},
      {"calibration", [](double r) { calibration::CheckBurrRadius(r); }, "burr_radius_mm"},
      {"milling task",
       [](double r) {
         eval::MillingTaskOptions o;
         o.burr_radius_mm = r;
         o.pocket_half_width_mm = 15.0;
         o.sphere_radius_mm = 25.0;  // At least the burr's diameter.
         o.Validate();
       },
       "MillingTaskOptions: field 'burr_radius_mm'"},
      {"experiment config",
       [](double r) {
         // Not a JSON number (NaN) as a string: refused by type.
         const std::string value = std::isnan(r) ? "\"nan\""
                                   : r == kAbove ? "10.000001"
                                                 : std::to_string(r);
         experiment::ParseExperimentConfig("{\"burr_radius_mm\": " + value + "}", "e.json");
       },
       "e.json: field 'burr_radius_mm': expected a number in (0, 10]"},
  };
  for (const auto& v : validators) {
    EXPECT_EQ(ErrorOf([&] { v.check(kMaxBurrRadiusMm); }), "no error") << v.what;
    EXPECT_EQ(ErrorOf([&] { v.check(2.5); }), "no error") << v.what;
    for (const double bad : {kAbove, 0.0, -1.0, std::nan("")}) {
      const std::string e = ErrorOf([&] { v.check(bad); });
      EXPECT_THAT(e, HasSubstr(v.field)) << v.what << " at " << bad;
      EXPECT_THAT(e, HasSubstr("(0, 10]")) << v.what << " at " << bad;
    }
  }
  // The test trajectories of eval/milling refuse the same radii.
  eval::PocketRasterOptions pocket;
  pocket.burr_radius = kAbove;
  EXPECT_THAT([&] { pocket.Validate(); },
              ::testing::ThrowsMessage<Error>(HasSubstr("PocketRasterOptions.burr_radius")));
  pocket.burr_radius = 0.0;
  EXPECT_THAT([&] { pocket.Validate(); },
              ::testing::ThrowsMessage<Error>(HasSubstr("must be in (0, 10] mm")));
}

}  // namespace
}  // namespace atc
