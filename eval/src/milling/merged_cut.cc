#include "atc/eval/milling/merged_cut.h"

#include <algorithm>
#include <cmath>

#include "atc/common/error.h"

namespace atc::eval {
namespace {

// Squared distance from p to the segment [a, b].
double SquaredDistanceToSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).squaredNorm();
}

}  // namespace

void MergedCutOptions::Validate() const {
  ATC_THROW_UNLESS(
      std::isfinite(tolerance_mm) && tolerance_mm >= 0.0 && tolerance_mm <= kMaxToleranceMm,
      "merged cut: field 'tolerance_mm': expected a number in [0, "
          << kMaxToleranceMm << "] mm, got " << tolerance_mm);
  ATC_THROW_UNLESS(
      max_steps >= 1 && max_steps <= 4096,
      "merged cut: field 'max_steps': expected an integer in [1, 4096], got " << max_steps);
}

MergedCut::MergedCut(DexelBlock* block, const MergedCutOptions& options)
    : block_(block), options_(options) {
  ATC_THROW_UNLESS(block_ != nullptr, "merged cut: no block");
  options_.Validate();
  path_.reserve(static_cast<std::size_t>(options_.max_steps) + 1);
}

// The merged capsule from the start to `to` keeps every point passed through
// within the tolerance of its axis. The vertices suffice: the points within a
// distance of a segment form a convex set, so the steps between two vertices
// inside it stay inside. Conversely every point of the axis is within the
// tolerance of the path, which runs continuously from its start to its end
// and so projects onto all of it: the two swept volumes are within the
// tolerance of each other.
bool MergedCut::Extends(const Eigen::Vector3d& to) const {
  const double tol2 = options_.tolerance_mm * options_.tolerance_mm;
  const Eigen::Vector3d& start = path_.front();
  for (std::size_t i = 1; i < path_.size(); ++i) {
    if (SquaredDistanceToSegment(path_[i], start, to) > tol2) return false;
  }
  return true;
}

void MergedCut::Step(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double radius,
                     bool cutting) {
  if (cutting) ++cutting_steps_;
  const bool valid = from.allFinite() && to.allFinite() && std::isfinite(radius) && radius > 0.0;
  if (options_.tolerance_mm == 0.0 || !cutting || !valid) {
    Flush();
    block_->Cut(from, to, radius, cutting);
    if (cutting) ++capsules_;
    return;
  }
  const bool continues = !path_.empty() && path_.back() == from && radius == radius_;
  if (continues && static_cast<int>(path_.size()) <= options_.max_steps && Extends(to)) {
    path_.push_back(to);
    return;
  }
  Flush();
  path_.push_back(from);
  path_.push_back(to);
  radius_ = radius;
}

void MergedCut::Flush() {
  if (path_.size() >= 2) {
    block_->Cut(path_.front(), path_.back(), radius_, true);
    ++capsules_;
  }
  path_.clear();
}

}  // namespace atc::eval
