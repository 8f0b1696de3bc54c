// atc::pipeline::ReadTelemetry (core/include/atc/pipeline/telemetry.h): the
// binary .atctlm files `atc telemetry` reads, through a scratch file.
#include <cstddef>
#include <cstdint>

#include "atc/common/error.h"
#include "atc/pipeline/telemetry.h"

#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static atc::fuzz::ScratchFile file("telemetry", ".atctlm");
  const auto& path = file.Write(data, size);
  try {
    const auto records = atc::pipeline::ReadTelemetry(path);
    FUZZ_CHECK(records.size() * sizeof(atc::pipeline::TelemetryRecord) <= size);
  } catch (const atc::Error&) {
  }
  return 0;
}
