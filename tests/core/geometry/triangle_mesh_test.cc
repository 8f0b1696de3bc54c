// Mesh IO (STL ascii/binary and OBJ through CGAL, OFF and PLY by the toolkit), validation errors
// naming the file and element, degenerate triangles, analysis, primitives.
#include "atc/geometry/triangle_mesh.h"

#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/geometry/primitives.h"

#include "utils/error_of.h"

namespace atc::geometry {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class MeshIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("atc_mesh_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path Write(const std::string& name, const std::string& text) {
    WriteFileAtomically(dir_ / name, text);
    return dir_ / name;
  }
  std::string ErrorOf(const fs::path& p) {
    return ::atc::testing::ErrorOf([&] { LoadMesh(p); });
  }
  fs::path dir_;
};

TEST_F(MeshIo, ReadsEveryFormatAndRoundTrips) {
  const TriangleMesh box = MakeBox({-1, -2, -3}, {1, 2, 3}, 2);
  for (const char* ext : {".stl", ".ply", ".obj"}) {
    const fs::path p = dir_ / (std::string("box") + ext);
    SaveMesh(box, p);
    const LoadedMesh m = LoadMesh(p);
    EXPECT_EQ(m.mesh.num_triangles(), box.num_triangles()) << ext;
    const MeshStats s = AnalyzeMesh(m.mesh);
    EXPECT_EQ(s.components, 1u) << ext;
    EXPECT_EQ(s.boundary_edges, 0u) << ext;
    EXPECT_NEAR(s.area_mm2, 2 * (2 * 4 + 4 * 6 + 2 * 6), 1e-4) << ext;
    EXPECT_NEAR(s.bbox_min.z(), -3, 1e-6);
  }
  const fs::path ascii =
      Write("t.stl",
            "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
            "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n");
  EXPECT_EQ(LoadMesh(ascii).mesh.num_triangles(), 1u);
  const fs::path off = Write("q.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
  const LoadedMesh quad = LoadMesh(off);
  EXPECT_EQ(quad.mesh.num_triangles(), 2u);
  EXPECT_EQ(quad.report.polygons_triangulated, 1u);
}

TEST_F(MeshIo, OpenNonManifoldMultiComponentMeshesAreValid) {
  TriangleMesh m = MakeQuadPatch({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 2, 2);
  m.Append(MakeQuadPatch({5, 0, 0}, {1, 0, 0}, {0, 0, 1}));
  // A fin: a third triangle on an existing edge.
  m.vertices.push_back({0, 0, 1});
  m.faces.push_back({0, 1, static_cast<std::int32_t>(m.vertices.size() - 1)});
  m.vertices.push_back({0, 0, -1});
  m.faces.push_back({0, 1, static_cast<std::int32_t>(m.vertices.size() - 1)});
  const MeshStats s = AnalyzeMesh(m);
  EXPECT_EQ(s.components, 2u);
  EXPECT_GT(s.boundary_edges, 0u);
  EXPECT_EQ(s.non_manifold_edges, 1u);
  SaveMesh(m, dir_ / "m.ply");
  EXPECT_EQ(LoadMesh(dir_ / "m.ply").mesh.num_triangles(), m.num_triangles());
}

TEST_F(MeshIo, DegenerateTrianglesAreCollapsedToTheirEdgesAndCounted) {
  const fs::path p = Write("d.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n2 0 0\n3 0 1 2\n3 0 1 3\n");
  // Was dropped whole, which lost the open edges 1-3 and 3-0 as constraints:
  // they now stay as segments (a, b, b); 0-1 belongs to the kept triangle.
  const LoadedMesh m = LoadMesh(p);
  ASSERT_EQ(m.mesh.num_triangles(), 3u);
  EXPECT_EQ(m.report.degenerate_dropped, 1u);
  EXPECT_EQ(m.report.clean.segments_kept, 2u);
  EXPECT_EQ(m.mesh.faces[1][1], m.mesh.faces[1][2]);
  EXPECT_EQ(m.mesh.faces[2][1], m.mesh.faces[2][2]);
  // Without cleaning, the old drop.
  MeshLoadOptions raw;
  raw.clean = false;
  const LoadedMesh r = LoadMesh(p, raw);
  EXPECT_EQ(r.mesh.num_triangles(), 1u);
  EXPECT_EQ(r.report.degenerate_dropped, 1u);
}

TEST(ShippedMeshes, LoadUnchangedByTheWeldAndTheCollapse) {
  // Run from the source root (as CTest does). Every shipped geometry is clean:
  // loading welds nothing and collapses nothing, so its triangles are the
  // file's (what the experiment and the golden values were computed on).
  int files = 0;
  for (const auto& dir : fs::directory_iterator("datasets/geometries")) {
    if (!dir.is_directory()) continue;
    for (const auto& entry : fs::directory_iterator(dir.path())) {
      const std::string ext = entry.path().extension().string();
      if (ext != ".stl" && ext != ".ply") continue;
      ++files;
      const LoadedMesh clean = LoadMesh(entry.path());
      MeshLoadOptions raw_options;
      raw_options.clean = false;
      const LoadedMesh raw = LoadMesh(entry.path(), raw_options);
      const std::string name = entry.path().string();
      // Binary STL is float32; a PLY of round coordinates may be too.
      if (ext == ".stl") {
        EXPECT_TRUE(clean.report.float32_input) << name;
      }
      EXPECT_EQ(clean.report.clean.vertices_welded, 0u) << name;
      EXPECT_EQ(clean.report.clean.needles_collapsed, 0u) << name;
      EXPECT_EQ(clean.report.clean.degenerate_collapsed, 0u) << name;
      EXPECT_EQ(clean.report.clean.segments_kept, 0u) << name;
      ASSERT_EQ(clean.mesh.num_triangles(), raw.mesh.num_triangles()) << name;
      for (std::size_t i = 0; i < raw.mesh.num_triangles(); ++i) {
        const Triangle a = clean.mesh.triangle(i), b = raw.mesh.triangle(i);
        ASSERT_TRUE(a.a == b.a && a.b == b.b && a.c == b.c) << name << " triangle " << i;
      }
    }
  }
  EXPECT_EQ(files, 12);
}

TEST_F(MeshIo, RecognisesFloat32InputAndWeldsAtItsPrecision) {
  // Vertex 3 is vertex 2 one float ulp (2^-20 at 10) off in x: one vertex
  // written twice by a float32 exporter. Every coordinate is a float.
  const std::string off =
      "OFF\n5 2 0\n0 0 0\n10 0 0\n0 10 0\n10.00000095367431640625 0 0\n10 10 0\n"
      "3 0 1 2\n3 3 4 2\n";
  const LoadedMesh f = LoadMesh(Write("f.off", off));
  EXPECT_TRUE(f.report.float32_input);
  EXPECT_NEAR(f.report.weld_tolerance_mm, 16 * 0x1p-24 * 10.00000095367431640625, 1e-18);
  EXPECT_EQ(f.report.clean.vertices_welded, 1u);
  EXPECT_EQ(f.mesh.vertices.size(), 4u);
  EXPECT_EQ(f.mesh.faces[1][0], 1);
  // The same offset in a double file (0.1 is no float) is a distinct vertex.
  const std::string dbl =
      "OFF\n5 2 0\n0 0 0.1\n10 0 0.1\n0 10 0.1\n10.00000095367431640625 0 0.1\n10 10 0.1\n"
      "3 0 1 2\n3 3 4 2\n";
  const LoadedMesh d = LoadMesh(Write("d.off", dbl));
  EXPECT_FALSE(d.report.float32_input);
  EXPECT_EQ(d.report.clean.vertices_welded, 0u);
  EXPECT_EQ(d.mesh.vertices.size(), 5u);
}

TEST_F(MeshIo, BadInputNamesTheFileAndElement) {
  EXPECT_THAT(ErrorOf(dir_ / "none.stl"), HasSubstr("none.stl"));
  EXPECT_THAT(ErrorOf(Write("x.abc", "")), HasSubstr("unknown mesh format"));
  EXPECT_THAT(ErrorOf(Write("garbage.off", "OFF\nthis is not a mesh\n")), HasSubstr("garbage.off"));
  EXPECT_THAT(ErrorOf(Write("empty.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n")),
              HasSubstr("empty mesh"));
  EXPECT_THAT(ErrorOf(Write("allbad.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n")),
              HasSubstr("degenerate"));
  const std::string nan = ErrorOf(Write("nan.obj", "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n"));
  EXPECT_THAT(nan, HasSubstr("nan.obj"));
  const std::string idx = ErrorOf(Write("idx.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"));
  EXPECT_THAT(idx, HasSubstr("idx.off"));
  TriangleMesh m = MakeQuadPatch({0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  m.faces[1][2] = 99;
  EXPECT_THAT(::atc::testing::ErrorOf([&] { ValidateMesh(m, "mem"); }), HasSubstr("face 1"));
  EXPECT_THROW(SaveMesh(MakeQuadPatch({0, 0, 0}, {1, 0, 0}, {0, 1, 0}), dir_ / "x.xyz"), Error);
}

// OFF is read by the toolkit (CGAL 5.5's scanner overflowed a buffer and cast
// out-of-range floats on malformed files; tests/fuzz/regressions/mesh_off).
TEST_F(MeshIo, OffVariantsReadAndErrorsNameTheLine) {
  const std::string tet = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
  EXPECT_EQ(
      LoadMesh(Write("a.off", "OFF 4 2 0\n" + tet + "3 0 1 2\n3 0 1 3\n")).mesh.num_triangles(),
      2u);
  EXPECT_EQ(
      LoadMesh(Write("b.off", "# no keyword\n4 1\n" + tet + "3 0 2 3\n")).mesh.num_triangles(), 1u);
  const LoadedMesh coff = LoadMesh(Write(
      "c.off",
      "COFF\n4 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n0 0 1 9 9 9 255\n"
      "4 0 1 3 2 0.5 0.5 0.5 1  # a quad with a colour\n"));
  EXPECT_EQ(coff.mesh.num_triangles(), 2u);
  EXPECT_EQ(coff.report.polygons_triangulated, 1u);
  EXPECT_EQ(
      LoadMesh(Write("n.off", "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n"))
          .mesh.num_triangles(),
      1u);

  EXPECT_THAT(ErrorOf(Write("bin.off", "OFF BINARY\n")), HasSubstr("binary OFF is not supported"));
  EXPECT_THAT(ErrorOf(Write("4d.off", "4OFF\n")), HasSubstr("4d.off:1: '4OFF': only 3D"));
  EXPECT_THAT(ErrorOf(Write("i.off", "OFF\n4 1 0\n" + tet + "3 0 1 7\n")),
              HasSubstr("i.off:7: face 0: index '7' out of range [0, 4)"));
  EXPECT_THAT(ErrorOf(Write("neg.off", "OFF\n4 1 0\n" + tet + "3 0 -1 2\n")),
              HasSubstr("neg.off:7: face 0: index '-1' out of range"));
  EXPECT_THAT(ErrorOf(Write("two.off", "OFF\n4 1 0\n" + tet + "2 0 1\n")),
              HasSubstr("two.off:7: face 0 has 2 corners (need >= 3)"));
  EXPECT_THAT(ErrorOf(Write("col.off", "OFF\n4 1 0\n" + tet + "3 0 1 2 1 2 3 4 5\n")),
              HasSubstr("col.off:7: face 0: 3 corners need 3 indices (and at most 4 colour"));
  // The heap overflow in File_scanner_OFF::scan_color: a vertex line with a
  // stray byte among its colour values.
  EXPECT_THAT(ErrorOf(Write("scan.off", "COFF\n4 1 0\n0 0 \xb8 255 0 0 255\n" + tet + "3 0 1 2\n")),
              HasSubstr("scan.off:3: vertex 0: '\xb8' is not a number"));
  EXPECT_THAT(ErrorOf(Write("nan.off", "OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n")),
              HasSubstr("nan.off:4: vertex 1 has a NaN or Inf coordinate"));
  // Counts are claims: reading stops at the data, nothing is reserved for them.
  EXPECT_THAT(ErrorOf(Write("big.off", "OFF\n2000000000 2000000000 0\n0 0 0\n")),
              HasSubstr("big.off: data end after 1 of 2000000000 vertices"));
  EXPECT_THAT(ErrorOf(Write("huge.off", "OFF\n4294967296 1 0\n")), HasSubstr("out of range"));
}

// PLY meshes are read by the toolkit too (CGAL's PLY_reader called back() on
// an empty element list; tests/fuzz/regressions/mesh_ply).
TEST_F(MeshIo, PlyMeshesAsciiAndBinaryAndErrors) {
  const std::string ascii =
      "ply\nformat ascii 1.0\ncomment c\nelement camera 1\nproperty float f\n"
      "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nelement face 2\nproperty list uchar int vertex_index\n"
      "property float quality\nend_header\n7\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\n"
      "3 0 1 2 0.5\n4 0 1 3 2 0.5\n";
  const LoadedMesh a = LoadMesh(Write("a.ply", ascii));
  EXPECT_EQ(a.mesh.num_triangles(), 3u);
  EXPECT_EQ(a.report.polygons_triangulated, 1u);

  // Binary big endian, float coordinates, face element before the vertices.
  auto be = [](std::string* s, const void* p, std::size_t n) {
    const char* c = static_cast<const char*>(p);
    for (std::size_t i = 0; i < n; ++i) s->push_back(c[n - 1 - i]);
  };
  std::string bin =
      "ply\nformat binary_big_endian 1.0\nelement face 1\n"
      "property list uchar uint vertex_indices\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n";
  bin.push_back(3);
  for (std::uint32_t i : {0u, 1u, 2u}) be(&bin, &i, 4);
  for (float v : {0.f, 0.f, 0.f, 2.f, 0.f, 0.f, 0.f, 2.f, 0.f}) be(&bin, &v, 4);
  const LoadedMesh b = LoadMesh(Write("b.ply", bin));
  ASSERT_EQ(b.mesh.num_triangles(), 1u);
  EXPECT_EQ(b.mesh.vertices[1], Eigen::Vector3d(2, 0, 0));

  const std::string head = "ply\nformat ascii 1.0\n";
  EXPECT_THAT(ErrorOf(Write("p.ply", head + "property float x\nend_header\n")),
              HasSubstr("p.ply:3: property before any element"));
  EXPECT_THAT(
      ErrorOf(Write("l.ply", head + "element face 1\nproperty list float int vertex_indices\n"
                                    "end_header\n")),
      HasSubstr("l.ply:4: list length type 'float' is not an integer type"));
  EXPECT_THAT(ErrorOf(Write("v.ply", head + "element vertex 3\nproperty float x\nproperty float y\n"
                                            "property float z\nend_header\n0 0 0\n1 0\n")),
              HasSubstr("v.ply:9: vertex 1: too few values"));
  EXPECT_THAT(ErrorOf(Write("nf.ply", head + "element vertex 1\nproperty float x\n"
                                             "property float y\nproperty float z\n"
                                             "element face 1\nproperty int n\nend_header\n")),
              HasSubstr("face element has no vertex_indices list"));
  EXPECT_THAT(ErrorOf(Write("c.ply", head + "element vertex 4294967296\n")),
              HasSubstr("c.ply:3: bad element count '4294967296' (expected an integer in [0, "
                        "4294967295])"));
  // A count of 4e9 faces in a few bytes fails without reserving for it.
  std::string tall =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\n"
      "property double y\nproperty double z\nelement face 4000000000\n"
      "property list uchar int vertex_indices\nend_header\n";
  tall.append(72, '\0');
  tall.append("\x03\0\0\0\0\x01\0\0\0\x02\0\0\0", 13);
  EXPECT_THAT(ErrorOf(Write("tall.ply", tall)),
              HasSubstr("binary data too short for 4000000000 'face' records"));
}

TEST(Primitives, AreasOfThePlanningPrimitives) {
  EXPECT_NEAR(AnalyzeMesh(MakeQuadPatch({0, 0, 0}, {3, 0, 0}, {0, 2, 0}, 5, 4)).area_mm2, 6, 1e-12);
  // Lower half sphere of R 15: area 2 pi R^2, to the tessellation's chord error.
  EXPECT_NEAR(AnalyzeMesh(MakeSphereCap({0, 0, 0}, 15, M_PI / 2, 64, 256)).area_mm2, 2 * M_PI * 225,
              2.0);
  EXPECT_NEAR(AnalyzeMesh(MakeIcosphere({0, 0, 0}, 10, 5)).area_mm2, 4 * M_PI * 100, 1.0);
  EXPECT_NEAR(AnalyzeMesh(MakeCylinder({0, 0, 0}, 2, 5, 256)).area_mm2, 2 * M_PI * 2 * 5, 0.05);
  const MeshStats pocket = AnalyzeMesh(MakeBox({-15, -15, -15}, {15, 15, 0}, 3, true));
  EXPECT_NEAR(pocket.area_mm2, 900 + 4 * 450, 1e-9);
  EXPECT_EQ(pocket.boundary_edges, 4u * 3u);  // The open top's rim.
  EXPECT_THROW(MakeQuadPatch({0, 0, 0}, {1, 0, 0}, {2, 0, 0}), Error);
}

}  // namespace
}  // namespace atc::geometry
