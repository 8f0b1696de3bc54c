// docs/hazards.md names the CTest tests that show each reaction: every name
// there must be a test of this tree (the source file defines it), and every
// row of the table names at least one test or says that it is pending.
#include <filesystem>
#include <regex>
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
bool Defined(const std::string& dir, const std::string& file, const std::string& suite,
             const std::string& name) {
  const fs::path source = fs::path("tests") / dir / (file + ".cc");
  if (!fs::exists(source)) return false;
  const std::string text = ReadFileToString(source);
  const std::regex def("TEST(_F)?\\(\\s*" + suite + ",\\s*" + name + "\\s*\\)");
  return std::regex_search(text, def);
}

TEST(HazardsDoc, EveryNamedTestExistsAndEveryRowNamesOne) {
  const std::string doc = ReadFileToString("docs/hazards.md");
  const std::vector<std::string> rows = TableRows(doc);
  ASSERT_GE(rows.size(), 20u) << "the hazard table is missing or short";
  const std::regex name("`([a-z0-9_/]+)/([a-z0-9_]+_test)\\.([A-Za-z0-9_]+)\\.([A-Za-z0-9_]+)`");
  int named = 0;
  for (const std::string& row : rows) {
    // The last column starts at the fifth '|' (the row starts with one).
    std::size_t pos = 0;
    for (int i = 0; i < 4 && pos != std::string::npos; ++i) pos = row.find('|', pos + 1);
    ASSERT_NE(pos, std::string::npos) << "a row with fewer than five columns: " << row;
    const std::string test = row.substr(pos);
    int in_row = 0;
    for (std::sregex_iterator it(test.begin(), test.end(), name), end; it != end; ++it) {
      const std::smatch& m = *it;
      EXPECT_TRUE(Defined(m[1], m[2], m[3], m[4]))
          << "docs/hazards.md names " << m[0] << ", which no test source defines";
      ++in_row;
    }
    EXPECT_TRUE(in_row > 0 || test.find("(pending: hw)") != std::string::npos)
        << "a row names no test and is not pending: " << row;
    named += in_row;
  }
  EXPECT_GE(named, 20);
}

}  // namespace
}  // namespace atc::pipeline
