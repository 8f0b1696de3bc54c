#include "osteotomy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

#include "atc/common/error.h"
#include "atc/common/random.h"
#include "atc/datasets/plan.h"

#include "trial_setup.h"

namespace atc::experiment::internal {
namespace {

using Eigen::Vector3d;

// The disk of the cad triangles on one side of x = 0 (the slab centre).
PlannedCutPlane Disk(const geometry::TriangleMesh& cad, bool distal) {
  PlannedCutPlane plane;
  plane.name = distal ? "distal_cut" : "proximal_cut";
  Vector3d area_normal = Vector3d::Zero();
  Vector3d moment = Vector3d::Zero();
  double area = 0.0;
  for (std::size_t i = 0; i < cad.num_triangles(); ++i) {
    const geometry::Triangle t = cad.triangle(i);
    const Vector3d centroid = (t.a + t.b + t.c) / 3.0;
    if ((centroid.x() < 0.0) != distal) continue;
    const Vector3d n2 = (t.b - t.a).cross(t.c - t.a);  // twice the area, along the normal
    area_normal += n2;
    area += 0.5 * n2.norm();
    moment += 0.5 * n2.norm() * centroid;
  }
  ATC_THROW_UNLESS(area > 0.0, kOsteotomyPlanFile << ": cad mesh has no "
                                                  << (distal ? "distal" : "proximal") << " disk");
  plane.centre_K = moment / area;
  plane.normal_K = area_normal.normalized();
  for (const Vector3d& v : cad.vertices) {
    if ((v.x() < 0.0) != distal) continue;
    plane.radius_mm = std::max(plane.radius_mm, (v - plane.centre_K).norm());
  }
  return plane;
}

OsteotomyPlan BuildPlan() {
  const datasets::Plan plan = datasets::ShippedPlan("femoral_neck_osteotomy");
  OsteotomyPlan out;
  out.constraint = datasets::PlanMeshNamed(plan, "constraint");
  const geometry::TriangleMesh& cad = datasets::PlanMeshNamed(plan, "cad");
  out.cut_planes = {Disk(cad, true), Disk(cad, false)};
  const PlannedCutPlane& distal = out.cut_planes[0];
  const PlannedCutPlane& proximal = out.cut_planes[1];
  // The slab raster (eval::PlanMillingPath) assumes planes x = -a and x = +a
  // facing each other, centred on the neck axis.
  const bool parallel = distal.normal_K.dot(Vector3d::UnitX()) > 1.0 - 1e-9 &&
                        proximal.normal_K.dot(-Vector3d::UnitX()) > 1.0 - 1e-9;
  const bool centred = std::abs(distal.centre_K.x() + proximal.centre_K.x()) < 1e-6 &&
                       distal.centre_K.tail<2>().norm() < 1e-6 &&
                       proximal.centre_K.tail<2>().norm() < 1e-6;
  ATC_THROW_UNLESS(parallel && centred,
                   kOsteotomyPlanFile << ": the cad disks are not the planes x = -a (facing +x) "
                                         "and x = +a (facing -x) about the neck axis");
  out.slab_half_thickness_mm = 0.5 * (proximal.centre_K.x() - distal.centre_K.x());
  out.section_radius_mm = std::max(distal.radius_mm, proximal.radius_mm);
  return out;
}

}  // namespace

const OsteotomyPlan& GetOsteotomyPlan() {
  static const OsteotomyPlan plan = BuildPlan();
  return plan;
}

eval::DexelBlockOptions OsteotomyStockOptions(const OsteotomyPlan& plan,
                                              const eval::DexelBlockOptions& base) {
  eval::DexelBlockOptions o = base;
  const double h = o.resolution;
  const double half_x = std::ceil(12.0 / h - 1e-9) * h;
  const double half_yz = std::ceil(plan.section_radius_mm / h - 1e-9) * h;
  o.size = Vector3d(2 * half_x, 2 * half_yz, 2 * half_yz);
  o.X_KB = geometry::RigidTransform::Translation({-half_x, -half_yz, -half_yz});
  return o;
}

nlohmann::json OsteotomyOptionsJson(const ExperimentConfig& config) {
  using nlohmann::json;
  const auto vec = [](const Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); };
  const OsteotomyPlan& plan = GetOsteotomyPlan();
  const eval::DexelBlockOptions stock =
      OsteotomyStockOptions(plan, MakeTrialSetup(config, control::Mode::kEm).block);
  json planes = json::array();
  for (const PlannedCutPlane& p : plan.cut_planes) {
    planes.push_back({{"name", p.name},
                      {"centre_K_mm", vec(p.centre_K)},
                      {"normal", vec(p.normal_K)},
                      {"radius_mm", p.radius_mm}});
  }
  return {
      {"plan", kOsteotomyPlanFile},
      {"constraint_triangles", plan.constraint.num_triangles()},
      {"slab_half_thickness_mm", plan.slab_half_thickness_mm},
      {"section_radius_mm", plan.section_radius_mm},
      {"cut_planes", planes},
      {"stock", {{"size_mm", vec(stock.size)}, {"origin_K_mm", vec(stock.X_KB.translation())}}}};
}

CutPlaneDisks::CutPlaneDisks(std::vector<PlannedCutPlane> planes) : planes_(std::move(planes)) {
  ATC_THROW_UNLESS(!planes_.empty(), "CutPlaneDisks: no planes");
  for (PlannedCutPlane& p : planes_) {
    ATC_THROW_UNLESS(std::isfinite(p.radius_mm) && p.radius_mm > 0.0 && p.centre_K.allFinite() &&
                         p.normal_K.allFinite() && p.normal_K.norm() > 0.0,
                     "CutPlaneDisks: plane '" << p.name << "' is degenerate");
    p.normal_K.normalize();
  }
}

eval::SurfacePoint CutPlaneDisks::Sample(std::mt19937_64& rng) const {
  // The disk by area, then a point uniform by area in it (radius sqrt(u) R).
  double pick = random::UniformReal(rng, 0.0, Area());
  std::size_t k = 0;
  while (k + 1 < planes_.size() &&
         pick > std::numbers::pi * planes_[k].radius_mm * planes_[k].radius_mm) {
    pick -= std::numbers::pi * planes_[k].radius_mm * planes_[k].radius_mm;
    ++k;
  }
  const PlannedCutPlane& p = planes_[k];
  const double rho = p.radius_mm * std::sqrt(random::UniformReal(rng, 0.0, 1.0));
  const double phi = random::UniformReal(rng, 0.0, 2.0 * std::numbers::pi);
  // An orthonormal pair in the plane.
  const Vector3d u = p.normal_K.unitOrthogonal();
  const Vector3d v = p.normal_K.cross(u);
  eval::SurfacePoint s;
  s.p_K = p.centre_K + rho * (std::cos(phi) * u + std::sin(phi) * v);
  s.n_K = p.normal_K;
  return s;
}

std::optional<eval::SurfacePoint> CutPlaneDisks::AtXY(double, double) const { return std::nullopt; }

double CutPlaneDisks::Area() const {
  double a = 0.0;
  for (const PlannedCutPlane& p : planes_) a += std::numbers::pi * p.radius_mm * p.radius_mm;
  return a;
}

double CutPlaneDisks::SignedDistance(const Vector3d& p_K) const {
  double best = std::numeric_limits<double>::infinity();
  for (const PlannedCutPlane& p : planes_) {
    const double d = p.normal_K.dot(p_K - p.centre_K);
    if (std::abs(d) < std::abs(best)) best = d;
  }
  return best;
}

}  // namespace atc::experiment::internal
