#include "atc/pipeline/semi_automatic.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "atc/common/error.h"

namespace atc::pipeline {
namespace {

// Per-cell flags. Free and near-constraint are properties of the world and
// kept; reached and planned belong to the current pass; done is kept.
constexpr std::uint8_t kFreeKnown = 1u << 0;
constexpr std::uint8_t kFree = 1u << 1;
constexpr std::uint8_t kReached = 1u << 2;  ///< Examined by this pass's flood fill.
constexpr std::uint8_t kPlanned = 1u << 3;  ///< To be milled in this pass.
constexpr std::uint8_t kDone = 1u << 4;
constexpr std::uint8_t kNearKnown = 1u << 5;
constexpr std::uint8_t kNear = 1u << 6;  ///< A 6-neighbour is not free.

// Clearance a free cell needs beyond the radius: the contact tolerance of
// the sweeps is 1e-9 mm, so a centre this far out is never counted touching.
constexpr double kFreeMarginMm = 1e-6;

const Eigen::Vector3i kNeighbours[6] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                        {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};

}  // namespace

const char* ToString(SamState state) noexcept {
  switch (state) {
    case SamState::kInactive:
      return "inactive";
    case SamState::kFollowing:
      return "following";
    case SamState::kPlanning:
      return "planning";
    case SamState::kMilling:
      return "milling";
    case SamState::kDone:
      return "done";
  }
  return "unknown";
}

void SemiAutomaticOptions::SetStep(double step) {
  step_mm = step;
  overshoot_mm = std::max(overshoot_mm, step);
}

void SemiAutomaticOptions::Validate(double radius_mm) const {
  const char* p = "pipeline: sam: field '";
  ATC_THROW_UNLESS(region_min_K.allFinite() && region_max_K.allFinite() && enabled(),
                   p << "region_min_K' / 'region_max_K' must bound a box of positive size (got ["
                     << region_min_K.transpose() << "] to [" << region_max_K.transpose() << "])");
  ATC_THROW_UNLESS(std::isfinite(step_mm) && step_mm > 0.0 && step_mm < radius_mm,
                   p << "step_mm' = " << step_mm << " must be > 0 and below the burr radius "
                     << radius_mm << " mm");
  ATC_THROW_UNLESS(std::isfinite(feed_mm_per_s) && feed_mm_per_s > 0.0 && feed_mm_per_s <= 500.0,
                   p << "feed_mm_per_s' = " << feed_mm_per_s << " must be in (0, 500]");
  ATC_THROW_UNLESS(
      std::isfinite(overshoot_mm) && overshoot_mm >= step_mm && overshoot_mm < radius_mm,
      p << "overshoot_mm' = " << overshoot_mm << " must be in [step_mm = " << step_mm << ", radius "
        << radius_mm << ")");
  ATC_THROW_UNLESS(std::isfinite(still_radius_mm) && still_radius_mm > 0.0,
                   p << "still_radius_mm' = " << still_radius_mm << " must be > 0");
  ATC_THROW_UNLESS(std::isfinite(still_time_s) && still_time_s >= 0.0,
                   p << "still_time_s' = " << still_time_s << " must be >= 0");
  ATC_THROW_UNLESS(std::isfinite(hold_margin_mm) && hold_margin_mm > still_radius_mm,
                   p << "hold_margin_mm' = " << hold_margin_mm
                     << " must exceed still_radius_mm = " << still_radius_mm);
  ATC_THROW_UNLESS(
      std::isfinite(handback_speed_mm_per_s) && handback_speed_mm_per_s > 0.0 &&
          handback_speed_mm_per_s <= 500.0,
      p << "handback_speed_mm_per_s' = " << handback_speed_mm_per_s << " must be in (0, 500]");
  ATC_THROW_UNLESS(std::isfinite(waypoint_timeout_s) && waypoint_timeout_s > 0.0,
                   p << "waypoint_timeout_s' = " << waypoint_timeout_s << " must be > 0");
  ATC_THROW_UNLESS(cells_per_tick >= 1 && cells_per_tick <= 100000,
                   p << "cells_per_tick' = " << cells_per_tick << " must be in [1, 100000]");
  ATC_THROW_UNLESS(max_passes >= 1 && max_passes <= 100,
                   p << "max_passes' = " << max_passes << " must be in [1, 100]");
  ATC_THROW_UNLESS(max_cells >= 1 && max_cells <= std::numeric_limits<std::int32_t>::max(),
                   p << "max_cells' = " << max_cells << " must be in [1, 2^31 - 1]");
}

SemiAutomaticMode::SemiAutomaticMode(const geometry::CollisionWorld* world,
                                     const kinematics::KinematicModel* model, double radius_mm,
                                     const SemiAutomaticOptions& options)
    : world_(world), model_(model), radius_mm_(radius_mm), options_(options) {
  ATC_THROW_UNLESS(world_ != nullptr && model_ != nullptr,
                   "pipeline: sam: the collision world and the kinematic model are required");
  options_.Validate(radius_mm_);
  const Eigen::Vector3d extent = (options_.region_max_K - options_.region_min_K) / options_.step_mm;
  std::int64_t total = 1;
  for (int a = 0; a < 3; ++a) {
    const double cells = std::floor(extent[a] + 1e-9) + 1.0;
    ATC_THROW_UNLESS(cells <= static_cast<double>(options_.max_cells),
                     "pipeline: sam: the region needs "
                         << cells << " cells along axis " << a << " at step_mm = "
                         << options_.step_mm << " (max_cells " << options_.max_cells << ")");
    n_[a] = static_cast<int>(cells);
    total *= n_[a];
    ATC_THROW_UNLESS(total <= options_.max_cells, "pipeline: sam: the region needs more than "
                                                      << options_.max_cells
                                                      << " cells at step_mm = " << options_.step_mm
                                                      << " (field 'max_cells')");
  }
  flags_.assign(static_cast<std::size_t>(total), 0);
  queue_.resize(static_cast<std::size_t>(total));
}

SemiAutomaticMode::Index SemiAutomaticMode::CellOf(const Eigen::Vector3i& ijk) const noexcept {
  if ((ijk.array() < 0).any() || (ijk.array() >= n_.array()).any()) return -1;
  return (ijk.z() * n_.y() + ijk.y()) * n_.x() + ijk.x();
}

Eigen::Vector3i SemiAutomaticMode::Ijk(Index cell) const noexcept {
  return {cell % n_.x(), (cell / n_.x()) % n_.y(), cell / (n_.x() * n_.y())};
}

Eigen::Vector3d SemiAutomaticMode::Centre(const Eigen::Vector3i& ijk) const noexcept {
  return options_.region_min_K + options_.step_mm * ijk.cast<double>();
}

bool SemiAutomaticMode::Free(Index cell) noexcept {
  std::uint8_t& f = flags_[static_cast<std::size_t>(cell)];
  if ((f & kFreeKnown) == 0) {
    const double d = world_->Distance(Centre(Ijk(cell)), radius_mm_ + 1.0);
    f |= kFreeKnown;
    if (d > radius_mm_ + kFreeMarginMm) f |= kFree;
  }
  return (f & kFree) != 0;
}

bool SemiAutomaticMode::NearConstraint(Index cell) noexcept {
  std::uint8_t& f = flags_[static_cast<std::size_t>(cell)];
  if ((f & kNearKnown) == 0) {
    bool near = false;
    const Eigen::Vector3i ijk = Ijk(cell);
    for (const Eigen::Vector3i& d : kNeighbours) {
      const Index n = CellOf(ijk + d);
      near = near || (n >= 0 && !Free(n));
    }
    f |= kNearKnown;
    if (near) f |= kNear;
  }
  return (f & kNear) != 0;
}

bool SemiAutomaticMode::IsDone(const Eigen::Vector3d& p_K) const noexcept {
  if (!p_K.allFinite()) return false;
  const Eigen::Vector3d u = (p_K - options_.region_min_K) / options_.step_mm;
  const Index c = CellOf(u.array().round().cast<int>());
  return c >= 0 && (flags_[static_cast<std::size_t>(c)] & kDone) != 0;
}

void SemiAutomaticMode::Pause() noexcept {
  if (status_.state != SamState::kInactive) status_.state = SamState::kFollowing;
  still_at_K_.setConstant(NAN);
}

// A new pass of the station: the flood fill from the cell at the burr.
void SemiAutomaticMode::StartPlanning(const Eigen::Vector3d& p_K_burr,
                                      const Eigen::Vector3d& shaft_K) noexcept {
  status_.state = SamState::kPlanning;
  ++status_.passes;
  status_.station_cells = 0;
  done_at_pass_start_ = status_.done_cells;
  seed_K_ = p_K_burr;
  for (std::uint8_t& f : flags_) f &= static_cast<std::uint8_t>(~(kReached | kPlanned));
  queue_head_ = queue_tail_ = 0;
  // Layers along the K axis nearest the shaft, from the handle's side down.
  shaft_K.cwiseAbs().maxCoeff(&up_);
  up_sign_ = shaft_K[up_] >= 0.0 ? 1 : -1;
  along_ = (up_ + 1) % 3;
  across_ = (up_ + 2) % 3;
  // The seed: a free, reachable cell next to the burr that a sweep from the
  // burr reaches without contact (the burr may start above the region).
  if (!p_K_burr.allFinite()) return;
  const Eigen::Vector3d u = (p_K_burr - options_.region_min_K) / options_.step_mm;
  const Eigen::Vector3i nearest =
      u.array().round().cast<int>().max(0).min((n_.array() - 1)).matrix();
  for (int dz = -1; dz <= 1 && queue_tail_ == 0; ++dz) {
    for (int dy = -1; dy <= 1 && queue_tail_ == 0; ++dy) {
      for (int dx = -1; dx <= 1 && queue_tail_ == 0; ++dx) {
        const Index c = CellOf(nearest + Eigen::Vector3i(dx, dy, dz));
        if (c < 0 || !Free(c)) continue;
        const Eigen::Vector3d p = Centre(Ijk(c));
        const kinematics::IkResult ik = model_->Inverse(X_CK_anchor_ * p);
        if (!ik.ok() || ik.margin_mm < options_.hold_margin_mm + options_.overshoot_mm) continue;
        geometry::SweepResult sweep;
        world_->SweepSphere(p_K_burr, p, radius_mm_, &sweep);
        if (sweep.status != geometry::SweepStatus::kFree) continue;
        flags_[static_cast<std::size_t>(c)] |= kReached;
        queue_[queue_tail_++] = c;
      }
    }
  }
}

// cells_per_tick cells of the flood fill (see the file comment).
void SemiAutomaticMode::Plan() noexcept {
  const double margin = options_.hold_margin_mm + options_.overshoot_mm;
  int budget = options_.cells_per_tick;
  while (budget > 0 && queue_head_ < queue_tail_) {
    const Index c = queue_[queue_head_++];
    std::uint8_t& f = flags_[static_cast<std::size_t>(c)];
    if ((f & kDone) == 0) {
      f |= kPlanned;
      ++status_.station_cells;
    }
    const Eigen::Vector3i ijk = Ijk(c);
    for (const Eigen::Vector3i& d : kNeighbours) {
      const Index n = CellOf(ijk + d);
      if (n < 0 || (flags_[static_cast<std::size_t>(n)] & kReached) != 0) continue;
      flags_[static_cast<std::size_t>(n)] |= kReached;
      --budget;
      if (!Free(n)) continue;
      const kinematics::IkResult ik = model_->Inverse(X_CK_anchor_ * Centre(Ijk(n)));
      if (ik.ok() && ik.margin_mm >= margin) queue_[queue_tail_++] = n;
    }
  }
}

bool SemiAutomaticMode::FreeNoCache(Index cell) const noexcept {
  const std::uint8_t f = flags_[static_cast<std::size_t>(cell)];
  if ((f & kFreeKnown) != 0) return (f & kFree) != 0;
  return world_->Distance(Centre(Ijk(cell)), radius_mm_ + 1.0) > radius_mm_ + kFreeMarginMm;
}

SemiAutomaticMode::FreeVolume SemiAutomaticMode::FindFreeVolume(
    const Eigen::Vector3d& start_K) const {
  FreeVolume v;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-INFINITY);
  std::vector<char> seen(flags_.size(), 0);
  std::vector<Index> queue;
  if (start_K.allFinite()) {
    const Eigen::Vector3d u = (start_K - options_.region_min_K) / options_.step_mm;
    const Index s = CellOf(u.array().round().cast<int>());
    if (s >= 0 && FreeNoCache(s)) {
      seen[static_cast<std::size_t>(s)] = 1;
      queue.push_back(s);
    }
  }
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const Index c = queue[head];
    const Eigen::Vector3i ijk = Ijk(c);
    const Eigen::Vector3d p = Centre(ijk);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    ++v.cells;
    if ((flags_[static_cast<std::size_t>(c)] & kDone) != 0) ++v.done_cells;
    for (const Eigen::Vector3i& d : kNeighbours) {
      const Index n = CellOf(ijk + d);
      if (n < 0 || seen[static_cast<std::size_t>(n)] != 0) continue;
      seen[static_cast<std::size_t>(n)] = 1;
      if (FreeNoCache(n)) queue.push_back(n);
    }
  }
  if (v.cells > 0) {
    v.min_K = lo;
    v.max_K = hi;
  }
  return v;
}

// The next planned cell in path order after the cursor; false at the end.
bool SemiAutomaticMode::NextWaypoint() noexcept {
  const int nu = n_[up_], nr = n_[across_], nc = n_[along_];
  for (; layer_ < nu; ++layer_, row_ = 0, col_ = 0) {
    const int iu = up_sign_ > 0 ? nu - 1 - layer_ : layer_;
    for (; row_ < nr; ++row_, col_ = 0) {
      // Boustrophedon: rows alternate per layer, columns per row.
      const int ir = layer_ % 2 == 0 ? row_ : nr - 1 - row_;
      const bool forward = (layer_ * nr + row_) % 2 == 0;
      for (; col_ < nc; ++col_) {
        Eigen::Vector3i ijk;
        ijk[up_] = iu;
        ijk[across_] = ir;
        ijk[along_] = forward ? col_ : nc - 1 - col_;
        const Index c = CellOf(ijk);
        const std::uint8_t f = flags_[static_cast<std::size_t>(c)];
        if ((f & kPlanned) == 0 || (f & kDone) != 0) continue;
        ++col_;
        waypoint_cell_ = c;
        waypoint_K_ = Centre(ijk);
        if (NearConstraint(c)) {
          Eigen::Vector3d push = Eigen::Vector3d::Zero();
          for (const Eigen::Vector3i& d : kNeighbours) {
            const Index n = CellOf(ijk + d);
            if (n >= 0 && !Free(n)) push += d.cast<double>();
          }
          if (push.squaredNorm() > 0.0) waypoint_K_ += options_.overshoot_mm * push.normalized();
        }
        waypoint_since_s_ = -1.0;
        return true;
      }
    }
  }
  waypoint_cell_ = -1;
  return false;
}

// The home toward the waypoint at the feed; the waypoint is done once the home
// is there and the burr came to its cell, skipped after the timeout.
void SemiAutomaticMode::Mill(double t_s, const Eigen::Vector3d& p_K_burr) noexcept {
  if (waypoint_cell_ < 0) return;
  const double dt = std::clamp(t_s - last_t_s_, 0.0, 0.1);
  const Eigen::Vector3d to_go = waypoint_K_ - home_K_;
  const double travel = options_.feed_mm_per_s * dt;
  const double remaining = to_go.norm();
  if (remaining > travel) {
    home_K_ += (travel / remaining) * to_go;
    return;
  }
  home_K_ = waypoint_K_;
  if (waypoint_since_s_ < 0.0) waypoint_since_s_ = t_s;
  // Next to a constraint the controller stops the burr between the centre and
  // the pushed waypoint: within the push plus a cell of the centre.
  const Eigen::Vector3d centre = Centre(Ijk(waypoint_cell_));
  const double reach = (waypoint_K_ - centre).norm() + options_.step_mm;
  if ((p_K_burr - centre).norm() <= reach) {
    flags_[static_cast<std::size_t>(waypoint_cell_)] |= kDone;
    ++status_.done_cells;
  } else if (t_s - waypoint_since_s_ >= options_.waypoint_timeout_s) {
    ++status_.skipped_cells;
  } else {
    return;
  }
  if (!NextWaypoint()) waypoint_cell_ = -1;
}

Eigen::Vector3d SemiAutomaticMode::Step(double t_s, const Eigen::Vector3d& p_KH,
                                        const geometry::RigidTransform& X_CK,
                                        const Eigen::Vector3d& p_K_burr,
                                        const Eigen::Vector3d& shaft_K) noexcept {
  if (status_.state == SamState::kInactive) status_.state = SamState::kFollowing;
  // Stillness: the hand stayed within still_radius_mm of one point.
  if (!((p_KH - still_at_K_).norm() <= options_.still_radius_mm)) {
    still_at_K_ = p_KH;
    still_since_s_ = t_s;
  }
  const bool still = t_s - still_since_s_ >= options_.still_time_s;
  const bool left = !((p_KH - anchor_K_).norm() <= options_.hold_margin_mm);
  Eigen::Vector3d home = SamHome(t_s, p_KH, X_CK, p_K_burr, still, left, shaft_K);
  const bool hand_drives =
      status_.state == SamState::kFollowing || status_.state == SamState::kDone;
  // Handing the burr back: the home returns from the path to the hand's at
  // handback_speed_mm_per_s, then follows the hand exactly.
  if (!hand_drives) {
    handed_back_ = false;
  } else if (!handed_back_) {
    const double step = options_.handback_speed_mm_per_s * std::clamp(t_s - last_t_s_, 0.0, 0.1);
    const Eigen::Vector3d d = p_KH - out_K_;
    if (!out_K_.allFinite() || d.norm() <= step) {
      handed_back_ = true;
    } else {
      home = out_K_ + (step / d.norm()) * d;
    }
  }
  out_K_ = home;
  last_t_s_ = t_s;
  return home;
}

// The home of this tick by the state machine (see the file comment); the
// hand's home whenever the hand drives.
Eigen::Vector3d SemiAutomaticMode::SamHome(double t_s, const Eigen::Vector3d& p_KH,
                                           const geometry::RigidTransform& X_CK,
                                           const Eigen::Vector3d& p_K_burr, bool still, bool left,
                                           const Eigen::Vector3d& shaft_K) noexcept {
  Eigen::Vector3d home = p_KH;
  switch (status_.state) {
    case SamState::kInactive:
    case SamState::kFollowing:
      if (still && !((p_KH - done_anchor_K_).norm() <= options_.hold_margin_mm)) {
        anchor_K_ = p_KH;
        X_CK_anchor_ = X_CK;
        ++status_.stations;
        status_.passes = 0;
        StartPlanning(p_K_burr, shaft_K);
        home = seed_K_;
      }
      break;
    case SamState::kPlanning:
      if (left) {
        status_.state = SamState::kFollowing;
        break;
      }
      Plan();
      home = seed_K_;
      if (queue_head_ < queue_tail_) break;
      if (status_.station_cells == 0) {
        status_.state = SamState::kDone;
        done_anchor_K_ = anchor_K_;
        home = p_KH;
        break;
      }
      status_.state = SamState::kMilling;
      layer_ = row_ = col_ = 0;
      home_K_ = seed_K_;
      NextWaypoint();
      break;
    case SamState::kMilling:
      if (left) {
        status_.state = SamState::kFollowing;
        break;
      }
      Mill(t_s, p_K_burr);
      home = home_K_;
      if (waypoint_cell_ >= 0) break;
      // The pass is over: plan again from here, unless it made no progress.
      if (status_.passes < options_.max_passes && status_.done_cells > done_at_pass_start_) {
        StartPlanning(p_K_burr, shaft_K);
        home = seed_K_;
      } else {
        status_.state = SamState::kDone;
        done_anchor_K_ = anchor_K_;
      }
      break;
    case SamState::kDone:
      if (left) status_.state = SamState::kFollowing;
      break;
  }
  return home;
}

}  // namespace atc::pipeline
