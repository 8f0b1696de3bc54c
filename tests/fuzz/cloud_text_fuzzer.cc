// atc::eval::ParseTextCloud (eval/include/atc/eval/cloud_io.h): .csv, .txt,
// .xyz and .asc clouds, with and without skip_non_finite.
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
          atc::eval::ParseTextCloud(atc::fuzz::AsText(data, size), "fuzz.csv", options), options);
    } catch (const atc::Error&) {
    }
  }
  return 0;
}
