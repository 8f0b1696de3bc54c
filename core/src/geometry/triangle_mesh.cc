#include "atc/geometry/triangle_mesh.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <numeric>
#include <unordered_map>

#include <CGAL/IO/polygon_soup_io.h>
#include <CGAL/Simple_cartesian.h>

#include "atc/common/error.h"
#include "atc/common/file_io.h"

#include "geometry/mesh_readers.h"

namespace atc::geometry {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;

std::string LowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

double TriangleArea(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  return 0.5 * (b - a).cross(c - a).norm();
}

}  // namespace

void TriangleMesh::Append(const TriangleMesh& other) {
  const auto offset = static_cast<std::int32_t>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  faces.reserve(faces.size() + other.faces.size());
  for (const auto& f : other.faces) faces.push_back({f[0] + offset, f[1] + offset, f[2] + offset});
}

void TriangleMesh::Transform(const RigidTransform& X_AB) {
  for (auto& v : vertices) v = X_AB * v;
}

void ValidateMesh(const TriangleMesh& mesh, const std::string& source_name) {
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    ATC_THROW_UNLESS(mesh.vertices[i].allFinite(),
                     source_name << ": vertex " << i << " has a NaN or Inf coordinate");
  }
  const auto nv = static_cast<std::int64_t>(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      const std::int64_t idx = mesh.faces[i][k];
      ATC_THROW_UNLESS(idx >= 0 && idx < nv, source_name << ": face " << i << " index " << idx
                                                         << " out of range [0, " << nv << ")");
    }
  }
}

LoadedMesh LoadMesh(const std::filesystem::path& path, const MeshLoadOptions& options) {
  const std::string name = path.string();
  const std::string ext = LowerExtension(path);
  ATC_THROW_UNLESS(
      ext == ".stl" || ext == ".obj" || ext == ".off" || ext == ".ply",
      name << ": unknown mesh format '" << ext << "' (expected .stl, .obj, .off, .ply)");
  ATC_THROW_UNLESS(std::filesystem::is_regular_file(path), name << ": no such file");
  ATC_THROW_UNLESS(options.scale_to_mm > 0 && std::isfinite(options.scale_to_mm),
                   name << ": scale_to_mm must be positive");

  internal::PolygonSoup soup;
  if (ext == ".off") {
    soup = internal::ReadOffSoup(ReadFileToString(path), name);
  } else if (ext == ".ply") {
    soup = internal::ReadPlySoup(ReadFileToString(path), name);
  } else {
    // STL and OBJ through CGAL; its OFF and PLY readers are not robust
    // against malformed files (geometry/mesh_readers.h).
    std::vector<Kernel::Point_3> points;
    bool ok = false;
    try {
      ok = CGAL::IO::read_polygon_soup(name, points, soup.polygons,
                                       CGAL::parameters::verbose(false));
    } catch (const std::exception& e) {
      ATC_THROW_UNLESS(false, name << ": cannot read mesh: " << e.what());
    }
    ATC_THROW_UNLESS(ok, name << ": cannot read mesh (malformed or unreadable " << ext << " file)");
    soup.points.reserve(points.size());
    for (const auto& p : points) soup.points.emplace_back(p.x(), p.y(), p.z());
  }
  const auto& polygons = soup.polygons;
  ATC_THROW_UNLESS(!polygons.empty(), name << ": empty mesh (no faces)");
  // Indices are 32-bit in TriangleMesh.
  ATC_THROW_UNLESS(soup.points.size() <= 0x7fffffffu,
                   name << ": " << soup.points.size() << " vertices, more than 2^31 - 1");

  LoadedMesh out;
  out.report.polygons_read = polygons.size();
  // float32 storage (binary STL, PLY "float", or text written from floats):
  // every coordinate as read is a float value.
  out.report.float32_input = std::all_of(soup.points.begin(), soup.points.end(), [](const auto& p) {
    for (int k = 0; k < 3; ++k) {
      if (static_cast<double>(static_cast<float>(p[k])) != p[k]) return false;
    }
    return true;
  });
  auto& mesh = out.mesh;
  mesh.vertices.reserve(soup.points.size());
  for (std::size_t i = 0; i < soup.points.size(); ++i) {
    // Checked after scaling: 1e308 m is finite, 1e311 mm is not.
    const Eigen::Vector3d v = soup.points[i] * options.scale_to_mm;
    ATC_THROW_UNLESS(v.allFinite(), name << ": vertex " << i << " has a NaN or Inf coordinate");
    mesh.vertices.push_back(v);
  }
  const std::size_t nv = soup.points.size();
  for (std::size_t f = 0; f < polygons.size(); ++f) {
    const auto& poly = polygons[f];
    ATC_THROW_UNLESS(poly.size() >= 3,
                     name << ": face " << f << " has " << poly.size() << " corners (need >= 3)");
    for (std::size_t idx : poly) {
      ATC_THROW_UNLESS(idx < nv, name << ": face " << f << " index " << idx << " out of range [0, "
                                      << nv << ")");
    }
    if (poly.size() > 3) ++out.report.polygons_triangulated;
    // Fan split; polygons in constraint files are planar and convex in practice.
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
      const std::array<std::int32_t, 3> tri{static_cast<std::int32_t>(poly[0]),
                                            static_cast<std::int32_t>(poly[k]),
                                            static_cast<std::int32_t>(poly[k + 1])};
      if (!options.clean && TriangleArea(mesh.vertices[tri[0]], mesh.vertices[tri[1]],
                                         mesh.vertices[tri[2]]) <= options.min_triangle_area_mm2) {
        ++out.report.degenerate_dropped;
        continue;
      }
      mesh.faces.push_back(tri);
    }
  }
  if (options.clean) {
    double max_abs = 0.0;
    for (const auto& v : mesh.vertices) max_abs = std::max(max_abs, v.cwiseAbs().maxCoeff());
    MeshCleanOptions clean;
    clean.weld_tolerance_mm = tolerances::WeldToleranceMm(max_abs, out.report.float32_input);
    clean.min_triangle_area_mm2 = options.min_triangle_area_mm2;
    out.report.weld_tolerance_mm = clean.weld_tolerance_mm;
    out.report.clean = CleanMesh(&mesh, clean);
    out.report.degenerate_dropped = out.report.clean.degenerate_collapsed;
  }
  const std::size_t removed = out.report.degenerate_dropped + out.report.clean.needles_collapsed +
                              out.report.clean.points_dropped;
  ATC_THROW_UNLESS(
      std::any_of(mesh.faces.begin(), mesh.faces.end(), [](const auto& f) { return f[1] != f[2]; }),
      name << ": empty mesh (all " << removed << " triangles are degenerate)");
  return out;
}

namespace {

void AppendBytes(std::string* out, const void* data, std::size_t n) {
  out->append(static_cast<const char*>(data), n);
}

std::string EncodeStl(const TriangleMesh& mesh) {
  std::string out;
  out.reserve(84 + 50 * mesh.faces.size());
  char header[80] = {};
  std::snprintf(header, sizeof(header), "ATC binary STL, millimetres");
  AppendBytes(&out, header, 80);
  const auto n = static_cast<std::uint32_t>(mesh.faces.size());
  AppendBytes(&out, &n, 4);
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    const Triangle t = mesh.triangle(i);
    Eigen::Vector3d nrm = (t.b - t.a).cross(t.c - t.a);
    if (nrm.norm() > 0) nrm.normalize();
    float values[12];
    const Eigen::Vector3d* vs[4] = {&nrm, &t.a, &t.b, &t.c};
    for (int k = 0; k < 4; ++k) {
      for (int j = 0; j < 3; ++j) values[3 * k + j] = static_cast<float>((*vs[k])[j]);
    }
    AppendBytes(&out, values, sizeof(values));
    const std::uint16_t attr = 0;
    AppendBytes(&out, &attr, 2);
  }
  return out;
}

std::string EncodePly(const TriangleMesh& mesh) {
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment ATC mesh, millimetres\n";
  out += "element vertex " + std::to_string(mesh.vertices.size()) + "\n";
  out += "property double x\nproperty double y\nproperty double z\n";
  out += "element face " + std::to_string(mesh.faces.size()) + "\n";
  out += "property list uchar int vertex_indices\nend_header\n";
  for (const auto& v : mesh.vertices) AppendBytes(&out, v.data(), 3 * sizeof(double));
  for (const auto& f : mesh.faces) {
    const unsigned char three = 3;
    AppendBytes(&out, &three, 1);
    AppendBytes(&out, f.data(), 3 * sizeof(std::int32_t));
  }
  return out;
}

std::string EncodeObj(const TriangleMesh& mesh) {
  std::string out = "# ATC mesh, millimetres\n";
  char line[128];
  for (const auto& v : mesh.vertices) {
    std::snprintf(line, sizeof(line), "v %.17g %.17g %.17g\n", v.x(), v.y(), v.z());
    out += line;
  }
  for (const auto& f : mesh.faces) {
    std::snprintf(line, sizeof(line), "f %d %d %d\n", f[0] + 1, f[1] + 1, f[2] + 1);
    out += line;
  }
  return out;
}

}  // namespace

void SaveMesh(const TriangleMesh& mesh, const std::filesystem::path& path) {
  ValidateMesh(mesh, path.string());
  const std::string ext = LowerExtension(path);
  if (ext == ".stl") {
    WriteFileAtomically(path, EncodeStl(mesh));
  } else if (ext == ".ply") {
    WriteFileAtomically(path, EncodePly(mesh));
  } else if (ext == ".obj") {
    WriteFileAtomically(path, EncodeObj(mesh));
  } else {
    ATC_THROW_UNLESS(false, path.string() << ": cannot write mesh format '" << ext
                                          << "' (expected .stl, .ply, .obj)");
  }
}

MeshStats AnalyzeMesh(const TriangleMesh& mesh) {
  MeshStats stats;
  stats.triangles = mesh.faces.size();
  // Weld by exact position: STL stores corners per facet.
  std::map<std::array<double, 3>, std::int32_t> weld;
  std::vector<std::int32_t> remap(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const auto& v = mesh.vertices[i];
    auto [it, inserted] = weld.emplace(std::array<double, 3>{v.x(), v.y(), v.z()},
                                       static_cast<std::int32_t>(weld.size()));
    remap[i] = it->second;
  }
  stats.vertices = weld.size();
  std::vector<std::int32_t> parent(weld.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](std::int32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::unordered_map<std::uint64_t, int> edge_use;
  bool first = true;
  std::vector<bool> used(weld.size(), false);
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    const Triangle t = mesh.triangle(i);
    const double area = TriangleArea(t.a, t.b, t.c);
    stats.area_mm2 += area;
    // A segment (a, b, b) of CleanMesh is no face: it has no open edge either.
    if (mesh.faces[i][1] == mesh.faces[i][2] && mesh.faces[i][0] != mesh.faces[i][1]) {
      ++stats.segments;
      continue;
    }
    if (area <= 1e-12) ++stats.degenerate_faces;
    std::array<std::int32_t, 3> w{remap[mesh.faces[i][0]], remap[mesh.faces[i][1]],
                                  remap[mesh.faces[i][2]]};
    for (int k = 0; k < 3; ++k) {
      used[w[k]] = true;
      const std::int32_t u = std::min(w[k], w[(k + 1) % 3]);
      const std::int32_t v = std::max(w[k], w[(k + 1) % 3]);
      if (u != v) ++edge_use[(static_cast<std::uint64_t>(u) << 32) | static_cast<std::uint32_t>(v)];
      parent[find(w[k])] = find(w[(k + 1) % 3]);
    }
    for (const auto* p : {&t.a, &t.b, &t.c}) {
      if (first) {
        stats.bbox_min = stats.bbox_max = *p;
        first = false;
      }
      stats.bbox_min = stats.bbox_min.cwiseMin(*p);
      stats.bbox_max = stats.bbox_max.cwiseMax(*p);
    }
  }
  for (const auto& [edge, count] : edge_use) {
    if (count == 1) ++stats.boundary_edges;
    if (count > 2) ++stats.non_manifold_edges;
  }
  for (std::size_t v = 0; v < parent.size(); ++v) {
    if (used[v] && find(static_cast<std::int32_t>(v)) == static_cast<std::int32_t>(v)) {
      ++stats.components;
    }
  }
  return stats;
}

}  // namespace atc::geometry
