// Home-position trajectories (`atc replay --input`, the scripted hand of
// `atc run`): columns found by name, row counts, time order, errors with lines.
#include "atc/pipeline/home_trajectory.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

namespace atc::pipeline {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(HomeTrajectory, ParsesRowsWithLineNumbers) {
  const HomeTrajectory t =
      ParseHomeTrajectory("# hand\nt_s,x_mm,y_mm,z_mm\n0,1,2,3\n\n0.001,1.5,2.5,3.5\n", "h.csv");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_DOUBLE_EQ(t.t_s[1], 0.001);
  EXPECT_EQ(t.home_K_mm[1], Eigen::Vector3d(1.5, 2.5, 3.5));
  EXPECT_EQ(t.line_numbers, (std::vector<int>{3, 5}));
}

// `atc run` used to take y and z as the two columns after x_mm: with this
// header it swapped y and z, and with x_mm last it read past the row.
TEST(HomeTrajectory, FindsEveryColumnByName) {
  const HomeTrajectory t =
      ParseHomeTrajectory("z_mm,extra,t_s,y_mm,x_mm\n3,9,0,2,1\n6,9,1,5,4\n", "r.csv",
                          {.min_rows = 2, .strictly_increasing_time = true});
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t.home_K_mm[0], Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(t.home_K_mm[1], Eigen::Vector3d(4, 5, 6));
  EXPECT_DOUBLE_EQ(t.t_s[1], 1.0);
}

TEST(HomeTrajectory, RowCountsAndTimeOrderAreChecked) {
  const std::string header = "t_s,x_mm,y_mm,z_mm\n";
  EXPECT_THAT([&] { ParseHomeTrajectory(header, "e.csv"); },
              ThrowsMessage<Error>(HasSubstr("e.csv: no rows")));
  EXPECT_THAT([&] { ParseHomeTrajectory(header + "0,1,2,3\n", "one.csv", {.min_rows = 2}); },
              ThrowsMessage<Error>(HasSubstr("one.csv: need at least 2 rows")));
  const std::string back = header + "0,0,0,0\n0.2,1,1,1\n0.1,2,2,2\n";
  EXPECT_EQ(ParseHomeTrajectory(back, "b.csv").size(), 3u);  // Replay copies t_s through.
  EXPECT_THAT([&] { ParseHomeTrajectory(back, "b.csv", {.strictly_increasing_time = true}); },
              ThrowsMessage<Error>(HasSubstr("b.csv:4: t_s must increase")));
}

TEST(HomeTrajectory, MalformedInputNamesFileAndLine) {
  EXPECT_THAT([] { ParseHomeTrajectory("t_s,x_mm,y_mm\n0,1,2\n", "m.csv"); },
              ThrowsMessage<Error>(HasSubstr("m.csv:1: missing column 'z_mm'")));
  EXPECT_THAT([] { ParseHomeTrajectory("t_s,x_mm,y_mm,z_mm\n0,1,2,nan\n", "n.csv"); },
              ThrowsMessage<Error>(HasSubstr("n.csv:2: non-finite")));
  EXPECT_THAT([] { ParseHomeTrajectory("0,1,2,3\n", "h.csv"); },
              ThrowsMessage<Error>(HasSubstr("h.csv:1: expected a header line")));
}

}  // namespace
}  // namespace atc::pipeline
