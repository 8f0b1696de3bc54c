// atc::ParseNumericTable (core/include/atc/common/csv.h): every numeric text
// table (trajectories, text clouds, reference tables). Runs the three option
// sets the toolkit uses and checks the shape of what parses.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "atc/common/csv.h"
#include "atc/common/error.h"

#include "fuzz_util.h"

namespace {

void CheckTable(const atc::NumericTable& t, const atc::NumericTableOptions& options) {
  FUZZ_CHECK(t.columns.size() == t.num_columns);
  FUZZ_CHECK(t.values.size() == t.rows() * t.num_columns);
  FUZZ_CHECK(t.num_columns >= 1);
  for (std::size_t i = 1; i < t.line_numbers.size(); ++i) {
    FUZZ_CHECK(t.line_numbers[i] > t.line_numbers[i - 1]);
  }
  for (double v : t.values) FUZZ_CHECK(std::isfinite(v));
  if (!options.skip_non_finite_rows) FUZZ_CHECK(t.skipped_lines.empty());
  for (const auto& name : options.required_columns) FUZZ_CHECK(t.FindColumn(name).has_value());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = atc::fuzz::AsText(data, size);
  const atc::NumericTableOptions option_sets[] = {
      {},
      {.min_columns = 3, .skip_non_finite_rows = true},
      {.required_columns = {"t_s", "x_mm", "y_mm", "z_mm"}},
  };
  for (const auto& options : option_sets) {
    try {
      CheckTable(atc::ParseNumericTable(text, "fuzz.csv", options), options);
    } catch (const atc::Error&) {
    }
  }
  return 0;
}
