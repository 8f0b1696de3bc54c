// Runs the built `atc eval volume` on generated scan meshes of the shipped
// cuboid pocket: the JSON contract against closed-form volumes (a floor
// partly 0.2 mm too deep, partly 0.1 mm high, over a known area), outliers
// excluded and reported, the atomic --out file, registration by fiducials
// and by ICP, metres, and the errors that name their file, line or option.
#include <cmath>
#include <filesystem>
#include <numbers>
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

// A scan of the whole pocket, in K: the floor over [-12, 12]^2 (1 mm cells)
// with a 0.2 mm deep dent at |x|, |y| <= 4 and the rest raised by delta, and
// the four walls over 24 x 10 mm (3 mm clear of every crease and of the open
// top). delta makes the floor vertices' mean deviation zero and the layout is
// symmetric in x and y, so the point-to-plane gradient at the identity
// (sum of d_i and of its moments) is zero: the plan pose is ICP's optimum.
struct PocketScan {
  geometry::TriangleMesh mesh;
  double delta{0};
  double rms_mm{0};  // RMS of the vertices' distances to the plan at the plan pose.
};
PocketScan MakePocketScan() {
  PocketScan s;
  int in = 0, out = 0;
  for (int i = -12; i <= 12; ++i) {
    for (int j = -12; j <= 12; ++j) (std::abs(i) <= 4 && std::abs(j) <= 4 ? in : out) += 1;
  }
  s.delta = 0.2 * in / out;
  const double delta = s.delta;
  s.mesh = geometry::MakeHeightField(-12, 12, -12, 12, 24, [delta](double x, double y) {
    return std::abs(x) <= 4 + 1e-9 && std::abs(y) <= 4 + 1e-9 ? -15.2 : -15.0 + delta;
  });
  for (int w = 0; w < 4; ++w) {
    // (u, v) over [-12, 12] x [-13, -3] onto the wall x = 15 turned by w quarter turns.
    geometry::TriangleMesh wall =
        geometry::MakeHeightField(-12, 12, -13, -3, 12, [](double, double) { return 0.0; });
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(w * std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).matrix();
    for (auto& v : wall.vertices) v = R * Eigen::Vector3d(15.0, v.x(), v.y());
    s.mesh.Append(wall);
  }
  const auto n = static_cast<double>(s.mesh.vertices.size());
  s.rms_mm = std::sqrt((in * 0.2 * 0.2 + out * delta * delta) / n);
  return s;
}

TEST_F(EvalVolumeCliTest, IcpRecoversTheVolumesOfADisplacedScan) {
  const PocketScan pocket = MakePocketScan();
  geometry::SaveMesh(pocket.mesh, P("pocket.ply"));
  // The same scan moved by 1 degree about a skew axis and 0.5 mm.
  const geometry::RigidTransform X_SK(
      Eigen::AngleAxisd(std::numbers::pi / 180, Eigen::Vector3d(1, 2, 3).normalized())
          .toRotationMatrix(),
      Eigen::Vector3d(0.3, -0.24, 0.32));
  geometry::TriangleMesh moved = pocket.mesh;
  moved.Transform(X_SK);
  geometry::SaveMesh(moved, P("moved.ply"));
  const auto run = [&](const std::string& args) {
    const RunResult r = Run(std::string("eval volume ") + kNominal + " " + args + " --json");
    EXPECT_EQ(r.code, 0) << args << "\n" << r.err;
    return r.code == 0 ? json::parse(r.out) : json::object();
  };
  const json ref = run(P("pocket.ply"));
  const json icp = run(P("moved.ply") + " --icp");
  const json raw = run(P("moved.ply"));
  ASSERT_FALSE(ref.empty() || icp.empty() || raw.empty());
  EXPECT_EQ(ref["registration"]["method"], "none");
  EXPECT_TRUE(ref["registration"]["icp_rms_mm"].is_null());
  // ICP stops after an update that moves every vertex by less than 1e-7 mm;
  // on planes with the right faces matched that Gauss-Newton update errs only
  // to second order in the rotation it makes, so the pose is the optimum to
  // the rounding of the coordinates (~1e-14 mm), which over the ~1500 mm^2 of
  // scan is ~1e-11 mm^3 (measured: 1e-12). 1e-8 mm^3 and 1e-10 on X_KS leave
  // a wide margin, yet a pose off by the stopping rule's 1e-7 mm (1e-4 mm^3)
  // fails.
  for (const char* f : {"overcut_volume_mm3", "undercut_volume_mm3"}) {
    SCOPED_TRACE(f);
    EXPECT_GT(ref[f].get<double>(), 10.0);
    EXPECT_NEAR(icp[f].get<double>(), ref[f].get<double>(), 1e-8);
    // Without ICP the 0.5 mm shift changes each volume by tens of mm^3 (86 and 273).
    EXPECT_GT(std::abs(raw[f].get<double>() - ref[f].get<double>()), 5.0);
  }
  EXPECT_NEAR(icp["projected_area_mm2"].get<double>(), ref["projected_area_mm2"].get<double>(),
              1e-8);
  const json& reg = icp["registration"];
  EXPECT_EQ(reg["method"], "icp");
  EXPECT_TRUE(reg["fre_mm"].is_null());
  EXPECT_EQ(reg["icp_converged"], true);
  EXPECT_GT(reg["icp_iterations"].get<int>(), 1);
  EXPECT_EQ(reg["icp_points"].get<std::size_t>(), pocket.mesh.vertices.size());
  EXPECT_NEAR(reg["icp_rms_mm"].get<double>(), pocket.rms_mm, 1e-12);
  // X_KS is the inverse motion.
  const Eigen::Matrix4d X = X_SK.inverse().matrix();
  for (int i = 0; i < 16; ++i) {
    EXPECT_NEAR(reg["X_KS"][static_cast<std::size_t>(i)].get<double>(), X(i / 4, i % 4), 1e-10)
        << i;
  }
  // The text names the ICP RMS.
  const RunResult t = Run(std::string("eval volume ") + kNominal + " " + P("moved.ply") + " --icp");
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_THAT(t.out, HasSubstr("registration icp, ICP RMS "));
}

TEST_F(EvalVolumeCliTest, IcpAfterFiducialsAndIcpThatCannotFixThePoseIsAnError) {
  // Fiducials 0.3 mm off along x leave the scan shifted; ICP takes it back.
  const PocketScan pocket = MakePocketScan();
  geometry::SaveMesh(pocket.mesh, P("pocket.ply"));
  geometry::TriangleMesh in_s = pocket.mesh;
  in_s.Transform(kX_KS.inverse());
  geometry::SaveMesh(in_s, P("pocket_s.ply"));
  const std::vector<Eigen::Vector3d> k{{-25, -25, 0}, {25, -25, 0}, {25, 25, 0}, {-25, 25, 0}};
  std::vector<Eigen::Vector3d> s, k_off;
  for (const auto& p : k) {
    s.push_back(kX_KS.inverse() * p);
    k_off.push_back(p + Eigen::Vector3d(0.3, 0, 0));
  }
  WriteFileAtomically(P("plan.csv"), FiducialCsv(k_off));
  WriteFileAtomically(P("scan.csv"), FiducialCsv(s));
  const std::string fid = " --fiducials " + P("plan.csv") + ":" + P("scan.csv");
  const RunResult ref =
      Run(std::string("eval volume ") + kNominal + " " + P("pocket.ply") + " --json");
  const RunResult r =
      Run(std::string("eval volume ") + kNominal + " " + P("pocket_s.ply") + fid + " --icp --json");
  ASSERT_EQ(ref.code, 0) << ref.err;
  ASSERT_EQ(r.code, 0) << r.err;
  const json a = json::parse(ref.out), b = json::parse(r.out);
  // Tolerances as in IcpRecoversTheVolumesOfADisplacedScan.
  EXPECT_EQ(b["registration"]["method"], "fiducials+icp");
  EXPECT_LT(b["registration"]["fre_mm"].get<double>(), 1e-9);  // A pure shift fits exactly.
  EXPECT_EQ(b["registration"]["fiducials"]["n"], 4);
  EXPECT_NEAR(b["overcut_volume_mm3"].get<double>(), a["overcut_volume_mm3"].get<double>(), 1e-8);
  EXPECT_NEAR(b["undercut_volume_mm3"].get<double>(), a["undercut_volume_mm3"].get<double>(), 1e-8);
  const Eigen::Matrix4d X = kX_KS.matrix();
  for (int i = 0; i < 16; ++i) {
    EXPECT_NEAR(b["registration"]["X_KS"][static_cast<std::size_t>(i)].get<double>(),
                X(i / 4, i % 4), 1e-10)
        << i;
  }
  // A floor alone leaves x, y and the turn about z free: not converged, an
  // error naming the scan, exit 1.
  const std::string floor = WriteScan("floor.ply", {});
  ExpectError(std::string(kNominal) + " " + floor + " --icp",
              {floor + ": ICP is ill-conditioned", "six degrees of freedom"});
  // Units are checked before ICP: a metre scan read as mm is named as such.
  const std::string metres = WriteScan("metres.ply", {}, 0.001);
  ExpectError(std::string(kNominal) + " " + metres + " --icp", {metres, "units off by 1000"});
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
