#pragma once
// The simulated user of the semi-automatic mode (paper Sec. 4: "the user
// simply holds the device close to the milled structures. As soon as the
// reachable material is completely removed, the user moves the HHRD to the
// next position"): the hand holds still at a station, with the operator's
// own tremor and drift, until SAM says it is done there, then moves on to the
// next station at the operator's speed. It repositions only when told.

#include <random>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "atc/eval/operator/hand_motion.h"
#include "atc/eval/operator/operator.h"
#include "atc/eval/operator/operator_profile.h"
#include "atc/pipeline/semi_automatic.h"

namespace atc::experiment::internal {

/// The stations (home positions in K, shaft along z of K) that cover the box
/// [lo, hi] of burr centres with a reach of `usable_half_mm` about each home
/// along every axis: levels from the top (the first at hi.z, so the hand
/// starts at the surface; each next one lower by at most a reach, never
/// lower than lo.z + usable_half_mm), in each level a boustrophedon grid of
/// as few tiles as cover x and y. @throws atc::Error for an empty box or a
/// reach <= 0.
std::vector<Eigen::Vector3d> SamStations(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                                         double usable_half_mm);

class SamOperator {
 public:
  /// Starts `approach_mm` above the first station and moves down to it.
  /// Draws the hand's realisation from `rng`. @throws atc::Error for no
  /// stations or an invalid profile.
  SamOperator(std::vector<Eigen::Vector3d> stations, const eval::OperatorProfile& profile,
              std::mt19937_64& rng, double approach_mm);

  /// Advances by dt_s, told what SAM did at the last tick. noexcept.
  const eval::HandPose& Step(double dt_s, pipeline::SamState state) noexcept;
  const eval::HandPose& pose() const { return pose_; }
  /// True once SAM said "done" at the last station.
  bool finished() const { return finished_; }
  /// Stations reached so far.
  int stations_reached() const { return reached_; }

 private:
  void Place(double t_s) noexcept;

  std::vector<Eigen::Vector3d> stations_;
  eval::OperatorProfile profile_;
  eval::HandMotion motion_;
  eval::HandPose pose_{};
  Eigen::Vector3d intended_K_{Eigen::Vector3d::Zero()};
  std::size_t next_{0};    ///< The station moved to or held at.
  bool holding_{false};    ///< At stations_[next_], waiting to be told.
  bool saw_other_{false};  ///< SAM was not "done" since arriving.
  bool finished_{false};
  int reached_{0};
};

}  // namespace atc::experiment::internal
