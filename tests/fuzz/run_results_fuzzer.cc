// atc::reports::ParseRunResults (reports/include/atc/reports/results.h): the
// results.json that `atc report` reads. What parses holds trials of geometry
// names fit for file names, known modes and ordered statistics.
#include <cstddef>
#include <cstdint>

#include "atc/common/error.h"
#include "atc/reports/results.h"

#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  atc::reports::RunResults run;
  try {
    run = atc::reports::ParseRunResults(atc::fuzz::AsText(data, size), "results.json");
  } catch (const atc::Error&) {
    return 0;
  }
  FUZZ_CHECK(!run.trials.empty());
  std::size_t by_geometry = 0;
  for (const auto& g : run.Geometries()) {
    FUZZ_CHECK(atc::reports::IsGeometryName(g));
    by_geometry += run.Trials(g).size();
  }
  FUZZ_CHECK(by_geometry == run.trials.size());
  for (const auto& t : run.trials) {
    FUZZ_CHECK(t.trial >= 1 && t.n >= 0 && t.rms_mm >= 0 && t.min_mm <= t.max_mm);
    FUZZ_CHECK(t.mode == "PCM" || t.mode == "EM" || t.mode == "SM");
  }
  return 0;
}
