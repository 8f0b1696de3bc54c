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
  struct Axis {
    Eigen::Vector3d base;
    Eigen::Vector3d axis;  // unit
    RevolutionProfile profile;
  };
  std::map<std::string, Eigen::Vector3d> points;
  std::map<std::string, Line> lines;
  std::map<std::string, Axis> revolutions;
  std::set<std::string> names;
  PlanOptions options;        // Where fit.points_csv files are, and their limits.
  std::vector<PlanFit> fits;  // The fitted primitives so far.
};

/// One entry of "primitives" with the label its whole-primitive errors carry.
struct PrimitiveFields {
  JsonFields f;
  std::string label;  ///< "plane 'top'", or "box" for an unnamed one.
  /// "<file>: field 'primitives[2]' (plane 'top')", or of its field `key`.
  std::string Where(std::string_view key = "") const { return f.Where(key) + " (" + label + ")"; }
};

/// Whether a primitive is fitted to digitized points ("fit" given); then its
/// geometric fields in `fitted` must be absent ("<key>: ... give either").
bool HasFit(const JsonFields& f, std::initializer_list<std::string_view> fitted);
/// The points of "fit": {"points_csv": FILE} (FILE relative to
/// options.base_dir; columns x_mm, y_mm, z_mm), with the record of the fit
/// started (type, name, file, n). @throws atc::Error naming the plan file,
/// the primitive and the CSV file: no base_dir, not a regular file, too
/// large, a malformed row, fewer than `min_points` points.
std::vector<Eigen::Vector3d> ReadFitPoints(const PrimitiveFields& p, const std::string& type,
                                           const std::string& name, std::size_t min_points,
                                           const Scope& scope, PlanFit* fit);
/// The least-squares fits; each fills the fitted values and residuals of
/// `fit` and throws atc::Error "<where>: <csv>: <why>" on degenerate points
/// (a mean of n >= 1 points has none).
void FitPointTo(const std::vector<Eigen::Vector3d>& pts, PlanFit* fit);
void FitLineTo(const std::vector<Eigen::Vector3d>& pts, const std::string& where, PlanFit* fit);
/// `side_hint` (unit) picks the normal's sign.
void FitPlaneTo(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& side_hint,
                const std::string& where, PlanFit* fit);
/// `fixed_radius_mm` > 0 fixes the radius (only the centre is fitted).
void FitSphereTo(const std::vector<Eigen::Vector3d>& pts, double fixed_radius_mm,
                 const std::string& where, PlanFit* fit);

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
