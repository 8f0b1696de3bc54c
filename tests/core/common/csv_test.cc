#include "atc/common/csv.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/error_of.h"

namespace atc {
namespace {

using ::atc::testing::ErrorOf;
using ::testing::HasSubstr;

TEST(NumericTable, ParsesHeaderAndRows) {
  const auto t = ParseNumericTable("# comment\nt_s,x_mm\n0,1.5\n\n0.001,-2e-3\n", "mem.csv",
                                   {.required_columns = {"t_s", "x_mm"}});
  ASSERT_TRUE(t.had_header);
  ASSERT_EQ(t.rows(), 2u);
  EXPECT_EQ(t.line_numbers[1], 5);
  EXPECT_DOUBLE_EQ(t.at(1, 1), -2e-3);
  EXPECT_EQ(*t.FindColumn("x_mm"), 1u);
}

TEST(NumericTable, WhitespaceAndTabs) {
  const auto t = ParseNumericTable("1 2  3\n4\t5\t6\r\n", "a.xyz");
  EXPECT_FALSE(t.had_header);
  ASSERT_EQ(t.rows(), 2u);
  EXPECT_DOUBLE_EQ(t.at(1, 2), 6.0);
}

TEST(NumericTable, MalformedFieldNamesLine) {
  const std::string e = ErrorOf([] { ParseNumericTable("a,b\n1,2\n3,x\n", "f.csv"); });
  EXPECT_THAT(e, HasSubstr("f.csv:3"));
  EXPECT_THAT(e, HasSubstr("(b)"));
}

TEST(NumericTable, WrongFieldCountNamesLine) {
  EXPECT_THROW(ParseNumericTable("a,b\n1,2\n3\n", "f.csv"), Error);
}

TEST(NumericTable, MissingColumn) {
  EXPECT_THAT(
      ErrorOf([] { ParseNumericTable("a,b\n1,2\n", "f.csv", {.required_columns = {"t_s"}}); }),
      HasSubstr("missing column 't_s'"));
}

TEST(NumericTable, NonFiniteRowsRejectedOrSkipped) {
  EXPECT_THROW(ParseNumericTable("1,2\nnan,3\n", "f.csv"), Error);
  const auto t = ParseNumericTable("1,2\nnan,3\n4,5\n", "f.csv", {.skip_non_finite_rows = true});
  EXPECT_EQ(t.rows(), 2u);
  ASSERT_EQ(t.skipped_lines.size(), 1u);
  EXPECT_EQ(t.skipped_lines[0], 2);
}

TEST(NumericTable, EmptyIsError) { EXPECT_THROW(ParseNumericTable("# only\n\n", "e.csv"), Error); }

TEST(FormatDouble, RoundTrips) {
  EXPECT_EQ(FormatDouble(0.5), "0.5");
  EXPECT_EQ(std::stod(FormatDouble(0.1 + 0.2)), 0.1 + 0.2);
}

}  // namespace
}  // namespace atc
