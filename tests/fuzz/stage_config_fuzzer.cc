// atc::app::ParseStageConfig (app/stage_config.h): the --stage file of
// `atc doctor` and "stage_config" of `atc run`. What parses is a valid
// hw::TechnosoftStageOptions.
#include <cstddef>
#include <cstdint>

#include "atc/common/error.h"
#include "atc/hw/bus_load.h"
#include "atc/hw/technosoft_stage.h"

#include "fuzz_util.h"
#include "stage_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  atc::app::StageConfig config;
  try {
    config = atc::app::ParseStageConfig(std::string(atc::fuzz::AsText(data, size)), "fuzz.json");
  } catch (const atc::Error&) {
    return 0;
  }
  config.options.Validate();  // Throws (a finding: uncaught) if an invalid config got through.
  try {
    // What `atc doctor` prints; it may refuse the traffic (e.g. a zero bitrate).
    const atc::hw::BusLoadReport report =
        atc::hw::ComputeBusLoad(atc::hw::StageBusTraffic(config.options));
    FUZZ_CHECK(!report.Format().empty());
  } catch (const atc::Error&) {
  }
  return 0;
}
