#include "atc/datasets/reference_tables.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "utils/error_of.h"

namespace atc::datasets {
namespace {

using ::testing::HasSubstr;

void ExpectSameRows(const ReferenceTable& a, const ReferenceTable& b) {
  ASSERT_EQ(a.rows.size(), b.rows.size());
  for (std::size_t i = 0; i < a.rows.size(); ++i) {
    EXPECT_EQ(a.rows[i].trial, b.rows[i].trial);
    EXPECT_EQ(a.rows[i].mode, b.rows[i].mode);
    EXPECT_EQ(a.rows[i].n, b.rows[i].n);
    EXPECT_EQ(a.rows[i].rms_mm, b.rows[i].rms_mm);
    EXPECT_EQ(a.rows[i].var_mm2, b.rows[i].var_mm2);
    EXPECT_EQ(a.rows[i].min_mm, b.rows[i].min_mm);
    EXPECT_EQ(a.rows[i].max_mm, b.rows[i].max_mm);
  }
}

TEST(ReferenceTablesTest, CompiledInTablesEqualTheFiles) {
  // Tests run in the source root.
  ExpectSameRows(PaperReferenceTable("cuboid"),
                 ReadReferenceTable("datasets/reference/table1_cuboid.csv"));
  ExpectSameRows(PaperReferenceTable("half_sphere"),
                 ReadReferenceTable("datasets/reference/table2_half_sphere.csv"));
  EXPECT_THROW(PaperReferenceTable("cube"), std::exception);
}

TEST(ReferenceTablesTest, HoldThePapersValuesByWhatTheyAre) {
  const ReferenceTable t1 = PaperReferenceTable("cuboid");
  const ReferenceTable t2 = PaperReferenceTable("half_sphere");
  ASSERT_EQ(t1.rows.size(), 9u);
  ASSERT_EQ(t2.rows.size(), 9u);
  // Table 1, trial 1, PCM: 2010 points, 0.44, 0.20, "delta_max" -1.31, "delta_min" 1.70.
  const ReferenceRow* r = t1.Find(1, "PCM");
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->n, 2010);
  EXPECT_EQ(r->rms_mm, 0.44);
  EXPECT_EQ(r->var_mm2, 0.20);
  EXPECT_EQ(r->min_mm, -1.31);
  EXPECT_EQ(r->max_mm, 1.70);
  // Table 2, trial 3, EM: 2175, 0.58, 0.34, -1.35, 1.96.
  r = t2.Find(3, "EM");
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->n, 2175);
  EXPECT_EQ(r->max_mm, 1.96);
  for (const auto* t : {&t1, &t2}) {
    for (const auto& row : t->rows) {
      EXPECT_LT(row.min_mm, 0.0);
      EXPECT_GT(row.max_mm, 0.0);
      EXPECT_GE(row.n, 900);
      // The paper's rounding: var ~ rms^2 within the printed precision.
      EXPECT_NEAR(row.var_mm2, row.rms_mm * row.rms_mm, 0.02);
    }
  }
  EXPECT_EQ(t1.Find(4, "PCM"), nullptr);
}

TEST(ReferenceTablesTest, ErrorsNameSourceLineAndColumn) {
  const std::string header = "trial,mode,n,rms_mm,var_mm2,min_mm,max_mm\n";
  const struct {
    std::string text;
    std::string expected;
  } cases[] = {
      {"trial,mode,n,rms,var,min,max\n", "t.csv:1: expected the header"},
      {header + "1,PCM,10,0.1,0.01,-1,1\n1,XM,1,1,1,-1,1\n", "t.csv:3: mode: 'XM'"},
      {header + "1,PCM,10,x,0.01,-1,1\n", "t.csv:2: rms_mm: 'x' is not a finite number"},
      {header + "0,PCM,10,0.1,0.01,-1,1\n", "t.csv:2: trial: must be >= 1"},
      {header + "1,PCM,10,0.1,0.01,1,-1\n", "t.csv:2: min_mm 1 exceeds max_mm -1"},
      {header + "1,PCM,10,0.1,0.01\n", "t.csv:2: expected 7 fields, got 5"},
      {header + "1,PCM,1.5,0.1,0.01,-1,1\n", "t.csv:2: n: '1.5' is not an integer"},
      {header + "1,EM,10,0.1,0.01,-1,1\n\n# c\n1,EM,10,0.1,0.01,-1,1\n", "t.csv:5: duplicate"},
      {"", "t.csv: empty table"},
  };
  for (const auto& c : cases) {
    EXPECT_THAT(::atc::testing::ErrorOf([&] { ParseReferenceTable(c.text, "t.csv"); }),
                HasSubstr(c.expected))
        << c.text;
  }
  EXPECT_EQ(ParseReferenceTable(header, "t.csv").rows.size(), 0u);
}

}  // namespace
}  // namespace atc::datasets
