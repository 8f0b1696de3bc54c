// atc::eval::ParseOperatorProfileJson (eval/include/atc/eval/operator/
// operator_profile.h): operator profile files. What parses is valid and
// survives OperatorProfileToJson unchanged.
#include <cstddef>
#include <cstdint>

#include "atc/common/error.h"
#include "atc/eval/operator/operator_profile.h"

#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  atc::eval::OperatorProfile profile;
  try {
    profile = atc::eval::ParseOperatorProfileJson(atc::fuzz::AsText(data, size), "fuzz.json");
  } catch (const atc::Error&) {
    return 0;
  }
  profile.Validate();  // Throws (a finding: uncaught) if parsing let an invalid profile through.
  const auto again =
      atc::eval::ParseOperatorProfileJson(atc::eval::OperatorProfileToJson(profile), "out.json");
  FUZZ_CHECK(again == profile);
  return 0;
}
