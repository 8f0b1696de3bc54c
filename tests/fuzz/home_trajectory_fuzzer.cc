// atc::pipeline::ParseHomeTrajectory (core/include/atc/pipeline/home_trajectory.h):
// the --input CSV of `atc replay` and the scripted hand of `atc run`, with the
// options of both commands.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "atc/common/error.h"
#include "atc/pipeline/home_trajectory.h"

#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = atc::fuzz::AsText(data, size);
  const atc::pipeline::HomeTrajectoryOptions option_sets[] = {
      {},                                                 // atc replay
      {.min_rows = 2, .strictly_increasing_time = true},  // atc run's scripted hand
  };
  for (const auto& options : option_sets) {
    try {
      const auto t = atc::pipeline::ParseHomeTrajectory(text, "fuzz.csv", options);
      FUZZ_CHECK(t.size() >= options.min_rows);
      FUZZ_CHECK(t.home_K_mm.size() == t.size() && t.line_numbers.size() == t.size());
      for (std::size_t i = 0; i < t.size(); ++i) {
        FUZZ_CHECK(t.home_K_mm[i].allFinite() && std::isfinite(t.t_s[i]));
        if (options.strictly_increasing_time && i > 0) FUZZ_CHECK(t.t_s[i] > t.t_s[i - 1]);
      }
    } catch (const atc::Error&) {
    }
  }
  return 0;
}
