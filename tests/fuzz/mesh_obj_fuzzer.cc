// atc::geometry::LoadMesh on .obj files: Wavefront OBJ. See mesh_fuzzer.h.
#include <cstddef>
#include <cstdint>

#include "mesh_fuzzer.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static atc::fuzz::ScratchFile file("mesh_obj", ".obj");
  return atc::fuzz::FuzzMesh(&file, data, size);
}
