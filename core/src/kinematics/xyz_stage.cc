#include "atc/kinematics/xyz_stage.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "atc/common/error.h"

namespace atc::kinematics {
namespace {

bool IsPositiveFinite(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

void XyzStageOptions::Validate() const {
  ATC_THROW_UNLESS(
      IsPositiveFinite(pitch_mm_per_rev),
      "XyzStageOptions: pitch_mm_per_rev = " << pitch_mm_per_rev << " must be finite and > 0");
  ATC_THROW_UNLESS(IsPositiveFinite(max_speed_rev_per_s),
                   "XyzStageOptions: max_speed_rev_per_s = " << max_speed_rev_per_s
                                                             << " must be finite and > 0");
  ATC_THROW_UNLESS(counts_per_rev > 0,
                   "XyzStageOptions: counts_per_rev = " << counts_per_rev << " must be > 0");
  ATC_THROW_UNLESS(IsPositiveFinite(cube_edge_mm),
                   "XyzStageOptions: cube_edge_mm = " << cube_edge_mm << " must be finite and > 0");
  for (int i = 0; i < 3; ++i) {
    ATC_THROW_UNLESS(axis_sign[i] == 1.0 || axis_sign[i] == -1.0, "XyzStageOptions: axis_sign["
                                                                      << i << "] = " << axis_sign[i]
                                                                      << " must be +1 or -1");
  }
  ATC_THROW_UNLESS(home_joints_mm.allFinite(), "XyzStageOptions: home_joints_mm = ("
                                                   << home_joints_mm.transpose()
                                                   << ") must be finite");
  ATC_THROW_UNLESS(p_CH_C.allFinite(),
                   "XyzStageOptions: p_CH_C = (" << p_CH_C.transpose() << ") must be finite");
  ATC_THROW_UNLESS(shaft_axis_C.allFinite() && shaft_axis_C.norm() > 1e-9,
                   "XyzStageOptions: shaft_axis_C = (" << shaft_axis_C.transpose()
                                                       << ") must be finite and non-zero");
}

XyzStage::XyzStage(const XyzStageOptions& options) : options_(options) {
  options_.Validate();
  options_.shaft_axis_C.normalize();
  const Eigen::Vector3d half = Eigen::Vector3d::Constant(0.5 * options_.cube_edge_mm);
  limits_.lower = options_.home_joints_mm - half;
  limits_.upper = options_.home_joints_mm + half;
}

Eigen::Vector3d XyzStage::Forward(const Eigen::Vector3d& q) const noexcept {
  return options_.p_CH_C + options_.axis_sign.cwiseProduct(q - options_.home_joints_mm);
}

IkResult XyzStage::Inverse(const Eigen::Vector3d& p_CT_C) const noexcept {
  IkResult result;
  if (!p_CT_C.allFinite()) {
    result.q = options_.home_joints_mm;
    result.status = IkStatus::kInvalidInput;
    result.margin_mm = -std::numeric_limits<double>::infinity();
    return result;
  }
  // axis_sign is +-1, so it is its own inverse.
  result.q = options_.home_joints_mm + options_.axis_sign.cwiseProduct(p_CT_C - options_.p_CH_C);
  result.margin_mm = ReachabilityMargin(p_CT_C);
  result.status = WithinLimits(result.q) ? IkStatus::kOk : IkStatus::kUnreachable;
  return result;
}

double XyzStage::ReachabilityMargin(const Eigen::Vector3d& p_CT_C) const noexcept {
  if (!p_CT_C.allFinite()) return -std::numeric_limits<double>::infinity();
  // Signed distance of an axis-aligned box: per-axis excess over the half edge.
  const Eigen::Vector3d excess = (p_CT_C - options_.p_CH_C).cwiseAbs() -
                                 Eigen::Vector3d::Constant(0.5 * options_.cube_edge_mm);
  const double outside = excess.cwiseMax(0.0).norm();
  const double inside = std::min(excess.maxCoeff(), 0.0);
  return -(outside + inside);
}

Eigen::Vector3d XyzStage::ShaftAxis(const Eigen::Vector3d& /*q*/) const noexcept {
  return options_.shaft_axis_C;
}

double XyzStage::max_speed_mm_per_s() const noexcept {
  return options_.pitch_mm_per_rev * options_.max_speed_rev_per_s;
}

double XyzStage::MmToCounts(double mm) const noexcept {
  return mm / options_.pitch_mm_per_rev * options_.counts_per_rev;
}

double XyzStage::CountsToMm(double counts) const noexcept {
  return counts / options_.counts_per_rev * options_.pitch_mm_per_rev;
}

double XyzStage::MmPerSToRevPerS(double mm_per_s) const noexcept {
  return mm_per_s / options_.pitch_mm_per_rev;
}

double XyzStage::RevPerSToMmPerS(double rev_per_s) const noexcept {
  return rev_per_s * options_.pitch_mm_per_rev;
}

double XyzStage::MmPerSToCountsPerS(double mm_per_s) const noexcept { return MmToCounts(mm_per_s); }

}  // namespace atc::kinematics
