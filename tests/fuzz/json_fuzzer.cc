// atc::json::Parse (core/include/atc/common/json.h), the reader of calibration
// files. Beyond "parses or throws atc::Error": whatever parses must serialise
// (compact and pretty) and read back to an equal value.
#include <cstddef>
#include <cstdint>

#include "atc/common/error.h"
#include "atc/common/json.h"

#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  atc::json::Value value;
  try {
    value = atc::json::Parse(atc::fuzz::AsText(data, size), "fuzz.json");
  } catch (const atc::Error&) {
    return 0;
  }
  // Parse never yields a non-finite number, so Dump must not throw.
  for (const bool pretty : {false, true}) {
    const std::string text = value.Dump(pretty);
    FUZZ_CHECK(atc::json::Parse(text, "dumped.json") == value);
  }
  return 0;
}
