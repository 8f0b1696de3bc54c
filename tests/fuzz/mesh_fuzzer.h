#pragma once
// The body of the mesh targets (mesh_<format>_fuzzer.cc): atc::geometry::LoadMesh
// (core/include/atc/geometry/triangle_mesh.h) on a scratch file of the format's
// extension, then what `atc mesh check` does with a loaded mesh.
#include <cstddef>
#include <cstdint>

#include "atc/common/error.h"
#include "atc/geometry/triangle_mesh.h"

#include "fuzz_util.h"

namespace atc::fuzz {

inline int FuzzMesh(ScratchFile* file, const std::uint8_t* data, std::size_t size) {
  const auto& path = file->Write(data, size);
  geometry::LoadedMesh loaded;
  try {
    loaded = geometry::LoadMesh(path);
  } catch (const Error&) {
    return 0;
  }
  const geometry::TriangleMesh& mesh = loaded.mesh;
  // LoadMesh promises finite vertices and in-range indices: ValidateMesh must
  // accept whatever it returns.
  try {
    geometry::ValidateMesh(mesh, path.string());
  } catch (const Error& e) {
    std::fprintf(stderr, "ValidateMesh rejected a loaded mesh: %s\n", e.what());
    std::abort();
  }
  FUZZ_CHECK(!mesh.faces.empty());
  FUZZ_CHECK(loaded.report.polygons_read >= loaded.report.polygons_triangulated);
  const geometry::MeshStats stats = geometry::AnalyzeMesh(mesh);
  FUZZ_CHECK(stats.triangles == mesh.faces.size());
  FUZZ_CHECK(stats.vertices <= mesh.vertices.size());
  FUZZ_CHECK(stats.components >= 1 && stats.components <= stats.triangles);
  FUZZ_CHECK(stats.degenerate_faces == 0);  // LoadMesh drops them.
  FUZZ_CHECK((stats.bbox_min.array() <= stats.bbox_max.array()).all());
  return 0;
}

}  // namespace atc::fuzz
