#pragma once
// The two workpieces of the paper's experiment (Sec. 2.8.1, Tables 1 and 2),
// the femoral neck osteotomy (Sec. 2.8.2, osteotomy.h), and what a trial
// needs of each, chosen once from the config's geometry name
// instead of comparing strings at every use.

#include <cstdint>
#include <memory>
#include <string>

#include "atc/eval/milling/nominal_surface.h"
#include "atc/eval/operator/milling_path.h"
#include "atc/experiment/experiment.h"
#include "atc/geometry/triangle_mesh.h"

#include "trial_setup.h"

namespace atc::experiment::internal {

struct TrialGeometry {
  const char* name;  ///< As in configs and results.json: "cuboid", "half_sphere", "osteotomy".
  eval::TaskGeometry task;    ///< The operator's milling task.
  std::uint64_t seed_offset;  ///< Part of the trial seed (TrialSeed).
};

/// The geometry of that name, or nullptr when there is none.
const TrialGeometry* FindTrialGeometry(const std::string& name);
/// The geometry of that name. @throws atc::Error naming it when there is none.
const TrialGeometry& GetTrialGeometry(const std::string& name);

/// The seed of a trial (operator realisation, digitizer, and camera via a
/// fixed xor). The mode is deliberately not part of it: PCM, EM and SM of one
/// trial get the same hand.
std::uint64_t TrialSeed(const ExperimentConfig& config, const TrialGeometry& geometry, int trial);

/// The constraint surfaces in the block frame K (top at z = 0): the milled
/// target plus the block top around its opening. Protected: everything else.
/// The osteotomy's are the plan's constraint mesh in the bone frame K.
geometry::TriangleMesh ConstraintMesh(const TrialGeometry& geometry);

/// The nominal surface the digitizer probes and the maps are measured from.
std::unique_ptr<eval::NominalSurface> MakeNominal(const TrialGeometry& geometry,
                                                  const TrialSetup& setup);

/// The fit and statistics of a trial's digitized cloud: EvaluateCloud for the
/// paper's geometries, EvaluateCutPlanes against the plan's cut planes for the
/// osteotomy.
CloudEvaluation EvaluateTrialCloud(const TrialGeometry& geometry,
                                   const Eigen::Ref<const Eigen::Matrix3Xd>& points_K);

/// The dexel block of a trial: setup.block for the paper's geometries, the
/// box around the slab for the osteotomy (OsteotomyStockOptions).
eval::DexelBlockOptions StockOptions(const TrialGeometry& geometry, const TrialSetup& setup);

/// The operator's task: setup.task for the geometry, with the slab's
/// dimensions from the plan for the osteotomy.
eval::MillingTaskOptions TaskOptions(const TrialGeometry& geometry, const TrialSetup& setup);

}  // namespace atc::experiment::internal
