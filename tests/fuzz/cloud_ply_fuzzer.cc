// atc::eval::ParsePlyCloud (eval/include/atc/eval/cloud_io.h): the toolkit's
// own PLY reader (ascii, binary little and big endian), with and without
// skip_non_finite.
#include <cstddef>
#include <cstdint>

#include "atc/common/error.h"
#include "atc/eval/cloud_io.h"

#include "cloud_check.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  for (const bool skip : {false, true}) {
    const atc::eval::CloudReadOptions options{.skip_non_finite = skip};
    try {
      atc::fuzz::CheckCloud(
          atc::eval::ParsePlyCloud(atc::fuzz::AsText(data, size), "fuzz.ply", options), options);
    } catch (const atc::Error&) {
    }
  }
  return 0;
}
