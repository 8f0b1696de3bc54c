// Runs the built `atc eval volume` on generated scan meshes of the shipped
// cuboid pocket: the JSON contract against closed-form volumes (a floor
// partly 0.2 mm too deep, partly 0.1 mm high, over a known area), outliers
// excluded and reported, the atomic --out file, registration by fiducials,
// metres, and the errors that name their file, line or option.
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"
#include "atc/geometry/primitives.h"
#include "atc/geometry/rigid_transform.h"
#include "atc/geometry/triangle_mesh.h"

#include "utils/cli_runner.h"

namespace atc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;

const char* kNominal = "datasets/geometries/cuboid_pocket/cad.ply";

using RunResult = ::atc::testing::CliResult;

const geometry::RigidTransform kX_KS(
    Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0.2).normalized()).toRotationMatrix(),
    Eigen::Vector3d(-80, 40, 210));

class EvalVolumeCliTest : public ::atc::testing::CliScratchTest {
 protected:
  EvalVolumeCliTest() : CliScratchTest("atc_eval_volume_cli", ATC_BINARY) {}

  // The floor (z = -15) scanned over [-12, 12] x [-10, 10] in 1 mm cells,
  // 0.2 mm too deep at x < 0 and 0.1 mm high at x >= 0, mapped by X_SK and scaled.
  std::string WriteScan(const std::string& name, const geometry::RigidTransform& X_SK,
                        double scale = 1.0) {
    geometry::TriangleMesh m = geometry::MakeHeightField(
        -12, 12, -10, 10, 24, [](double x, double) { return x < 0 ? -15.2 : -14.9; });
    m.Transform(X_SK);
    for (auto& v : m.vertices) v *= scale;
    geometry::SaveMesh(m, P(name));
    return P(name);
  }
  // A fiducial CSV (x_mm,y_mm,z_mm) with round-trip precision.
  static std::string FiducialCsv(const std::vector<Eigen::Vector3d>& p) {
    std::ostringstream o;
    o.precision(17);
    o << "x_mm,y_mm,z_mm\n";
    for (const auto& q : p) o << q.x() << "," << q.y() << "," << q.z() << "\n";
    return o.str();
  }
  // The command's exit code and stderr, expecting exit 1 and every `needle`.
  void ExpectError(const std::string& args, const std::vector<std::string>& needles) {
    const RunResult r = Run("eval volume " + args);
    EXPECT_EQ(r.code, 1) << args << "\n" << r.out;
    for (const auto& n : needles) EXPECT_THAT(r.err, HasSubstr(n)) << args;
  }
};

TEST_F(EvalVolumeCliTest, FloorTooDeepGivesAreaTimesDepthInTheJson) {
  const std::string scan = WriteScan("scan.ply", {});
  const RunResult r = Run(std::string("eval volume ") + kNominal + " " + scan + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  // Vertices at whole mm: 11 x 20 mm at 0.2 mm deep, 12 x 20 mm at 0.1 mm
  // high, and the cells on x in [-1, 0] ramp from -0.2 to +0.1 mm (zero at
  // x = -1/3): 20 x (2/3) x 0.2 / 2 overcut and 20 x (1/3) x 0.1 / 2 undercut.
  EXPECT_NEAR(j["overcut_volume_mm3"].get<double>(), 220 * 0.2 + 4.0 / 3.0, 1e-6);
  EXPECT_NEAR(j["undercut_volume_mm3"].get<double>(), 240 * 0.1 + 1.0 / 3.0, 1e-6);
  EXPECT_NEAR(j["projected_area_mm2"].get<double>(), 480.0, 1e-6);
  EXPECT_GE(j["area_mm2"].get<double>(), 480.0);
  EXPECT_EQ(j["excluded"]["triangles"], 0);
  EXPECT_EQ(j["registration"]["method"], "none");
  EXPECT_EQ(j["scan"], scan);
  EXPECT_THAT(j["conventions"].get<std::string>(), HasSubstr("overcut = material removed"));
}

TEST_F(EvalVolumeCliTest, FiducialsRegisterAScanInItsOwnFrameAndMetresAreScaled) {
  const std::string scan = WriteScan("scan_m.stl", kX_KS.inverse(), 0.001);
  const std::vector<Eigen::Vector3d> k{{-25, -25, 0}, {25, -25, 0}, {25, 25, 0}, {-25, 25, 0}};
  std::vector<Eigen::Vector3d> s;
  for (const auto& p : k) s.push_back(kX_KS.inverse() * p);
  const std::string a = FiducialCsv(k), b = FiducialCsv(s);
  WriteFileAtomically(P("plan.csv"), a);
  WriteFileAtomically(P("scan.csv"), b);
  const RunResult r = Run(std::string("eval volume ") + kNominal + " " + scan + " --unit m" +
                          " --fiducials " + P("plan.csv") + ":" + P("scan.csv") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  // The STL stores float32 metres: half an ulp at 0.23 m is 7.5e-6 mm, at
  // most 6e-3 mm^3 over 480 mm^2 even if every rounding had one sign.
  EXPECT_NEAR(j["overcut_volume_mm3"].get<double>(), 220 * 0.2 + 4.0 / 3.0, 0.01);
  EXPECT_NEAR(j["undercut_volume_mm3"].get<double>(), 240 * 0.1 + 1.0 / 3.0, 0.01);
  EXPECT_EQ(j["registration"]["method"], "fiducials");
  EXPECT_LT(j["registration"]["fre_mm"].get<double>(), 1e-9);
  EXPECT_EQ(j["registration"]["fiducials"]["n"], 4);
  // The fiducials are exact (17 digits): X_KS is the pose the scan was moved by.
  const Eigen::Matrix4d X = kX_KS.matrix();
  for (int i = 0; i < 16; ++i) {
    EXPECT_NEAR(j["registration"]["X_KS"][static_cast<std::size_t>(i)].get<double>(),
                X(i / 4, i % 4), 1e-9)
        << i;
  }
}

TEST_F(EvalVolumeCliTest, OutWritesTheJsonAtomicallyAndTextNamesTheVolumes) {
  const std::string scan = WriteScan("scan.ply", {});
  const fs::path out = dir_ / "out";
  const RunResult j =
      Run(std::string("eval volume ") + kNominal + " " + scan + " --json --out " + out.string());
  ASSERT_EQ(j.code, 0) << j.err;
  EXPECT_EQ(json::parse(ReadFileToString(out / "volume.json")), json::parse(j.out));
  // Only the renamed file is left: no temporary beside it.
  EXPECT_EQ(std::distance(fs::directory_iterator(out), fs::directory_iterator{}), 1);
  const RunResult t = Run(std::string("eval volume ") + kNominal + " " + scan);
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_THAT(t.out, HasSubstr(scan + ": overcut 45.3333 mm^3, undercut 24.3333 mm^3 over"));
  EXPECT_THAT(t.out, HasSubstr("(480.000 mm^2 projected on the plan"));
  EXPECT_THAT(t.out, HasSubstr("excluded 0 triangles"));
  EXPECT_THAT(t.out, HasSubstr("registration none"));
}

TEST_F(EvalVolumeCliTest, TrianglesFarFromThePlanAreExcludedAndReported) {
  // The floor scan plus a 4 x 4 mm plate 6 mm above the floor (a chip, the
  // fixture): its 2 x 4 x 4 triangles are outliers, counted and left out.
  geometry::TriangleMesh m = geometry::MakeHeightField(
      -12, 12, -10, 10, 24, [](double x, double) { return x < 0 ? -15.2 : -14.9; });
  const geometry::TriangleMesh plate =
      geometry::MakeHeightField(-2, 2, -2, 2, 4, [](double, double) { return -9.0; });
  const auto base = static_cast<int>(m.vertices.size());
  m.vertices.insert(m.vertices.end(), plate.vertices.begin(), plate.vertices.end());
  for (auto f : plate.faces) {
    for (auto& i : f) i += base;
    m.faces.push_back(f);
  }
  geometry::SaveMesh(m, P("chip.ply"));
  const RunResult r = Run(std::string("eval volume ") + kNominal + " " + P("chip.ply") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["excluded"]["triangles"], plate.num_triangles());
  EXPECT_EQ(j["excluded"]["triangles"], 32);
  EXPECT_NEAR(j["excluded"]["area_mm2"].get<double>(), 16.0, 1e-9);
  EXPECT_EQ(j["excluded"]["max_distance_mm"], 2.0);
  EXPECT_EQ(j["triangles"], 2 * 24 * 24 + 32);
  EXPECT_NEAR(j["overcut_volume_mm3"].get<double>(), 220 * 0.2 + 4.0 / 3.0, 1e-6);
  EXPECT_NEAR(j["undercut_volume_mm3"].get<double>(), 240 * 0.1 + 1.0 / 3.0, 1e-6);
  // A wider outlier distance takes the plate in: 6 mm over 16 mm^2 more undercut.
  const RunResult w = Run(std::string("eval volume ") + kNominal + " " + P("chip.ply") +
                          " --max-distance-mm 7 --json");
  ASSERT_EQ(w.code, 0) << w.err;
  const json k = json::parse(w.out);
  EXPECT_EQ(k["excluded"]["triangles"], 0);
  EXPECT_NEAR(k["undercut_volume_mm3"].get<double>(), 240 * 0.1 + 1.0 / 3.0 + 6 * 16, 1e-6);
}

TEST_F(EvalVolumeCliTest, AScanInItsOwnFrameNeedsItsFiducials) {
  const std::string scan = WriteScan("scan_s.ply", kX_KS.inverse());
  ExpectError(std::string(kNominal) + " " + scan,
              {scan, "farther than 2 mm", "not registered to the plan"});
  // Too few and collinear fiducials name their files.
  const std::vector<Eigen::Vector3d> line{{0, 0, 0}, {10, 0, 0}, {20, 0, 0}};
  WriteFileAtomically(P("line_k.csv"), FiducialCsv(line));
  WriteFileAtomically(P("line_s.csv"), FiducialCsv(line));
  ExpectError(std::string(kNominal) + " " + scan + " --fiducials " + P("line_k.csv") + ":" +
                  P("line_s.csv"),
              {P("line_k.csv"), "collinear"});
  WriteFileAtomically(P("two.csv"), FiducialCsv({{0, 0, 0}, {10, 0, 0}}));
  ExpectError(
      std::string(kNominal) + " " + scan + " --fiducials " + P("two.csv") + ":" + P("two.csv"),
      {P("two.csv"), "at least 3"});
  // A fiducial file with a bad row names the file and the line.
  WriteFileAtomically(P("bad.csv"), "x_mm,y_mm,z_mm\n0,0,0\n1,2,abc\n3,4,5\n");
  ExpectError(
      std::string(kNominal) + " " + scan + " --fiducials " + P("bad.csv") + ":" + P("line_s.csv"),
      {P("bad.csv") + ":3: field 3 (z_mm)"});
  ExpectError(std::string(kNominal) + " " + scan + " --fiducials " + P("line_k.csv"),
              {"--fiducials", "expected NOMINAL.csv:SCAN.csv"});
}

TEST_F(EvalVolumeCliTest, BadMeshesAreErrorsNamingTheFile) {
  // Metres read as millimetres.
  const std::string metres = WriteScan("metres.ply", {}, 0.001);
  ExpectError(std::string(kNominal) + " " + metres, {metres, "units off by 1000", "--unit"});
  // Non-manifold: three triangles on one edge.
  WriteFileAtomically(P("fin.obj"),
                      "v 0 0 -15\nv 1 0 -15\nv 0 1 -15\nv 0 -1 -15\nv 0 0 -14\n"
                      "f 1 2 3\nf 1 4 2\nf 1 2 5\n");
  ExpectError(std::string(kNominal) + " " + P("fin.obj"), {P("fin.obj"), "non-manifold"});
  // Empty (no faces; only zero-area ones), unreadable, missing, a point
  // cloud instead of a mesh, a NaN corner, a face past the vertices.
  WriteFileAtomically(P("empty.off"), "OFF\n0 0 0\n");
  ExpectError(std::string(kNominal) + " " + P("empty.off"), {P("empty.off"), "empty mesh"});
  WriteFileAtomically(P("flat.off"), "OFF\n3 1 0\n0 0 -15\n1 0 -15\n2 0 -15\n3 0 1 2\n");
  ExpectError(std::string(kNominal) + " " + P("flat.off"), {P("flat.off"), "degenerate"});
  WriteFileAtomically(P("empty.obj"), "# nothing\n");
  ExpectError(std::string(kNominal) + " " + P("empty.obj"), {P("empty.obj"), "cannot read mesh"});
  ExpectError(std::string(kNominal) + " " + P("missing.ply"), {P("missing.ply"), "no such file"});
  WriteFileAtomically(P("cloud.csv"), "x_mm,y_mm,z_mm\n0,0,-15\n");
  ExpectError(std::string(kNominal) + " " + P("cloud.csv"),
              {P("cloud.csv"), "unknown mesh format"});
  WriteFileAtomically(P("nan.off"), "OFF\n3 1 0\n0 0 nan\n1 0 -15\n0 1 -15\n3 0 1 2\n");
  ExpectError(std::string(kNominal) + " " + P("nan.off"), {P("nan.off") + ":3: vertex 0", "NaN"});
  WriteFileAtomically(P("index.off"), "OFF\n3 1 0\n0 0 -15\n1 0 -15\n0 1 -15\n3 0 1 7\n");
  ExpectError(std::string(kNominal) + " " + P("index.off"),
              {P("index.off") + ":6: face 0", "out of range"});
  // The plan itself.
  ExpectError(P("no_plan.ply") + " " + metres, {P("no_plan.ply"), "no such file"});
  // Not registered: every triangle far from the plan.
  const std::string far = WriteScan("far.ply", geometry::RigidTransform::Translation({0, 0, 30}));
  ExpectError(std::string(kNominal) + " " + far, {far, "farther than 2 mm"});
  // Option values out of range are command-line errors (exit 2, as main returns them).
  const RunResult r =
      Run(std::string("eval volume ") + kNominal + " " + far + " --max-distance-mm -1");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("--max-distance-mm"));
}

}  // namespace
}  // namespace atc
