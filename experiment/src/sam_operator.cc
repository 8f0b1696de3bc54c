#include "sam_operator.h"

#include <algorithm>
#include <cmath>

#include "atc/common/error.h"

namespace atc::experiment::internal {

namespace {

// Tile centres covering [lo, hi] with tiles of half-width h: as few as cover
// it, spread evenly (a single tile sits in the middle).
std::vector<double> Tiles(double lo, double hi, double h) {
  const int n = std::max(1, static_cast<int>(std::ceil((hi - lo) / (2.0 * h) - 1e-9)));
  std::vector<double> c;
  if (n == 1) return {0.5 * (lo + hi)};
  for (int i = 0; i < n; ++i) c.push_back(lo + h + (hi - lo - 2.0 * h) * i / (n - 1));
  return c;
}

}  // namespace

std::vector<Eigen::Vector3d> SamStations(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                                         double usable_half_mm) {
  ATC_THROW_UNLESS(lo.allFinite() && hi.allFinite() && (lo.array() <= hi.array()).all(),
                   "experiment: SAM: no plan volume to lay stations over");
  ATC_THROW_UNLESS(
      std::isfinite(usable_half_mm) && usable_half_mm > 0.0,
      "experiment: SAM: the device's reach leaves " << usable_half_mm << " mm for the stations");
  const double h = usable_half_mm;
  std::vector<double> levels{hi.z()};
  while (levels.back() - h > lo.z() + 1e-9) {
    levels.push_back(std::max(levels.back() - 2.0 * h, lo.z() + h));
  }
  const std::vector<double> xs = Tiles(lo.x(), hi.x(), h), ys = Tiles(lo.y(), hi.y(), h);
  std::vector<Eigen::Vector3d> stations;
  for (std::size_t l = 0; l < levels.size(); ++l) {
    for (std::size_t j = 0; j < ys.size(); ++j) {
      const std::size_t jy = l % 2 == 0 ? j : ys.size() - 1 - j;
      for (std::size_t i = 0; i < xs.size(); ++i) {
        const std::size_t ix = (l * ys.size() + j) % 2 == 0 ? i : xs.size() - 1 - i;
        stations.emplace_back(xs[ix], ys[jy], levels[l]);
      }
    }
  }
  return stations;
}

SamOperator::SamOperator(std::vector<Eigen::Vector3d> stations,
                         const eval::OperatorProfile& profile, std::mt19937_64& rng,
                         double approach_mm)
    : stations_(std::move(stations)), profile_(profile), motion_(profile, rng) {
  ATC_THROW_UNLESS(!stations_.empty(), "experiment: SAM: no stations");
  intended_K_ = stations_.front() + Eigen::Vector3d(0.0, 0.0, approach_mm);
  Place(0.0);
}

void SamOperator::Place(double t_s) noexcept {
  pose_.time_s = t_s;
  pose_.intended_K = intended_K_;
  pose_.motion_T = motion_.At(t_s);
  // The shaft stays along z of K (R_KD = I): the hand's motion is in K.
  pose_.X_KD = geometry::RigidTransform(Eigen::Matrix3d::Identity(), intended_K_ + pose_.motion_T);
  pose_.kind = holding_ ? eval::PathSegmentKind::kRough : eval::PathSegmentKind::kTransit;
}

const eval::HandPose& SamOperator::Step(double dt_s, pipeline::SamState state) noexcept {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return pose_;
  if (holding_ && !finished_) {
    // Told only by a "done" that follows this station's own planning.
    if (state != pipeline::SamState::kDone) saw_other_ = true;
    if (state == pipeline::SamState::kDone && saw_other_) {
      holding_ = false;
      if (++next_ == stations_.size()) finished_ = true;
    }
  } else if (!finished_) {
    const Eigen::Vector3d to_go = stations_[next_] - intended_K_;
    const double travel = profile_.speed_mm_per_s * dt_s;
    if (to_go.norm() <= travel) {
      intended_K_ = stations_[next_];
      holding_ = true;
      saw_other_ = false;
      ++reached_;
    } else {
      intended_K_ += (travel / to_go.norm()) * to_go;
    }
  }
  Place(pose_.time_s + dt_s);
  return pose_;
}

}  // namespace atc::experiment::internal
