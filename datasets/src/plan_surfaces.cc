// The surface primitives of a plan (plan_internal.h): plane, box, sphere,
// cylinder and revolution, each read through JsonFields, charged to the
// triangle budget and then built.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/geometry/primitives.h"

#include "plan_internal.h"

namespace atc::datasets::internal {

using geometry::RigidTransform;
using geometry::TriangleMesh;

void TriangleBudget::Charge(double estimate, const std::string& where) {
  const double need = estimate * copies_;
  if (!(used_ + need <= max_)) {
    char buf[160];
    std::snprintf(buf, sizeof(buf),
                  "about %.3g triangles, more than the %.0f left of the plan's budget of %.0f",
                  need, max_ - used_, max_);
    throw Error(where + ": " + buf + " (fewer segments, rings or cells, or a larger max_edge_mm)");
  }
  used_ += need;
}

namespace {

// Runs a geometry builder and prefixes its errors with the primitive's place.
template <typename F>
TriangleMesh Build(const std::string& where, F&& f) {
  try {
    return f();
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
}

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

int IntegerOf(const JsonFields& f, std::string_view key, int fallback, int lo, int hi) {
  return static_cast<int>(f.Integer(key, fallback, lo, hi));
}

// A plane fitted to "fit.points_csv", constrained by its relations: "normal"
// is the side hint (optional when the relations fix the normal), a given
// "point_mm" (the outline's centre) is projected onto the fitted plane.
void FitPlane(const PrimitiveFields& p, const std::string& name, const Relations& relations,
              Scope* scope, PlanarRegion* region) {
  if (relations.Complete()) {
    FailAt(p, "fit",
           "the relations (" + relations.text +
               ") fix the plane completely: nothing is left to fit (drop 'fit' or a relation)");
  }
  using Kind = DirectionConstraint::Kind;
  // Parameters left to the fit: the normal's (2, 1 or 0) and the offset's
  // (1, or 0 through a point); each point adds one equation.
  const int normal_dof = relations.direction.kind == Kind::kFree            ? 2
                         : relations.direction.kind == Kind::kPerpendicular ? 1
                                                                            : 0;
  const std::size_t min_points = static_cast<std::size_t>(normal_dof + (relations.through ? 0 : 1));
  PlanFit fit;
  const FitPoints pts = ReadFitPoints(p, "plane", name, min_points, *scope, &fit);
  std::optional<Eigen::Vector3d> hint;
  if (p.f.Has("normal") || relations.direction.kind != Kind::kFixed) {
    hint = ReadDirection(p.f, "normal", *scope);
  }
  FitPlaneTo(pts, hint, relations, p.Where("fit"), &fit);
  region->normal = fit.direction;
  region->point_mm = fit.point_mm;
  if (p.f.Has("point_mm")) {
    const Eigen::Vector3d q = ReadPosition(p.f, "point_mm", *scope);
    region->point_mm = q - (q - fit.point_mm).dot(fit.direction) * fit.direction;
  }
  scope->fits.push_back(std::move(fit));
}

// A declared plane snapped to its relations: the normal as SnappedDirection,
// the plane through the "through" point or at the offset, and a given
// "point_mm" projected onto it (the snapping point by default).
void SnapPlane(const PrimitiveFields& p, const Relations& relations, const Scope& scope,
               PlanarRegion* region) {
  region->normal = SnappedDirection(p, "normal", relations, scope);
  const std::optional<Eigen::Vector3d> on =
      relations.through ? relations.through : relations.offset_origin;
  if (!on) {
    region->point_mm = ReadPosition(p.f, "point_mm", scope);
    return;
  }
  const Eigen::Vector3d q = p.f.Has("point_mm") ? ReadPosition(p.f, "point_mm", scope) : *on;
  region->point_mm = q - (q - *on).dot(region->normal) * region->normal;
}

TriangleMesh BuildPlane(const PrimitiveFields& p, const std::string& name,
                        const std::optional<RigidTransform>& own, Scope* scope_ptr,
                        TriangleBudget* budget) {
  const JsonFields& f = p.f;
  const Scope& scope = *scope_ptr;
  RejectUnknownOf(f, {"type", "name", "in", "transform", "point_mm", "normal", "u_axis", "size_mm",
                      "radius_mm", "segments", "hole", "max_edge_mm", "fit", "parallel_to",
                      "perpendicular_to", "through", "offset_mm"});
  const Relations relations = ReadRelations(p, "plane", name, scope);
  if (!relations.text.empty() && own) {
    FailAt(p, "transform",
           "a plane with relations is snapped in the plan frame, where its references are: give "
           "no 'transform'");
  }
  PlanarRegion region;
  if (HasFit(f, {})) {
    FitPlane(p, name, relations, scope_ptr, &region);
  } else {
    SnapPlane(p, relations, scope, &region);
  }
  if (!name.empty()) {
    // Later relations see the plane where its triangles are.
    Scope::Plane plane{region.point_mm, region.normal};
    if (own) plane = {(*own) * region.point_mm, own->rotation() * region.normal};
    scope_ptr->planes[name] = plane;
  }
  region.u_axis = ReadDirection(f, "u_axis", scope, Eigen::Vector3d::Zero());
  region.outline = ReadShape(f, scope, region.point_mm, region.normal, 64);
  if (const auto hole = f.OptionalObject("hole")) {
    RejectUnknownOf(*hole, {"size_mm", "radius_mm", "centre_mm", "segments"});
    PlanarShape shape = ReadShape(*hole, scope, region.point_mm, region.normal, 64);
    if (hole->Has("centre_mm")) {
      const std::vector<double> c = hole->Numbers("centre_mm", 2, FieldRange::Any());
      shape.centre_mm = Eigen::Vector2d(c[0], c[1]);
    }
    region.hole = shape;
  }
  const double extent = region.outline.kind == PlanarShape::Kind::kCircle
                            ? 2.0 * region.outline.radius_mm
                            : region.outline.size_mm.minCoeff();
  region.max_edge_mm = f.Number("max_edge_mm", extent / 8.0, FieldRange::Above(0));
  if (const auto n = PlaneTriangles(region)) budget->Charge(*n, p.Where());
  return Build(p.Where(), [&] { return MakePlanarRegion(region); });
}

TriangleMesh BuildBox(const PrimitiveFields& p, const Scope& scope, TriangleBudget* budget) {
  const JsonFields& f = p.f;
  RejectUnknownOf(
      f, {"type", "name", "in", "transform", "min_mm", "max_mm", "open", "cells", "normals"});
  const Eigen::Vector3d lo = ReadPosition(f, "min_mm", scope);
  const Eigen::Vector3d hi = ReadPosition(f, "max_mm", scope);
  if ((hi - lo).minCoeff() <= 0) f.Fail("max_mm", "expected a corner above min_mm on every axis");
  const int cells = IntegerOf(f, "cells", 1, 1, 1000);
  const unsigned open = ReadOpenFaces(f);
  const Facing facing = ReadFacing(f);
  budget->Charge(12.0 * cells * cells, p.Where());
  return Build(p.Where(), [&] { return MakeBoxSurface(lo, hi, cells, open, facing); });
}

// A sphere fitted to "fit.points_csv"; a given "radius_mm" fixes the radius.
std::pair<Eigen::Vector3d, double> FitSphere(const PrimitiveFields& p, const std::string& name,
                                             Scope* scope) {
  const double fixed = p.f.Has("radius_mm") ? p.f.Number("radius_mm", FieldRange::Above(0)) : 0.0;
  PlanFit fit;
  const FitPoints pts = ReadFitPoints(p, "sphere", name, 4, *scope, &fit);
  FitSphereTo(pts, fixed, p.Where("fit"), &fit);
  std::pair<Eigen::Vector3d, double> out{fit.point_mm, fit.radius_mm};
  scope->fits.push_back(std::move(fit));
  return out;
}

TriangleMesh BuildSphere(const PrimitiveFields& p, const std::string& name, Scope* scope_ptr,
                         TriangleBudget* budget) {
  const JsonFields& f = p.f;
  const Scope& scope = *scope_ptr;
  RejectUnknownOf(f, {"type", "name", "in", "transform", "centre_mm", "radius_mm", "cap", "rings",
                      "segments", "subdivisions", "u_axis", "normals", "fit"});
  const std::pair<Eigen::Vector3d, double> centre_radius =
      HasFit(f, {"centre_mm"})
          ? FitSphere(p, name, scope_ptr)
          : std::pair<Eigen::Vector3d, double>{ReadPosition(f, "centre_mm", scope),
                                               f.Number("radius_mm", FieldRange::Above(0))};
  const Eigen::Vector3d c = centre_radius.first;
  const double r = centre_radius.second;
  const Facing facing = ReadFacing(f);
  if (const auto cap = f.OptionalObject("cap")) {
    RejectUnknownOf(*cap, {"axis", "max_polar_deg"});
    if (f.Has("subdivisions")) f.Fail("subdivisions", "applies to full spheres only");
    const Eigen::Vector3d axis = ReadDirection(*cap, "axis", scope);
    const double deg = cap->Number("max_polar_deg", FieldRange::AboveUpTo(0, 180));
    const int rings = IntegerOf(f, "rings", 16, 1, 10000);
    const int segments = IntegerOf(f, "segments", 64, 3, 100000);
    const Eigen::Vector3d u = ReadDirection(f, "u_axis", scope, Eigen::Vector3d::Zero());
    budget->Charge(2.0 * rings * segments, p.Where());
    return Build(p.Where(), [&] {
      return MakeSphereCapAbout(c, r, axis, deg * M_PI / 180.0, rings, segments, facing, u);
    });
  }
  for (const char* key : {"rings", "segments", "u_axis"}) {
    if (f.Has(key)) f.Fail(key, "applies to caps only (full spheres use subdivisions)");
  }
  const int subdivisions = IntegerOf(f, "subdivisions", 3, 0, 7);
  budget->Charge(20.0 * std::pow(4.0, subdivisions), p.Where());
  TriangleMesh mesh = Build(p.Where(), [&] { return geometry::MakeIcosphere(c, r, subdivisions); });
  if (facing == Facing::kInward) {
    for (auto& face : mesh.faces) std::swap(face[1], face[2]);
  }
  return mesh;
}

// "caps" of a cylinder: disks at its "base" and/or "top".
void AddCylinderCaps(const PrimitiveFields& p, const Eigen::Vector3d& base,
                     const Eigen::Vector3d& axis, const Eigen::Vector3d& u, double h,
                     const Eigen::Vector2d& radii, int segments, Facing facing,
                     TriangleBudget* budget, TriangleMesh* mesh) {
  const std::vector<std::string> caps = p.f.Strings("caps");
  for (std::size_t i = 0; i < caps.size(); ++i) {
    const std::string key = "caps[" + std::to_string(i) + "]";
    if (caps[i] != "base" && caps[i] != "top") {
      p.f.Expected(key, "one of: base, top", nlohmann::json(caps[i]));
    }
    const bool top = caps[i] == "top";
    const double r = top ? radii[1] : radii[0];
    if (!(r > 0)) {
      p.f.Fail(key, std::string("expected an end of radius > 0 for a cap, got ") +
                        (top ? "top_radius_mm" : "radius_mm") + " = 0");
    }
    PlanarRegion disk;
    disk.point_mm = base + (top ? h : 0.0) * axis;
    const bool out = facing == Facing::kOutward;
    disk.normal = (top == out) ? axis : Eigen::Vector3d(-axis);
    disk.u_axis = u;
    disk.outline.kind = PlanarShape::Kind::kCircle;
    disk.outline.radius_mm = r;
    disk.outline.segments = segments;
    disk.max_edge_mm = std::max(2.0 * M_PI * r / segments, 1e-3);
    if (const auto n = PlaneTriangles(disk)) budget->Charge(*n, p.Where(key));
    mesh->Append(Build(p.Where(key), [&] { return MakePlanarRegion(disk); }));
  }
}

TriangleMesh BuildCylinder(const PrimitiveFields& p, const Scope& scope, TriangleBudget* budget) {
  const JsonFields& f = p.f;
  RejectUnknownOf(
      f, {"type", "name", "in", "transform", "base_mm", "axis", "radius_mm", "top_radius_mm",
          "height_mm", "segments", "rings", "caps", "u_axis", "normals"});
  const Eigen::Vector3d base = ReadPosition(f, "base_mm", scope);
  const Eigen::Vector3d axis = ReadDirection(f, "axis", scope);
  const double r0 = f.Number("radius_mm", FieldRange::AtLeast(0));
  const double r1 = f.Number("top_radius_mm", r0, FieldRange::AtLeast(0));
  const double h = f.Number("height_mm", FieldRange::Above(0));
  const int segments = IntegerOf(f, "segments", 64, 3, 100000);
  const int rings = IntegerOf(f, "rings", 1, 1, 10000);
  const Eigen::Vector3d u_hint = ReadDirection(f, "u_axis", scope, Eigen::Vector3d::Zero());
  const Facing facing = ReadFacing(f);
  budget->Charge(2.0 * rings * segments, p.Where());
  TriangleMesh mesh = Build(p.Where(), [&] {
    return MakeFrustum(base, axis, r0, r1, h, segments, rings, facing, u_hint);
  });
  if (f.Has("caps")) {
    const Eigen::Vector3d u = u_hint.isZero(0) ? AnyPerpendicular(axis) : u_hint;
    AddCylinderCaps(p, base, axis, u, h, {r0, r1}, segments, facing, budget, &mesh);
  }
  return mesh;
}

// "profile" of a revolution; *radius_variation bounds its arc length for the
// triangle budget: r(s) rises to and falls from each piece's largest radius
// at most twice.
std::vector<ProfilePiece> ReadProfile(const JsonFields& f, double* radius_variation) {
  const std::vector<JsonFields> profile = f.Objects("profile");
  if (profile.empty()) {
    f.Fail("profile", "expected a non-empty array of sphere/cone pieces, got an empty array");
  }
  std::vector<ProfilePiece> pieces;
  *radius_variation = 0;
  for (const JsonFields& piece : profile) {
    ProfilePiece out;
    if (piece.Choice("type", {"sphere", "cone"}) == "sphere") {
      RejectUnknownOf(piece, {"type", "centre_s_mm", "radius_mm"});
      out.kind = ProfilePiece::Kind::kSphere;
      out.centre_s_mm = piece.Number("centre_s_mm", FieldRange::Any());
      out.radius_mm = piece.Number("radius_mm", FieldRange::Above(0));
    } else {
      RejectUnknownOf(piece, {"type", "s0_mm", "r0_mm", "s1_mm", "r1_mm"});
      out.kind = ProfilePiece::Kind::kCone;
      out.s0_mm = piece.Number("s0_mm", FieldRange::Any());
      out.r0_mm = piece.Number("r0_mm", FieldRange::AtLeast(0));
      out.s1_mm = piece.Number("s1_mm", FieldRange::Above(out.s0_mm));
      out.r1_mm = piece.Number("r1_mm", FieldRange::AtLeast(0));
    }
    *radius_variation += 4 * (out.kind == ProfilePiece::Kind::kSphere
                                  ? out.radius_mm
                                  : std::max(std::abs(out.r0_mm), std::abs(out.r1_mm)));
    pieces.push_back(out);
  }
  return pieces;
}

// "s_range_mm" and "exclude_s_mm": the part of the profile that is swept.
void ReadRevolutionRange(const JsonFields& f, Revolution* rev) {
  if (f.Has("s_range_mm")) {
    const std::vector<double> r = f.Numbers("s_range_mm", 2, FieldRange::Any());
    if (r[1] <= r[0]) {
      f.Fail("s_range_mm",
             "expected [from, to] with to > from, got " + f.Value("s_range_mm").dump());
    }
    rev->s_from_mm = r[0];
    rev->s_to_mm = r[1];
  }
  if (f.Has("exclude_s_mm")) {
    const nlohmann::json& ex = f.Value("exclude_s_mm");
    if (!ex.is_array()) f.Expected("exclude_s_mm", "an array of [from, to] pairs", ex);
    const std::vector<double> m = f.Matrix("exclude_s_mm", ex.size(), 2, FieldRange::Any());
    for (std::size_t i = 0; i < ex.size(); ++i) {
      rev->exclude_s_mm.emplace_back(m[2 * i], m[2 * i + 1]);
    }
  }
}

TriangleMesh BuildRevolution(const PrimitiveFields& p, Scope* scope,
                             const std::optional<RigidTransform>& own_transform,
                             const std::string& name, TriangleBudget* budget) {
  const JsonFields& f = p.f;
  RejectUnknownOf(
      f, {"type", "name", "in", "transform", "base_mm", "axis", "u_axis", "profile", "blend_mm",
          "s_range_mm", "exclude_s_mm", "segments", "max_edge_mm", "normals"});
  Revolution rev;
  rev.base_mm = ReadPosition(f, "base_mm", *scope);
  rev.axis = ReadDirection(f, "axis", *scope);
  rev.u_axis = ReadDirection(f, "u_axis", *scope, Eigen::Vector3d::Zero());
  double radius_variation = 0;
  std::vector<ProfilePiece> pieces = ReadProfile(f, &radius_variation);
  const double blend = f.Number("blend_mm", 0.0, FieldRange::AtLeast(0));
  RevolutionProfile rp(std::move(pieces), blend);
  rev.s_from_mm = rp.s_min();
  rev.s_to_mm = rp.s_max();
  ReadRevolutionRange(f, &rev);
  rev.segments = IntegerOf(f, "segments", 64, 3, 100000);
  rev.max_edge_mm = f.Number("max_edge_mm", 2.0, FieldRange::Above(0));
  rev.facing = ReadFacing(f);
  const double arc_bound = (rev.s_to_mm - rev.s_from_mm) + radius_variation;
  budget->Charge(
      2.0 * rev.segments *
          (arc_bound / rev.max_edge_mm + static_cast<double>(rev.exclude_s_mm.size()) + 2),
      p.Where());
  TriangleMesh mesh = Build(p.Where(), [&] { return MakeRevolution(rev, rp); });
  if (!name.empty()) {
    const RigidTransform X = own_transform.value_or(RigidTransform());
    scope->revolutions.emplace(
        name, Scope::Axis{X * rev.base_mm, X.rotation() * rev.axis.normalized(), std::move(rp)});
  }
  return mesh;
}

}  // namespace

TriangleMesh BuildSurface(const PrimitiveFields& p, const std::string& type,
                          const std::string& name, const std::optional<RigidTransform>& own,
                          Scope* scope, TriangleBudget* budget) {
  if (type == "plane") return BuildPlane(p, name, own, scope, budget);
  if (type == "box") return BuildBox(p, *scope, budget);
  if (type == "sphere") return BuildSphere(p, name, scope, budget);
  if (type == "cylinder") return BuildCylinder(p, *scope, budget);
  if (type == "revolution") return BuildRevolution(p, scope, own, name, budget);
  if (type == "surface") return BuildRecordedSurface(p, name, scope, budget);
  // ReadPrimitive has checked the type against this list.
  p.f.Expected("type", "one of: plane, box, sphere, cylinder, revolution, surface",
               nlohmann::json(type));
}

}  // namespace atc::datasets::internal
