#include "atc/datasets/plan.h"

#include <cmath>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/datasets/planning_primitives.h"

#include "utils/error_of.h"

namespace atc::datasets {
namespace {

using geometry::AnalyzeMesh;
using ::testing::HasSubstr;

// Tests run in the source root (atc_add_tests_in_dir sets WORKING_DIRECTORY).
const PlanMesh& Mesh(const Plan& plan, const std::string& name) {
  for (const auto& m : plan.meshes) {
    if (m.name == name) return m;
  }
  throw std::runtime_error("no mesh " + name);
}

TEST(PlanTest, CuboidPocketIsOneOpenSurfaceWithTheRightArea) {
  const Plan plan = LoadPlan("datasets/plans/cuboid_pocket.json");
  EXPECT_EQ(plan.name, "cuboid_pocket");
  const auto c = AnalyzeMesh(Mesh(plan, "constraint").mesh);
  EXPECT_EQ(c.components, 1u) << "the block top must weld to the pocket rim";
  EXPECT_EQ(c.boundary_edges, 48u);  // Only the plate's outer rim (60 mm in 5 mm edges).
  EXPECT_EQ(c.non_manifold_edges, 0u);
  EXPECT_NEAR(c.area_mm2, 60 * 60 - 30 * 30 + 30 * 30 + 4 * 30 * 15, 1e-9);
  EXPECT_NEAR(c.bbox_min.z(), -15, 1e-12);
  EXPECT_NEAR(c.bbox_max.z(), 0, 1e-12);
  const auto cad = AnalyzeMesh(Mesh(plan, "cad").mesh);
  EXPECT_NEAR(cad.area_mm2, 30 * 30 + 4 * 30 * 15, 1e-9);
  EXPECT_EQ(cad.boundary_edges, 24u);  // The pocket rim.
  // Inward: the floor faces up, into the pocket.
  const auto& m = Mesh(plan, "cad").mesh;
  for (std::size_t i = 0; i < m.num_triangles(); ++i) {
    const auto t = m.triangle(i);
    const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a);
    const Eigen::Vector3d p = (t.a + t.b + t.c) / 3.0;
    EXPECT_LT(n.dot(p - Eigen::Vector3d(0, 0, -7.5)), 0.0);
  }
}

TEST(PlanTest, HalfSphereBowlMeetsTheBlockTop) {
  const Plan plan = LoadPlan("datasets/plans/half_sphere.json");
  const auto c = AnalyzeMesh(Mesh(plan, "constraint").mesh);
  EXPECT_EQ(c.components, 1u);
  EXPECT_EQ(c.boundary_edges, 80u);  // Outer rim, 60 mm in 3 mm edges.
  const auto& cad = Mesh(plan, "cad").mesh;
  for (const auto& v : cad.vertices) {
    EXPECT_NEAR(v.norm(), 15.0, 1e-9);
    EXPECT_LE(v.z(), 1e-12);
  }
  EXPECT_NEAR(AnalyzeMesh(cad).area_mm2, 2 * M_PI * 225, 0.005 * 2 * M_PI * 225);
}

TEST(PlanTest, FemoralNeckSlabIsFreeAndBoundedByTheCutPlanes) {
  const Plan plan = LoadPlan("datasets/plans/femoral_neck_osteotomy.json");
  const auto& constraint = Mesh(plan, "constraint").mesh;
  for (const auto& v : constraint.vertices) {
    EXPECT_FALSE(std::abs(v.x()) < 5 - 1e-9) << "a constraint vertex inside the slab";
  }
  const auto s = AnalyzeMesh(constraint);
  EXPECT_NEAR(s.bbox_min.x(), -35, 1e-9);
  EXPECT_NEAR(s.bbox_max.x(), 52, 1e-9);  // Head pole: 30 + 22.
  EXPECT_EQ(s.components, 4u);            // Two bone pieces, two cut disks.
  // The CAD cut planes are the neck sections at x = -5 and +5.
  const RevolutionProfile profile({{ProfilePiece::Kind::kSphere, 30, 22, 0, 0, 0, 0},
                                   {ProfilePiece::Kind::kCone, 0, 0, -35, 18, 30, 13}},
                                  6.0);
  double max_r_minus = 0, max_r_plus = 0;
  for (const auto& v : Mesh(plan, "cad").mesh.vertices) {
    ASSERT_NEAR(std::abs(v.x()), 5.0, 1e-9);
    const double r = std::hypot(v.y(), v.z());
    (v.x() < 0 ? max_r_minus : max_r_plus) = std::max(v.x() < 0 ? max_r_minus : max_r_plus, r);
  }
  EXPECT_NEAR(max_r_minus, profile.RadiusAt(-5), 1e-9);
  EXPECT_NEAR(max_r_plus, profile.RadiusAt(5), 1e-9);
}

// A minimal valid plan with `primitive` as its only primitive.
std::string PlanWith(const std::string& primitives, const std::string& extra = "") {
  return R"({"name": "t", "title": "T", "frame": "F", "protected": "P",
             "meshes": {"constraint": "c"}, )" +
         extra + R"("primitives": [)" + primitives + "]}";
}

// A field's error is in the wording of every reader (JsonFields): the file,
// the field's path, what it expects and what it got; an error of a whole
// primitive (its geometry, its budget) adds its type and name.
TEST(PlanTest, ErrorsNameFilePrimitiveAndField) {
  const struct {
    std::string text;
    std::vector<std::string> expected;
  } cases[] = {
      {PlanWith(R"({"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1]},
                   {"type": "plane", "point_mm": [0, 0], "normal": "+z", "size_mm": [1, 1]})"),
       {"my.json: field 'primitives[1].point_mm': expected an array of 3 numbers, got an array of "
        "2"}},
      {PlanWith(R"({"type": "sphere", "name": "s", "centre_mm": [0, 0, 0], "radius_mm": -2})"),
       {"my.json: field 'primitives[0].radius_mm': expected a number > 0, got -2"}},
      {PlanWith(R"({"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1], "cels": 3})"),
       {"my.json: unknown field 'primitives[0].cels' (expected one of: type, name, in, transform, "
        "min_mm, max_mm, open, cells, normals, note, comment; did you mean 'cells'?)"}},
      {PlanWith(R"({"type": "cone", "x": 1})"),
       {"my.json: field 'primitives[0].type': expected one of: point, line, plane, box, sphere, "
        "cylinder, revolution, surface, got 'cone'"}},
      {PlanWith(R"({"type": "plane", "point_mm": "origin", "normal": "+z", "size_mm": [1, 1]},
                   {"type": "point", "name": "origin", "at_mm": [0, 0, 0]})"),
       {"my.json: field 'primitives[0].point_mm': unknown point 'origin' (points must be declared "
        "before they are used)"}},
      {PlanWith(R"({"type": "plane", "point_mm": [0, 0, 0], "normal": "axis", "size_mm": [1, 1]})"),
       {"my.json: field 'primitives[0].normal': unknown line 'axis' (a direction is"}},
      {PlanWith(R"({"type": "plane", "in": "cad", "point_mm": [0, 0, 0], "normal": "+z",
                    "size_mm": [1, 1]})"),
       {"my.json: field 'primitives[0].in': unknown mesh 'cad' (declare it in \"meshes\")"}},
      {PlanWith(R"({"type": "plane", "point_mm": [0, 0, 0], "normal": "+z", "size_mm": [10, 10],
                    "hole": {"size_mm": [20, 2]}})"),
       {"my.json: field 'primitives[0]' (plane): plane: the hole must lie strictly inside the "
        "outline"}},
      {PlanWith(R"({"type": "point", "at_mm": [0, 0, 0]})"),
       {"my.json: missing field 'primitives[0].name' (a point is referenced by name)"}},
      {PlanWith(R"({"type": "point", "name": "p", "at_mm": [0, 0, 0]},
                   {"type": "point", "name": "p", "at_mm": [1, 0, 0]})"),
       {"my.json: field 'primitives[1].name': 'p' is already used by an earlier primitive"}},
      {PlanWith(R"({"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1], "open": ["top"]})"),
       {"my.json: field 'primitives[0].open[0]': expected one of: -x, +x, -y, +y, -z, +z, got "
        "'top'"}},
      {PlanWith(R"({"type": "revolution", "name": "r", "base_mm": [0, 0, 0], "axis": "+x",
                    "profile": [{"type": "cone", "s0_mm": 0, "r0_mm": 1, "s1_mm": 5, "r1_mm": 1}],
                    "exclude_s_mm": [[-1, 2]]})"),
       {"my.json: field 'primitives[0]' (revolution 'r'): revolution: excluded interval [-1, 2]"}},
      {PlanWith(R"({"type": "plane", "point_mm": [0, 0, 0], "normal": "+z",
                    "radius_mm": {"section_of": "nothing"}})"),
       {"my.json: field 'primitives[0].radius_mm.section_of': unknown revolution 'nothing'"}},
      {PlanWith(R"({"type": "point", "name": "p", "at_mm": [0, 0, 0]})"),
       {"my.json: field 'meshes.constraint': no primitive goes into this mesh"}},
      {PlanWith(R"({"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1]})",
                R"("formats": ["step"], )"),
       {"my.json: field 'formats[0]': expected one of: stl, ply, obj, got 'step'"}},
      {R"({"name": "t", "title": "T", "frame": "F", "protected": "P",
           "meshes": {"constraint": "c", "cad": "d"},
           "primitives": [{"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1]}]})",
       {"my.json: missing field 'primitives[0].in' (which of the declared meshes receive this "
        "surface)"}},
      {R"({"name": "t", "title": "T", "frame": "F", "meshes": {"constraint": "c"},
           "primitives": [{"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1]}]})",
       {"my.json: missing field 'protected'"}},
      {"{\"name\": \"t\",\n \"title\": }", {"my.json: malformed JSON", "line 2"}},
      {"{\"name\": \"t\", \"weld_mm\": 1e400}", {"my.json: malformed JSON", "1e400"}},
      {std::string(300, '[') + std::string(300, ']'), {"my.json: malformed JSON: nesting deeper"}},
  };
  for (const auto& c : cases) {
    const std::string e = ::atc::testing::ErrorOf([&] { ParsePlan(c.text, "my.json"); });
    for (const auto& s : c.expected) EXPECT_THAT(e, HasSubstr(s)) << c.text;
  }
}

// The checks the plan reader gained with JsonFields: types, integer and
// number ranges, nested objects, and "note"/"comment" anywhere.
TEST(PlanTest, FieldErrorsNameTheJsonPathAndTheExpectedRange) {
  const std::string box = R"({"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1]})";
  const struct {
    std::string text;
    std::string expected;
  } cases[] = {
      {"[1, 2]", "my.json: expected a JSON object at the top level, found an array"},
      {PlanWith(box, R"("primitive": [], )"),
       "my.json: unknown field 'primitive' (expected one of: name, title, description, frame, "
       "protected, units, meshes, formats, weld_mm, transform, primitives, note, comment; did you "
       "mean 'primitives'?)"},
      {PlanWith(box, R"("units": "inch", )"),
       "my.json: field 'units': expected one of: mm, got 'inch'"},
      {PlanWith(box, R"("weld_mm": -1, )"),
       "my.json: field 'weld_mm': expected a number >= 0, got -1"},
      {PlanWith(box, R"("formats": ["stl", 3], )"),
       "my.json: field 'formats[1]': expected a string, got 3"},
      {PlanWith(box, R"("transform": {"translation_mm": [1, 2, 3], "scale": 2}, )"),
       "my.json: unknown field 'transform.scale' (expected one of: translation_mm, "
       "rotation_vector_deg, note, comment)"},
      {R"({"name": "a b", "title": "T", "frame": "F", "protected": "P"})",
       "my.json: field 'name': expected a name of 1 to 64 characters A-Z, a-z, 0-9, '_' or '-', "
       "got 'a b'"},
      {PlanWith(R"({"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1], "cells": 2.5})"),
       "my.json: field 'primitives[0].cells': expected an integer in [1, 1000], got 2.5"},
      {PlanWith(R"({"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1], "cells": 1001})"),
       "my.json: field 'primitives[0].cells': expected an integer in [1, 1000], got 1001"},
      {PlanWith(R"({"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, "z"]})"),
       "my.json: field 'primitives[0].max_mm[2]': expected a finite number, got 'z'"},
      {PlanWith(R"({"type": "box", "min_mm": true, "max_mm": [1, 1, 1]})"),
       "my.json: field 'primitives[0].min_mm': expected a position: [x, y, z] in mm, a point "
       "name"},
      {PlanWith(R"({"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1], "normals": "up"})"),
       "my.json: field 'primitives[0].normals': expected one of: outward, inward, got 'up'"},
      {PlanWith(R"({"type": "sphere", "centre_mm": [0, 0, 0], "radius_mm": 1,
                    "cap": {"axis": "+z", "max_polar_deg": 200}})"),
       "my.json: field 'primitives[0].cap.max_polar_deg': expected a number in (0, 180], got 200"},
      {PlanWith(R"({"type": "plane", "point_mm": [0, 0, 0], "normal": [0, 0, 0],
                    "size_mm": [1, 1]})"),
       "my.json: field 'primitives[0].normal': expected a non-zero direction, got [0,0,0]"},
      {PlanWith(R"({"type": "plane", "point_mm": [0, 0, 0], "normal": "+z", "size_mm": [1, 0]})"),
       "my.json: field 'primitives[0].size_mm[1]': expected a number > 0, got 0"},
      {PlanWith(R"({"type": "plane", "point_mm": [0, 0, 0], "normal": "+z", "size_mm": [4, 4],
                    "hole": {"radius_mm": 1, "centre": [0, 0]}})"),
       "my.json: unknown field 'primitives[0].hole.centre' (expected one of: size_mm, radius_mm, "
       "centre_mm, segments, note, comment; did you mean 'centre_mm'?)"},
      {PlanWith(R"({"type": "cylinder", "base_mm": {"from": [0, 0, 0], "offset_mm": [1, 2]},
                    "axis": "+z", "radius_mm": 1, "height_mm": 1})"),
       "my.json: field 'primitives[0].base_mm.offset_mm': expected an array of 3 numbers, got an "
       "array of 2"},
      {PlanWith(R"({"type": "cylinder", "base_mm": [0, 0, 0], "axis": "+z", "radius_mm": 1,
                    "height_mm": 1, "caps": ["side"]})"),
       "my.json: field 'primitives[0].caps[0]': expected one of: base, top, got 'side'"},
      {PlanWith(R"({"type": "revolution", "base_mm": [0, 0, 0], "axis": "+x",
                    "profile": [{"type": "cone", "s0_mm": 5, "r0_mm": 1, "s1_mm": 2, "r1_mm": 1}]})"),
       "my.json: field 'primitives[0].profile[0].s1_mm': expected a number > 5, got 2"},
      {PlanWith(R"({"type": "revolution", "base_mm": [0, 0, 0], "axis": "+x", "profile": []})"),
       "my.json: field 'primitives[0].profile': expected a non-empty array of sphere/cone pieces, "
       "got an empty array"},
      {PlanWith(R"({"type": "revolution", "base_mm": [0, 0, 0], "axis": "+x",
                    "profile": [{"type": "cone", "s0_mm": 0, "r0_mm": 1, "s1_mm": 5, "r1_mm": 1}],
                    "exclude_s_mm": [[1, 2, 3]]})"),
       "my.json: field 'primitives[0].exclude_s_mm[0]': expected an array of 2 numbers, got an "
       "array of 3"},
      {PlanWith(R"({"type": "line", "name": "l", "from_mm": [0, 0, 0], "to_mm": [0, 0, 0]})"),
       "my.json: field 'primitives[0].to_mm': expected a point other than from_mm"},
      {R"({"name": "t", "title": "T", "frame": "F", "protected": "P", "meshes": {"constraint": 1},
           "primitives": [{"type": "box", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1]}]})",
       "my.json: field 'meshes.constraint': expected a string, got 1"},
  };
  for (const auto& c : cases) {
    EXPECT_THAT([&] { ParsePlan(c.text, "my.json"); },
                ::testing::ThrowsMessage<Error>(HasSubstr(c.expected)))
        << c.text;
  }
  // "note" and "comment" are accepted in every object of a plan, and ignored.
  const Plan noted =
      ParsePlan(PlanWith(R"({"type": "box", "note": "n", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1],
                   "transform": {"comment": "c", "translation_mm": [0, 0, 1]}})",
                         R"("comment": "c", )"),
                "noted.json");
  EXPECT_NEAR(AnalyzeMesh(noted.meshes[0].mesh).bbox_max.z(), 2, 1e-12);
}

// The compiled-in plans are the files of datasets/plans, vertex for vertex
// (a stale build would differ from the file it claims to be).
TEST(PlanTest, ShippedPlansAreThePlanFiles) {
  const std::vector<std::string> names = ShippedPlanNames();
  EXPECT_THAT(names,
              ::testing::ElementsAre("cuboid_pocket", "femoral_neck_osteotomy", "half_sphere"));
  for (const std::string& name : names) {
    const Plan shipped = ShippedPlan(name);
    const Plan file = LoadPlan("datasets/plans/" + name + ".json");
    EXPECT_EQ(shipped.source, "datasets/plans/" + name + ".json");
    ASSERT_EQ(shipped.meshes.size(), file.meshes.size()) << name;
    for (std::size_t i = 0; i < file.meshes.size(); ++i) {
      const geometry::TriangleMesh& a = shipped.meshes[i].mesh;
      const geometry::TriangleMesh& b = PlanMeshNamed(file, shipped.meshes[i].name);
      ASSERT_EQ(a.vertices.size(), b.vertices.size()) << name;
      ASSERT_EQ(a.faces.size(), b.faces.size()) << name;
      for (std::size_t v = 0; v < a.vertices.size(); ++v) {
        ASSERT_EQ(a.vertices[v], b.vertices[v]) << name << " vertex " << v;
      }
      for (std::size_t f = 0; f < a.faces.size(); ++f) {
        ASSERT_EQ(a.faces[f], b.faces[f]) << name << " face " << f;
      }
    }
  }
  EXPECT_EQ(testing::ErrorOf([] { ShippedPlan("cuboid"); }),
            "no shipped plan 'cuboid' (datasets/plans has: cuboid_pocket, "
            "femoral_neck_osteotomy, half_sphere)");
  EXPECT_EQ(testing::ErrorOf([] { PlanMeshNamed(ShippedPlan("half_sphere"), "bone"); }),
            "datasets/plans/half_sphere.json: no mesh 'bone' (the plan has: cad, constraint)");
}

// A plan of a few hundred bytes could ask for 1e7 triangles per primitive;
// the budget refuses it before building, naming the primitive.
TEST(PlanTest, TriangleBudgetIsChargedBeforeBuilding) {
  std::size_t shipped = 0;
  for (const char* f : {"datasets/plans/cuboid_pocket.json", "datasets/plans/half_sphere.json",
                        "datasets/plans/femoral_neck_osteotomy.json"}) {
    // The fuzz target's budget (tests/fuzz/plan_fuzzer.cc) admits every shipped plan.
    const Plan plan = ParsePlan(ReadFileToString(f), f, {.max_triangles = 50000});
    for (const auto& m : plan.meshes) shipped += m.mesh.num_triangles();
  }
  EXPECT_LT(shipped, 50000u);
  const std::string big = PlanWith(
      R"({"type": "cylinder", "base_mm": [0, 0, 0], "axis": "+z", "radius_mm": 5,
          "height_mm": 10, "segments": 10000, "rings": 1000})");
  EXPECT_THAT(
      [&] { ParsePlan(big, "big.json", {.max_triangles = 1000000}); },
      ::testing::ThrowsMessage<Error>(HasSubstr(
          "big.json: field 'primitives[0]' (cylinder): about 2e+07 triangles, more than the "
          "1000000 left of the plan's budget of 1000000")));
  // A box in two meshes counts twice: 2 x 12 x 10^2.
  const std::string twice = R"({"name": "t", "title": "T", "frame": "F", "protected": "P",
      "meshes": {"constraint": "c", "cad": "d"},
      "primitives": [{"type": "box", "in": ["constraint", "cad"], "min_mm": [0, 0, 0],
                      "max_mm": [1, 1, 1], "cells": 10}]})";
  EXPECT_NO_THROW(ParsePlan(twice, "t.json", {.max_triangles = 2400}));
  EXPECT_THROW(ParsePlan(twice, "t.json", {.max_triangles = 2399}), Error);
}

// max_edge_mm = 1e-300 used to overflow the int ring count (undefined).
TEST(PlanTest, RevolutionRingCountIsBoundedBeforeTheCast) {
  const std::string rev = PlanWith(
      R"({"type": "revolution", "base_mm": [0, 0, 0], "axis": "+z", "segments": 8,
          "profile": [{"type": "cone", "s0_mm": 0, "r0_mm": 1, "s1_mm": 5, "r1_mm": 2}],
          "max_edge_mm": 1e-300})");
  EXPECT_THAT(
      [&] { ParsePlan(rev, "r.json"); },
      ::testing::ThrowsMessage<Error>(HasSubstr("r.json: field 'primitives[0]' (revolution)")));
  const std::string fine = PlanWith(
      R"({"type": "revolution", "base_mm": [0, 0, 0], "axis": "+z", "segments": 3,
          "profile": [{"type": "cone", "s0_mm": 0, "r0_mm": 1, "s1_mm": 5, "r1_mm": 2}],
          "max_edge_mm": 4e-5})");
  EXPECT_THAT([&] { ParsePlan(fine, "r.json"); },
              ::testing::ThrowsMessage<Error>(HasSubstr("rings x segments must not exceed 1e7")));
}

TEST(PlanTest, ReferencesTransformsAndMeshMembership) {
  const std::string text = PlanWith(
      R"({"type": "point", "name": "o", "at_mm": [1, 2, 3]},
         {"type": "line", "name": "ax", "from_mm": "o", "to_mm": [1, 2, 13]},
         {"type": "cylinder", "base_mm": {"on": "ax", "at_mm": 2}, "axis": "ax", "radius_mm": 4,
          "height_mm": 5, "segments": 32, "caps": ["base", "top"],
          "transform": {"translation_mm": [0, 0, 100]}},
         {"type": "sphere", "centre_mm": {"from": "o", "offset_mm": [0, 0, -10]}, "radius_mm": 1,
          "subdivisions": 2})",
      R"("transform": {"translation_mm": [10, 0, 0], "rotation_vector_deg": [0, 0, 90]}, )");
  const Plan plan = ParsePlan(text, "t.json");
  ASSERT_EQ(plan.meshes.size(), 1u);
  const auto s = AnalyzeMesh(plan.meshes[0].mesh);
  EXPECT_EQ(s.components, 2u);      // Capped cylinder (welded) and sphere.
  EXPECT_EQ(s.boundary_edges, 0u);  // Both closed.
  // The cylinder axis runs through (1, 2) at z in [105, 110] before the plan
  // transform; after a 90 degree turn about z and +10 in x it is at (8, 1).
  double zmax = -1e9;
  for (const auto& v : plan.meshes[0].mesh.vertices) zmax = std::max(zmax, v.z());
  EXPECT_NEAR(zmax, 110, 1e-9);
  EXPECT_NEAR(s.bbox_min.x(), 8 - 4, 1e-9);
  EXPECT_NEAR(s.bbox_max.x(), 8 + 4, 1e-9);
}

TEST(PlanTest, WritePlanWritesEveryFormatAndAReadme) {
  const Plan plan = LoadPlan("datasets/plans/cuboid_pocket.json");
  const auto dir = std::filesystem::temp_directory_path() / "atc-plan-test-write";
  std::filesystem::remove_all(dir);
  const auto files = WritePlan(plan, dir, "cuboid_pocket.json");
  EXPECT_EQ(files.size(), 5u);  // cad and constraint in stl and ply, README.md.
  for (const auto& f : files) EXPECT_TRUE(std::filesystem::is_regular_file(f)) << f;
  const auto loaded = geometry::LoadMesh(dir / "constraint.ply");
  EXPECT_EQ(loaded.mesh.num_triangles(), Mesh(plan, "constraint").mesh.num_triangles());
  const std::string readme = PlanReadme(plan, "cuboid_pocket.json");
  EXPECT_THAT(readme, HasSubstr("## What is protected"));
  EXPECT_THAT(readme, HasSubstr("| constraint | `constraint.stl`, `constraint.ply` | 628 |"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace atc::datasets
