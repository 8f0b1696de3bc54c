#include "sam_trial.h"

#include <cmath>
#include <vector>

#include "atc/common/error.h"

#include "milling_rig.h"
#include "sam_operator.h"

namespace atc::experiment::internal {
namespace {

using Eigen::Vector3d;

// The user brings the device down onto the first station from this high
// above it (mm).
constexpr double kApproachMm = 10.0;

}  // namespace

void SamRegion(const TrialGeometry& geometry, const TrialSetup& setup, Vector3d* min_K,
               Vector3d* max_K) {
  const eval::DexelBlockOptions stock = StockOptions(geometry, setup);
  *min_K = Vector3d::Constant(INFINITY);
  *max_K = Vector3d::Constant(-INFINITY);
  for (int c = 0; c < 8; ++c) {
    const Vector3d corner_B((c & 1) * stock.size.x(), ((c >> 1) & 1) * stock.size.y(),
                            ((c >> 2) & 1) * stock.size.z());
    const Vector3d p_K = stock.X_KB * corner_B;
    *min_K = min_K->cwiseMin(p_K);
    *max_K = max_K->cwiseMax(p_K);
  }
}

void SimulateSamMilling(const ExperimentConfig& config, const TrialGeometry& geometry,
                        const TrialSetup& setup, std::mt19937_64& rng, eval::DexelBlock* block,
                        TrialResult* res) {
  const eval::OperatorProfile& profile =
      config.operators[static_cast<std::size_t>(res->trial - 1) % config.operators.size()];
  const double dt = 1.0 / config.rate_hz;
  pipeline::PipelineOptions options = setup.pipeline;
  SamRegion(geometry, setup, &options.sam.region_min_K, &options.sam.region_max_K);

  // The user knows where the plan's volume is (the stock opens at its top,
  // above its centre): the stations cover the burr centres that fill it,
  // within the device's reach less SAM's drift margin and push.
  const pipeline::SemiAutomaticOptions& sam = options.sam;
  MillingRig rig(config, geometry, setup, options, res->seed, block);
  const Vector3d start(0.5 * (sam.region_min_K.x() + sam.region_max_K.x()),
                       0.5 * (sam.region_min_K.y() + sam.region_max_K.y()),
                       sam.region_max_K.z() - config.burr_radius_mm - sam.step_mm);
  const pipeline::SemiAutomaticMode& mode = *rig.pipeline().semi_automatic();
  const pipeline::SemiAutomaticMode::FreeVolume volume = mode.FindFreeVolume(start);
  ATC_THROW_UNLESS(volume.cells > 0, "experiment: SAM: geometry '" << geometry.name
                                                                   << "' has no free volume below ["
                                                                   << start.transpose() << "]");
  // A station reaches its cells with SAM's margin about where the hand came
  // to rest, which drifts from the station itself by up to about the drift SAM
  // tolerates (hold_margin_mm): the stations overlap by that much. More
  // stations cost little (a cell is milled once); a gap between two reaches
  // would leave material standing.
  const kinematics::KinematicModel& model = rig.model();
  const double reach = model.Inverse(model.HomePosition()).margin_mm;
  const std::vector<Vector3d> stations =
      SamStations(volume.min_K, volume.max_K, reach - 2.0 * sam.hold_margin_mm - sam.overshoot_mm);
  SamOperator op(stations, profile, rng, kApproachMm);

  const auto cap = static_cast<std::int64_t>(std::ceil(config.sam_max_time_s * config.rate_hz));
  const auto settle = static_cast<std::int64_t>(config.settle_s * config.rate_hz);
  pipeline::SamState told = pipeline::SamState::kInactive;
  std::int64_t k = 0, finished_at = -1;
  for (;; ++k) {
    const eval::HandPose& hand = k == 0 ? op.pose() : op.Step(dt, told);
    told = rig.Tick(k, hand, nullptr, res).sam_state;
    if (op.finished() && finished_at < 0) finished_at = k;
    if ((finished_at >= 0 && k >= finished_at + settle) || k >= cap) break;
  }
  rig.FinishCut();
  res->milling_time_s = static_cast<double>(k) * dt;
  res->overflows = block->stats().overflows;
  const pipeline::SamStatus& status = mode.status();
  TrialResult::Sam out;
  out.stations = static_cast<int>(stations.size());
  out.stations_held = op.stations_reached();
  out.cells = volume.cells;  // The world is immutable: the volume is the one laid out.
  out.done_cells = status.done_cells;
  out.skipped_cells = status.skipped_cells;
  out.finished = op.finished();
  res->sam = out;
}

}  // namespace atc::experiment::internal
