#pragma once
// The toolkit's own OFF and PLY mesh readers (LoadMesh uses CGAL only for STL
// and OBJ). CGAL 5.5's readers trust their input: fuzzing LoadMesh found a
// heap overflow in File_scanner_OFF::scan_color, out-of-range float-to-integer
// casts of vertex indices and header counts in the OFF scanner, and
// PLY_reader::init calling back() on an empty element list for a property
// line before any element (tests/fuzz/regressions/mesh_off, mesh_ply).
//
// Both readers bound their work by the input: counts are checked against the
// bytes (or lines) that remain before anything is reserved, and every record
// must be present. Errors name the file and the line ("f.off:12: ...") or,
// for binary PLY, the element, record and byte offset.

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace atc::geometry::internal {

/// Vertices and polygons as read, before LoadMesh validates and triangulates.
struct PolygonSoup {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<std::size_t>> polygons;
};

/// ASCII OFF: an optional [ST][C][N]OFF keyword line (counts may follow on
/// it), "nv nf [ne]", then one vertex per line (x y z, then any numeric
/// extras: normal, colour, texture coordinates) and one face per line (n,
/// n indices, then at most four colour components). '#' starts a comment.
/// Binary OFF, 4OFF and nOFF are rejected.
/// @throws atc::Error "<name>:<line>: ...".
PolygonSoup ReadOffSoup(std::string_view text, const std::string& name);

/// PLY (ascii, binary_little_endian, binary_big_endian): element "vertex"
/// with scalar x, y, z of any type and element "face" with an integer list
/// "vertex_indices" (or "vertex_index"); other elements and properties are
/// skipped. The header is atc::ParsePlyHeader's (shared with the point-cloud
/// reader); ASCII data hold one record per line.
/// @throws atc::Error naming the file and the header line, data line or
///         binary record.
PolygonSoup ReadPlySoup(std::string_view bytes, const std::string& name);

}  // namespace atc::geometry::internal
