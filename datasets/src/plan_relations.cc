// Relations that snap a plane or a line to earlier primitives (plan_internal.h),
// as OrthoCAD does when the surgeon plans with a pointer (paper Sec. 2.2):
// a cut plane parallel to a digitized flat at a given offset, a plane through
// a divot perpendicular to a digitized axis, a line parallel to another. With
// a "fit" the relations constrain the least-squares fit (plan_fit.cc); without
// one they snap the declared normal, direction or point.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"

#include "plan_internal.h"

namespace atc::datasets::internal {
namespace {

using Kind = DirectionConstraint::Kind;

// A given direction closer than this to what it must be projected away from,
// or to perpendicular to a fixed direction whose sign it picks, is a guess.
constexpr double kMinAngleDeg = 5.0;

std::string Deg(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g", v);
  return buf;
}

// An earlier primitive a relation names: its type and its direction (a
// line's direction, a plane's normal) or position (a point's).
struct Reference {
  std::string type;
  Eigen::Vector3d point;
  Eigen::Vector3d direction;
};

// The allowed types as words for the messages: "plane or line".
std::string Kinds(std::initializer_list<std::string_view> allowed) {
  std::string s;
  std::size_t i = 0;
  for (std::string_view t : allowed) {
    s += (i == 0 ? "" : (i + 1 == allowed.size() ? " or " : ", ")) + std::string(t);
    ++i;
  }
  return s;
}

Reference Resolve(const PrimitiveFields& p, std::string_view key, const std::string& own_name,
                  const Scope& scope, std::initializer_list<std::string_view> allowed) {
  const std::string name = p.f.String(key);
  const std::string kinds = Kinds(allowed);
  if (!own_name.empty() && name == own_name) {
    FailAt(p, key,
           "'" + name + "' is this primitive itself; a " + kinds +
               " it relates to must be an earlier primitive");
  }
  const auto type = scope.types.find(name);
  if (type == scope.types.end()) {
    FailAt(p, key,
           "unknown " + kinds + " '" + name +
               "' (references resolve to earlier primitives only: declare it before this one)");
  }
  if (std::find(allowed.begin(), allowed.end(), type->second) == allowed.end()) {
    FailAt(p, key, "'" + name + "' is a " + type->second + ", expected a " + kinds);
  }
  Reference r{type->second, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  if (r.type == "point") r.point = scope.points.at(name);
  if (r.type == "line") {
    r.point = scope.lines.at(name).through;
    r.direction = scope.lines.at(name).direction;
  }
  if (r.type == "plane") {
    r.point = scope.planes.at(name).point;
    r.direction = scope.planes.at(name).normal;
  }
  return r;
}

void Append(std::string* text, const std::string& part) {
  *text += (text->empty() ? "" : ", ") + part;
}

// "parallel_to" and "perpendicular_to": each either fixes the normal (a
// plane) or direction (a line) to +-v, or makes it perpendicular to v. Two
// perpendicularities fix it to their cross product.
void ReadDirectionRelations(const PrimitiveFields& p, const std::string& type,
                            const std::string& name, const Scope& scope, Relations* out,
                            std::optional<Reference>* parallel_plane) {
  const std::string what = type == "plane" ? "normal" : "direction";
  std::vector<std::pair<std::string_view, Eigen::Vector3d>> perpendicular;
  std::optional<std::string_view> fixed_by;
  for (std::string_view key : {"parallel_to", "perpendicular_to"}) {
    if (!p.f.Has(key)) continue;
    const bool parallel = key == "parallel_to";
    if (!parallel && p.f.Has("parallel_to") &&
        p.f.String("parallel_to") == p.f.String("perpendicular_to")) {
      FailAt(p, key,
             "names '" + p.f.String(key) + "' as 'parallel_to' does: a " + type +
                 " cannot be both parallel and perpendicular to it");
    }
    const Reference ref = Resolve(p, key, name, scope, {"plane", "line"});
    if (parallel && ref.type == "plane") *parallel_plane = ref;
    Append(&out->text, std::string(parallel ? "parallel" : "perpendicular") + " to " + ref.type +
                           " '" + p.f.String(key) + "'");
    // A plane parallel to a plane, or perpendicular to a line, has its
    // normal along the reference; a line likewise when parallel to a line or
    // perpendicular to a plane. The other cases only forbid one direction.
    const bool fixes = parallel == (ref.type == type);
    if (fixes && (fixed_by || !perpendicular.empty())) {
      FailAt(p, key,
             "contradicts or repeats '" +
                 std::string(fixed_by ? *fixed_by : perpendicular[0].first) +
                 "': this relation fixes the " + what + " by itself (give one of them)");
    }
    if (!fixes && fixed_by) {
      FailAt(p, key,
             "contradicts or repeats '" + std::string(*fixed_by) + "', which fixes the " + what +
                 " already (give one of them)");
    }
    if (fixes) {
      out->direction = {Kind::kFixed, ref.direction};
      fixed_by = key;
    } else {
      perpendicular.emplace_back(key, ref.direction);
    }
  }
  if (perpendicular.size() == 1) out->direction = {Kind::kPerpendicular, perpendicular[0].second};
  if (perpendicular.size() == 2) {
    const Eigen::Vector3d c = perpendicular[0].second.cross(perpendicular[1].second);
    if (!(c.norm() > std::sin(kMinAngleDeg * M_PI / 180.0))) {
      FailAt(p, "perpendicular_to",
             "with 'parallel_to' it leaves the " + what + " undefined: the two references' " +
                 "directions are within " + Deg(kMinAngleDeg) + " deg of parallel");
    }
    out->direction = {Kind::kFixed, c.normalized()};
  }
}

}  // namespace

void FailAt(const PrimitiveFields& p, std::string_view key, const std::string& what) {
  throw Error(p.Where(key) + ": " + what);
}

Relations ReadRelations(const PrimitiveFields& p, const std::string& type, const std::string& name,
                        const Scope& scope) {
  Relations out;
  std::optional<Reference> parallel_plane;
  ReadDirectionRelations(p, type, name, scope, &out, &parallel_plane);
  if (p.f.Has("through")) {
    const Reference ref = Resolve(p, "through", name, scope, {"point"});
    out.through = ref.point;
    Append(&out.text, "through point '" + p.f.String("through") + "'");
  }
  if (p.f.Has("offset_mm")) {
    if (type != "plane") {
      FailAt(p, "offset_mm",
             "a " + type + " takes no offset (offset_mm places a plane parallel to a plane)");
    }
    if (!parallel_plane) {
      FailAt(p, "offset_mm",
             "needs 'parallel_to' naming a plane: the plane the offset is measured from");
    }
    if (out.through) {
      FailAt(p, "offset_mm", "'through' places the plane already: give one of the two");
    }
    const double d = p.f.Number("offset_mm", FieldRange::Any());
    out.offset_origin = parallel_plane->point + d * parallel_plane->direction;
    char buf[48];
    std::snprintf(buf, sizeof(buf), "offset %.6g mm", d);
    Append(&out.text, buf);
  }
  return out;
}

Eigen::Vector3d SnappedDirection(const PrimitiveFields& p, std::string_view key,
                                 const Relations& relations, const Scope& scope) {
  const DirectionConstraint& dc = relations.direction;
  if (dc.kind == Kind::kFree) return ReadDirection(p.f, key, scope);
  if (dc.kind == Kind::kFixed) {
    if (!p.f.Has(key)) return dc.v;
    const Eigen::Vector3d hint = ReadDirection(p.f, key, scope);
    const double c = hint.dot(dc.v);
    if (!(std::abs(c) > std::sin(kMinAngleDeg * M_PI / 180.0))) {
      FailAt(p, key,
             "is within " + Deg(kMinAngleDeg) +
                 " deg of perpendicular to the direction the relations fix: which sign is meant "
                 "is ambiguous (it only picks the sign; it may be left out)");
    }
    return c < 0 ? Eigen::Vector3d(-dc.v) : dc.v;
  }
  const Eigen::Vector3d given = ReadDirection(p.f, key, scope);
  const Eigen::Vector3d projected = given - given.dot(dc.v) * dc.v;
  if (!(projected.norm() > std::sin(kMinAngleDeg * M_PI / 180.0))) {
    FailAt(p, key,
           "is within " + Deg(kMinAngleDeg) +
               " deg of the direction the relations make it perpendicular to: its projection is "
               "undefined");
  }
  return projected.normalized();
}

}  // namespace atc::datasets::internal
