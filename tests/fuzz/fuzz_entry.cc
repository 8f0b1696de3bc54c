// libFuzzer's entry point for a target whose body (<target>_fuzzer.cc) is
// compiled once, as the object the replay test links, with its entry renamed
// to AtcFuzzOneInput_<target> (tests/fuzz/CMakeLists.txt passes that name as
// ATC_FUZZ_ENTRY), so that the sanitizer build compiles each body once.
#include <cstddef>
#include <cstdint>

#ifndef ATC_FUZZ_ENTRY
#error "ATC_FUZZ_ENTRY names the target's renamed entry point"
#endif

extern "C" int ATC_FUZZ_ENTRY(const std::uint8_t* data, std::size_t size);

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return ATC_FUZZ_ENTRY(data, size);
}
