#include "atc/eval/operator/milling_path.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "atc/common/burr.h"
#include "atc/common/error.h"

namespace atc::eval {
namespace {

using Eigen::Vector3d;

constexpr double kMinSegmentMm = 1e-12;
// Largest azimuth step on the spiral: near the pole the arc length per radian
// is tiny, this keeps the polyline a smooth curve there too.
constexpr double kMaxAzimuthStep = 0.25;

Vector3d Nlerp(const Vector3d& a, const Vector3d& b, double u) {
  const Vector3d v = (1.0 - u) * a + u * b;
  const double n = v.norm();
  return n > 1e-12 ? Vector3d(v / n) : a;
}

void PlanPocket(const MillingTaskOptions& task, const OperatorProfile& profile, MillingPath* path) {
  const double r = task.burr_radius_mm;
  const double clear_z = r + task.clearance_mm;
  const double e = task.pocket_half_width_mm - r + profile.push_mm;  // pushed wall
  const double e_nominal = task.pocket_half_width_mm - r;
  const double s = profile.stroke_spacing_mm;
  std::vector<double> layer_z = PocketLayerCentreZ(task, profile);
  layer_z.insert(layer_z.end(), task.finishing_passes - 1, layer_z.back());
  const int num_layers = static_cast<int>(layer_z.size());
  const int first_finish = num_layers - task.finishing_passes;

  std::vector<double> stroke_y;
  for (double y = -e; y < e - 1e-9; y += s) stroke_y.push_back(y);
  stroke_y.push_back(e);

  const Vector3d up = Vector3d::UnitZ();
  *path = MillingPath(Vector3d(-e_nominal, -e_nominal, clear_z), up);
  path->LineTo(Vector3d(-e_nominal, -e_nominal, layer_z[0]), up, PathSegmentKind::kApproach, 0);
  double x = -e;
  double y = -e;
  for (int layer = 0; layer < num_layers; ++layer) {
    const PathSegmentKind kind =
        layer >= first_finish ? PathSegmentKind::kFinish : PathSegmentKind::kRough;
    const double z = layer_z[layer];
    // The plunge into this layer (for layer 0: from the nominal into the pushed corner).
    path->LineTo(Vector3d(x, y, z), up, kind, layer);
    const bool ascending = y < 0.0;
    const int n = static_cast<int>(stroke_y.size());
    for (int j = 0; j < n; ++j) {
      const double yj = ascending ? stroke_y[j] : stroke_y[n - 1 - j];
      path->LineTo(Vector3d(x, yj, z), up, kind, layer);  // step-over along the wall
      x = -x;
      path->LineTo(Vector3d(x, yj, z), up, kind, layer);  // the stroke
      y = yj;
    }
  }
  path->LineTo(Vector3d(x, y, clear_z), up, PathSegmentKind::kRetract, num_layers - 1);
}

// Half chord of the section (radius R about the x axis) at the height within
// the burr's reach of zc that is nearest the axis: the widest bone the burr
// meets on a layer at zc.
double SlabHalfChord(double R, double r, double zc) {
  const double z = std::abs(zc) <= r ? 0.0 : zc - std::copysign(r, zc);
  return std::sqrt(std::max(0.0, R * R - z * z));
}

void PlanSlab(const MillingTaskOptions& task, const OperatorProfile& profile, MillingPath* path) {
  const double r = task.burr_radius_mm;
  const double R = task.slab_section_radius_mm;
  const double clear_z = R + r + task.clearance_mm;
  const double e = task.slab_half_thickness_mm - r + profile.push_mm;  // pushed cut plane
  const double s = profile.stroke_spacing_mm;
  std::vector<double> layer_z = SlabLayerCentreZ(task, profile);
  layer_z.insert(layer_z.end(), task.finishing_passes - 1, layer_z.back());
  const int num_layers = static_cast<int>(layer_z.size());
  const int first_finish = num_layers - task.finishing_passes;

  std::vector<double> stroke_x;
  for (double x = -e; x < e - 1e-9; x += s) stroke_x.push_back(x);
  stroke_x.push_back(e);

  const auto stroke_end = [&](double z) { return SlabHalfChord(R, r, z) + r + profile.push_mm; };
  const Vector3d up = Vector3d::UnitZ();
  double x = -e;
  double y = -stroke_end(layer_z[0]);
  // Entry in the middle of the 10 mm slot: at the nominal wall the hand's
  // drift alone would put the burr into a cut-plane disk before it starts.
  *path = MillingPath(Vector3d(0.0, y, clear_z), up);
  path->LineTo(Vector3d(0.0, y, layer_z[0]), up, PathSegmentKind::kApproach, 0);
  for (int layer = 0; layer < num_layers; ++layer) {
    const PathSegmentKind kind =
        layer >= first_finish ? PathSegmentKind::kFinish : PathSegmentKind::kRough;
    const double z = layer_z[layer];
    // The plunge into this layer, outside the section at the stroke end (for
    // layer 0: from the slab centre into the pushed cut plane).
    y = std::copysign(stroke_end(z), y);
    path->LineTo(Vector3d(x, y, z), up, kind, layer);
    const bool ascending = x < 0.0;
    const int n = static_cast<int>(stroke_x.size());
    for (int j = 0; j < n; ++j) {
      const double xj = ascending ? stroke_x[j] : stroke_x[n - 1 - j];
      path->LineTo(Vector3d(xj, y, z), up, kind, layer);  // step-over outside the section
      y = -y;
      path->LineTo(Vector3d(xj, y, z), up, kind, layer);  // the stroke across the section
      x = xj;
    }
  }
  path->LineTo(Vector3d(x, y, clear_z), up, PathSegmentKind::kRetract, num_layers - 1);
}

Vector3d OnSphere(double rho, double polar, double azimuth) {
  // Polar angle from the -z axis: 0 at the pole (0, 0, -rho), pi/2 on the rim.
  return rho * Vector3d(std::sin(polar) * std::cos(azimuth), std::sin(polar) * std::sin(azimuth),
                        -std::cos(polar));
}

// One shell, rim to pole: a full rim circle, then the spiral down.
std::vector<Vector3d> ShellRimToPole(double rho, double burr_radius, double stroke_spacing,
                                     double max_segment) {
  constexpr double kPi = std::numbers::pi;
  const double polar_per_turn = stroke_spacing / (rho + burr_radius);
  const double spiral_azimuth = 2.0 * kPi * (kPi / 2.0) / polar_per_turn;
  const double total_azimuth = 2.0 * kPi + spiral_azimuth;
  const double dpolar_dazimuth = polar_per_turn / (2.0 * kPi);
  std::vector<Vector3d> points;
  double azimuth = 0.0;
  while (true) {
    const double polar = azimuth <= 2.0 * kPi
                             ? kPi / 2.0
                             : std::max(0.0, kPi / 2.0 - (azimuth - 2.0 * kPi) * dpolar_dazimuth);
    points.push_back(OnSphere(rho, polar, azimuth));
    if (azimuth >= total_azimuth) break;
    const double sin_polar = std::sin(polar);
    const double slope = azimuth < 2.0 * kPi ? 0.0 : dpolar_dazimuth;
    const double ds_dazimuth = rho * std::sqrt(sin_polar * sin_polar + slope * slope);
    double step = std::min(kMaxAzimuthStep, max_segment / std::max(ds_dazimuth, 1e-12));
    // Land exactly on the end of the rim circle and on the pole.
    if (azimuth < 2.0 * kPi && azimuth + step > 2.0 * kPi) step = 2.0 * kPi - azimuth;
    azimuth = std::min(total_azimuth, azimuth + step);
  }
  return points;
}

void PlanHalfSphere(const MillingTaskOptions& task, const OperatorProfile& profile,
                    MillingPath* path) {
  const double r = task.burr_radius_mm;
  const double clear_z = r + task.clearance_mm;
  const double blend = profile.shaft_normal_blend;
  std::vector<double> radii = SphereShellCentreRadii(task, profile);
  radii.insert(radii.end(), task.finishing_passes - 1, radii.back());
  const int num_layers = static_cast<int>(radii.size());
  const int first_finish = num_layers - task.finishing_passes;
  for (int layer = 0; layer < num_layers; ++layer) {
    const PathSegmentKind kind =
        layer >= first_finish ? PathSegmentKind::kFinish : PathSegmentKind::kRough;
    std::vector<Vector3d> shell =
        ShellRimToPole(radii[layer], r, profile.stroke_spacing_mm, task.max_segment_mm);
    if (profile.spiral_from_pole) std::reverse(shell.begin(), shell.end());
    const Vector3d& first = shell.front();
    const Vector3d first_shaft = HalfSphereShaft(first, blend);
    const Vector3d above_first(first.x(), first.y(), clear_z);
    if (layer == 0) {
      *path = MillingPath(above_first, first_shaft);
      path->LineTo(first, first_shaft, PathSegmentKind::kApproach, 0);
    } else {
      const PathVertex last = path->vertices().back();
      const Vector3d lift(last.p_K.x(), last.p_K.y(), clear_z);
      path->LineTo(lift, last.shaft_K, PathSegmentKind::kTransit, layer);
      // Across at the clearance height, turning the shaft on the way.
      const Vector3d d = above_first - lift;
      const int n = std::max(1, static_cast<int>(std::ceil(d.norm() / task.max_segment_mm)));
      for (int i = 1; i <= n; ++i) {
        const double u = static_cast<double>(i) / n;
        path->LineTo(lift + u * d, Nlerp(last.shaft_K, first_shaft, u), PathSegmentKind::kTransit,
                     layer);
      }
      path->LineTo(first, first_shaft, PathSegmentKind::kTransit, layer);
    }
    for (std::size_t i = 1; i < shell.size(); ++i) {
      path->LineTo(shell[i], HalfSphereShaft(shell[i], blend), kind, layer);
    }
  }
  const PathVertex last = path->vertices().back();
  path->LineTo(Vector3d(last.p_K.x(), last.p_K.y(), clear_z), last.shaft_K,
               PathSegmentKind::kRetract, num_layers - 1);
}

void CheckCommon(const MillingTaskOptions& task, const OperatorProfile& profile) {
  task.Validate();
  profile.Validate();
  ATC_THROW_UNLESS(profile.stroke_spacing_mm <= 2.0 * task.burr_radius_mm,
                   "PlanMillingPath: stroke_spacing_mm = "
                       << profile.stroke_spacing_mm << " exceeds the burr diameter "
                       << 2.0 * task.burr_radius_mm << " (strips between strokes stay uncut)");
}

}  // namespace

const char* ToString(PathSegmentKind kind) {
  switch (kind) {
    case PathSegmentKind::kApproach:
      return "approach";
    case PathSegmentKind::kRough:
      return "rough";
    case PathSegmentKind::kFinish:
      return "finish";
    case PathSegmentKind::kTransit:
      return "transit";
    case PathSegmentKind::kRetract:
      return "retract";
  }
  return "?";
}

const char* ToString(TaskGeometry geometry) {
  switch (geometry) {
    case TaskGeometry::kCuboidPocket:
      return "cuboid_pocket";
    case TaskGeometry::kHalfSphere:
      return "half_sphere";
    case TaskGeometry::kOsteotomySlab:
      return "osteotomy_slab";
  }
  return "?";
}

MillingPath::MillingPath() : MillingPath(Vector3d::Zero(), Vector3d::UnitZ()) {}

MillingPath::MillingPath(const Vector3d& start_K, const Vector3d& shaft_K) {
  vertices_.push_back({start_K, shaft_K.normalized()});
  arc_length_.push_back(0.0);
}

void MillingPath::LineTo(const Vector3d& p_K, const Vector3d& shaft_K, PathSegmentKind kind,
                         int layer) {
  ATC_DEMAND(layer >= 0 && p_K.allFinite() && shaft_K.allFinite() && shaft_K.norm() > 1e-12);
  const double length = (p_K - vertices_.back().p_K).norm();
  if (length < kMinSegmentMm) return;
  vertices_.push_back({p_K, shaft_K.normalized()});
  arc_length_.push_back(arc_length_.back() + length);
  kinds_.push_back(kind);
  layers_.push_back(layer);
  num_layers_ = std::max(num_layers_, layer + 1);
}

PathSample MillingPath::SampleSegment(int segment, double s_mm) const noexcept {
  PathSample out;
  if (kinds_.empty()) {
    out.p_K = vertices_[0].p_K;
    out.shaft_K = vertices_[0].shaft_K;
    return out;
  }
  const PathVertex& a = vertices_[segment];
  const PathVertex& b = vertices_[segment + 1];
  const double s0 = arc_length_[segment];
  const double length = arc_length_[segment + 1] - s0;
  const double u = std::clamp((s_mm - s0) / length, 0.0, 1.0);
  out.p_K = a.p_K + u * (b.p_K - a.p_K);
  out.shaft_K = Nlerp(a.shaft_K, b.shaft_K, u);
  out.tangent_K = (b.p_K - a.p_K) / length;
  out.s_mm = s_mm;
  out.segment = segment;
  out.kind = kinds_[segment];
  out.layer = layers_[segment];
  return out;
}

PathSample MillingPath::Sample(double s_mm) const noexcept {
  int hint = -1;
  return Sample(s_mm, &hint);
}

PathSample MillingPath::Sample(double s_mm, int* segment_hint) const noexcept {
  const int n = num_segments();
  if (n == 0) return SampleSegment(0, 0.0);
  const double s = std::isfinite(s_mm) ? std::clamp(s_mm, 0.0, length_mm()) : 0.0;
  int i = segment_hint != nullptr ? *segment_hint : -1;
  if (i >= 0 && i < n && arc_length_[i] <= s && s <= arc_length_[i + 1]) {
    // Hint still valid.
  } else if (i >= 0 && i + 1 < n && arc_length_[i + 1] <= s && s <= arc_length_[i + 2]) {
    ++i;  // The common case of a monotone query: the next segment.
  } else {
    const auto it = std::upper_bound(arc_length_.begin(), arc_length_.end(), s);
    i = std::clamp(static_cast<int>(it - arc_length_.begin()) - 1, 0, n - 1);
  }
  if (segment_hint != nullptr) *segment_hint = i;
  return SampleSegment(i, s);
}

void MillingTaskOptions::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  ATC_THROW_UNLESS(BurrRadiusRange().Contains(burr_radius_mm),
                   "MillingTaskOptions: field 'burr_radius_mm' = "
                       << burr_radius_mm << " must be " << BurrRadiusRange().Text() << " mm");
  ATC_THROW_UNLESS(positive(pocket_half_width_mm) && pocket_half_width_mm > burr_radius_mm,
                   "MillingTaskOptions: field 'pocket_half_width_mm' = "
                       << pocket_half_width_mm
                       << " must exceed burr_radius_mm = " << burr_radius_mm);
  ATC_THROW_UNLESS(positive(pocket_depth_mm) && pocket_depth_mm <= 200.0,
                   "MillingTaskOptions: field 'pocket_depth_mm' = " << pocket_depth_mm
                                                                    << " must be in (0, 200]");
  ATC_THROW_UNLESS(positive(sphere_radius_mm) && sphere_radius_mm >= 2.0 * burr_radius_mm,
                   "MillingTaskOptions: field 'sphere_radius_mm' = "
                       << sphere_radius_mm << " must be at least the burr diameter "
                       << 2.0 * burr_radius_mm);
  // Checked for the slab only: the paper's geometries accept any burr of the
  // range, wider than the 10 mm slab.
  ATC_THROW_UNLESS(
      geometry != TaskGeometry::kOsteotomySlab ||
          (std::isfinite(slab_half_thickness_mm) && slab_half_thickness_mm > burr_radius_mm),
      "MillingTaskOptions: field 'slab_half_thickness_mm' = "
          << slab_half_thickness_mm << " must exceed burr_radius_mm = " << burr_radius_mm);
  ATC_THROW_UNLESS(geometry != TaskGeometry::kOsteotomySlab ||
                       (positive(slab_section_radius_mm) && slab_section_radius_mm <= 200.0),
                   "MillingTaskOptions: field 'slab_section_radius_mm' = "
                       << slab_section_radius_mm << " must be in (0, 200]");
  ATC_THROW_UNLESS(
      std::isfinite(clearance_mm) && clearance_mm >= 0.0 && clearance_mm <= 100.0,
      "MillingTaskOptions: field 'clearance_mm' = " << clearance_mm << " must be in [0, 100]");
  ATC_THROW_UNLESS(
      positive(max_segment_mm) && max_segment_mm <= 5.0,
      "MillingTaskOptions: field 'max_segment_mm' = " << max_segment_mm << " must be in (0, 5]");
  ATC_THROW_UNLESS(finishing_passes >= 1 && finishing_passes <= 10,
                   "MillingTaskOptions: field 'finishing_passes' = " << finishing_passes
                                                                     << " must be in [1, 10]");
}

std::vector<double> PocketLayerCentreZ(const MillingTaskOptions& task,
                                       const OperatorProfile& profile) {
  CheckCommon(task, profile);
  const double r = task.burr_radius_mm;
  const double depth = task.pocket_depth_mm;
  const double rough_bottom = depth - profile.stock_mm;  // burr-bottom depth of the stock layer
  std::vector<double> z;
  for (int k = 1; k * profile.depth_of_cut_mm < rough_bottom - 1e-9; ++k) {
    z.push_back(-k * profile.depth_of_cut_mm + r);
  }
  if (rough_bottom > 1e-9) z.push_back(-rough_bottom + r);
  z.push_back(-depth - profile.push_mm + r);
  return z;
}

std::vector<double> SlabLayerCentreZ(const MillingTaskOptions& task,
                                     const OperatorProfile& profile) {
  CheckCommon(task, profile);
  const double r = task.burr_radius_mm;
  const double R = task.slab_section_radius_mm;
  std::vector<double> z;
  // No stock layer: the cut planes are walls, finished by every layer's push.
  for (int k = 1; R + r - k * profile.depth_of_cut_mm > -R + 1e-9; ++k) {
    z.push_back(R + r - k * profile.depth_of_cut_mm);
  }
  z.push_back(-R - profile.push_mm);
  return z;
}

std::vector<double> SphereShellCentreRadii(const MillingTaskOptions& task,
                                           const OperatorProfile& profile) {
  CheckCommon(task, profile);
  const double r = task.burr_radius_mm;
  std::vector<double> rho;
  for (double surface = task.sphere_radius_mm - profile.stock_mm; surface - r >= 0.5 * r - 1e-12;
       surface -= profile.depth_of_cut_mm) {
    rho.push_back(surface - r);
  }
  std::reverse(rho.begin(), rho.end());
  rho.push_back(task.sphere_radius_mm - r + profile.push_mm);
  return rho;
}

Vector3d HalfSphereShaft(const Vector3d& c_K, double shaft_normal_blend) {
  const double n = c_K.norm();
  const Vector3d inward = n > 1e-12 ? Vector3d(-c_K / n) : Vector3d::UnitZ();
  return Nlerp(Vector3d::UnitZ(), inward, shaft_normal_blend);
}

MillingPath PlanMillingPath(const MillingTaskOptions& task, const OperatorProfile& profile) {
  CheckCommon(task, profile);
  MillingPath path;
  switch (task.geometry) {
    case TaskGeometry::kCuboidPocket:
      PlanPocket(task, profile, &path);
      break;
    case TaskGeometry::kHalfSphere:
      PlanHalfSphere(task, profile, &path);
      break;
    case TaskGeometry::kOsteotomySlab:
      PlanSlab(task, profile, &path);
      break;
  }
  return path;
}

}  // namespace atc::eval
