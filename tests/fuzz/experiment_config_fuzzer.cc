// atc::experiment::ParseExperimentConfig (experiment/include/atc/
// experiment/experiment.h): `atc experiment --config`. A config that parses
// is valid, and its JSON form (stored in results.json) reads back the same.
#include <cstddef>
#include <cstdint>

#include "atc/common/error.h"
#include "atc/experiment/experiment.h"

#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  atc::experiment::ExperimentConfig config;
  try {
    config = atc::experiment::ParseExperimentConfig(atc::fuzz::AsText(data, size), "fuzz.json");
  } catch (const atc::Error&) {
    return 0;
  }
  config.Validate();  // Throws (a finding: uncaught) if parsing let an invalid config through.
  const std::string json = atc::experiment::ExperimentConfigToJson(config);
  const auto again = atc::experiment::ParseExperimentConfig(json, "results.json");
  FUZZ_CHECK(atc::experiment::ExperimentConfigToJson(again) == json);
  return 0;
}
