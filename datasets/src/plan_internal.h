#pragma once
// The pieces of the plan reader (plan.cc): the field readers of positions,
// directions, transforms and planar shapes (plan_fields.cc) and the builders
// of the surface primitives with their triangle budget (plan_surfaces.cc).
// Every field goes through JsonFields, so that a plan's errors read like
// those of every other file: "<file>: field 'primitives[2].normal': expected
// ..., got ...". Errors of a whole primitive (its geometry, its budget) name
// it with its type and name: "<file>: field 'primitives[2]' (plane 'top'): ...".

#include <filesystem>
#include <initializer_list>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "atc/common/json_fields.h"
#include "atc/datasets/plan.h"
#include "atc/datasets/planning_primitives.h"
#include "atc/geometry/rigid_transform.h"
#include "atc/geometry/triangle_mesh.h"

namespace atc::datasets::internal {

/// Named construction elements and revolutions, visible to later primitives.
struct Scope {
  struct Line {
    Eigen::Vector3d through;
    Eigen::Vector3d direction;  // unit
  };
  struct Plane {
    Eigen::Vector3d point;
    Eigen::Vector3d normal;  // unit, into the free side
  };
  struct Axis {
    Eigen::Vector3d base;
    Eigen::Vector3d axis;  // unit
    RevolutionProfile profile;
  };
  std::map<std::string, Eigen::Vector3d> points;
  std::map<std::string, Line> lines;
  std::map<std::string, Plane> planes;  // Named planes, in the plan frame.
  std::map<std::string, Axis> revolutions;
  std::set<std::string> names;
  std::map<std::string, std::string> types;  // Name -> type of the earlier primitives.
  PlanOptions options;                       // Where fit.points_csv files are, and their limits.
  std::vector<PlanFit> fits;                 // The fitted primitives so far.
};

/// One entry of "primitives" with the label its whole-primitive errors carry.
struct PrimitiveFields {
  JsonFields f;
  std::string label;  ///< "plane 'top'", or "box" for an unnamed one.
  /// "<file>: field 'primitives[2]' (plane 'top')", or of its field `key`.
  std::string Where(std::string_view key = "") const { return f.Where(key) + " (" + label + ")"; }
};

/// "<file>: field 'primitives[2].<key>' (plane 'top'): <what>".
[[noreturn]] void FailAt(const PrimitiveFields& p, std::string_view key, const std::string& what);

/// What the relations of a plane or line leave free of its normal or
/// direction: anything, a direction perpendicular to `v`, or +-`v` itself.
struct DirectionConstraint {
  enum class Kind { kFree, kPerpendicular, kFixed };
  Kind kind{Kind::kFree};
  Eigen::Vector3d v{Eigen::Vector3d::Zero()};  ///< Unit.
};

/// The relations of a plane or a line (OrthoCAD-style snapping):
/// "parallel_to" and "perpendicular_to" (an earlier plane or line),
/// "through" (an earlier point) and, for a plane parallel to a plane,
/// "offset_mm" (along that plane's normal).
struct Relations {
  DirectionConstraint direction;
  std::optional<Eigen::Vector3d> through;
  /// With offset_mm: a point of the offset plane (its normal is +-direction.v).
  std::optional<Eigen::Vector3d> offset_origin;
  /// "parallel to plane 'a', through point 'q'"; empty without relations.
  std::string text;
  /// Whether nothing is left to fit: the direction and a point are fixed.
  bool Complete() const {
    return direction.kind == DirectionConstraint::Kind::kFixed && (through || offset_origin);
  }
};

/// The relation fields every primitive type but plane and line refuses.
inline constexpr std::string_view kRelationKeys[] = {"parallel_to", "perpendicular_to", "through",
                                                     "offset_mm"};

/// Reads and resolves the relations of a plane or line `name` against the
/// earlier primitives of `scope`. @throws atc::Error naming the primitive and
/// the field: an unknown, later or wrongly typed reference, contradictory or
/// degenerate relations, offset_mm without parallel_to a plane or on a line.
Relations ReadRelations(const PrimitiveFields& p, const std::string& type, const std::string& name,
                        const Scope& scope);

/// The normal (plane) or direction (line) of a declared primitive snapped
/// to its relations: `key` ("normal", "direction") is the given direction,
/// the sign hint when the relations fix it (optional then), projected onto
/// the plane perpendicular to direction.v when they leave one degree of
/// freedom. @throws atc::Error naming the primitive and `key` when the
/// given direction is within 5 deg of what it must be projected away from,
/// or the sign is ambiguous.
Eigen::Vector3d SnappedDirection(const PrimitiveFields& p, std::string_view key,
                                 const Relations& relations, const Scope& scope);

/// Points closer together than this are the same point: a pointer's accuracy
/// is tenths of a millimetre, so nothing meaningful is lost.
inline constexpr double kCoincidentMm = 1e-6;
/// A point set whose spread across a direction is below this fraction of its
/// largest spread is degenerate in that direction (collinear, coplanar).
inline constexpr double kFlatRatio = 1e-6;
/// A side hint (the "normal" of a fitted plane or recorded surface) must be at
/// least this far from perpendicular to the fitted normal, otherwise the side
/// of the surface is a guess.
inline constexpr double kMinHintAngleDeg = 5.0;

/// Whether a primitive is fitted to digitized points ("fit" given); then its
/// geometric fields in `fitted` must be absent ("<key>: ... give either").
bool HasFit(const JsonFields& f, std::initializer_list<std::string_view> fitted);
/// Digitized points with their weights 1 / accuracy_mm^2 (empty without an
/// accuracy_mm column: every point weighs 1).
struct FitPoints {
  std::vector<Eigen::Vector3d> p;
  std::vector<double> w;
};
/// The points of "fit": {"points_csv": FILE} (FILE relative to
/// options.base_dir; columns x_mm, y_mm, z_mm and optionally accuracy_mm),
/// with the record of the fit started (type, name, file, n, weighted).
/// @throws atc::Error naming the plan file, the primitive and the CSV file:
/// no base_dir, not a regular file, too large, a malformed row or accuracy,
/// fewer than `min_points` points.
FitPoints ReadFitPoints(const PrimitiveFields& p, const std::string& type, const std::string& name,
                        std::size_t min_points, const Scope& scope, PlanFit* fit);
/// The (weighted) least-squares fits; each fills the fitted values and
/// residuals of `fit` and throws atc::Error "<where>: <csv>: <why>" on
/// degenerate points (a mean of n >= 1 points has none). The line and plane
/// fits are constrained by `relations` (never Complete()).
void FitPointTo(const FitPoints& pts, PlanFit* fit);
void FitLineTo(const FitPoints& pts, const Relations& relations, const std::string& where,
               PlanFit* fit);
/// `side_hint` (unit) picks the normal's sign; without it (allowed only when
/// the relations fix the normal) the normal is +direction.v.
void FitPlaneTo(const FitPoints& pts, const std::optional<Eigen::Vector3d>& side_hint,
                const Relations& relations, const std::string& where, PlanFit* fit);
/// `fixed_radius_mm` > 0 fixes the radius (only the centre is fitted).
void FitSphereTo(const FitPoints& pts, double fixed_radius_mm, const std::string& where,
                 PlanFit* fit);

/// PlanOptions::max_triangles. Each primitive is charged, before it is built,
/// an upper bound of its triangles from its parameters (times the meshes it
/// goes into), so that a file of a few hundred bytes cannot ask for gigabytes.
class TriangleBudget {
 public:
  explicit TriangleBudget(std::size_t max) : max_(static_cast<double>(max)) {}
  void set_copies(std::size_t copies) { copies_ = static_cast<double>(copies); }
  /// @throws atc::Error "<where>: about N triangles, more than the M left ...".
  void Charge(double estimate, const std::string& where);

 private:
  double max_;
  double used_{0};
  double copies_{1};
};

/// A recorded surface patch ("type": "surface"): the points of "fit"
/// triangulated by CGAL's advancing-front surface reconstruction, oriented
/// towards "normal" or away from "away_from" (plan_recorded_surface.cc). Appends its PlanFit (with
/// the points) to the scope.
/// @throws atc::Error naming the primitive: too few, collinear points, no
/// triangles, a non-manifold or non-orientable patch, an ambiguous side.
geometry::TriangleMesh BuildRecordedSurface(const PrimitiveFields& p, const std::string& name,
                                            Scope* scope, TriangleBudget* budget);

/// RejectUnknown with the two fields every object of a plan may carry and
/// that are ignored: "note" and "comment".
void RejectUnknownOf(const JsonFields& f, std::initializer_list<std::string_view> known);
/// A name field: 1 to 64 characters of [A-Za-z0-9_-] (it becomes a file name).
bool IsIdentifier(const std::string& s);
std::string ReadName(const JsonFields& f, std::string_view key);

/// [x, y, z] in mm, a declared point's name, {"on": line, "at_mm": t} or
/// {"from": position, "offset_mm": [dx, dy, dz]}.
Eigen::Vector3d ReadPosition(const JsonFields& f, std::string_view key, const Scope& scope);
/// A unit direction: [x, y, z] (non-zero), "+x" ... "-z", or a declared
/// line's name ("-name" reversed).
Eigen::Vector3d ReadDirection(const JsonFields& f, std::string_view key, const Scope& scope);
Eigen::Vector3d ReadDirection(const JsonFields& f, std::string_view key, const Scope& scope,
                              const Eigen::Vector3d& fallback);
/// {"translation_mm": [x, y, z], "rotation_vector_deg": [x, y, z]}, both optional.
geometry::RigidTransform ReadTransform(const JsonFields& f, std::string_view key);
/// "normals": "outward" (the default) or "inward".
Facing ReadFacing(const JsonFields& f);
/// The outline of a plane or its hole: "size_mm" (a rectangle) or "radius_mm"
/// (a circle, or the section of a declared revolution).
PlanarShape ReadShape(const JsonFields& f, const Scope& scope, const Eigen::Vector3d& point,
                      const Eigen::Vector3d& normal, int default_segments);
/// "open": the box faces left out, as a BoxFace mask.
unsigned ReadOpenFaces(const JsonFields& f);

/// The triangles of one surface primitive (plane, box, sphere, cylinder,
/// revolution), in its own transform `own`; a named revolution is added to
/// the scope for later sections.
geometry::TriangleMesh BuildSurface(const PrimitiveFields& p, const std::string& type,
                                    const std::string& name,
                                    const std::optional<geometry::RigidTransform>& own,
                                    Scope* scope, TriangleBudget* budget);

}  // namespace atc::datasets::internal
