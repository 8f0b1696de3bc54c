// Primitives fitted to digitized pointer points (plan_internal.h): the
// OrthoCAD-style planning of paper Sec. 2.2, where the surgeon touches a
// divot, an edge, a flat or a spherical surface with a tracked pointer and
// the planner makes a point, line, plane or sphere of the recorded points by
// least squares. Every fit reports its point-to-primitive residuals, so a
// slipped pointer shows up as a large max_mm instead of a silently tilted cut.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <system_error>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "atc/common/csv.h"
#include "atc/common/error.h"
#include "atc/geometry/principal_axes.h"

#include "plan_internal.h"

namespace atc::datasets::internal {
namespace {

namespace fs = std::filesystem;

// Coordinates beyond this (1 km) are not pointer readings in millimetres.
constexpr double kMaxCoordinateMm = 1e6;

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

[[noreturn]] void Degenerate(const std::string& where, const PlanFit& fit, const std::string& why) {
  throw Error(where + ": " + fit.csv_path.string() + ": " + why);
}

using geometry::PrincipalAxes;
using geometry::PrincipalAxesOf;
using Kind = DirectionConstraint::Kind;

double WeightOf(const FitPoints& pts, std::size_t i) { return pts.w.empty() ? 1.0 : pts.w[i]; }

// The scatter of `pa` restricted to the plane perpendicular to the unit b: its
// axes of least and largest spread there (a constrained fit's 2-D eigenproblem).
struct InPlane {
  Eigen::Vector3d least, largest;
  double least_spread, largest_spread;
};

InPlane Restricted(const PrincipalAxes& pa, const Eigen::Vector3d& b) {
  Eigen::Matrix<double, 3, 2> B;
  B.col(0) = b.unitOrthogonal();
  B.col(1) = b.cross(B.col(0)).normalized();
  const Eigen::Matrix2d S = B.transpose() * pa.scatter * B;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(S);
  const Eigen::Vector2d spread = (es.eigenvalues().cwiseMax(0.0) / pa.weight_sum).cwiseSqrt();
  return {(B * es.eigenvectors().col(0)).normalized(), (B * es.eigenvectors().col(1)).normalized(),
          spread(0), spread(1)};
}

// rms_mm and max_mm of the distances.
void SetResiduals(const std::vector<double>& d, PlanFit* fit) {
  double sum = 0, max = 0;
  for (double v : d) {
    sum += v * v;
    max = std::max(max, std::abs(v));
  }
  fit->rms_mm = std::sqrt(sum / static_cast<double>(d.size()));
  fit->max_mm = max;
}

// One Gauss-Newton step on the (weighted) geometric residuals |p - c| - r,
// in the centre (and the radius when it is free). Returns the step, or
// nullopt when the normal equations are singular.
std::optional<Eigen::Vector4d> SphereStep(const FitPoints& pts, const Eigen::Vector3d& c, double r,
                                          bool free_radius) {
  Eigen::Matrix4d JtJ = Eigen::Matrix4d::Zero();
  Eigen::Vector4d Jtr = Eigen::Vector4d::Zero();
  for (std::size_t i = 0; i < pts.p.size(); ++i) {
    const Eigen::Vector3d d = pts.p[i] - c;
    const double len = d.norm();
    Eigen::Vector4d J;
    J.head<3>() = len > 0 ? Eigen::Vector3d(-d / len) : Eigen::Vector3d::Zero();
    J(3) = free_radius ? -1.0 : 0.0;
    const double w = WeightOf(pts, i);
    JtJ += w * J * J.transpose();
    Jtr += w * J * (len - r);
  }
  if (!free_radius) JtJ(3, 3) = 1.0;  // The radius row is then inert.
  const Eigen::LDLT<Eigen::Matrix4d> ldlt(JtJ);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-14)) return std::nullopt;
  Eigen::Vector4d step = ldlt.solve(-Jtr);
  if (!free_radius) step(3) = 0;
  if (!step.allFinite()) return std::nullopt;
  return step;
}

// The algebraic sphere: |q|^2 = 2 c.q + k is linear in (c, k), solved (with
// the points' weights) in coordinates centred on the centroid and scaled by
// the rms spread so the normal equations stay well conditioned.
void AlgebraicSphere(const FitPoints& pts, const Eigen::Vector3d& centroid, double scale,
                     Eigen::Vector3d* centre, double* radius) {
  Eigen::Matrix4d AtA = Eigen::Matrix4d::Zero();
  Eigen::Vector4d Atb = Eigen::Vector4d::Zero();
  for (std::size_t i = 0; i < pts.p.size(); ++i) {
    const Eigen::Vector3d q = (pts.p[i] - centroid) / scale;
    const Eigen::Vector4d a(2 * q.x(), 2 * q.y(), 2 * q.z(), 1.0);
    AtA += WeightOf(pts, i) * a * a.transpose();
    Atb += WeightOf(pts, i) * a * q.squaredNorm();
  }
  const Eigen::Vector4d x = AtA.ldlt().solve(Atb);
  *centre = centroid + scale * x.head<3>();
  const double r2 = x(3) + x.head<3>().squaredNorm();
  *radius = r2 > 0 ? scale * std::sqrt(r2) : 0.0;
}

// The accuracy_mm column: weights 1 / accuracy^2. An accuracy below a
// micrometre or beyond the coordinate limit is not a pointer's, and its
// weight would overflow the sums.
std::vector<double> ReadWeights(const NumericTable& table, std::size_t column,
                                const std::string& file) {
  std::vector<double> w;
  w.reserve(table.rows());
  for (std::size_t i = 0; i < table.rows(); ++i) {
    const double a = table.at(i, column);
    if (!(std::isfinite(a) && a >= kCoincidentMm && a <= kMaxCoordinateMm)) {
      throw Error(file + ":" + std::to_string(table.line_numbers[i]) +
                  ": accuracy_mm = " + Number(a) + ": expected a finite accuracy > 0 (from " +
                  Number(kCoincidentMm) + " to " + Number(kMaxCoordinateMm) + " mm)");
    }
    w.push_back(1.0 / (a * a));
  }
  return w;
}

}  // namespace

bool HasFit(const JsonFields& f, std::initializer_list<std::string_view> fitted) {
  if (!f.Has("fit")) return false;
  for (std::string_view key : fitted) {
    if (f.Has(key)) {
      f.Fail(key, "is fitted from fit.points_csv: give either '" + std::string(key) +
                      "' or 'fit', not both");
    }
  }
  return true;
}

FitPoints ReadFitPoints(const PrimitiveFields& p, const std::string& type, const std::string& name,
                        std::size_t min_points, const Scope& scope, PlanFit* fit) {
  const JsonFields f = p.f.Object("fit");
  RejectUnknownOf(f, {"points_csv"});
  const std::string where = f.Where("points_csv") + " (" + p.label + ")";
  fit->type = type;
  fit->name = name;
  fit->points_csv = f.String("points_csv");
  if (fit->points_csv.empty()) throw Error(where + ": expected a file name, got \"\"");
  if (!scope.options.base_dir) {
    throw Error(where + ": fit.points_csv needs a plan file: use LoadPlan / atc plan FILE");
  }
  fit->csv_path = *scope.options.base_dir / fit->points_csv;
  const std::string file = where + ": " + fit->csv_path.string();
  // Only regular files of a bounded size: a device, a FIFO or /dev/zero
  // would otherwise be read without end.
  std::error_code ec;
  const fs::file_status status = fs::status(fit->csv_path, ec);
  if (ec || !fs::exists(status)) throw Error(file + ": cannot open: no such file");
  if (!fs::is_regular_file(status)) throw Error(file + ": not a regular file");
  const std::uintmax_t bytes = fs::file_size(fit->csv_path, ec);
  if (ec || bytes > scope.options.max_points_file_bytes) {
    throw Error(file + ": larger than the limit of " +
                std::to_string(scope.options.max_points_file_bytes) + " bytes");
  }
  NumericTableOptions options;
  options.required_columns = {"x_mm", "y_mm", "z_mm"};
  NumericTable table;
  try {
    table = ReadNumericTable(fit->csv_path, options);
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
  if (table.rows() > scope.options.max_points) {
    throw Error(file + ": " + std::to_string(table.rows()) + " points, more than the limit of " +
                std::to_string(scope.options.max_points));
  }
  if (table.rows() < min_points) {
    throw Error(file + ": " + std::to_string(table.rows()) + " point(s), a " + type +
                (p.f.Has("parallel_to") || p.f.Has("perpendicular_to") || p.f.Has("through")
                     ? " with these relations"
                     : "") +
                " needs at least " + std::to_string(min_points));
  }
  const std::size_t cx = *table.FindColumn("x_mm");
  const std::size_t cy = *table.FindColumn("y_mm");
  const std::size_t cz = *table.FindColumn("z_mm");
  FitPoints pts;
  pts.p.reserve(table.rows());
  for (std::size_t i = 0; i < table.rows(); ++i) {
    pts.p.emplace_back(table.at(i, cx), table.at(i, cy), table.at(i, cz));
    // Finite but absurd values would overflow the sums of squares.
    if (!(pts.p.back().cwiseAbs().maxCoeff() <= kMaxCoordinateMm)) {
      throw Error(file + ":" + std::to_string(table.line_numbers[i]) + ": a coordinate beyond +-" +
                  Number(kMaxCoordinateMm) + " mm, not a pointer reading in mm");
    }
  }
  if (const auto ca = table.FindColumn("accuracy_mm")) {
    pts.w = ReadWeights(table, *ca, file);
    fit->weighted = true;
  }
  fit->points = pts.p.size();
  fit->points_mm = pts.p;
  return pts;
}

void FitPointTo(const FitPoints& pts, PlanFit* fit) {
  // The (weighted) mean; no axes are needed.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double weight_sum = 0;
  for (std::size_t i = 0; i < pts.p.size(); ++i) {
    sum += WeightOf(pts, i) * pts.p[i];
    weight_sum += WeightOf(pts, i);
  }
  const Eigen::Vector3d mean = sum / weight_sum;
  fit->point_mm = mean;
  std::vector<double> d;
  for (const auto& p : pts.p) d.push_back((p - mean).norm());
  SetResiduals(d, fit);
}

void FitLineTo(const FitPoints& pts, const Relations& relations, const std::string& where,
               PlanFit* fit) {
  // The scatter about the "through" point, else about the weighted centroid
  // (the best point of a line of any given direction).
  const PrincipalAxes pa = PrincipalAxesOf(pts.p, pts.w, relations.through);
  const DirectionConstraint& dc = relations.direction;
  Eigen::Vector3d u = dc.v;
  if (dc.kind == Kind::kPerpendicular) {
    const InPlane in = Restricted(pa, dc.v);
    if (!(in.largest_spread > kCoincidentMm)) {
      Degenerate(where, *fit,
                 "the points lie on one line along the direction the fitted line must be "
                 "perpendicular to (spread across it " +
                     Number(in.largest_spread) + " mm): its direction is undefined");
    }
    u = in.largest;
  } else if (dc.kind == Kind::kFree) {
    if (!(pa.spread(2) > kCoincidentMm)) {
      Degenerate(where, *fit,
                 "the points coincide" +
                     std::string(relations.through ? " with the 'through' point" : "") +
                     " (spread " + Number(pa.spread(2)) + " mm): a line needs two distinct points");
    }
    u = pa.axes.col(2).normalized();
  }
  if (dc.kind != Kind::kFixed) {
    // From the first point to the last (from the "through" point for one point).
    const Eigen::Vector3d along =
        pts.p.size() > 1 ? Eigen::Vector3d(pts.p.back() - pts.p.front()) : pts.p[0] - pa.centre;
    if (u.dot(along) < 0) u = -u;
  }
  fit->point_mm = pa.centre;
  fit->direction = u;
  fit->relations = relations.text;
  fit->through = relations.through.has_value();
  std::vector<double> d;
  for (const auto& p : pts.p) {
    const Eigen::Vector3d q = p - pa.centre;
    d.push_back((q - q.dot(u) * u).norm());
  }
  SetResiduals(d, fit);
}

namespace {

// The normal of least (weighted) scatter the relations allow.
Eigen::Vector3d ConstrainedNormal(const PrincipalAxes& pa, const Relations& relations,
                                  const std::string& where, const PlanFit& fit) {
  const DirectionConstraint& dc = relations.direction;
  if (dc.kind == Kind::kFixed) return dc.v;
  if (dc.kind == Kind::kPerpendicular) {
    const InPlane in = Restricted(pa, dc.v);
    if (!(in.largest_spread > kCoincidentMm)) {
      Degenerate(where, fit,
                 "the points" + std::string(relations.through ? " and the 'through' point" : "") +
                     " lie on one line along the direction the plane must contain (spread across "
                     "it " +
                     Number(in.largest_spread) + " mm): the normal is undefined");
    }
    return in.least;
  }
  const std::string with = relations.through ? " with the 'through' point" : "";
  if (!(pa.spread(2) > kCoincidentMm)) {
    Degenerate(where, fit,
               "the points coincide" + with + ": a plane needs three non-collinear points");
  }
  if (!(pa.spread(1) > kFlatRatio * pa.spread(2))) {
    Degenerate(where, fit,
               "the points are collinear" + with + " (spread across their line " +
                   Number(pa.spread(1)) + " mm): the normal is undefined; a plane needs three " +
                   "non-collinear points");
  }
  return pa.axes.col(0).normalized();
}

}  // namespace

void FitPlaneTo(const FitPoints& pts, const std::optional<Eigen::Vector3d>& side_hint,
                const Relations& relations, const std::string& where, PlanFit* fit) {
  // About the "through" point, else the weighted centroid: the best offset
  // for any normal.
  const PrincipalAxes pa = PrincipalAxesOf(pts.p, pts.w, relations.through);
  Eigen::Vector3d n = ConstrainedNormal(pa, relations, where, *fit);
  if (side_hint) {
    const double cos_hint = n.dot(side_hint->normalized());
    const double angle_deg = std::acos(std::min(1.0, std::abs(cos_hint))) * 180.0 / M_PI;
    if (angle_deg > 90.0 - kMinHintAngleDeg) {
      Degenerate(where, *fit,
                 "the fitted normal is " + Number(angle_deg) +
                     " deg from the 'normal' hint, within " + Number(kMinHintAngleDeg) +
                     " deg of perpendicular: which side is free is ambiguous (give a 'normal' "
                     "pointing into the free side)");
    }
    if (cos_hint < 0) n = -n;
  }
  fit->point_mm = pa.centre;
  fit->direction = n;
  fit->relations = relations.text;
  fit->through = relations.through.has_value();
  std::vector<double> d;
  for (const auto& p : pts.p) d.push_back((p - pa.centre).dot(n));
  SetResiduals(d, fit);
}

void FitSphereTo(const FitPoints& pts, double fixed_radius_mm, const std::string& where,
                 PlanFit* fit) {
  const PrincipalAxes pa = PrincipalAxesOf(pts.p, pts.w);
  if (!(pa.spread(0) > kFlatRatio * pa.spread(2)) || !(pa.spread(2) > kCoincidentMm)) {
    Degenerate(where, *fit,
               "the points are coplanar (spread off their plane " + Number(pa.spread(0)) +
                   " mm): a sphere needs four points not on one plane");
  }
  const bool free_radius = !(fixed_radius_mm > 0);
  Eigen::Vector3d c;
  double r = 0;
  AlgebraicSphere(pts, pa.centre, pa.spread.norm(), &c, &r);
  if (!free_radius) r = fixed_radius_mm;
  const double scale = std::max(pa.spread(2), r);
  // Gauss-Newton converges quadratically near the minimum; the last step,
  // not the iteration count, says whether it got there.
  double last_step = std::numeric_limits<double>::infinity();
  for (int it = 0; it < 100 && c.allFinite(); ++it) {
    const std::optional<Eigen::Vector4d> step = SphereStep(pts, c, r, free_radius);
    if (!step) break;
    c += step->head<3>();
    r += (*step)(3);
    last_step = step->norm();
    if (last_step <= 1e-13 * scale) break;
  }
  if (!(last_step <= 1e-9 * scale) || !c.allFinite() || !(r > 0)) {
    Degenerate(where, *fit, "the sphere fit did not converge (points too close to a plane?)");
  }
  fit->point_mm = c;
  fit->radius_mm = r;
  fit->radius_fixed = !free_radius;
  std::vector<double> d;
  for (const auto& p : pts.p) d.push_back((p - c).norm() - r);
  SetResiduals(d, fit);
}

}  // namespace atc::datasets::internal
