#pragma once
// Helpers shared by the libFuzzer targets in tests/fuzz/*_fuzzer.cc.
//
// Every target feeds one input to one user-facing parser. The contract under
// test: an input either parses or throws atc::Error (the target catches exactly
// that); any other exception, a crash, a hang, a leak, a sanitizer report or a
// failed FUZZ_CHECK (an invariant of what was parsed) is a finding. The same
// sources are compiled without libFuzzer into tests/fuzz/replay_test.cc, which
// feeds the seed corpora and the regressions through them in every CTest run.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include <unistd.h>

namespace atc::fuzz {

/// The input as text (parsers take std::string_view).
inline std::string_view AsText(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// A scratch file for parsers that only read paths (CGAL, PCL, telemetry):
/// one per process and target, rewritten for every input and removed at exit.
/// The bytes go through a plain ofstream, not atc::WriteFileAtomically: the
/// file is throwaway and an fsync per input would cost most of the fuzzing
/// throughput.
class ScratchFile {
 public:
  /// `stem` names the target, `extension` (with the dot) selects the reader.
  ScratchFile(std::string_view stem, std::string_view extension)
      : path_(std::filesystem::temp_directory_path() /
              ("atc_fuzz_" + std::string(stem) + "_" + std::to_string(::getpid()) +
               std::string(extension))) {}
  ~ScratchFile() {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;

  /// Replaces the contents and returns the path.
  const std::filesystem::path& Write(const std::uint8_t* data, std::size_t size) {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    out.close();
    if (!out) {
      std::fprintf(stderr, "fuzz: cannot write %s\n", path_.c_str());
      std::abort();
    }
    return path_;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace atc::fuzz

/// An invariant of a successful parse. On failure prints the condition and
/// aborts, which libFuzzer reports as a crash (and the replay test as a
/// failed test).
#define FUZZ_CHECK(condition)                                                                 \
  do {                                                                                        \
    if (!(condition)) {                                                                       \
      std::fprintf(stderr, "%s:%d: FUZZ_CHECK failed: %s\n", __FILE__, __LINE__, #condition); \
      std::abort();                                                                           \
    }                                                                                         \
  } while (false)
