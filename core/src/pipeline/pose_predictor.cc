#include "atc/pipeline/pose_predictor.h"

#include <algorithm>
#include <cmath>

#include "atc/common/error.h"

namespace atc::pipeline {
namespace {

using Eigen::Quaterniond;
using Eigen::Vector3d;

// Exp of a rotation vector (axis * angle) as a unit quaternion; the series
// below 1e-12 rad avoids dividing by the angle.
Quaterniond Exp(const Vector3d& w) noexcept {
  const double angle = w.norm();
  if (angle < 1e-12) return Quaterniond(1.0, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z()).normalized();
  return Quaterniond(Eigen::AngleAxisd(angle, w / angle));
}

// Log of a unit quaternion: the rotation vector of angle in [0, pi].
Vector3d Log(const Quaterniond& q_in) noexcept {
  // q and -q are the same rotation; the positive scalar part gives angle <= pi.
  const Quaterniond q = q_in.w() < 0 ? Quaterniond(-q_in.coeffs()) : q_in;
  const Vector3d u = q.vec();
  const double s = u.norm();
  if (s < 1e-12) return 2.0 * u;
  return (2.0 * std::atan2(s, q.w()) / s) * u;
}

bool Finite(const geometry::RigidTransform& X) {
  return X.rotation().allFinite() && X.translation().allFinite();
}

}  // namespace

void PosePredictorOptions::Validate() const {
  ATC_THROW_UNLESS(std::isfinite(theta) && theta > 0 && theta < 1,
                   "pipeline: field 'prediction.theta' = " << theta << " must be in (0, 1)");
  ATC_THROW_UNLESS(
      std::isfinite(max_horizon_s) && max_horizon_s > 0 && max_horizon_s <= 0.5,
      "pipeline: field 'prediction.max_horizon_s' = " << max_horizon_s << " must be in (0, 0.5]");
  ATC_THROW_UNLESS(std::isfinite(lead_s) && lead_s >= 0 && lead_s <= max_horizon_s,
                   "pipeline: field 'prediction.lead_s' = "
                       << lead_s << " must be in [0, prediction.max_horizon_s = " << max_horizon_s
                       << "]");
  ATC_THROW_UNLESS(
      std::isfinite(max_frame_gap_s) && max_frame_gap_s > 0 && max_frame_gap_s <= 1,
      "pipeline: field 'prediction.max_frame_gap_s' = " << max_frame_gap_s << " must be in (0, 1]");
}

double StepOvershootBound(double theta, double horizon_frames) {
  ATC_THROW_UNLESS(theta > 0 && theta < 1 && horizon_frames >= 0,
                   "StepOvershootBound: theta = " << theta << " must be in (0, 1), horizon = "
                                                  << horizon_frames << " must be >= 0");
  // sup over n >= 0 of theta^n (c n - 1), at n* = 1/c + 1/|ln theta|.
  const double c = (1.0 - theta) * (1.0 + horizon_frames * (1.0 - theta) / theta);
  return c * std::pow(theta, 1.0 / c) / (std::exp(1.0) * std::abs(std::log(theta)));
}

PosePredictor::PosePredictor(const PosePredictorOptions& options) : options_(options) {
  options_.Validate();
}

void PosePredictor::Reset() noexcept {
  frames_ = 0;
  v_.setZero();
  w_.setZero();
}

void PosePredictor::Update(const geometry::RigidTransform& X_KD, double stamp_s) noexcept {
  if (!Finite(X_KD) || !std::isfinite(stamp_s)) {
    Reset();
    return;
  }
  if (frames_ > 0 && stamp_s == stamp_s_) return;  // The same frame again.
  const double T = stamp_s - stamp_s_;
  const Vector3d p = X_KD.translation();
  const Quaterniond q = Quaterniond(X_KD.rotation()).normalized();
  if (frames_ == 0 || !(T > 0) || T > options_.max_frame_gap_s) {
    // First frame, or a restart: the pose, no velocity.
    p_ = p;
    q_ = q;
    v_.setZero();
    w_.setZero();
    frames_ = 1;
  } else if (frames_ == 1) {
    // Second frame: velocities by differencing (exact for constant velocity).
    v_ = (p - p_) / T;
    w_ = Log(q_.conjugate() * q) / T;
    p_ = p;
    q_ = q;
    frames_ = 2;
  } else {
    const double a = options_.alpha();
    const double b = options_.beta() / T;
    const Vector3d p_pred = p_ + T * v_;
    const Quaterniond q_pred = q_ * Exp(T * w_);
    const Vector3d r_p = p - p_pred;
    const Vector3d r_q = Log(q_pred.conjugate() * q);  // Small: in D.
    p_ = p_pred + a * r_p;
    v_ += b * r_p;
    q_ = (q_pred * Exp(a * r_q)).normalized();
    w_ += b * r_q;
    ++frames_;
  }
  stamp_s_ = stamp_s;
}

geometry::RigidTransform PosePredictor::Predict(double t_s, double* horizon_s) const noexcept {
  // Written so that a NaN loop time gives horizon 0, never a NaN pose.
  double h = t_s + options_.lead_s - stamp_s_;
  h = h > 0 ? std::min(h, options_.max_horizon_s) : 0.0;
  if (frames_ == 0) h = 0.0;
  if (horizon_s != nullptr) *horizon_s = h;
  const Quaterniond q = q_ * Exp(h * w_);
  return geometry::RigidTransform(q.toRotationMatrix(), p_ + h * v_);
}

}  // namespace atc::pipeline
