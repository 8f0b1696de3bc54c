#pragma once
// The femoral neck osteotomy of the paper's Sec. 2.8.2 as an experiment
// geometry: everything a trial takes from the shipped plan
// datasets/plans/femoral_neck_osteotomy.json, which is compiled in (as the
// reference tables are) so that `atc experiment` needs no data directory.
// The plan is the one home of the geometry: the constraints are its
// "constraint" mesh, the cut planes and the slab are read off its "cad" mesh.
//
// Frame K is the plan's bone frame: origin on the neck axis at the slab
// centre, +x along the neck axis toward the head, +z up (the approach side);
// the camera reports the bone tracker at the identity, as for the foam block.

#include <random>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/eval/milling/dexel_block.h"
#include "atc/eval/milling/nominal_surface.h"
#include "atc/experiment/experiment.h"
#include "atc/experiment/trial_evaluation.h"
#include "atc/geometry/triangle_mesh.h"

namespace atc::experiment::internal {

/// What the trial takes from the plan.
struct OsteotomyPlan {
  geometry::TriangleMesh constraint;  ///< The plan's "constraint" mesh.
  /// The two cut planes, distal (x = -5) first, from the "cad" mesh's disks:
  /// centre and normal area-weighted over each disk's triangles, radius the
  /// farthest vertex from the centre.
  std::vector<PlannedCutPlane> cut_planes;
  double slab_half_thickness_mm{0};  ///< Half the distance between the planes.
  double section_radius_mm{0};       ///< The larger disk's radius.
};

/// The shipped plan (datasets::ShippedPlan("femoral_neck_osteotomy")), parsed
/// and assembled once (thread-safe).
/// @throws atc::Error when the plan does not have the meshes and the two
///         parallel disks described above.
const OsteotomyPlan& GetOsteotomyPlan();

/// Name of the shipped plan file, as results.json records it.
inline constexpr const char* kOsteotomyPlanFile = "femoral_neck_osteotomy.json";

/// The stock: a dexel box around the slab, x in [-12, 12] (the faces and the
/// digitizer's probes, 3 mm in front and 5 mm behind them, with margin) and
/// y, z in [-c, c], c the section radius rounded up to the column spacing.
/// Only the cut faces inside the bone section are evaluated, so the box's
/// corners outside the bone (left standing where the operator does not
/// reach) are of no consequence. `base` gives the other options.
eval::DexelBlockOptions OsteotomyStockOptions(const OsteotomyPlan& plan,
                                              const eval::DexelBlockOptions& base);

/// The "osteotomy" record of results.json "options" (written when the config
/// has the geometry): the plan file, the slab, the planned cut planes, the
/// constraint's size and the stock box under `config`.
nlohmann::json OsteotomyOptionsJson(const ExperimentConfig& config);

/// The cut-plane disks as the digitizer's nominal surface: points uniform by
/// area over both disks, each with its planned normal (from the bone into
/// the slab). AtXY has no answer (the disks are vertical), so the deviation
/// map of a trial is empty; SignedDistance is to the nearer plane.
class CutPlaneDisks final : public eval::NominalSurface {
 public:
  explicit CutPlaneDisks(std::vector<PlannedCutPlane> planes);
  eval::SurfacePoint Sample(std::mt19937_64& rng) const override;
  std::optional<eval::SurfacePoint> AtXY(double x_K, double y_K) const override;
  double Area() const override;
  double SignedDistance(const Eigen::Vector3d& p_K) const override;

 private:
  std::vector<PlannedCutPlane> planes_;
};

}  // namespace atc::experiment::internal
