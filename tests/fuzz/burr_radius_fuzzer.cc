// atc::calibration::ParseBurrRadius (core/include/atc/calibration/
// calibration_file.h): the burr radius typed at step 4 of `atc calibrate`.
#include <cstddef>
#include <cstdint>

#include "atc/calibration/calibration_file.h"
#include "atc/common/error.h"

#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const double r = atc::calibration::ParseBurrRadius(atc::fuzz::AsText(data, size));
    FUZZ_CHECK(r > 0 && r <= atc::kMaxBurrRadiusMm);
  } catch (const atc::Error&) {
  }
  return 0;
}
