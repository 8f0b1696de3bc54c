#pragma once
/// @file
/// The burr's steps merged into longer capsules before the dexel cut, within
/// a stated distance of the path. At 1 kHz a step is 0.01-0.03 mm, far below
/// the dexel spacing, and each step's cut costs about the half of the burr's
/// shadow ahead of it; a capsule over several steps costs about the same as
/// one of them (docs/performance.md).

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "atc/eval/milling/dexel_block.h"

namespace atc::eval {

/// Options of MergedCut.
struct MergedCutOptions {
  /// Steps are merged while every point the burr passed through since the
  /// merged capsule's start lies within this distance of the capsule's axis,
  /// mm. The volume the merged capsules sweep then lies within this distance
  /// of the one the steps sweep (Hausdorff distance), so no milled surface
  /// moves by more. 0: every step is cut as given.
  double tolerance_mm{0.0};
  /// Steps merged into one capsule at most (bounds the work per step).
  int max_steps{64};

  /// The largest tolerance_mm accepted: a fifth of the paper experiment's
  /// dexel spacing (0.05 mm).
  static constexpr double kMaxToleranceMm = 0.01;

  /// @throws atc::Error naming the field: tolerance_mm in [0, kMaxToleranceMm],
  ///         max_steps in [1, 4096].
  void Validate() const;
};

/// Cuts a DexelBlock along the burr's path, step by step, merging consecutive
/// cutting steps into one capsule while the path stays within
/// MergedCutOptions::tolerance_mm of it. The block lags the path by the
/// pending capsule: call Flush() before reading the block.
class MergedCut {
 public:
  /// `block` must outlive this object. @throws atc::Error if options.Validate() throws.
  MergedCut(DexelBlock* block, const MergedCutOptions& options);

  /// The burr's step from `from` to `to` (radius r), as DexelBlock::Cut takes
  /// it. A cutting step that starts where the pending capsule ends, with its
  /// radius, and keeps the path within the tolerance extends the capsule;
  /// anything else cuts the pending capsule first. Steps that do not cut
  /// (and invalid ones) go to the block at once, after that flush.
  void Step(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double radius, bool cutting);

  /// Cuts the pending capsule, if any.
  void Flush();

  /// Capsules given to the block so far (merged or not).
  std::int64_t capsules() const { return capsules_; }
  /// Cutting steps taken so far.
  std::int64_t cutting_steps() const { return cutting_steps_; }

 private:
  bool Extends(const Eigen::Vector3d& to) const;

  DexelBlock* block_;
  MergedCutOptions options_;
  std::vector<Eigen::Vector3d> path_;  ///< Pending: the capsule's start, then each step's end.
  double radius_{0.0};
  std::int64_t capsules_{0};
  std::int64_t cutting_steps_{0};
};

}  // namespace atc::eval
