// atc::geometry::LoadMesh on .stl files: STL, ASCII and binary (CGAL picks by content). See
// mesh_fuzzer.h.
#include <cstddef>
#include <cstdint>

#include "mesh_fuzzer.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static atc::fuzz::ScratchFile file("mesh_stl", ".stl");
  return atc::fuzz::FuzzMesh(&file, data, size);
}
