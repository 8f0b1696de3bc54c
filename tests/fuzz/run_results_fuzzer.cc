// atc::eval::ParseResultsFile (eval/include/atc/eval/results_file.h), the one
// reader of results.json, with both of its checks: what `atc report` reads
// and what a resume reads back. What parses holds trials of geometry names
// fit for file names, known modes and ordered statistics.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "atc/common/error.h"
#include "atc/control/modes.h"
#include "atc/eval/results_file.h"

#include "fuzz_util.h"

namespace {

void CheckParsed(std::string_view text, atc::eval::ResultsCheck check) {
  atc::eval::ResultsFileOptions options;
  options.check = check;
  atc::eval::ResultsFile file;
  try {
    file = atc::eval::ParseResultsFile(text, "results.json", options);
  } catch (const atc::Error&) {
    return;
  }
  FUZZ_CHECK(check == atc::eval::ResultsCheck::kResume || !file.trials.empty());
  for (const auto& t : file.trials) {
    FUZZ_CHECK(atc::eval::IsGeometryName(t.key.geometry));
    FUZZ_CHECK(check == atc::eval::ResultsCheck::kResume || t.key.trial >= 1);
    FUZZ_CHECK(t.n >= 0 && t.rms_mm >= 0 && t.var_mm2 >= 0 && t.min_mm <= t.max_mm);
    bool known_mode = false;
    for (const std::string_view m : atc::control::kModeNames) known_mode |= t.key.mode == m;
    FUZZ_CHECK(known_mode);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = atc::fuzz::AsText(data, size);
  CheckParsed(text, atc::eval::ResultsCheck::kReport);
  CheckParsed(text, atc::eval::ResultsCheck::kResume);
  return 0;
}
