#include "atc/datasets/plan.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"
#include "atc/common/version.h"
#include "atc/datasets/planning_primitives.h"
#include "atc/geometry/primitives.h"

#include "plan_internal.h"
#include "reference_data.h"

namespace atc::datasets {
namespace {

using geometry::RigidTransform;
using geometry::TriangleMesh;
using internal::PrimitiveFields;
using internal::Scope;
using internal::TriangleBudget;
using json = nlohmann::json;

std::string FormatDir(const Eigen::Vector3d& v) {
  char buf[80];
  std::snprintf(buf, sizeof(buf), "%.6f, %.6f, %.6f", v.x(), v.y(), v.z());
  return buf;
}

std::string FormatMm(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", std::abs(v) < 5e-4 ? 0.0 : v);
  return buf;
}

// The plan's own fields: name, texts, units and weld tolerance.
void ReadHeader(const JsonFields& root, Plan* plan) {
  internal::RejectUnknownOf(root, {"name", "title", "description", "frame", "protected", "units",
                                   "meshes", "formats", "weld_mm", "transform", "primitives"});
  plan->name = internal::ReadName(root, "name");
  plan->title = root.String("title");
  plan->description = root.String("description", "");
  plan->frame = root.String("frame");
  plan->protected_text = root.String("protected");
  if (root.Has("units")) root.Choice("units", {"mm"});  // The only unit.
  plan->weld_mm = root.Number("weld_mm", 1e-6, FieldRange::AtLeast(0));
}

// "formats": the mesh formats written, in order, without repeats.
std::vector<std::string> ReadFormats(const JsonFields& root) {
  if (!root.Has("formats")) return {"stl", "ply"};
  const std::vector<std::string> list = root.Strings("formats");
  if (list.empty()) {
    root.Fail("formats",
              "expected a non-empty array of formats (stl, ply, obj), got an empty array");
  }
  std::vector<std::string> formats;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string& fmt = list[i];
    if (fmt != "stl" && fmt != "ply" && fmt != "obj") {
      root.Expected("formats[" + std::to_string(i) + "]", "one of: stl, ply, obj", json(fmt));
    }
    if (std::find(formats.begin(), formats.end(), fmt) == formats.end()) formats.push_back(fmt);
  }
  return formats;
}

// "meshes": the declared output meshes; returns name -> index in plan->meshes.
std::map<std::string, std::size_t> ReadMeshes(const JsonFields& root, Plan* plan) {
  const JsonFields meshes = root.Object("meshes");
  if (meshes.json().empty()) {
    root.Fail("meshes",
              "expected an object {\"<mesh name>\": \"<description>\", ...}, got an empty object");
  }
  std::map<std::string, std::size_t> mesh_index;
  for (const auto& item : meshes.json().items()) {
    const std::string& key = item.key();
    if (!internal::IsIdentifier(key)) {
      root.Fail("meshes",
                "expected mesh names of 1 to 64 characters A-Z, a-z, 0-9, '_' or '-', got " +
                    JsonFields::Shown(json(key)));
    }
    mesh_index[key] = plan->meshes.size();
    plan->meshes.push_back({key, meshes.String(key), {}});
  }
  return mesh_index;
}

// "<file>: missing field '<path>' (<why>)": a field that is required only
// in some primitives, with the reason.
[[noreturn]] void Missing(const JsonFields& f, std::string_view key, const std::string& why) {
  throw Error(f.file() + ": missing field '" + f.PathOf(key) + "' (" + why + ")");
}

// A point (the (weighted) mean, e.g. of a divot digitized several times)
// fitted to "fit.points_csv".
void FitPoint(const JsonFields& f, const std::string& name, Scope* scope) {
  const PrimitiveFields p{f, "point '" + name + "'"};
  PlanFit fit;
  internal::FitPointTo(internal::ReadFitPoints(p, "point", name, 1, *scope, &fit), &fit);
  scope->points[name] = fit.point_mm;
  scope->fits.push_back(std::move(fit));
}

// A line fitted to "fit.points_csv" (centroid and principal direction),
// constrained by its relations.
void FitLine(const PrimitiveFields& p, const std::string& name,
             const internal::Relations& relations, Scope* scope) {
  using Kind = internal::DirectionConstraint::Kind;
  if (relations.Complete()) {
    internal::FailAt(
        p, "fit",
        "the relations (" + relations.text +
            ") fix the line completely: nothing is left to fit (drop 'fit' or a relation)");
  }
  // Two points make a free line; one does when the relations fix its
  // direction or it passes through a given point.
  const std::size_t min_points =
      relations.direction.kind == Kind::kFixed || relations.through ? 1 : 2;
  PlanFit fit;
  const internal::FitPoints pts =
      internal::ReadFitPoints(p, "line", name, min_points, *scope, &fit);
  internal::FitLineTo(pts, relations, p.Where("fit"), &fit);
  scope->lines[name] = Scope::Line{fit.point_mm, fit.direction};
  scope->fits.push_back(std::move(fit));
}

// A declared line snapped to its relations: through the "through" point or
// "through_mm", its direction as SnappedDirection.
Scope::Line SnapLine(const PrimitiveFields& p, const internal::Relations& relations,
                     const Scope& scope) {
  const JsonFields& f = p.f;
  for (const char* key : {"from_mm", "to_mm"}) {
    if (f.Has(key)) {
      internal::FailAt(p, key,
                       "a line snapped by relations is given by 'through' or 'through_mm' and "
                       "'direction', not by from_mm + to_mm");
    }
  }
  if (relations.through && f.Has("through_mm")) {
    internal::FailAt(p, "through_mm", "'through' places the line already: give one of the two");
  }
  Scope::Line line;
  line.through =
      relations.through ? *relations.through : internal::ReadPosition(f, "through_mm", scope);
  line.direction = internal::SnappedDirection(p, "direction", relations, scope);
  return line;
}

// A point or a line: construction only, named, visible to later primitives.
void ReadConstruction(const JsonFields& f, const std::string& type, const std::string& name,
                      Scope* scope) {
  if (name.empty()) Missing(f, "name", "a " + type + " is referenced by name");
  if (f.Has("in")) f.Fail("in", "a " + type + " is construction only (no triangles)");
  if (type == "point") {
    internal::RejectUnknownOf(f, {"type", "name", "at_mm", "fit"});
    if (internal::HasFit(f, {"at_mm"})) {
      FitPoint(f, name, scope);
      return;
    }
    scope->points[name] = internal::ReadPosition(f, "at_mm", *scope);
    return;
  }
  internal::RejectUnknownOf(f, {"type", "name", "through_mm", "direction", "from_mm", "to_mm",
                                "fit", "parallel_to", "perpendicular_to", "through", "offset_mm"});
  const PrimitiveFields p{f, type + " '" + name + "'"};
  const internal::Relations relations = internal::ReadRelations(p, type, name, *scope);
  if (internal::HasFit(f, {"through_mm", "direction", "from_mm", "to_mm"})) {
    FitLine(p, name, relations, scope);
    return;
  }
  if (!relations.text.empty()) {
    scope->lines[name] = SnapLine(p, relations, *scope);
    return;
  }
  Scope::Line line;
  if (f.Has("through_mm")) {
    if (f.Has("from_mm") || f.Has("to_mm")) {
      f.Fail("", "give either through_mm + direction or from_mm + to_mm");
    }
    line.through = internal::ReadPosition(f, "through_mm", *scope);
    line.direction = internal::ReadDirection(f, "direction", *scope);
  } else {
    if (f.Has("direction")) f.Fail("direction", "needs through_mm, not from_mm");
    line.through = internal::ReadPosition(f, "from_mm", *scope);
    const Eigen::Vector3d to = internal::ReadPosition(f, "to_mm", *scope);
    if ((to - line.through).norm() < 1e-9) f.Fail("to_mm", "expected a point other than from_mm");
    line.direction = (to - line.through).normalized();
  }
  scope->lines[name] = line;
}

// "in": the declared meshes that receive a surface (the only one by default).
std::vector<std::size_t> ReadTargets(const JsonFields& f,
                                     const std::map<std::string, std::size_t>& mesh_index) {
  if (!f.Has("in")) {
    if (mesh_index.size() != 1) {
      Missing(f, "in", "which of the declared meshes receive this surface");
    }
    return {0};
  }
  const json& in = f.Value("in");
  std::vector<std::string> list;
  if (in.is_string()) {
    list.push_back(f.String("in"));
  } else if (in.is_array() && !in.empty()) {
    list = f.Strings("in");
  } else {
    f.Expected("in", "a mesh name or a non-empty array of mesh names", in);
  }
  std::vector<std::size_t> targets;
  for (const auto& m : list) {
    const auto it = mesh_index.find(m);
    if (it == mesh_index.end()) {
      f.Fail("in", "unknown mesh " + JsonFields::Shown(json(m)) + " (declare it in \"meshes\")");
    }
    targets.push_back(it->second);
  }
  return targets;
}

// primitives[i]: its type and name, then a construction element or a surface
// appended to its target meshes.
void ReadPrimitive(const JsonFields& f, const std::map<std::string, std::size_t>& mesh_index,
                   Scope* scope, TriangleBudget* budget, Plan* plan) {
  const std::string type = f.Choice(
      "type", {"point", "line", "plane", "box", "sphere", "cylinder", "revolution", "surface"});
  std::string name;
  if (f.Has("name")) {
    name = internal::ReadName(f, "name");
    if (!scope->names.insert(name).second) {
      f.Fail("name", "'" + name + "' is already used by an earlier primitive");
    }
  }
  const PrimitiveFields p{f, type + (name.empty() ? "" : " '" + name + "'")};
  if (type != "plane" && type != "line") {
    for (std::string_view key : internal::kRelationKeys) {
      if (f.Has(key)) {
        internal::FailAt(p, key,
                         "a " + type +
                             " takes no relations (parallel_to, perpendicular_to, through and "
                             "offset_mm apply to planes and lines)");
      }
    }
  }
  if (!name.empty()) scope->types[name] = type;
  if (type == "point" || type == "line") {
    ReadConstruction(f, type, name, scope);
    return;
  }
  const std::vector<std::size_t> targets = ReadTargets(f, mesh_index);
  std::optional<RigidTransform> own;
  if (f.Has("transform")) own = internal::ReadTransform(f, "transform");
  budget->set_copies(targets.size());
  const std::size_t fits_before = scope->fits.size();
  TriangleMesh mesh = internal::BuildSurface(p, type, name, own, scope, budget);
  if (own) {
    mesh.Transform(*own);
    // The view shows a fit's points where its triangles are.
    for (std::size_t i = fits_before; i < scope->fits.size(); ++i) {
      for (auto& q : scope->fits[i].points_mm) q = (*own) * q;
    }
  }
  for (std::size_t t : targets) plan->meshes[t].mesh.Append(mesh);
}

std::string FormatVector(const Eigen::Vector3d& v) {
  return FormatMm(v.x()) + ", " + FormatMm(v.y()) + ", " + FormatMm(v.z());
}

// The README's table of fitted primitives with their residuals (mm), in the
// primitive's own frame.
std::string FitTable(const std::vector<PlanFit>& fits) {
  std::ostringstream out;
  out << "## Fitted primitives\n\n"
      << "Least-squares fits to digitized points; rms and max are the points' distances to the "
         "fitted primitive.";
  if (std::any_of(fits.begin(), fits.end(), [](const PlanFit& f) { return f.type == "surface"; })) {
    out << " A recorded surface interpolates its points (every vertex is one), so its rms and max "
           "are the distances of the points it left out (the others count 0).";
  }
  out << "\n\n";
  out << "| primitive | points file | n | rms (mm) | max (mm) | fitted |\n";
  out << "|---|---|---|---|---|---|\n";
  for (const PlanFit& f : fits) out << "| " << DescribeFit(f) << " |\n";
  return out.str();
}

// A recorded surface: the patch, and the points it left out.
std::string SurfaceValues(const PlanFit& fit) {
  char buf[200];
  std::snprintf(buf, sizeof(buf),
                "%zu triangles, area %.1f mm^2, longest edge %s, %zu open edges, %zu point(s) "
                "off the patch, facing %s",
                fit.triangles, fit.area_mm2, FormatMm(fit.longest_edge_mm).c_str(),
                fit.boundary_edges, fit.unused_points, FormatDir(fit.direction).c_str());
  return buf;
}

}  // namespace

std::string DescribeFit(const PlanFit& fit, std::string_view separator) {
  const std::string sep(separator);
  std::string values;
  if (fit.type == "point") values = "at " + FormatVector(fit.point_mm);
  if (fit.type == "line") {
    values = "through " + FormatVector(fit.point_mm) + ", direction " + FormatDir(fit.direction);
  }
  if (fit.type == "plane") {
    values = (fit.through ? "through " : "centroid ") + FormatVector(fit.point_mm) + ", normal " +
             FormatDir(fit.direction);
  }
  if (fit.type == "sphere") {
    values = "centre " + FormatVector(fit.point_mm) + ", radius " + FormatMm(fit.radius_mm) +
             (fit.radius_fixed ? " (fixed)" : "");
  }
  if (fit.type == "surface") values = SurfaceValues(fit);
  std::string notes = fit.relations.empty() ? "" : "constrained " + fit.relations;
  // A recorded surface interpolates: the accuracies are checked, not used.
  if (fit.weighted && fit.type != "surface") {
    notes += (notes.empty() ? "" : "; ") + std::string("weighted by accuracy_mm");
  }
  if (!notes.empty()) values += " (" + notes + ")";
  return fit.type + (fit.name.empty() ? "" : " '" + fit.name + "'") + sep + "`" + fit.points_csv +
         "`" + sep + std::to_string(fit.points) + sep + FormatMm(fit.rms_mm) + sep +
         FormatMm(fit.max_mm) + sep + values;
}

void PlanOptions::Validate() const {
  ATC_THROW_UNLESS(max_triangles > 0, "PlanOptions::max_triangles: expected > 0, got 0");
  ATC_THROW_UNLESS(max_points_file_bytes > 0,
                   "PlanOptions::max_points_file_bytes: expected > 0, got 0");
  ATC_THROW_UNLESS(max_points > 0, "PlanOptions::max_points: expected > 0, got 0");
}

Plan ParsePlan(std::string_view json_text, const std::string& source_name,
               const PlanOptions& options) {
  options.Validate();
  const json doc = ParseExternalJson<json>(json_text, source_name, "malformed JSON");
  const JsonFields root(doc, source_name);
  Plan plan;
  plan.source = source_name;
  ReadHeader(root, &plan);
  plan.formats = ReadFormats(root);
  const std::map<std::string, std::size_t> mesh_index = ReadMeshes(root, &plan);

  std::optional<RigidTransform> X_KP;
  if (root.Has("transform")) X_KP = internal::ReadTransform(root, "transform");

  const std::vector<JsonFields> primitives = root.Objects("primitives");
  if (primitives.empty()) {
    root.Fail("primitives", "expected a non-empty array of primitives, got an empty array");
  }
  Scope scope;
  scope.options = options;
  TriangleBudget budget(options.max_triangles);
  for (const JsonFields& p : primitives) ReadPrimitive(p, mesh_index, &scope, &budget, &plan);
  plan.fits = std::move(scope.fits);

  if (X_KP) {
    for (auto& fit : plan.fits) {
      for (auto& q : fit.points_mm) q = (*X_KP) * q;
    }
  }
  for (auto& m : plan.meshes) {
    if (m.mesh.faces.empty()) {
      throw Error(root.Where("meshes." + m.name) + ": no primitive goes into this mesh");
    }
    if (X_KP) m.mesh.Transform(*X_KP);
    WeldVertices(&m.mesh, plan.weld_mm);
  }
  return plan;
}

Plan LoadPlan(const std::filesystem::path& path, PlanOptions options) {
  options.base_dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  return ParsePlan(ReadFileToString(path), path.string(), options);
}

std::vector<std::string> ShippedPlanNames() {
  std::vector<std::string> names;
  for (const internal::EmbeddedPlan& p : internal::EmbeddedPlans()) names.emplace_back(p.name);
  return names;
}

Plan ShippedPlan(std::string_view name) {
  std::string known;
  for (const internal::EmbeddedPlan& p : internal::EmbeddedPlans()) {
    if (p.name == name) {
      // Named as the file it was compiled from, so that an error (a plan
      // edited into an invalid one) points at the source.
      return ParsePlan(p.json, "datasets/plans/" + std::string(name) + ".json");
    }
    known += (known.empty() ? "" : ", ") + std::string(p.name);
  }
  ATC_THROW_UNLESS(false, "no shipped plan '" << name << "' (datasets/plans has: " << known << ")");
}

const geometry::TriangleMesh& PlanMeshNamed(const Plan& plan, std::string_view mesh) {
  std::string known;
  for (const PlanMesh& m : plan.meshes) {
    if (m.name == mesh) return m.mesh;
    known += (known.empty() ? "" : ", ") + m.name;
  }
  ATC_THROW_UNLESS(false,
                   plan.source << ": no mesh '" << mesh << "' (the plan has: " << known << ")");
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
  if (!plan.fits.empty()) out << "\n" << FitTable(plan.fits);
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
