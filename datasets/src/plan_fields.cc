// The field readers of a plan (plan_internal.h): positions, directions,
// transforms, facings and planar shapes, each through JsonFields.
#include <algorithm>
#include <cmath>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"

#include "plan_internal.h"

namespace atc::datasets::internal {
namespace {

using json = nlohmann::json;

constexpr const char* kPositionKinds =
    "a position: [x, y, z] in mm, a point name, {\"on\": line, \"at_mm\": t} or "
    "{\"from\": point, \"offset_mm\": [dx, dy, dz]}";

Eigen::Vector3d Vector3(const JsonFields& f, std::string_view key) {
  const std::vector<double> v = f.Numbers(key, 3, FieldRange::Any());
  return {v[0], v[1], v[2]};
}

}  // namespace

void RejectUnknownOf(const JsonFields& f, std::initializer_list<std::string_view> known) {
  std::vector<std::string> keys(known.begin(), known.end());
  keys.emplace_back("note");
  keys.emplace_back("comment");
  f.RejectUnknown(keys);
}

bool IsIdentifier(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

std::string ReadName(const JsonFields& f, std::string_view key) {
  std::string s = f.String(key);
  if (!IsIdentifier(s)) {
    f.Expected(key, "a name of 1 to 64 characters A-Z, a-z, 0-9, '_' or '-'", f.Value(key));
  }
  return s;
}

Eigen::Vector3d ReadPosition(const JsonFields& f, std::string_view key, const Scope& scope) {
  const json& v = f.Value(key);
  if (v.is_array()) return Vector3(f, key);
  if (v.is_string()) {
    const auto it = scope.points.find(v.get<std::string>());
    if (it == scope.points.end()) {
      f.Fail(key, "unknown point " + JsonFields::Shown(v) +
                      " (points must be declared before they are used)");
    }
    return it->second;
  }
  if (!v.is_object()) f.Expected(key, kPositionKinds, v);
  const JsonFields p = f.Object(key);
  if (p.Has("on")) {
    RejectUnknownOf(p, {"on", "at_mm"});
    const auto it = scope.lines.find(p.String("on"));
    if (it == scope.lines.end()) {
      p.Fail("on", "unknown line " + JsonFields::Shown(p.Value("on")) +
                       " (lines must be declared before they are used)");
    }
    return it->second.through + p.Number("at_mm", FieldRange::Any()) * it->second.direction;
  }
  if (p.Has("from")) {
    RejectUnknownOf(p, {"from", "offset_mm"});
    const Eigen::Vector3d from = ReadPosition(p, "from", scope);
    return from + Vector3(p, "offset_mm");
  }
  f.Expected(key, kPositionKinds, v);
}

Eigen::Vector3d ReadDirection(const JsonFields& f, std::string_view key, const Scope& scope) {
  const json& v = f.Value(key);
  if (v.is_array()) {
    const Eigen::Vector3d d = Vector3(f, key);
    if (d.norm() < 1e-12) f.Fail(key, "expected a non-zero direction, got " + v.dump());
    return d.normalized();
  }
  if (!v.is_string()) {
    f.Expected(key, "a direction: [x, y, z], an axis name like \"+z\" or a line name", v);
  }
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
    f.Fail(key, "unknown line " + JsonFields::Shown(json(s)) +
                    " (a direction is [x, y, z], +x/-x/+y/-y/+z/-z, or a declared line name, "
                    "'-name' reversed)");
  }
  return sign * it->second.direction;
}

Eigen::Vector3d ReadDirection(const JsonFields& f, std::string_view key, const Scope& scope,
                              const Eigen::Vector3d& fallback) {
  return f.Has(key) ? ReadDirection(f, key, scope) : fallback;
}

geometry::RigidTransform ReadTransform(const JsonFields& parent, std::string_view key) {
  const JsonFields f = parent.Object(key);
  RejectUnknownOf(f, {"translation_mm", "rotation_vector_deg"});
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  if (f.Has("translation_mm")) t = Vector3(f, "translation_mm");
  if (f.Has("rotation_vector_deg")) {
    const Eigen::Vector3d rv = Vector3(f, "rotation_vector_deg") * M_PI / 180.0;
    if (rv.norm() > 0) R = Eigen::AngleAxisd(rv.norm(), rv.normalized()).toRotationMatrix();
  }
  return geometry::RigidTransform(R, t);
}

Facing ReadFacing(const JsonFields& f) {
  if (!f.Has("normals")) return Facing::kOutward;
  return f.Choice("normals", {"outward", "inward"}) == "inward" ? Facing::kInward
                                                                : Facing::kOutward;
}

namespace {

// "radius_mm": {"section_of": revolution, "margin_mm": m}, a section of a
// declared revolution (OrthoCAD-style snapping): the radius of the surface
// where this plane cuts its axis at right angles, plus a margin.
double SectionRadius(const JsonFields& f, const Scope& scope, const Eigen::Vector3d& point,
                     const Eigen::Vector3d& normal) {
  const JsonFields r = f.Object("radius_mm");
  RejectUnknownOf(r, {"section_of", "margin_mm"});
  const std::string name = r.String("section_of");
  const auto it = scope.revolutions.find(name);
  if (it == scope.revolutions.end()) {
    r.Fail("section_of", "unknown revolution " + JsonFields::Shown(r.Value("section_of")) +
                             " (declare it before)");
  }
  const auto& rev = it->second;
  if (normal.normalized().cross(rev.axis).norm() > 1e-9) {
    r.Fail("section_of", "the plane normal must be parallel to the axis of '" + name + "'");
  }
  const Eigen::Vector3d d = point - rev.base;
  const double s = d.dot(rev.axis);
  if ((d - s * rev.axis).norm() > 1e-6) {
    r.Fail("section_of", "the plane point must lie on the axis of '" + name + "'");
  }
  const double section = rev.profile.RadiusAt(s);
  if (!(section > 0)) {
    r.Fail("section_of", "'" + name + "' has no section at s = " + std::to_string(s) + " mm");
  }
  const double radius = section + r.Number("margin_mm", 0.0, FieldRange::Any());
  if (!(radius > 0)) {
    r.Fail("margin_mm", "expected a margin above -" + std::to_string(section) +
                            " mm (the section's radius), got " +
                            JsonFields::Shown(r.Value("margin_mm")));
  }
  return radius;
}

}  // namespace

PlanarShape ReadShape(const JsonFields& f, const Scope& scope, const Eigen::Vector3d& point,
                      const Eigen::Vector3d& normal, int default_segments) {
  PlanarShape shape;
  if (f.Has("size_mm") == f.Has("radius_mm")) {
    f.Fail("", "give exactly one of 'size_mm' (rectangle [w, h]) and 'radius_mm' (circle)");
  }
  if (f.Has("size_mm")) {
    shape.kind = PlanarShape::Kind::kRectangle;
    const std::vector<double> size = f.Numbers("size_mm", 2, FieldRange::Above(0));
    shape.size_mm = Eigen::Vector2d(size[0], size[1]);
    return shape;
  }
  shape.kind = PlanarShape::Kind::kCircle;
  shape.segments = static_cast<int>(f.Integer("segments", default_segments, 3, 100000));
  const json& radius = f.Value("radius_mm");
  if (radius.is_object()) {
    shape.radius_mm = SectionRadius(f, scope, point, normal);
  } else if (radius.is_number()) {
    shape.radius_mm = f.Number("radius_mm", FieldRange::Above(0));
  } else {
    f.Expected("radius_mm", "a number > 0 or {\"section_of\": revolution, \"margin_mm\": m}",
               radius);
  }
  return shape;
}

unsigned ReadOpenFaces(const JsonFields& f) {
  if (!f.Has("open")) return 0;
  static const std::map<std::string, unsigned> kFaces = {{"-x", kBoxMinusX}, {"+x", kBoxPlusX},
                                                         {"-y", kBoxMinusY}, {"+y", kBoxPlusY},
                                                         {"-z", kBoxMinusZ}, {"+z", kBoxPlusZ}};
  const std::vector<std::string> faces = f.Strings("open");
  unsigned mask = 0;
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const auto it = kFaces.find(faces[i]);
    if (it == kFaces.end()) {
      f.Expected("open[" + std::to_string(i) + "]", "one of: -x, +x, -y, +y, -z, +z",
                 json(faces[i]));
    }
    mask |= it->second;
  }
  return mask;
}

}  // namespace atc::datasets::internal
