#pragma once
/// @file
/// Overcut and undercut volume of a simulated (dexel) block against the
/// planned cavity, integrated exactly along every dexel column.
///
/// Definitions (the sign convention of the results.json contract, where an
/// overcut is a negative deviation and material left a positive one):
///  - overcut volume: material removed outside the planned cavity, i.e. cut
///    into what the plan keeps (the protected, remaining material);
///  - undercut volume: planned cavity not removed, i.e. material the plan
///    removes that is still standing.
/// Both are >= 0, in mm^3. Per column (i, j) with material intervals M (in the
/// block's z range [0, size.z]) and planned-cavity interval C on the column's
/// line: removed R = [0, size.z] \ M, overcut = |R \ C|, undercut = |M n C|,
/// each times the column area h^2. This is exact along z and the midpoint rule
/// across (the same sampling as DexelBlock::RemovedVolume), so
/// removed - planned = overcut - undercut holds to rounding.
///
/// Frames: K is the plan frame of the cavity; the block gives X_KB. Units: mm.

#include <optional>
#include <utility>

#include <Eigen/Core>

#include "atc/eval/milling/dexel_block.h"

namespace atc::eval {

/// The material the plan removes, a convex solid in K (so a line meets it in
/// one interval at most).
class PlannedCavity {
 public:
  virtual ~PlannedCavity() = default;
  /// The parameter interval [t0, t1] of the line p_K + t u_K (u_K unit)
  /// inside the cavity, or nullopt when the line misses it.
  virtual std::optional<std::pair<double, double>> LineInterval(
      const Eigen::Vector3d& p_K, const Eigen::Vector3d& u_K) const = 0;
};

/// An axis-aligned box [min_K, max_K] of K (a cuboid pocket; max_K.z may be
/// +infinity: everything above the floor inside the footprint is removed).
class BoxCavity final : public PlannedCavity {
 public:
  /// @throws atc::Error unless min_K < max_K componentwise (no NaN).
  BoxCavity(const Eigen::Vector3d& min_K, const Eigen::Vector3d& max_K);
  std::optional<std::pair<double, double>> LineInterval(const Eigen::Vector3d& p_K,
                                                        const Eigen::Vector3d& u_K) const override;

 private:
  Eigen::Vector3d min_K_;
  Eigen::Vector3d max_K_;
};

/// The ball |p - centre| <= radius cut by the half space z <= top_z of K (a
/// half-sphere cavity is top_z = centre.z).
class SphereCapCavity final : public PlannedCavity {
 public:
  /// @throws atc::Error for a radius <= 0 or non-finite values.
  SphereCapCavity(const Eigen::Vector3d& centre_K, double radius, double top_z);
  std::optional<std::pair<double, double>> LineInterval(const Eigen::Vector3d& p_K,
                                                        const Eigen::Vector3d& u_K) const override;

 private:
  Eigen::Vector3d centre_K_;
  double radius_;
  double top_z_;
};

/// The volumes of a block against a plan (see the file comment), mm^3.
struct PlanVolumes {
  double overcut_volume_mm3{0.0};   ///< Removed outside the planned cavity.
  double undercut_volume_mm3{0.0};  ///< Planned cavity still material.
  double planned_volume_mm3{0.0};   ///< Cavity inside the block (same column sampling).
  double removed_volume_mm3{0.0};   ///< Removed from the block (DexelBlock::RemovedVolume).
  double column_area_mm2{0.0};      ///< h^2, the area each column stands for.
};

/// Integrates the volumes over every column of `block`. Reads the block only.
PlanVolumes ComputePlanVolumes(const DexelBlock& block, const PlannedCavity& cavity);

}  // namespace atc::eval
