// The parts of `atc fit-operators` that run no trial: field specs against a
// config (names, boxes from the valid ranges, refusals naming the field),
// setting values in every operator entry of a profile, the tables, the
// common-random-number seeds and the objective.
#include "atc/experiment/operator_fit.h"

#include <cmath>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/eval/operator/operator_profile.h"
#include "atc/experiment/study.h"

#include "utils/error_of.h"

namespace atc::experiment {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const ExperimentConfig& c, const std::vector<std::string>& specs) {
  return ::atc::testing::ErrorOf([&] { ParseFitParameters(c, specs); });
}

TEST(OperatorFit, ParsesFieldsWithBoxesFromTheValidRange) {
  const ExperimentConfig c;  // experienced, novice_a, novice_b.
  const auto ps = ParseFitParameters(
      c, {"novice_a.push_mm", "experienced.speed_mm_per_s", "novice_b.stroke_spacing_mm=3.5:5"});
  ASSERT_EQ(ps.size(), 3u);
  EXPECT_EQ(ps[0].name, "novice_a.push_mm");
  EXPECT_EQ(ps[0].profile, "novice_a");
  EXPECT_EQ(ps[0].field, "push_mm");
  EXPECT_DOUBLE_EQ(ps[0].start, eval::MakeOperatorProfile("novice_a").push_mm);
  EXPECT_DOUBLE_EQ(ps[0].lower, 0.0);  // push_mm is valid in [0, 5].
  EXPECT_DOUBLE_EQ(ps[0].upper, 5.0);
  // speed_mm_per_s is valid in (0, 200]: the open end moves inside.
  EXPECT_DOUBLE_EQ(ps[1].start, 15.0);
  EXPECT_DOUBLE_EQ(ps[1].lower, kOpenEndInset * 200.0);
  EXPECT_DOUBLE_EQ(ps[1].upper, 200.0);
  EXPECT_EQ(ps[2].name, "novice_b.stroke_spacing_mm");
  EXPECT_DOUBLE_EQ(ps[2].lower, 3.5);
  EXPECT_DOUBLE_EQ(ps[2].upper, 5.0);
  EXPECT_DOUBLE_EQ(ps[2].start, 4.5);
}

TEST(OperatorFit, RefusesBadFieldsNamingThem) {
  const ExperimentConfig c;
  EXPECT_THAT(ErrorOf(c, {"nobody.push_mm"}),
              HasSubstr("field 'nobody.push_mm': unknown profile 'nobody' (the operators of "
                        "the config's trials: experienced, novice_a, novice_b)"));
  // A profile no trial runs is not fitted: it cannot change a mean.
  ExperimentConfig one_trial = c;
  one_trial.trials = 1;
  EXPECT_THAT(ErrorOf(one_trial, {"novice_a.push_mm"}),
              HasSubstr("unknown profile 'novice_a' (the operators of the config's trials: "
                        "experienced)"));
  EXPECT_THAT(ErrorOf(c, {"novice_a.push"}),
              HasSubstr("field 'novice_a.push': unknown or non-numeric profile field 'push'"));
  EXPECT_THAT(ErrorOf(c, {"novice_a.spiral_from_pole"}), HasSubstr("non-numeric"));
  EXPECT_THAT(ErrorOf(c, {"push_mm"}), HasSubstr("field 'push_mm': expected PROFILE.FIELD"));
  EXPECT_THAT(ErrorOf(c, {".push_mm"}), HasSubstr("expected PROFILE.FIELD"));
  EXPECT_THAT(ErrorOf(c, {"novice_a.push_mm", "novice_a.push_mm=0:1"}),
              HasSubstr("'novice_a.push_mm' is given twice"));
  EXPECT_THAT(ErrorOf(c, {"novice_a.push_mm=0.1"}), HasSubstr("bounds must read LO:HI"));
  EXPECT_THAT(ErrorOf(c, {"novice_a.push_mm=a:1"}), HasSubstr("bound 'a' is not a finite number"));
  EXPECT_THAT(ErrorOf(c, {"novice_a.push_mm=1:0.5"}), HasSubstr("not LO < HI"));
  EXPECT_THAT(ErrorOf(c, {"novice_a.push_mm=0:6"}),
              HasSubstr("leave the field's valid range [0, 5]"));
  EXPECT_THAT(ErrorOf(c, {"novice_a.speed_mm_per_s=0:20"}), HasSubstr("(0, 200]"));
  EXPECT_THAT(ErrorOf(c, {"novice_a.push_mm=1:2"}),
              HasSubstr("the config's value 0.45 is outside the bounds [1, 2]"));
  EXPECT_THAT(ErrorOf(c, {}), HasSubstr("no fields"));
  // Two different operators of one name are ambiguous.
  ExperimentConfig twins = c;
  twins.operators[1].name = "experienced";
  EXPECT_THAT(ErrorOf(twins, {"experienced.push_mm"}), HasSubstr("two different operators"));
}

TEST(OperatorFit, SetsTheValueInEveryEntryOfTheProfileOnly) {
  ExperimentConfig c;
  c.operators.push_back(eval::MakeOperatorProfile("novice_a"));  // novice_a twice.
  const auto ps = ParseFitParameters(c, {"novice_a.push_mm", "experienced.tremor_across_rms_mm"});
  const ExperimentConfig out = ApplyFitValues(c, ps, {0.8, 0.123});
  EXPECT_DOUBLE_EQ(out.operators[1].push_mm, 0.8);
  EXPECT_DOUBLE_EQ(out.operators[3].push_mm, 0.8);
  EXPECT_DOUBLE_EQ(out.operators[0].tremor_across_rms_mm, 0.123);
  EXPECT_EQ(out.operators[2], c.operators[2]);  // novice_b untouched.
  // Everything but the two fields is the config's.
  ExperimentConfig back = out;
  back.operators[1].push_mm = back.operators[3].push_mm = c.operators[1].push_mm;
  back.operators[0].tremor_across_rms_mm = c.operators[0].tremor_across_rms_mm;
  EXPECT_EQ(ExperimentConfigToJson(back), ExperimentConfigToJson(c));
}

TEST(OperatorFit, NamesTheFieldOfAnInconsistentProfile) {
  const ExperimentConfig c;
  // tremor_low_hz alone is valid up to 100 Hz, but not above tremor_high_hz (12).
  const auto ps = ParseFitParameters(c, {"novice_b.tremor_low_hz"});
  const std::string e = ::atc::testing::ErrorOf([&] { ApplyFitValues(c, ps, {20.0}); });
  EXPECT_THAT(e, HasSubstr("field 'novice_b.tremor_low_hz' = 20"));
  EXPECT_THAT(e, HasSubstr("tremor_high_hz"));
}

TEST(OperatorFit, TablesSeedsAndObjective) {
  EXPECT_EQ(FitTableGeometries("1"), (std::vector<std::string>{"cuboid"}));
  EXPECT_EQ(FitTableGeometries("2"), (std::vector<std::string>{"half_sphere"}));
  EXPECT_EQ(FitTableGeometries("both"), (std::vector<std::string>{"cuboid", "half_sphere"}));
  EXPECT_THROW(FitTableGeometries("3"), Error);
  const auto seeds = FitSeeds(7, 3);
  ASSERT_EQ(seeds.size(), 3u);
  EXPECT_EQ(seeds[0], 7u);  // Replicate 0 is the config's own run.
  EXPECT_EQ(seeds[1], ReplicateSeed(7, 1));
  EXPECT_EQ(seeds[2], ReplicateSeed(7, 2));
  std::vector<FitCell> cells(2);
  cells[0].simulated_mean_mm = 0.5, cells[0].paper_mean_mm = 0.4;
  cells[1].simulated_mean_mm = 0.1, cells[1].paper_mean_mm = 0.3;
  EXPECT_NEAR(FitObjective(cells), 0.01 + 0.04, 1e-15);
}

TEST(OperatorFit, OptionsRefuseBadValuesNamingThem) {
  auto error = [](const OperatorFitOptions& o) {
    return ::atc::testing::ErrorOf([&] { o.Validate(); });
  };
  OperatorFitOptions o;
  o.fields = {"novice_a.push_mm"};
  EXPECT_EQ(error(o), "no error");
  OperatorFitOptions bad = o;
  bad.fields.clear();
  EXPECT_THAT(error(bad), HasSubstr("'fields'"));
  bad = o, bad.table = "3";
  EXPECT_THAT(error(bad), HasSubstr("table '3'"));
  bad = o, bad.replicates = 0;
  EXPECT_THAT(error(bad), HasSubstr("'replicates'"));
  bad = o, bad.max_evaluations = 0;
  EXPECT_THAT(error(bad), HasSubstr("'max_evaluations'"));
  bad = o, bad.initial_step = 0.0;
  EXPECT_THAT(error(bad), HasSubstr("'initial_step'"));
  bad = o, bad.x_tolerance = -0.1;
  EXPECT_THAT(error(bad), HasSubstr("'x_tolerance'"));
  bad = o, bad.f_tolerance = NAN;
  EXPECT_THAT(error(bad), HasSubstr("'f_tolerance'"));
  bad = o, bad.jobs = -1;
  EXPECT_THAT(error(bad), HasSubstr("'jobs'"));
}

}  // namespace
}  // namespace atc::experiment
