// atc::datasets::ParseReferenceTable (datasets/include/atc/datasets/
// reference_tables.h): the paper-style tables `atc experiment --reference DIR`
// and `atc report` compare against.
#include <cstddef>
#include <cstdint>

#include "atc/common/error.h"
#include "atc/datasets/reference_tables.h"

#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto table =
        atc::datasets::ParseReferenceTable(atc::fuzz::AsText(data, size), "table.csv");
    for (const auto& row : table.rows) {
      FUZZ_CHECK(row.trial >= 1 && row.n >= 0 && row.min_mm <= row.max_mm);
      FUZZ_CHECK(table.Find(row.trial, row.mode) == &row);  // Rows are unique.
    }
  } catch (const atc::Error&) {
  }
  return 0;
}
