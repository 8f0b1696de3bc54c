// Runs the built `atc` binary (ATC_BINARY) in the source root.
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "atc/common/file_io.h"
#include "atc/geometry/triangle_mesh.h"

#include "synthetic_results.h"
#include "utils/cli_runner.h"

namespace atc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

using Result = ::atc::testing::CliResult;

// Runs atc with `args`; `env` replaces the environment when non-empty.
Result Atc(const std::vector<std::string>& args, const std::vector<std::string>& env = {}) {
  return ::atc::testing::RunProgram(ATC_BINARY, args, env);
}

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTempDir("atc-cli-test"); }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(CliTest, MeshCheckPrintsTopologyAndSize) {
  const Result r = Atc({"mesh", "check", "datasets/geometries/cuboid_pocket/constraint.stl"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("triangles:          628"));
  EXPECT_THAT(r.out, HasSubstr("components:         1"));
  EXPECT_THAT(r.out, HasSubstr("open edges:         48"));
  EXPECT_THAT(r.out, HasSubstr("non-manifold edges: 0"));
  EXPECT_THAT(r.out, HasSubstr("bbox min:           -30 -30 -15 mm"));
  EXPECT_THAT(r.out, HasSubstr("area:               5400 mm^2"));
}

TEST_F(CliTest, MeshCheckJsonAgreesWithAnalyzeMesh) {
  // A mesh with a degenerate face, a non-manifold edge and two components.
  WriteFileAtomically(dir_ / "odd.obj",
                      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 2 0 0\n"
                      "v 5 5 5\nv 6 5 5\nv 5 6 5\n"
                      "f 1 2 3\nf 1 2 4\nf 1 2 5\nf 1 2 6\nf 7 8 9\n");
  const Result r = Atc({"mesh", "check", "--json", (dir_ / "odd.obj").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  // An array whatever the number of files (was an object for one file).
  const auto all = nlohmann::json::parse(r.out);
  ASSERT_TRUE(all.is_array());
  ASSERT_EQ(all.size(), 1u);
  const auto j = all[0];
  EXPECT_EQ(j["triangles"], 5);
  EXPECT_EQ(j["degenerate_faces"], 1);    // 1 2 6 is collinear.
  EXPECT_EQ(j["non_manifold_edges"], 1);  // Edge 1-2 is used four times.
  EXPECT_EQ(j["components"], 2);
  EXPECT_EQ(j["bbox_max_mm"][0], 6.0);
  for (const char* mesh : {"datasets/geometries/half_sphere/cad.ply",
                           "datasets/geometries/femoral_neck_osteotomy/constraint.stl"}) {
    const Result m = Atc({"mesh", "check", mesh, "--json"});
    ASSERT_EQ(m.code, 0) << m.err;
    const auto k = nlohmann::json::parse(m.out)[0];
    const auto s = geometry::AnalyzeMesh(geometry::LoadMesh(mesh).mesh);
    EXPECT_EQ(k["triangles"], s.triangles);
    EXPECT_EQ(k["vertices"], s.vertices);
    EXPECT_EQ(k["components"], s.components);
    EXPECT_EQ(k["open_edges"], s.boundary_edges);
    EXPECT_NEAR(k["area_mm2"].get<double>(), s.area_mm2, 1e-9 * s.area_mm2);
    // The shipped meshes are clean: loading changes nothing.
    EXPECT_EQ(k["vertices_welded"], 0);
    EXPECT_EQ(k["needles_collapsed"], 0);
    EXPECT_EQ(k["degenerate_collapsed"], 0);
    EXPECT_EQ(k["segments_kept"], 0);
  }
}

TEST_F(CliTest, MeshCheckReportsWeldedVerticesAndCollapsedNeedles) {
  // Vertex 5 is vertex 3 written 1e-15 mm off; face 2 is a needle whose
  // corner 4 lies 1e-12 mm off the edge 1-2 of face 1 (its other two edges
  // are open: they stay as segments).
  WriteFileAtomically(dir_ / "cad.obj",
                      "v 0 0 0\nv 10 0 0\nv 0 10 0\nv 5 -1e-12 0\nv 1e-15 10 0\nv 10 10 0\n"
                      "f 1 2 3\nf 1 4 2\nf 2 6 5\n");
  const Result text = Atc({"mesh", "check", (dir_ / "cad.obj").string()});
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_THAT(text.out, HasSubstr("welded:             1 vertices within 1.78e-14 mm (double "
                                  "coordinates), farthest 1e-15 mm"));
  EXPECT_THAT(text.out, HasSubstr("collapsed:          1 needles, 0 degenerate faces to their "
                                  "edges; 2 edges kept as segments"));
  const Result json = Atc({"mesh", "check", "--json", (dir_ / "cad.obj").string()});
  ASSERT_EQ(json.code, 0) << json.err;
  const auto j = nlohmann::json::parse(json.out)[0];
  EXPECT_EQ(j["float32_input"], false);
  EXPECT_EQ(j["vertices_welded"], 1);
  EXPECT_EQ(j["needles_collapsed"], 1);
  EXPECT_EQ(j["degenerate_collapsed"], 0);
  EXPECT_EQ(j["segments_kept"], 2);
  EXPECT_EQ(j["triangles"], 3);  // The file as written.
}

TEST_F(CliTest, MeshCheckExitCodes) {
  EXPECT_EQ(Atc({"mesh", "check"}).code, 2);
  EXPECT_EQ(Atc({"mesh"}).code, 2);
  EXPECT_EQ(Atc({"mesh", "check", "a.stl", "--bogus"}).code, 2);
  const Result missing = Atc({"mesh", "check", (dir_ / "absent.stl").string()});
  EXPECT_EQ(missing.code, 1);
  EXPECT_THAT(missing.err, HasSubstr("absent.stl: no such file"));
  WriteFileAtomically(dir_ / "bad.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n");
  EXPECT_EQ(Atc({"mesh", "check", (dir_ / "bad.off").string()}).code, 1);
}

// The committed geometries are what their plans produce.
TEST_F(CliTest, PlanReproducesTheCommittedGeometries) {
  for (const std::string name : {"cuboid_pocket", "half_sphere", "femoral_neck_osteotomy"}) {
    const fs::path out = dir_ / name;
    const Result r = Atc({"plan", "datasets/plans/" + name + ".json", "--out", out.string()});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("wrote " + (out / "README.md").string()));
    const fs::path committed = fs::path("datasets/geometries") / name;
    EXPECT_EQ(ReadFileToString(out / "README.md"), ReadFileToString(committed / "README.md"))
        << name << ": regenerate datasets/geometries (datasets/README.md)";
    for (const char* file : {"constraint.ply", "cad.ply", "constraint.stl", "cad.stl"}) {
      const auto a = geometry::LoadMesh(out / file).mesh;
      const auto b = geometry::LoadMesh(committed / file).mesh;
      ASSERT_EQ(a.vertices.size(), b.vertices.size()) << name << "/" << file;
      ASSERT_EQ(a.faces, b.faces) << name << "/" << file;
      for (std::size_t i = 0; i < a.vertices.size(); ++i) {
        ASSERT_LE((a.vertices[i] - b.vertices[i]).cwiseAbs().maxCoeff(), 1e-6)
            << name << "/" << file << " vertex " << i;
      }
    }
  }
}

TEST_F(CliTest, PlanErrorsAndExitCodes) {
  EXPECT_EQ(Atc({"plan"}).code, 2);
  EXPECT_EQ(Atc({"plan", "datasets/plans/cuboid_pocket.json"}).code, 2);  // No --out.
  const Result missing = Atc({"plan", (dir_ / "absent.json").string(), "--out", dir_.string()});
  EXPECT_EQ(missing.code, 1);
  EXPECT_THAT(missing.err, HasSubstr("absent.json"));
  WriteFileAtomically(dir_ / "bad.json", R"({"name": "b", "title": "B", "frame": "F",
    "protected": "P", "meshes": {"constraint": "c"}, "primitives": [
      {"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1]},
      {"type": "sphere", "centre_mm": [0, 0, 0], "radius_mm": "big"}]})");
  const Result bad = Atc({"plan", (dir_ / "bad.json").string(), "--out", (dir_ / "o").string()});
  EXPECT_EQ(bad.code, 1);
  EXPECT_THAT(
      bad.err,
      HasSubstr("bad.json: field 'primitives[1].radius_mm': expected a number > 0, got 'big'"));
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

// A fitted plane: its points file is found beside the plan (not in the
// working directory), and its residuals are printed and tabulated.
TEST_F(CliTest, PlanPrintsEachFit) {
  WriteFileAtomically(dir_ / "pts" / "top.csv",
                      "x_mm,y_mm,z_mm\n0,0,2.1\n10,0,1.9\n0,10,1.9\n10,10,2.1\n");
  WriteFileAtomically(dir_ / "fit.json", R"({"name": "f", "title": "F", "frame": "F",
    "protected": "P", "meshes": {"constraint": "c"}, "primitives": [
      {"type": "plane", "name": "top", "fit": {"points_csv": "pts/top.csv"}, "normal": "+z",
       "size_mm": [10, 10]}]})");
  const Result r = Atc({"plan", (dir_ / "fit.json").string(), "--out", (dir_ / "o").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("fit plane 'top', `pts/top.csv`, 4, 0.100, 0.100, centroid 5.000, "
                               "5.000, 2.000, normal 0.000000, 0.000000, 1.000000"));
  EXPECT_THAT(ReadFileToString(dir_ / "o" / "README.md"),
              HasSubstr("| plane 'top' | `pts/top.csv` | 4 | 0.100 | 0.100 |"));
}

// The shipped example of relations and a weighted fit: each fit's line says
// what constrained it and whether the pointer's accuracy weighted it.
TEST_F(CliTest, PlanPrintsTheRelationsAndWeightsOfEachFit) {
  const Result r =
      Atc({"plan", "datasets/plans/examples/pointer_cut.json", "--out", (dir_ / "o").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("fit plane 'top', `pointer_cut/top.csv`, 16, "));
  EXPECT_THAT(r.out, HasSubstr(" (weighted by accuracy_mm)\n"));
  EXPECT_THAT(r.out, HasSubstr("(constrained parallel to plane 'top')\n"));
  EXPECT_THAT(r.out, HasSubstr("fit plane 'wall', `pointer_cut/wall.csv`, 10, "));
  EXPECT_THAT(r.out,
              HasSubstr("(constrained perpendicular to plane 'top', through point 'entry')"));
  EXPECT_THAT(ReadFileToString(dir_ / "o" / "README.md"),
              HasSubstr("| line 'edge' | `pointer_cut/edge.csv` | 6 |"));
}

// The shipped recorded-surface example: the surface's line, and plan.html,
// one self-contained page (nothing loaded from the network) with every
// mesh's triangles and every fit's points as its data.
TEST_F(CliTest, PlanWritesTheRecordedSurfaceAndASelfContainedView) {
  const fs::path out = dir_ / "o";
  const Result r =
      Atc({"plan", "datasets/plans/examples/recorded_head.json", "--out", out.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("fit surface 'head_surface', `recorded_head/head.csv`, 300, "));
  EXPECT_THAT(r.out, HasSubstr(" triangles, area "));
  EXPECT_THAT(r.out, HasSubstr("wrote " + (out / "plan.html").string() + "\n"));
  const std::string html = ReadFileToString(out / "plan.html");
  EXPECT_THAT(html, ::testing::Not(HasSubstr("http://")));
  EXPECT_THAT(html, ::testing::Not(HasSubstr("https://")));
  EXPECT_THAT(html, HasSubstr("<meta http-equiv=\"Content-Security-Policy\" content=\"default-src "
                              "'none';"));
  const std::string open = "<script type=\"application/json\" id=\"atc-plan\">";
  const auto at = html.find(open);
  ASSERT_NE(at, std::string::npos);
  const auto data = nlohmann::json::parse(
      html.substr(at + open.size(), html.find("</script>", at) - at - open.size()));
  ASSERT_EQ(data["meshes"].size(), 2u);
  for (const auto& m : data["meshes"]) {
    const auto mesh = geometry::LoadMesh(out / (m["name"].get<std::string>() + ".ply")).mesh;
    // Per triangle 3 corners of 6 float32, base64 (4 characters per 3 bytes).
    const std::size_t bytes = mesh.faces.size() * 3 * 6 * 4;
    EXPECT_EQ(m["triangles"].get<std::string>().size(), 4 * ((bytes + 2) / 3)) << m["name"];
  }
  ASSERT_EQ(data["fits"].size(), 2u);
  EXPECT_EQ(data["fits"][0]["label"], "surface 'head_surface'");
  EXPECT_EQ(data["fits"][0]["points"].get<std::string>().size(), 4 * ((300 * 12 + 2) / 3));
}

TEST_F(CliTest, ReportWritesTheReport) {
  testing::WriteSyntheticRun(dir_, {.seed = 31});
  const Result r = Atc({"report", dir_.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("0 warnings"));
  for (const char* f :
       {"report.html", "tables.md", "tables.csv", "tables.tex", "figures/fig12_cuboid_boxplot.svg",
        "figures/fig13_half_sphere_boxplot.png", "figures/fig11_cuboid_deviation_maps.pdf"}) {
    EXPECT_TRUE(fs::is_regular_file(dir_ / f)) << f;
  }
}

TEST_F(CliTest, ReportWarnsAboutMissingFilesButSucceeds) {
  const auto trials = testing::WriteSyntheticRun(
      dir_, {.seed = 32, .geometries = {"cuboid"}, .trials = 1, .declare_missing_files = true});
  fs::remove(dir_ / trials[0].deviation_map_csv);
  const Result r = Atc({"report", dir_.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("atc: warning: cuboid trial 1 PCM: deviation_map_csv"));
  EXPECT_THAT(r.err, HasSubstr("absent_mesh.ply' does not exist"));
}

TEST_F(CliTest, ReportErrorsAndExitCodes) {
  EXPECT_EQ(Atc({"report"}).code, 2);
  EXPECT_EQ(Atc({"report", dir_.string(), "--no-such-flag"}).code, 2);
  const Result empty = Atc({"report", dir_.string()});
  EXPECT_EQ(empty.code, 1);
  EXPECT_THAT(empty.err, HasSubstr("results.json: no such file"));

  testing::WriteSyntheticRun(dir_, {.seed = 33, .geometries = {"cuboid"}, .trials = 1});
  auto doc = nlohmann::json::parse(ReadFileToString(dir_ / "results.json"));
  doc["trials"][0]["mode"] = "FAST";
  WriteFileAtomically(dir_ / "bad" / "results.json", doc.dump());
  const Result bad = Atc({"report", (dir_ / "bad").string()});
  EXPECT_EQ(bad.code, 1);
  EXPECT_THAT(
      bad.err,
      HasSubstr(
          "results.json: field 'trials[0].mode': expected one of: PCM, EM, SM, SAM, got 'FAST'"));

  // No gnuplot on PATH: a clear error naming the Debian package, nothing written.
  const Result no_gnuplot = Atc({"report", dir_.string()}, {"PATH=/nonexistent"});
  EXPECT_EQ(no_gnuplot.code, 1);
  EXPECT_THAT(no_gnuplot.err, HasSubstr("gnuplot not found on PATH"));
  EXPECT_THAT(no_gnuplot.err, HasSubstr("gnuplot-nox"));
  EXPECT_FALSE(fs::exists(dir_ / "report.html"));
}

// A closed tetrahedron, outward normals; `flip` reverses the winding of face 2.
std::string Tetrahedron(double scale, bool flip) {
  const std::string v = "v 0 0 0\nv " + std::to_string(scale) + " 0 0\nv 0 " +
                        std::to_string(scale) + " 0\nv 0 0 " + std::to_string(scale) + "\n";
  return v + "f 1 3 2\nf 1 2 4\n" + (flip ? "f 2 4 3\n" : "f 2 3 4\n") + "f 1 4 3\n";
}

TEST_F(CliTest, MeshCheckFindsAReversedTriangle) {
  WriteFileAtomically(dir_ / "good.obj", Tetrahedron(10, false));
  WriteFileAtomically(dir_ / "flipped.obj", Tetrahedron(10, true));
  const Result good = Atc({"mesh", "check", "--strict", (dir_ / "good.obj").string()});
  ASSERT_EQ(good.code, 0) << good.err;
  EXPECT_THAT(good.out, HasSubstr("orientation:        consistent"));
  EXPECT_THAT(good.out, HasSubstr("open edges:         0"));
  const Result flipped = Atc({"mesh", "check", (dir_ / "flipped.obj").string()});
  ASSERT_EQ(flipped.code, 0) << flipped.err;  // Reported; only --strict refuses it.
  EXPECT_THAT(flipped.out,
              HasSubstr("orientation:        1 triangles reversed against their neighbours "
                        "(0-based: 2), 3 inconsistent edges"));
  const Result strict =
      Atc({"mesh", "check", "--strict", "--json", (dir_ / "flipped.obj").string()});
  EXPECT_EQ(strict.code, 1);
  EXPECT_THAT(strict.err, HasSubstr("flipped.obj: --strict: 1 triangles reversed"));
  const auto j = nlohmann::json::parse(strict.out);
  EXPECT_EQ(j[0]["reversed_triangles"], nlohmann::json::array({2}));
  EXPECT_EQ(j[0]["inconsistent_edges"], 3);
}

TEST_F(CliTest, MeshCheckTakesSeveralFilesAndStrictRefusesDefects) {
  WriteFileAtomically(dir_ / "good.obj", Tetrahedron(10, false));
  // Degenerate face and a non-manifold edge (as in MeshCheckJsonAgreesWithAnalyzeMesh).
  WriteFileAtomically(dir_ / "odd.obj",
                      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 2 0 0\n"
                      "f 1 2 3\nf 1 2 4\nf 1 2 5\nf 1 2 6\n");
  const std::string good = (dir_ / "good.obj").string(), odd = (dir_ / "odd.obj").string();
  const std::string absent = (dir_ / "absent.stl").string();
  const Result both = Atc({"mesh", "check", good, odd});
  ASSERT_EQ(both.code, 0) << both.err;
  EXPECT_THAT(both.out, HasSubstr("file:               " + good));
  EXPECT_THAT(both.out, HasSubstr("file:               " + odd));
  const Result strict = Atc({"mesh", "check", "--strict", good, odd, absent});
  EXPECT_EQ(strict.code, 1);
  EXPECT_THAT(strict.err, HasSubstr("odd.obj: --strict: 1 degenerate faces, 1 non-manifold edges"));
  EXPECT_THAT(strict.err, HasSubstr("absent.stl: no such file"));
  EXPECT_THAT(strict.err, HasSubstr("2 of 3 meshes failed"));
  EXPECT_THAT(strict.out, HasSubstr("file:               " + good));
}

TEST_F(CliTest, MeshCheckSaysWhenAMeshIsInMetres) {
  WriteFileAtomically(dir_ / "metres.obj", Tetrahedron(0.03, false));
  const Result r = Atc({"mesh", "check", (dir_ / "metres.obj").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("metres.obj: the mesh spans only 0.03 mm; it is likely in metres"));
  WriteFileAtomically(dir_ / "mm.obj", Tetrahedron(30, false));
  EXPECT_THAT(Atc({"mesh", "check", (dir_ / "mm.obj").string()}).err, Not(HasSubstr("metres")));
}

}  // namespace
}  // namespace atc
