// atc::datasets::ParsePlan (datasets/include/atc/datasets/plan.h): `atc plan`
// files, which also build every mesh they declare. The assembled meshes must
// be valid, and the README summary must be computable. The triangle budget is
// 50000 here instead of 2e7 (the shipped plans need about 20000): like
// -max_len it caps legitimately slow inputs, which under the sanitizers would
// pass the 10 s timeout at a few hundred thousand triangles.
#include <cstddef>
#include <cstdint>

#include "atc/common/error.h"
#include "atc/datasets/plan.h"

#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  atc::datasets::Plan plan;
  try {
    plan = atc::datasets::ParsePlan(atc::fuzz::AsText(data, size), "fuzz.json",
                                    {.max_triangles = 50000});
  } catch (const atc::Error&) {
    return 0;
  }
  FUZZ_CHECK(!plan.meshes.empty() && !plan.formats.empty());
  for (const auto& m : plan.meshes) {
    FUZZ_CHECK(!m.mesh.faces.empty());
    try {
      atc::geometry::ValidateMesh(m.mesh, m.name);
    } catch (const atc::Error& e) {
      std::fprintf(stderr, "a plan assembled an invalid mesh: %s\n", e.what());
      std::abort();
    }
  }
  FUZZ_CHECK(!atc::datasets::PlanReadme(plan, "fuzz.json").empty());
  return 0;
}
