#include "atc/common/text_tokens.h"

#include <cmath>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

namespace atc {
namespace {

using Tokens = std::vector<std::string_view>;

TEST(SplitBlanks, SpacesTabsAndCarriageReturnsSeparate) {
  EXPECT_EQ(SplitBlanks("v 1.5\t-2 3e1\r"), (Tokens{"v", "1.5", "-2", "3e1"}));
  EXPECT_EQ(SplitBlanks("  \t a  "), (Tokens{"a"}));
  EXPECT_TRUE(SplitBlanks("").empty());
  EXPECT_TRUE(SplitBlanks(" \t\r ").empty());
  // Other characters (commas, form feeds) belong to the tokens.
  EXPECT_EQ(SplitBlanks("1,2 \f3"), (Tokens{"1,2", "\f3"}));
}

TEST(SplitBlanks, TokensViewTheLine) {
  const std::string_view line = "ab cd";
  const Tokens tok = SplitBlanks(line);
  ASSERT_EQ(tok.size(), 2u);
  EXPECT_EQ(tok[1].data(), line.data() + 3);
}

TEST(ParseDoubleToken, WholeTokenOnly) {
  double v = 0;
  EXPECT_TRUE(ParseDoubleToken("1.25", &v));
  EXPECT_EQ(v, 1.25);
  EXPECT_TRUE(ParseDoubleToken("+2e-3", &v));
  EXPECT_EQ(v, 2e-3);
  EXPECT_TRUE(ParseDoubleToken("-0", &v));
  EXPECT_TRUE(std::signbit(v));
  EXPECT_TRUE(ParseDoubleToken("nan", &v));
  EXPECT_TRUE(std::isnan(v));
  EXPECT_TRUE(ParseDoubleToken("-inf", &v));
  EXPECT_TRUE(std::isinf(v));
  for (const char* bad : {"", "+", "++1", "1.5x", "x", " 1", "1 ", "0x10", "1e400", "-"}) {
    EXPECT_FALSE(ParseDoubleToken(bad, &v)) << "'" << bad << "'";
  }
}

}  // namespace
}  // namespace atc
