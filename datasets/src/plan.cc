#include "atc/datasets/plan.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/version.h"
#include "atc/datasets/planning_primitives.h"
#include "atc/geometry/primitives.h"

namespace atc::datasets {
namespace {

using geometry::RigidTransform;
using geometry::TriangleMesh;
using json = nlohmann::json;

// Where an error happened: "<source>: primitives[2] (plane 'top')".
struct Where {
  std::string text;
  std::string Field(const std::string& key) const { return text + ": " + key; }
};

[[noreturn]] void Fail(const std::string& where, const std::string& what) {
  throw Error(where + ": " + what);
}

std::string Kind(const json& v) {
  if (v.is_null()) return "null";
  if (v.is_boolean()) return "a boolean";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "an array";
  return "an object";
}

void CheckKeys(const json& obj, const Where& w, const std::set<std::string>& allowed) {
  for (const auto& [key, value] : obj.items()) {
    if (key == "note" || key == "comment" || allowed.count(key)) continue;
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    Fail(w.text, "unknown field '" + key + "' (allowed: " + list + ", note, comment)");
  }
}

const json* Find(const json& obj, const std::string& key) {
  const auto it = obj.find(key);
  return it == obj.end() ? nullptr : &*it;
}

const json& Require(const json& obj, const Where& w, const std::string& key) {
  const json* v = Find(obj, key);
  if (!v) Fail(w.text, "missing field '" + key + "'");
  return *v;
}

double AsNumber(const json& v, const std::string& where) {
  if (!v.is_number()) Fail(where, "expected a number, got " + Kind(v));
  const double x = v.get<double>();
  if (!std::isfinite(x)) Fail(where, "must be finite");
  return x;
}

double Number(const json& obj, const Where& w, const std::string& key) {
  return AsNumber(Require(obj, w, key), w.Field(key));
}

double NumberOr(const json& obj, const Where& w, const std::string& key, double fallback) {
  const json* v = Find(obj, key);
  return v ? AsNumber(*v, w.Field(key)) : fallback;
}

double Positive(const json& obj, const Where& w, const std::string& key) {
  const double x = Number(obj, w, key);
  if (!(x > 0)) Fail(w.Field(key), "must be > 0 (got " + std::to_string(x) + ")");
  return x;
}

int IntegerOr(const json& obj, const Where& w, const std::string& key, int fallback, int lo,
              int hi) {
  const json* v = Find(obj, key);
  if (!v) return fallback;
  if (!v->is_number_integer()) Fail(w.Field(key), "expected an integer, got " + Kind(*v));
  const auto x = v->get<long long>();
  if (x < lo || x > hi) {
    Fail(w.Field(key), "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "] (got " +
                           std::to_string(x) + ")");
  }
  return static_cast<int>(x);
}

std::string String(const json& obj, const Where& w, const std::string& key) {
  const json& v = Require(obj, w, key);
  if (!v.is_string()) Fail(w.Field(key), "expected a string, got " + Kind(v));
  return v.get<std::string>();
}

std::string StringOr(const json& obj, const Where& w, const std::string& key,
                     const std::string& fallback) {
  return Find(obj, key) ? String(obj, w, key) : fallback;
}

template <int N>
Eigen::Matrix<double, N, 1> Vector(const json& v, const std::string& where, const char* what) {
  if (!v.is_array() || v.size() != N) {
    Fail(where, std::string("expected ") + what + " (an array of " + std::to_string(N) +
                    " numbers), got " + Kind(v));
  }
  Eigen::Matrix<double, N, 1> out;
  for (int i = 0; i < N; ++i) out[i] = AsNumber(v[i], where + "[" + std::to_string(i) + "]");
  return out;
}

bool IsIdentifier(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

RigidTransform ParseTransform(const json& v, const std::string& where) {
  if (!v.is_object()) Fail(where, "expected an object, got " + Kind(v));
  const Where w{where};
  CheckKeys(v, w, {"translation_mm", "rotation_vector_deg"});
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  if (const json* p = Find(v, "translation_mm")) {
    t = Vector<3>(*p, w.Field("translation_mm"), "[x, y, z] in mm");
  }
  if (const json* r = Find(v, "rotation_vector_deg")) {
    const Eigen::Vector3d rv =
        Vector<3>(*r, w.Field("rotation_vector_deg"), "a rotation vector in degrees") * M_PI /
        180.0;
    if (rv.norm() > 0) R = Eigen::AngleAxisd(rv.norm(), rv.normalized()).toRotationMatrix();
  }
  return RigidTransform(R, t);
}

// Named construction elements and revolutions, visible to later primitives.
struct Scope {
  struct Line {
    Eigen::Vector3d through;
    Eigen::Vector3d direction;  // unit
  };
  struct Axis {
    Eigen::Vector3d base;
    Eigen::Vector3d axis;  // unit
    RevolutionProfile profile;
  };
  std::map<std::string, Eigen::Vector3d> points;
  std::map<std::string, Line> lines;
  std::map<std::string, Axis> revolutions;
  std::set<std::string> names;
};

Eigen::Vector3d Position(const json& v, const std::string& where, const Scope& scope) {
  if (v.is_array()) return Vector<3>(v, where, "[x, y, z] in mm");
  if (v.is_string()) {
    const auto it = scope.points.find(v.get<std::string>());
    if (it == scope.points.end()) {
      Fail(where, "unknown point '" + v.get<std::string>() +
                      "' (points must be declared before they are used)");
    }
    return it->second;
  }
  if (v.is_object()) {
    const Where w{where};
    if (Find(v, "on")) {
      CheckKeys(v, w, {"on", "at_mm"});
      const std::string line = String(v, w, "on");
      const auto it = scope.lines.find(line);
      if (it == scope.lines.end()) {
        Fail(w.Field("on"),
             "unknown line '" + line + "' (lines must be declared before they are used)");
      }
      return it->second.through + Number(v, w, "at_mm") * it->second.direction;
    }
    if (Find(v, "from")) {
      CheckKeys(v, w, {"from", "offset_mm"});
      const Eigen::Vector3d p = Position(v["from"], w.Field("from"), scope);
      return p + Vector<3>(Require(v, w, "offset_mm"), w.Field("offset_mm"), "[dx, dy, dz] in mm");
    }
    Fail(where, "a position object needs 'on' (a line) or 'from' (a point)");
  }
  Fail(where,
       "expected a position: [x, y, z] in mm, a point name, {\"on\": line, \"at_mm\": t} "
       "or {\"from\": point, \"offset_mm\": [dx, dy, dz]}; got " +
           Kind(v));
}

Eigen::Vector3d Direction(const json& v, const std::string& where, const Scope& scope) {
  if (v.is_array()) {
    const Eigen::Vector3d d = Vector<3>(v, where, "a direction [x, y, z]");
    if (d.norm() < 1e-12) Fail(where, "direction must not be zero");
    return d.normalized();
  }
  if (v.is_string()) {
    std::string s = v.get<std::string>();
    static const std::map<std::string, Eigen::Vector3d> kAxes = {
        {"+x", Eigen::Vector3d::UnitX()}, {"-x", -Eigen::Vector3d::UnitX()},
        {"+y", Eigen::Vector3d::UnitY()}, {"-y", -Eigen::Vector3d::UnitY()},
        {"+z", Eigen::Vector3d::UnitZ()}, {"-z", -Eigen::Vector3d::UnitZ()}};
    if (const auto it = kAxes.find(s); it != kAxes.end()) return it->second;
    double sign = 1.0;
    if (!s.empty() && s.front() == '-') {
      sign = -1.0;
      s.erase(0, 1);
    }
    const auto it = scope.lines.find(s);
    if (it == scope.lines.end()) {
      Fail(where, "unknown line '" + s +
                      "' (a direction is [x, y, z], +x/-x/+y/-y/+z/-z, or a declared line "
                      "name, '-name' reversed)");
    }
    return sign * it->second.direction;
  }
  Fail(where,
       "expected a direction: [x, y, z], an axis name like \"+z\" or a line name; got " + Kind(v));
}

Eigen::Vector3d DirectionOr(const json& obj, const Where& w, const std::string& key,
                            const Scope& scope, const Eigen::Vector3d& fallback) {
  const json* v = Find(obj, key);
  return v ? Direction(*v, w.Field(key), scope) : fallback;
}

Facing ParseFacing(const json& obj, const Where& w) {
  const std::string s = StringOr(obj, w, "normals", "outward");
  if (s == "outward") return Facing::kOutward;
  if (s == "inward") return Facing::kInward;
  Fail(w.Field("normals"), "expected \"outward\" or \"inward\", got '" + s + "'");
}

// A shape of a plane: the outline (with "size_mm" or "radius_mm") or the hole.
PlanarShape ParseShape(const json& obj, const Where& w, const Scope& scope,
                       const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                       int default_segments) {
  PlanarShape shape;
  const json* size = Find(obj, "size_mm");
  const json* radius = Find(obj, "radius_mm");
  if ((size != nullptr) == (radius != nullptr)) {
    Fail(w.text, "give exactly one of 'size_mm' (rectangle [w, h]) and 'radius_mm' (circle)");
  }
  if (size) {
    shape.kind = PlanarShape::Kind::kRectangle;
    shape.size_mm = Vector<2>(*size, w.Field("size_mm"), "[width along u, height along v] in mm");
    if (shape.size_mm.minCoeff() <= 0) Fail(w.Field("size_mm"), "must be > 0 on both axes");
    return shape;
  }
  shape.kind = PlanarShape::Kind::kCircle;
  shape.segments = IntegerOr(obj, w, "segments", default_segments, 3, 100000);
  if (radius->is_object()) {
    // A section of a declared revolution (OrthoCAD-style snapping): the radius of
    // the surface where this plane cuts its axis at right angles, plus a margin.
    const Where rw{w.Field("radius_mm")};
    CheckKeys(*radius, rw, {"section_of", "margin_mm"});
    const std::string name = String(*radius, rw, "section_of");
    const auto it = scope.revolutions.find(name);
    if (it == scope.revolutions.end()) {
      Fail(rw.Field("section_of"), "unknown revolution '" + name + "' (declare it before)");
    }
    const auto& rev = it->second;
    if (normal.normalized().cross(rev.axis).norm() > 1e-9) {
      Fail(rw.Field("section_of"),
           "the plane normal must be parallel to the axis of '" + name + "'");
    }
    const Eigen::Vector3d d = point - rev.base;
    const double s = d.dot(rev.axis);
    if ((d - s * rev.axis).norm() > 1e-6) {
      Fail(rw.Field("section_of"), "the plane point must lie on the axis of '" + name + "'");
    }
    const double r = rev.profile.RadiusAt(s);
    if (!(r > 0)) {
      Fail(rw.Field("section_of"),
           "'" + name + "' has no section at s = " + std::to_string(s) + " mm");
    }
    shape.radius_mm = r + NumberOr(*radius, rw, "margin_mm", 0.0);
    if (!(shape.radius_mm > 0)) Fail(rw.Field("margin_mm"), "makes the radius <= 0");
  } else {
    shape.radius_mm = AsNumber(*radius, w.Field("radius_mm"));
    if (!(shape.radius_mm > 0)) Fail(w.Field("radius_mm"), "must be > 0");
  }
  return shape;
}

unsigned ParseOpenFaces(const json& obj, const Where& w) {
  const json* v = Find(obj, "open");
  if (!v) return 0;
  if (!v->is_array()) Fail(w.Field("open"), "expected an array of face names like \"+z\"");
  static const std::map<std::string, unsigned> kFaces = {{"-x", kBoxMinusX}, {"+x", kBoxPlusX},
                                                         {"-y", kBoxMinusY}, {"+y", kBoxPlusY},
                                                         {"-z", kBoxMinusZ}, {"+z", kBoxPlusZ}};
  unsigned mask = 0;
  for (std::size_t i = 0; i < v->size(); ++i) {
    const std::string where = w.Field("open") + "[" + std::to_string(i) + "]";
    if (!(*v)[i].is_string()) Fail(where, "expected a face name, got " + Kind((*v)[i]));
    const auto it = kFaces.find((*v)[i].get<std::string>());
    if (it == kFaces.end()) {
      Fail(where,
           "unknown face '" + (*v)[i].get<std::string>() + "' (expected -x, +x, -y, +y, -z or +z)");
    }
    mask |= it->second;
  }
  return mask;
}

// Runs a geometry builder and prefixes its errors with the primitive's location.
template <typename F>
TriangleMesh Build(const Where& w, F&& f) {
  try {
    return f();
  } catch (const Error& e) {
    Fail(w.text, e.what());
  }
}

// PlanOptions::max_triangles. Each primitive is charged, before it is built,
// an upper bound of its triangles from its parameters (times the meshes it
// goes into), so that a file of a few hundred bytes cannot ask for gigabytes.
class TriangleBudget {
 public:
  explicit TriangleBudget(std::size_t max) : max_(static_cast<double>(max)) {}
  void set_copies(std::size_t copies) { copies_ = static_cast<double>(copies); }
  void Charge(double estimate, const Where& w) {
    const double need = estimate * copies_;
    if (!(used_ + need <= max_)) {
      char buf[160];
      std::snprintf(buf, sizeof(buf),
                    "about %.3g triangles, more than the %.0f left of the plan's budget of %.0f",
                    need, max_ - used_, max_);
      Fail(w.text, std::string(buf) + " (fewer segments, rings or cells, or a larger max_edge_mm)");
    }
    used_ += need;
  }

 private:
  double max_;
  double used_{0};
  double copies_{1};
};

// Upper bound of MakePlanarRegion's triangles: a lattice of max_edge_mm over
// the outline's extent plus the circle samples. Nullopt where the builder
// itself refuses the region (more than 4000 edges across), so that its
// message stays the one the user sees.
std::optional<double> PlaneTriangles(const PlanarRegion& region) {
  const auto extent = [](const PlanarShape& shape) {
    return shape.kind == PlanarShape::Kind::kCircle
               ? Eigen::Vector2d(2 * shape.radius_mm, 2 * shape.radius_mm)
               : Eigen::Vector2d(shape.size_mm);
  };
  const Eigen::Vector2d across = extent(region.outline) / region.max_edge_mm;
  if (!across.allFinite() || across.maxCoeff() > 4000.0) return std::nullopt;
  double n = 2.0 * (across.x() + 2) * (across.y() + 2);
  for (const PlanarShape* shape : {&region.outline, region.hole ? &*region.hole : nullptr}) {
    if (shape && shape->kind == PlanarShape::Kind::kCircle) n += 2.0 * shape->segments;
  }
  return n;
}

TriangleMesh BuildPlane(const json& p, const Where& w, const Scope& scope, TriangleBudget* budget) {
  CheckKeys(p, w,
            {"type", "name", "in", "transform", "point_mm", "normal", "u_axis", "size_mm",
             "radius_mm", "segments", "hole", "max_edge_mm"});
  PlanarRegion region;
  region.point_mm = Position(Require(p, w, "point_mm"), w.Field("point_mm"), scope);
  region.normal = Direction(Require(p, w, "normal"), w.Field("normal"), scope);
  region.u_axis = DirectionOr(p, w, "u_axis", scope, Eigen::Vector3d::Zero());
  region.outline = ParseShape(p, w, scope, region.point_mm, region.normal, 64);
  if (const json* hole = Find(p, "hole")) {
    const Where hw{w.Field("hole")};
    if (!hole->is_object()) Fail(hw.text, "expected an object, got " + Kind(*hole));
    CheckKeys(*hole, hw, {"size_mm", "radius_mm", "centre_mm", "segments"});
    PlanarShape shape = ParseShape(*hole, hw, scope, region.point_mm, region.normal, 64);
    if (const json* c = Find(*hole, "centre_mm")) {
      shape.centre_mm = Vector<2>(*c, hw.Field("centre_mm"), "[u, v] in mm");
    }
    region.hole = shape;
  }
  const double extent = region.outline.kind == PlanarShape::Kind::kCircle
                            ? 2.0 * region.outline.radius_mm
                            : region.outline.size_mm.minCoeff();
  region.max_edge_mm = NumberOr(p, w, "max_edge_mm", extent / 8.0);
  if (!(region.max_edge_mm > 0)) Fail(w.Field("max_edge_mm"), "must be > 0");
  if (const auto n = PlaneTriangles(region)) budget->Charge(*n, w);
  return Build(w, [&] { return MakePlanarRegion(region); });
}

TriangleMesh BuildBox(const json& p, const Where& w, const Scope& scope, TriangleBudget* budget) {
  CheckKeys(p, w,
            {"type", "name", "in", "transform", "min_mm", "max_mm", "open", "cells", "normals"});
  const Eigen::Vector3d lo = Position(Require(p, w, "min_mm"), w.Field("min_mm"), scope);
  const Eigen::Vector3d hi = Position(Require(p, w, "max_mm"), w.Field("max_mm"), scope);
  if ((hi - lo).minCoeff() <= 0) Fail(w.Field("max_mm"), "must exceed min_mm on every axis");
  const int cells = IntegerOr(p, w, "cells", 1, 1, 1000);
  const unsigned open = ParseOpenFaces(p, w);
  const Facing facing = ParseFacing(p, w);
  budget->Charge(12.0 * cells * cells, w);
  return Build(w, [&] { return MakeBoxSurface(lo, hi, cells, open, facing); });
}

TriangleMesh BuildSphere(const json& p, const Where& w, const Scope& scope,
                         TriangleBudget* budget) {
  CheckKeys(p, w,
            {"type", "name", "in", "transform", "centre_mm", "radius_mm", "cap", "rings",
             "segments", "subdivisions", "u_axis", "normals"});
  const Eigen::Vector3d c = Position(Require(p, w, "centre_mm"), w.Field("centre_mm"), scope);
  const double r = Positive(p, w, "radius_mm");
  const Facing facing = ParseFacing(p, w);
  if (const json* cap = Find(p, "cap")) {
    const Where cw{w.Field("cap")};
    if (!cap->is_object()) Fail(cw.text, "expected an object, got " + Kind(*cap));
    CheckKeys(*cap, cw, {"axis", "max_polar_deg"});
    if (Find(p, "subdivisions")) Fail(w.Field("subdivisions"), "applies to full spheres only");
    const Eigen::Vector3d axis = Direction(Require(*cap, cw, "axis"), cw.Field("axis"), scope);
    const double deg = Number(*cap, cw, "max_polar_deg");
    if (!(deg > 0 && deg <= 180)) Fail(cw.Field("max_polar_deg"), "must be in (0, 180]");
    const int rings = IntegerOr(p, w, "rings", 16, 1, 10000);
    const int segments = IntegerOr(p, w, "segments", 64, 3, 100000);
    const Eigen::Vector3d u = DirectionOr(p, w, "u_axis", scope, Eigen::Vector3d::Zero());
    budget->Charge(2.0 * rings * segments, w);
    return Build(w, [&] {
      return MakeSphereCapAbout(c, r, axis, deg * M_PI / 180.0, rings, segments, facing, u);
    });
  }
  for (const char* key : {"rings", "segments", "u_axis"}) {
    if (Find(p, key)) Fail(w.Field(key), "applies to caps only (full spheres use subdivisions)");
  }
  const int subdivisions = IntegerOr(p, w, "subdivisions", 3, 0, 7);
  budget->Charge(20.0 * std::pow(4.0, subdivisions), w);
  TriangleMesh mesh = Build(w, [&] { return geometry::MakeIcosphere(c, r, subdivisions); });
  if (facing == Facing::kInward) {
    for (auto& f : mesh.faces) std::swap(f[1], f[2]);
  }
  return mesh;
}

TriangleMesh BuildCylinder(const json& p, const Where& w, const Scope& scope,
                           TriangleBudget* budget) {
  CheckKeys(p, w,
            {"type", "name", "in", "transform", "base_mm", "axis", "radius_mm", "top_radius_mm",
             "height_mm", "segments", "rings", "caps", "u_axis", "normals"});
  const Eigen::Vector3d base = Position(Require(p, w, "base_mm"), w.Field("base_mm"), scope);
  const Eigen::Vector3d axis = Direction(Require(p, w, "axis"), w.Field("axis"), scope);
  const double r0 = Number(p, w, "radius_mm");
  const double r1 = NumberOr(p, w, "top_radius_mm", r0);
  if (r0 < 0) Fail(w.Field("radius_mm"), "must be >= 0");
  if (r1 < 0) Fail(w.Field("top_radius_mm"), "must be >= 0");
  const double h = Positive(p, w, "height_mm");
  const int segments = IntegerOr(p, w, "segments", 64, 3, 100000);
  const int rings = IntegerOr(p, w, "rings", 1, 1, 10000);
  const Eigen::Vector3d u_hint = DirectionOr(p, w, "u_axis", scope, Eigen::Vector3d::Zero());
  const Facing facing = ParseFacing(p, w);
  budget->Charge(2.0 * rings * segments, w);
  TriangleMesh mesh =
      Build(w, [&] { return MakeFrustum(base, axis, r0, r1, h, segments, rings, facing, u_hint); });
  if (const json* caps = Find(p, "caps")) {
    if (!caps->is_array()) Fail(w.Field("caps"), "expected an array of \"base\" and/or \"top\"");
    const Eigen::Vector3d u = u_hint.isZero(0) ? AnyPerpendicular(axis) : u_hint;
    for (std::size_t i = 0; i < caps->size(); ++i) {
      const std::string where = w.Field("caps") + "[" + std::to_string(i) + "]";
      const json& cap = (*caps)[i];
      if (!cap.is_string() || (cap != "base" && cap != "top")) {
        Fail(where, "expected \"base\" or \"top\"");
      }
      const bool top = cap == "top";
      const double r = top ? r1 : r0;
      if (!(r > 0)) Fail(where, "a cap needs a radius > 0 at that end");
      PlanarRegion disk;
      disk.point_mm = base + (top ? h : 0.0) * axis;
      const bool out = facing == Facing::kOutward;
      disk.normal = (top == out) ? axis : Eigen::Vector3d(-axis);
      disk.u_axis = u;
      disk.outline.kind = PlanarShape::Kind::kCircle;
      disk.outline.radius_mm = r;
      disk.outline.segments = segments;
      disk.max_edge_mm = std::max(2.0 * M_PI * r / segments, 1e-3);
      if (const auto n = PlaneTriangles(disk)) budget->Charge(*n, Where{where});
      mesh.Append(Build(Where{where}, [&] { return MakePlanarRegion(disk); }));
    }
  }
  return mesh;
}

TriangleMesh BuildRevolution(const json& p, const Where& w, Scope* scope,
                             const std::optional<RigidTransform>& own_transform,
                             const std::string& name, TriangleBudget* budget) {
  CheckKeys(p, w,
            {"type", "name", "in", "transform", "base_mm", "axis", "u_axis", "profile", "blend_mm",
             "s_range_mm", "exclude_s_mm", "segments", "max_edge_mm", "normals"});
  Revolution rev;
  rev.base_mm = Position(Require(p, w, "base_mm"), w.Field("base_mm"), *scope);
  rev.axis = Direction(Require(p, w, "axis"), w.Field("axis"), *scope);
  rev.u_axis = DirectionOr(p, w, "u_axis", *scope, Eigen::Vector3d::Zero());
  const json& profile = Require(p, w, "profile");
  if (!profile.is_array() || profile.empty()) {
    Fail(w.Field("profile"), "expected a non-empty array of sphere/cone pieces");
  }
  std::vector<ProfilePiece> pieces;
  // Bounds the profile's arc length for the triangle budget: r(s) rises to
  // and falls from each piece's largest radius at most twice.
  double radius_variation = 0;
  for (std::size_t i = 0; i < profile.size(); ++i) {
    const Where pw{w.Field("profile") + "[" + std::to_string(i) + "]"};
    const json& piece = profile[i];
    if (!piece.is_object()) Fail(pw.text, "expected an object, got " + Kind(piece));
    const std::string type = String(piece, pw, "type");
    ProfilePiece out;
    if (type == "sphere") {
      CheckKeys(piece, pw, {"type", "centre_s_mm", "radius_mm"});
      out.kind = ProfilePiece::Kind::kSphere;
      out.centre_s_mm = Number(piece, pw, "centre_s_mm");
      out.radius_mm = Positive(piece, pw, "radius_mm");
    } else if (type == "cone") {
      CheckKeys(piece, pw, {"type", "s0_mm", "r0_mm", "s1_mm", "r1_mm"});
      out.kind = ProfilePiece::Kind::kCone;
      out.s0_mm = Number(piece, pw, "s0_mm");
      out.r0_mm = Number(piece, pw, "r0_mm");
      out.s1_mm = Number(piece, pw, "s1_mm");
      out.r1_mm = Number(piece, pw, "r1_mm");
      if (out.s1_mm <= out.s0_mm) Fail(pw.Field("s1_mm"), "must exceed s0_mm");
      if (out.r0_mm < 0) Fail(pw.Field("r0_mm"), "must be >= 0");
      if (out.r1_mm < 0) Fail(pw.Field("r1_mm"), "must be >= 0");
    } else {
      Fail(pw.Field("type"), "unknown profile piece '" + type + "' (expected sphere or cone)");
    }
    radius_variation += 4 * (out.kind == ProfilePiece::Kind::kSphere
                                 ? out.radius_mm
                                 : std::max(std::abs(out.r0_mm), std::abs(out.r1_mm)));
    pieces.push_back(out);
  }
  const double blend = NumberOr(p, w, "blend_mm", 0.0);
  if (blend < 0) Fail(w.Field("blend_mm"), "must be >= 0");
  RevolutionProfile rp(std::move(pieces), blend);
  rev.s_from_mm = rp.s_min();
  rev.s_to_mm = rp.s_max();
  if (const json* range = Find(p, "s_range_mm")) {
    const Eigen::Vector2d r = Vector<2>(*range, w.Field("s_range_mm"), "[from, to] in mm");
    rev.s_from_mm = r.x();
    rev.s_to_mm = r.y();
    if (r.y() <= r.x()) Fail(w.Field("s_range_mm"), "'to' must exceed 'from'");
  }
  if (const json* ex = Find(p, "exclude_s_mm")) {
    if (!ex->is_array()) Fail(w.Field("exclude_s_mm"), "expected an array of [from, to] pairs");
    for (std::size_t i = 0; i < ex->size(); ++i) {
      rev.exclude_s_mm.push_back(Vector<2>(
          (*ex)[i], w.Field("exclude_s_mm") + "[" + std::to_string(i) + "]", "[from, to] in mm"));
    }
  }
  rev.segments = IntegerOr(p, w, "segments", 64, 3, 100000);
  rev.max_edge_mm = NumberOr(p, w, "max_edge_mm", 2.0);
  if (!(rev.max_edge_mm > 0)) Fail(w.Field("max_edge_mm"), "must be > 0");
  rev.facing = ParseFacing(p, w);
  const double arc_bound = (rev.s_to_mm - rev.s_from_mm) + radius_variation;
  budget->Charge(
      2.0 * rev.segments *
          (arc_bound / rev.max_edge_mm + static_cast<double>(rev.exclude_s_mm.size()) + 2),
      w);
  TriangleMesh mesh = Build(w, [&] { return MakeRevolution(rev, rp); });
  if (!name.empty()) {
    const RigidTransform X = own_transform.value_or(RigidTransform());
    scope->revolutions.emplace(
        name, Scope::Axis{X * rev.base_mm, X.rotation() * rev.axis.normalized(), std::move(rp)});
  }
  return mesh;
}

std::string FormatMm(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", std::abs(v) < 5e-4 ? 0.0 : v);
  return buf;
}

// The plan's own fields: name, texts, units and weld tolerance.
void ParseHeader(const json& doc, const Where& top, Plan* plan) {
  CheckKeys(doc, top,
            {"name", "title", "description", "frame", "protected", "units", "meshes", "formats",
             "weld_mm", "transform", "primitives"});
  plan->name = String(doc, top, "name");
  if (!IsIdentifier(plan->name)) Fail(top.Field("name"), "must match [A-Za-z0-9_-]{1,64}");
  plan->title = String(doc, top, "title");
  plan->description = StringOr(doc, top, "description", "");
  plan->frame = String(doc, top, "frame");
  plan->protected_text = String(doc, top, "protected");
  if (StringOr(doc, top, "units", "mm") != "mm")
    Fail(top.Field("units"), "only \"mm\" is supported");
  plan->weld_mm = NumberOr(doc, top, "weld_mm", 1e-6);
  if (plan->weld_mm < 0) Fail(top.Field("weld_mm"), "must be >= 0");
}

// "formats": the mesh formats written, in order, without repeats.
std::vector<std::string> ParseFormats(const json& doc, const Where& top) {
  const json* f = Find(doc, "formats");
  if (!f) return {"stl", "ply"};
  if (!f->is_array() || f->empty()) Fail(top.Field("formats"), "expected a non-empty array");
  std::vector<std::string> formats;
  for (std::size_t i = 0; i < f->size(); ++i) {
    const std::string where = top.Field("formats") + "[" + std::to_string(i) + "]";
    if (!(*f)[i].is_string()) Fail(where, "expected \"stl\", \"ply\" or \"obj\"");
    const std::string fmt = (*f)[i].get<std::string>();
    if (fmt != "stl" && fmt != "ply" && fmt != "obj") {
      Fail(where, "unknown format '" + fmt + "' (expected stl, ply or obj)");
    }
    if (std::find(formats.begin(), formats.end(), fmt) == formats.end()) formats.push_back(fmt);
  }
  return formats;
}

// "meshes": the declared output meshes; returns name -> index in plan->meshes.
std::map<std::string, std::size_t> ParseMeshes(const json& doc, const Where& top, Plan* plan) {
  const json& meshes = Require(doc, top, "meshes");
  if (!meshes.is_object() || meshes.empty()) {
    Fail(top.Field("meshes"), "expected an object {\"<mesh name>\": \"<description>\", ...}");
  }
  std::map<std::string, std::size_t> mesh_index;
  for (const auto& [key, value] : meshes.items()) {
    const std::string where = top.Field("meshes") + "." + key;
    if (!IsIdentifier(key)) Fail(where, "a mesh name must match [A-Za-z0-9_-]{1,64}");
    if (!value.is_string()) Fail(where, "expected a description string, got " + Kind(value));
    mesh_index[key] = plan->meshes.size();
    plan->meshes.push_back({key, value.get<std::string>(), {}});
  }
  return mesh_index;
}

// A point or a line: construction only, named, visible to later primitives.
void ParseConstruction(const json& p, const Where& w, const std::string& type,
                       const std::string& name, Scope* scope) {
  if (name.empty()) Fail(w.text, "missing field 'name' (a " + type + " is referenced by name)");
  if (Find(p, "in")) Fail(w.Field("in"), "a " + type + " is construction only (no triangles)");
  if (type == "point") {
    CheckKeys(p, w, {"type", "name", "at_mm"});
    scope->points[name] = Position(Require(p, w, "at_mm"), w.Field("at_mm"), *scope);
    return;
  }
  CheckKeys(p, w, {"type", "name", "through_mm", "direction", "from_mm", "to_mm"});
  Scope::Line line;
  if (Find(p, "through_mm")) {
    if (Find(p, "from_mm") || Find(p, "to_mm")) {
      Fail(w.text, "give either through_mm + direction or from_mm + to_mm");
    }
    line.through = Position(p["through_mm"], w.Field("through_mm"), *scope);
    line.direction = Direction(Require(p, w, "direction"), w.Field("direction"), *scope);
  } else {
    if (Find(p, "direction")) Fail(w.Field("direction"), "needs through_mm, not from_mm");
    line.through = Position(Require(p, w, "from_mm"), w.Field("from_mm"), *scope);
    const Eigen::Vector3d to = Position(Require(p, w, "to_mm"), w.Field("to_mm"), *scope);
    if ((to - line.through).norm() < 1e-9) Fail(w.Field("to_mm"), "equals from_mm");
    line.direction = (to - line.through).normalized();
  }
  scope->lines[name] = line;
}

// "in": the declared meshes that receive a surface (the only one by default).
std::vector<std::size_t> ParseTargets(const json& p, const Where& w,
                                      const std::map<std::string, std::size_t>& mesh_index) {
  const json* in = Find(p, "in");
  if (!in) {
    if (mesh_index.size() != 1) {
      Fail(w.text, "missing field 'in' (which of the declared meshes receive this surface)");
    }
    return {0};
  }
  std::vector<std::string> list;
  if (in->is_string()) {
    list.push_back(in->get<std::string>());
  } else if (in->is_array() && !in->empty()) {
    for (const auto& item : *in) {
      if (!item.is_string()) Fail(w.Field("in"), "expected mesh names");
      list.push_back(item.get<std::string>());
    }
  } else {
    Fail(w.Field("in"), "expected a mesh name or an array of mesh names");
  }
  std::vector<std::size_t> targets;
  for (const auto& m : list) {
    const auto it = mesh_index.find(m);
    if (it == mesh_index.end()) {
      Fail(w.Field("in"), "unknown mesh '" + m + "' (declare it in \"meshes\")");
    }
    targets.push_back(it->second);
  }
  return targets;
}

// The triangles of one surface primitive, in its own transform.
TriangleMesh BuildSurface(const json& p, const Where& w, const std::string& type,
                          const std::string& name, const std::optional<RigidTransform>& own,
                          Scope* scope, TriangleBudget* budget) {
  if (type == "plane") return BuildPlane(p, w, *scope, budget);
  if (type == "box") return BuildBox(p, w, *scope, budget);
  if (type == "sphere") return BuildSphere(p, w, *scope, budget);
  if (type == "cylinder") return BuildCylinder(p, w, *scope, budget);
  if (type == "revolution") return BuildRevolution(p, w, scope, own, name, budget);
  Fail(w.Field("type"), "unknown primitive type '" + type +
                            "' (expected point, line, plane, box, sphere, cylinder, "
                            "revolution)");
}

// primitives[i]: its type and name, then a construction element or a surface
// appended to its target meshes.
void ParsePrimitive(const json& p, const std::string& index,
                    const std::map<std::string, std::size_t>& mesh_index, Scope* scope,
                    TriangleBudget* budget, Plan* plan) {
  if (!p.is_object()) Fail(index, "expected an object, got " + Kind(p));
  const Where bare{index};
  const std::string type = String(p, bare, "type");
  std::string name;
  if (Find(p, "name")) {
    name = String(p, bare, "name");
    if (!IsIdentifier(name)) Fail(bare.Field("name"), "must match [A-Za-z0-9_-]{1,64}");
    if (!scope->names.insert(name).second) {
      Fail(bare.Field("name"), "'" + name + "' is already used by an earlier primitive");
    }
  }
  const Where w{index + " (" + type + (name.empty() ? "" : " '" + name + "'") + ")"};
  if (type == "point" || type == "line") {
    ParseConstruction(p, w, type, name, scope);
    return;
  }
  const std::vector<std::size_t> targets = ParseTargets(p, w, mesh_index);
  std::optional<RigidTransform> own;
  if (const json* t = Find(p, "transform")) own = ParseTransform(*t, w.Field("transform"));
  budget->set_copies(targets.size());
  TriangleMesh mesh = BuildSurface(p, w, type, name, own, scope, budget);
  if (own) mesh.Transform(*own);
  for (std::size_t t : targets) plan->meshes[t].mesh.Append(mesh);
}

}  // namespace

Plan ParsePlan(std::string_view json_text, const std::string& source_name,
               const PlanOptions& options) {
  const json doc = ParseExternalJson<json>(json_text, source_name, "malformed JSON");
  const Where top{source_name};
  if (!doc.is_object()) Fail(source_name, "expected a JSON object at the top level");
  Plan plan;
  plan.source = source_name;
  ParseHeader(doc, top, &plan);
  plan.formats = ParseFormats(doc, top);
  const std::map<std::string, std::size_t> mesh_index = ParseMeshes(doc, top, &plan);

  std::optional<RigidTransform> X_KP;
  if (const json* t = Find(doc, "transform")) X_KP = ParseTransform(*t, top.Field("transform"));

  const json& primitives = Require(doc, top, "primitives");
  if (!primitives.is_array() || primitives.empty()) {
    Fail(top.Field("primitives"), "expected a non-empty array of primitives");
  }
  Scope scope;
  TriangleBudget budget(options.max_triangles);
  for (std::size_t i = 0; i < primitives.size(); ++i) {
    ParsePrimitive(primitives[i], source_name + ": primitives[" + std::to_string(i) + "]",
                   mesh_index, &scope, &budget, &plan);
  }

  for (auto& m : plan.meshes) {
    ATC_THROW_UNLESS(!m.mesh.faces.empty(),
                     source_name << ": meshes." << m.name << ": no primitive goes into this mesh");
    if (X_KP) m.mesh.Transform(*X_KP);
    WeldVertices(&m.mesh, plan.weld_mm);
  }
  return plan;
}

Plan LoadPlan(const std::filesystem::path& path) {
  return ParsePlan(ReadFileToString(path), path.string());
}

std::string PlanReadme(const Plan& plan, const std::string& plan_file_name) {
  std::ostringstream out;
  out << "# " << plan.title << "\n\n";
  out << "Generated by `atc plan " << plan_file_name << "` (ATC " << kVersion
      << "); edit the plan and regenerate instead of editing these files.\n\n";
  if (!plan.description.empty()) out << plan.description << "\n\n";
  out << "## Frame and units\n\n" << plan.frame << " Units: millimetres.\n\n";
  out << "## What is protected\n\n" << plan.protected_text << "\n\n";
  out << "Triangle normals point from the protected material into the free (milled or air) "
         "space. Constraint meshes are surfaces, not solids: open edges are expected.\n\n";
  out << "## Files\n\n";
  out << "| mesh | files | triangles | vertices | components | open edges | non-manifold edges "
         "| bbox min (mm) | bbox max (mm) | area (mm^2) |\n";
  out << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& m : plan.meshes) {
    const geometry::MeshStats s = geometry::AnalyzeMesh(m.mesh);
    std::string files;
    for (const auto& f : plan.formats)
      files += (files.empty() ? "" : ", ") + ("`" + m.name + "." + f + "`");
    char area[32];
    std::snprintf(area, sizeof(area), "%.1f", s.area_mm2);
    out << "| " << m.name << " | " << files << " | " << s.triangles << " | " << s.vertices << " | "
        << s.components << " | " << s.boundary_edges << " | " << s.non_manifold_edges << " | "
        << FormatMm(s.bbox_min.x()) << ", " << FormatMm(s.bbox_min.y()) << ", "
        << FormatMm(s.bbox_min.z()) << " | " << FormatMm(s.bbox_max.x()) << ", "
        << FormatMm(s.bbox_max.y()) << ", " << FormatMm(s.bbox_max.z()) << " | " << area << " |\n";
  }
  out << "\n";
  for (const auto& m : plan.meshes) out << "- `" << m.name << "`: " << m.description << "\n";
  return out.str();
}

std::vector<std::filesystem::path> WritePlan(const Plan& plan, const std::filesystem::path& out_dir,
                                             const std::string& plan_file_name) {
  std::vector<std::filesystem::path> written;
  for (const auto& m : plan.meshes) {
    for (const auto& f : plan.formats) {
      const auto path = out_dir / (m.name + "." + f);
      geometry::SaveMesh(m.mesh, path);
      written.push_back(path);
    }
  }
  const auto readme = out_dir / "README.md";
  WriteFileAtomically(readme, PlanReadme(plan, plan_file_name));
  written.push_back(readme);
  return written;
}

}  // namespace atc::datasets
