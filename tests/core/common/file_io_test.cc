#include "atc/common/file_io.h"

#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/error_of.h"

namespace atc {
namespace {

TEST(FileIo, AtomicWriteReplacesAndLeavesNoTemporary) {
  const auto dir = std::filesystem::temp_directory_path() / "atc_file_io_test";
  std::filesystem::remove_all(dir);
  const auto path = dir / "sub" / "x.txt";
  WriteFileAtomically(path, "one");
  WriteFileAtomically(path, "two");
  EXPECT_EQ(ReadFileToString(path), "two");
  int entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(path.parent_path()))
    ++entries;
  EXPECT_EQ(entries, 1);
  std::filesystem::remove_all(dir);
}

TEST(FileIo, MissingFileNamesPath) {
  EXPECT_THAT(::atc::testing::ErrorOf([] { ReadFileToString("/nonexistent/atc.txt"); }),
              ::testing::HasSubstr("/nonexistent/atc.txt"));
}

}  // namespace
}  // namespace atc
