// docs/hazards.md names the CTest tests that show each reaction: every name
// there must be a test of this tree (the source file defines it), and every
// row of the table names at least one test or says that it is pending.
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "atc/common/file_io.h"

namespace atc::pipeline {
namespace {

namespace fs = std::filesystem;

// The table rows of the document (lines starting with '|' after the header).
std::vector<std::string> TableRows(const std::string& doc) {
  std::vector<std::string> rows;
  std::istringstream in(doc);
  std::string line;
  bool in_table = false;
  while (std::getline(in, line)) {
    if (line.rfind("| hazard | detection | reaction | worst-case latency | test |", 0) == 0) {
      in_table = true;
      continue;
    }
    if (!in_table) continue;
    if (line.rfind("|---", 0) == 0) continue;
    if (line.empty() || line[0] != '|') break;
    rows.push_back(line);
  }
  return rows;
}

// True when tests/<dir>/<file>.cc defines TEST or TEST_F (suite, name).
// (No std::regex: GCC 12 warns inside it under ASan, and warnings are errors.)
bool Defined(const std::string& dir, const std::string& file, const std::string& suite,
             const std::string& name) {
  const fs::path source = fs::path("tests") / dir / (file + ".cc");
  if (!fs::exists(source)) return false;
  std::string text;
  for (const char c : ReadFileToString(source)) {
    if (c != ' ' && c != '\t' && c != '\n' && c != '\r') text += c;
  }
  const std::string args = "(" + suite + "," + name + ")";
  return text.find("TEST" + args) != std::string::npos ||
         text.find("TEST_F" + args) != std::string::npos;
}

bool IsIdentifier(const std::string& s, bool allow_slash) {
  if (s.empty()) return false;
  for (const char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || (allow_slash && c == '/');
    if (!ok) return false;
  }
  return true;
}

// A CTest name as ctest -N lists this tree's tests: `<dir>/<file>_test.<Suite>.<Name>`.
struct TestName {
  std::string dir, file, suite, name;
};

// The CTest names in backticks in `text`.
std::vector<TestName> NamedTests(const std::string& text) {
  std::vector<TestName> out;
  std::size_t pos = 0;
  while ((pos = text.find('`', pos)) != std::string::npos) {
    const std::size_t end = text.find('`', pos + 1);
    if (end == std::string::npos) break;
    const std::string token = text.substr(pos + 1, end - pos - 1);
    pos = end + 1;
    const std::size_t slash = token.rfind('/');
    const std::size_t dot1 = token.find('.', slash == std::string::npos ? 0 : slash);
    const std::size_t dot2 = dot1 == std::string::npos ? dot1 : token.find('.', dot1 + 1);
    if (slash == std::string::npos || dot2 == std::string::npos) continue;
    TestName t{token.substr(0, slash), token.substr(slash + 1, dot1 - slash - 1),
               token.substr(dot1 + 1, dot2 - dot1 - 1), token.substr(dot2 + 1)};
    const bool is_test = IsIdentifier(t.dir, true) && IsIdentifier(t.file, false) &&
                         t.file.size() > 5 && t.file.compare(t.file.size() - 5, 5, "_test") == 0 &&
                         IsIdentifier(t.suite, false) && IsIdentifier(t.name, false);
    if (is_test) out.push_back(t);
  }
  return out;
}

TEST(HazardsDoc, EveryNamedTestExistsAndEveryRowNamesOne) {
  const std::string doc = ReadFileToString("docs/hazards.md");
  const std::vector<std::string> rows = TableRows(doc);
  ASSERT_GE(rows.size(), 20u) << "the hazard table is missing or short";
  int named = 0;
  for (const std::string& row : rows) {
    // The last column starts at the fifth '|' (the row starts with one).
    std::size_t pos = 0;
    for (int i = 0; i < 4 && pos != std::string::npos; ++i) pos = row.find('|', pos + 1);
    ASSERT_NE(pos, std::string::npos) << "a row with fewer than five columns: " << row;
    const std::string test = row.substr(pos);
    int in_row = 0;
    for (const TestName& t : NamedTests(test)) {
      EXPECT_TRUE(Defined(t.dir, t.file, t.suite, t.name))
          << "docs/hazards.md names " << t.dir << "/" << t.file << "." << t.suite << "." << t.name
          << ", which no test source defines";
      ++in_row;
    }
    EXPECT_TRUE(in_row > 0 || test.find("(pending") != std::string::npos)
        << "a row names no test and is not pending: " << row;
    named += in_row;
  }
  EXPECT_GE(named, 20);
}

// The parser on made-up rows: names are found, other backticked words are not.
TEST(HazardsDoc, NamedTestsAreParsed) {
  const auto t = NamedTests("`hw/stage/x_test.Suite.Name`, `0x6007`, `a/b.c`, `core/y_test.S.N`");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].dir, "hw/stage");
  EXPECT_EQ(t[0].file, "x_test");
  EXPECT_EQ(t[0].suite, "Suite");
  EXPECT_EQ(t[0].name, "Name");
  EXPECT_EQ(t[1].dir, "core");
  EXPECT_FALSE(Defined("core/pipeline", "hazards_doc_test", "HazardsDoc", "NoSuchTest"));
  EXPECT_TRUE(Defined("core/pipeline", "hazards_doc_test", "HazardsDoc", "NamedTestsAreParsed"));
}

}  // namespace
}  // namespace atc::pipeline
