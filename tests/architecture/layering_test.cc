// The layering rule: every `#include "atc/..."` of the tree stays within the
// edges that docs/architecture.md allows. The table in that document is the
// rule's only home; this test reads it, derives which module owns which
// include directory from the tree itself, and lists every include that
// crosses an edge the table does not name.
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <unistd.h>

namespace {

namespace fs = std::filesystem;

// Directory (relative to the root, e.g. "core" or "tests/fuzz") -> the
// modules it may include besides itself.
using Rules = std::map<std::string, std::set<std::string>>;

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// The names between backticks in `text`, in order.
std::vector<std::string> BacktickNames(const std::string& text) {
  std::vector<std::string> names;
  std::size_t pos = 0;
  while ((pos = text.find('`', pos)) != std::string::npos) {
    const std::size_t end = text.find('`', pos + 1);
    if (end == std::string::npos) break;
    names.push_back(text.substr(pos + 1, end - pos - 1));
    pos = end + 1;
  }
  return names;
}

// Parses the rows of the "## Allowed edges" table: | `dir` | `a`, `b` | why |.
// (No std::regex: GCC 12 warns inside it under ASan, and warnings are errors.)
Rules ParseRules(const std::string& markdown, std::string* error) {
  Rules rules;
  std::istringstream lines(markdown);
  std::string line;
  bool in_section = false;
  while (std::getline(lines, line)) {
    if (line.rfind("## ", 0) == 0) in_section = (line == "## Allowed edges");
    if (!in_section || line.rfind("| `", 0) != 0) continue;
    const std::size_t first = line.find('|', 1);
    const std::size_t second = first == std::string::npos ? first : line.find('|', first + 1);
    if (second == std::string::npos) continue;
    const std::vector<std::string> dir = BacktickNames(line.substr(1, first - 1));
    if (dir.size() != 1) continue;
    std::set<std::string>& allowed = rules[dir[0]];
    for (const auto& name : BacktickNames(line.substr(first + 1, second - first - 1))) {
      allowed.insert(name);
    }
  }
  if (rules.empty()) *error = "no row in the section '## Allowed edges'";
  return rules;
}

// The <dir> of a line `#include "atc/<dir>/..."` or `#include <atc/<dir>/...>`,
// or empty.
std::string IncludedAtcDir(const std::string& line) {
  std::size_t i = line.find_first_not_of(" \t");
  if (i == std::string::npos || line[i] != '#') return {};
  i = line.find_first_not_of(" \t", i + 1);
  if (i == std::string::npos || line.compare(i, 7, "include") != 0) return {};
  i = line.find_first_not_of(" \t", i + 7);
  if (i == std::string::npos || (line[i] != '"' && line[i] != '<')) return {};
  if (line.compare(i + 1, 4, "atc/") != 0) return {};
  const std::size_t begin = i + 5;
  const std::size_t end = line.find('/', begin);
  if (end == std::string::npos || end == begin) return {};
  return line.substr(begin, end - begin);
}

// "atc/<dir>" -> the module whose <module>/include/atc/<dir> exists.
std::map<std::string, std::string> IncludeOwners(const fs::path& root, const Rules& rules) {
  std::map<std::string, std::string> owners;
  for (const auto& [dir, allowed] : rules) {
    const fs::path include = root / dir / "include" / "atc";
    if (dir.find('/') != std::string::npos || !fs::is_directory(include)) continue;
    for (const auto& entry : fs::directory_iterator(include)) {
      if (entry.is_directory()) owners[entry.path().filename().string()] = dir;
    }
  }
  return owners;
}

bool IsSource(const fs::path& path) {
  const std::string ext = path.extension().string();
  return ext == ".h" || ext == ".cc" || ext == ".hpp" || ext == ".cpp" || ext == ".inl";
}

// The rule of a directory under tests/: its own row, else the row of the
// module it tests plus that module itself.
bool RuleFor(const std::string& dir, const Rules& rules, std::string* self,
             std::set<std::string>* allowed) {
  if (auto it = rules.find(dir); it != rules.end()) {
    *self = dir;
    *allowed = it->second;
    return true;
  }
  const std::string prefix = "tests/";
  if (dir.rfind(prefix, 0) != 0) return false;
  auto it = rules.find(dir.substr(prefix.size()));
  if (it == rules.end()) return false;
  *self = it->first;
  *allowed = it->second;
  return true;
}

// Every crossing include of the tree below `root`, as "file:line: message".
std::vector<std::string> CheckTree(const fs::path& root, const Rules& rules) {
  const auto owners = IncludeOwners(root, rules);
  std::vector<std::string> violations;
  std::set<std::string> dirs;
  for (const auto& [dir, allowed] : rules) {
    if (dir.rfind("tests/", 0) != 0) dirs.insert(dir);
  }
  if (fs::is_directory(root / "tests")) {
    for (const auto& entry : fs::directory_iterator(root / "tests")) {
      if (entry.is_directory()) dirs.insert("tests/" + entry.path().filename().string());
    }
  }
  for (const std::string& dir : dirs) {
    if (!fs::is_directory(root / dir)) continue;
    std::string self;
    std::set<std::string> allowed;
    if (!RuleFor(dir, rules, &self, &allowed)) {
      violations.push_back(dir + ": no row of docs/architecture.md covers this directory");
      continue;
    }
    for (const auto& entry : fs::recursive_directory_iterator(root / dir)) {
      if (!entry.is_regular_file() || !IsSource(entry.path())) continue;
      std::istringstream lines(ReadFile(entry.path()));
      std::string line;
      for (int number = 1; std::getline(lines, line); ++number) {
        const std::string atc_dir = IncludedAtcDir(line);
        if (atc_dir.empty()) continue;
        const std::string where =
            fs::relative(entry.path(), root).string() + ":" + std::to_string(number) + ": ";
        auto owner = owners.find(atc_dir);
        if (owner == owners.end()) {
          violations.push_back(where + "atc/" + atc_dir + " belongs to no module");
        } else if (owner->second != self && !allowed.count(owner->second)) {
          violations.push_back(where + dir + " may not include " + owner->second + " (atc/" +
                               atc_dir + ")");
        }
      }
    }
  }
  return violations;
}

std::string Join(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& line : lines) out += line + "\n";
  return out;
}

TEST(Layering, NoIncludeCrossesTheAllowedEdges) {
  const fs::path root = ATC_SOURCE_DIR;
  std::string error;
  const Rules rules = ParseRules(ReadFile(root / "docs" / "architecture.md"), &error);
  ASSERT_TRUE(error.empty()) << "docs/architecture.md: " << error;
  const auto violations = CheckTree(root, rules);
  EXPECT_TRUE(violations.empty()) << Join(violations);
}

TEST(Layering, EveryModuleHasARow) {
  const fs::path root = ATC_SOURCE_DIR;
  std::string error;
  const Rules rules = ParseRules(ReadFile(root / "docs" / "architecture.md"), &error);
  ASSERT_TRUE(error.empty()) << error;
  EXPECT_TRUE(rules.count("core") && rules.at("core").empty())
      << "core must depend on nothing above it";
  for (const auto& entry : fs::directory_iterator(root)) {
    if (entry.is_directory() && fs::exists(entry.path() / "CMakeLists.txt") &&
        entry.path().filename() != "tests" && entry.path().filename() != "cmake") {
      EXPECT_TRUE(rules.count(entry.path().filename().string()))
          << entry.path().filename() << " has no row in docs/architecture.md";
    }
  }
}

// The checker on a small made-up tree: a crossing include, an include no
// module owns and a test reaching past its module are all reported.
TEST(Layering, ReportsEveryCrossingOfAMadeUpTree) {
  const fs::path root = fs::temp_directory_path() / ("atc_layering_" + std::to_string(::getpid()));
  fs::remove_all(root);
  auto write = [&](const std::string& rel, const std::string& text) {
    fs::create_directories((root / rel).parent_path());
    std::ofstream(root / rel) << text;
  };
  write("core/include/atc/common/a.h", "#pragma once\n");
  write("hw/include/atc/hw/b.h", "#pragma once\n#include \"atc/common/a.h\"\n");
  write("core/src/a.cc", "#include \"atc/common/a.h\"\n\n#include \"atc/hw/b.h\"\n");
  write("hw/src/b.cc", "#include <atc/nowhere/c.h>\n");
  write("tests/core/a_test.cc", "#include \"atc/hw/b.h\"\n");
  write("tests/hw/b_test.cc", "#include \"atc/hw/b.h\"\n#include \"atc/common/a.h\"\n");
  std::string error;
  const Rules rules = ParseRules(
      "## Allowed edges\n| dir | may | why |\n|---|---|---|\n| `core` | | x |\n| `hw` | `core` | y "
      "|\n",
      &error);
  ASSERT_TRUE(error.empty()) << error;
  const auto violations = CheckTree(root, rules);
  fs::remove_all(root);
  ASSERT_EQ(violations.size(), 3u) << Join(violations);
  EXPECT_EQ(violations[0], "core/src/a.cc:3: core may not include hw (atc/hw)");
  EXPECT_EQ(violations[1], "hw/src/b.cc:1: atc/nowhere belongs to no module");
  EXPECT_EQ(violations[2], "tests/core/a_test.cc:1: tests/core may not include hw (atc/hw)");
}

TEST(Layering, AMissingTableIsAnError) {
  std::string error;
  ParseRules("# Architecture\nno table here\n", &error);
  EXPECT_FALSE(error.empty());
}

}  // namespace
