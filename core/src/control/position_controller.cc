#include "atc/control/position_controller.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "atc/common/error.h"

namespace atc::control {
namespace {

using geometry::SweepStatus;
constexpr int kMaxRows = ControlOutput::kMaxNormals + 3;
using RestrictionMatrix = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor, kMaxRows, 3>;
// Normals closer than ~1.4e-7 rad are the same normal (coplanar neighbours);
// anything wider stays distinct so the special cases can see it.
constexpr double kSameNormalCos = 1.0 - 1e-14;
// Below this the sweep cache would be refilled in nearly every iteration.
constexpr double kMinCacheMarginMm = 1e-3;

// Validates before the cache allocates its capacity.
int ValidatedCacheCapacity(const PositionControllerOptions& options) {
  options.Validate();
  return options.cache_capacity;
}

}  // namespace

const char* ToString(ControlStatus status) {
  switch (status) {
    case ControlStatus::kFree:
      return "free";
    case ControlStatus::kContact:
      return "contact";
    case ControlStatus::kStuck:
      return "stuck";
    case ControlStatus::kPenetrating:
      return "penetrating";
    case ControlStatus::kInvalidInput:
      return "invalid";
  }
  return "unknown";
}

void PositionControllerOptions::Validate() const {
  ATC_THROW_UNLESS(
      std::isfinite(radius_mm) && radius_mm > 0.0 && radius_mm <= 100.0,
      "PositionControllerOptions: field 'radius_mm' = " << radius_mm << " must be in (0, 100]");
  ATC_THROW_UNLESS(std::isfinite(rank_tolerance) && rank_tolerance > 0.0 && rank_tolerance < 1.0,
                   "PositionControllerOptions: field 'rank_tolerance' = " << rank_tolerance
                                                                          << " must be in (0, 1)");
  ATC_THROW_UNLESS(
      std::isfinite(near_contact_mm) && near_contact_mm >= 0.0 && near_contact_mm <= 1e-3,
      "PositionControllerOptions: field 'near_contact_mm' = " << near_contact_mm
                                                              << " must be in [0, 1e-3]");
  ATC_THROW_UNLESS(
      std::isfinite(min_move_mm) && min_move_mm >= 0.0,
      "PositionControllerOptions: field 'min_move_mm' = " << min_move_mm << " must be >= 0");
  ATC_THROW_UNLESS(
      std::isfinite(cache_margin_mm) && cache_margin_mm >= 0.0 && cache_margin_mm <= 100.0,
      "PositionControllerOptions: field 'cache_margin_mm' = " << cache_margin_mm
                                                              << " must be in [0, 100]");
  ATC_THROW_UNLESS(cache_capacity > 0 && cache_capacity <= (1 << 24),
                   "PositionControllerOptions: field 'cache_capacity' = "
                       << cache_capacity << " must be in [1, 16777216]");
  sweep.Validate();
}

PositionController::PositionController(const geometry::CollisionWorld* world,
                                       const PositionControllerOptions& options)
    : world_(world),
      options_(options),
      cache_(ValidatedCacheCapacity(options)),
      cache_margin_mm_(options.cache_margin_mm) {
  ATC_THROW_UNLESS(world_ != nullptr, "PositionController: no collision world");
}

bool PositionController::ResetAt(const Eigen::Vector3d& p) noexcept {
  if (!p.allFinite()) return false;
  const Eigen::Vector3d from = has_last_valid_ ? last_valid_ : p;
  world_->SweepSphere(from, p, options_.radius_mm, &sweep_, options_.sweep);
  const double len = (p - from).norm();
  const bool ok =
      sweep_.status == SweepStatus::kFree ||
      (sweep_.status == SweepStatus::kHit &&
       (len == 0.0 || (1.0 - sweep_.s) * len <= options_.sweep.penetration_tolerance_mm));
  if (!ok) return false;
  last_valid_ = p;
  has_last_valid_ = true;
  return true;
}

const ControlOutput& PositionController::Step(const Eigen::Vector3d& home) noexcept {
  ControlOutput& out = out_;
  out.s = 1.0;
  out.phases = 0;
  out.rank = 0;
  out.sweeps = 0;
  out.cached_sweeps = 0;
  out.triangles_tested = 0;
  out.gathered = false;
  out.special_case = false;
  out.num_normals = 0;
  out.penetration_mm = 0.0;
  const double radius = options_.radius_mm;
  const auto& sweep_options = options_.sweep;

  if (!home.allFinite()) {
    out.status = ControlStatus::kInvalidInput;
    out.target = has_last_valid_ ? last_valid_ : out.target;
    return out;
  }
  if (!has_last_valid_) {
    // Start (or restart after a penetration): home must be free of the
    // constraints; until it is, the target follows home with the power off.
    world_->SweepSphere(home, home, radius, &sweep_, sweep_options);
    ++out.sweeps;
    out.target = home;
    if (sweep_.status == SweepStatus::kPenetrating) {
      out.status = ControlStatus::kPenetrating;
      out.penetration_mm = sweep_.penetration_mm;
      out.s = 0.0;
      return out;
    }
    last_valid_ = home;
    has_last_valid_ = true;
    out.status = ControlStatus::kFree;
    return out;
  }

  // l moves (by at most near_contact_mm) when a near contact is taken as s = 0.
  Eigen::Vector3d l = last_valid_;
  Eigen::Vector3d m = home - l;

  // Refill the sweep cache once l has moved half its margin from the gather.
  const geometry::SweepCache* cache = nullptr;
  if (options_.cache_margin_mm > 0.0) {
    const double touch = radius + sweep_options.contact_tolerance_mm;
    const double margin = cache_.radius_mm() - touch;
    if (!cache_.valid() || (l - cache_.centre()).norm() > 0.5 * margin) {
      out.gathered = true;
      // The margin adapts to the density of the triangles near l: halved when a
      // gather overflows, doubled back (up to the option) when one fills less
      // than a quarter of the capacity, so a dense mesh does not pay for a
      // failed gather in every refill. At the smallest margin one attempt per
      // iteration is made (the hierarchy answers meanwhile).
      while (true) {
        if (world_->Gather(l, touch + cache_margin_mm_, &cache_)) {
          if (4 * cache_.size() < cache_.capacity()) {
            cache_margin_mm_ = std::min(options_.cache_margin_mm, 2.0 * cache_margin_mm_);
          }
          break;
        }
        if (cache_margin_mm_ <= kMinCacheMarginMm) break;
        cache_margin_mm_ = std::max(kMinCacheMarginMm, 0.5 * cache_margin_mm_);
      }
    }
    if (cache_.valid()) cache = &cache_;
  }
  auto sweep = [&](const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
    world_->SweepSphere(from, to, radius, cache, &sweep_, sweep_options);
    ++out.sweeps;
    out.cached_sweeps += sweep_.from_cache ? 1 : 0;
    out.triangles_tested += sweep_.triangles_tested;
  };

  // Adds a distinct move plane normal; returns false when full.
  auto add_normal = [&](const Eigen::Vector3d& eta) {
    for (int i = 0; i < out.num_normals; ++i) {
      if (out.normals[i].dot(eta) > kSameNormalCos) return true;
    }
    if (out.num_normals >= ControlOutput::kMaxNormals) return false;
    out.normals[out.num_normals++] = eta;
    return true;
  };

  // Standard path (Fig. 6 / Fig. 8).
  Eigen::Matrix3d restriction = Eigen::Matrix3d::Zero();  // Columns: N_(k-1).
  int w_prev = 0;
  Eigen::Vector3d r_k = home;
  Eigen::Vector3d standard_target = l;
  double standard_s = 0.0;
  bool reached_home_directly = false;
  bool stuck = false;
  for (int k = 0; k < 3; ++k) {
    if ((r_k - l).norm() <= options_.min_move_mm) {
      standard_target = l;
      standard_s = 1.0;
      break;
    }
    sweep(l, r_k);
    ++out.phases;
    if (sweep_.status == SweepStatus::kPenetrating || sweep_.status == SweepStatus::kInvalidInput) {
      // l was valid when it was set; this happens only if the constraints moved
      // under it. Fall to the safe state and restart from a free home.
      out.status = ControlStatus::kPenetrating;
      out.penetration_mm = sweep_.penetration_mm;
      out.target = home;
      out.s = 0.0;
      has_last_valid_ = false;
      return out;
    }
    if (sweep_.status == SweepStatus::kFree) {
      standard_target = r_k;
      standard_s = 1.0;
      reached_home_directly = (k == 0);
      break;
    }
    if (sweep_.s * (r_k - l).norm() > options_.near_contact_mm) {
      standard_target = l + sweep_.s * (r_k - l);
      standard_s = sweep_.s;
      break;
    }
    // s_min = 0 (or within near_contact_mm of l: then l steps onto the contact
    // first, so no gap is left): Lambda_k, then SVD((Lambda_k N_(k-1))^T).
    if (sweep_.s > 0.0) {
      l = l + sweep_.s * (r_k - l);
      m = home - l;
    }
    // Zero rows pad the matrix to at least 3 rows; they change no singular vector.
    RestrictionMatrix rows =
        RestrictionMatrix::Zero(std::min(sweep_.num_contacts, ControlOutput::kMaxNormals) + 3, 3);
    int num_rows = 0;
    for (int i = 0; i < sweep_.num_contacts && num_rows < ControlOutput::kMaxNormals; ++i) {
      const Eigen::Vector3d& eta = sweep_.contacts[i].eta;
      add_normal(eta);
      rows.row(num_rows++) = eta.transpose();
    }
    for (int j = 0; j < w_prev; ++j) rows.row(num_rows++) = restriction.col(j).transpose();
    Eigen::JacobiSVD<RestrictionMatrix> svd(rows, Eigen::ComputeFullV);
    const Eigen::Vector3d sigma = svd.singularValues();
    int w = 0;
    for (int i = 0; i < 3; ++i) {
      if (sigma[i] > options_.rank_tolerance * sigma[0]) ++w;
    }
    w = std::min(w, 3);
    restriction.leftCols(w) = svd.matrixV().leftCols(w);
    w_prev = w;
    out.rank = w;
    if (w >= 3) {
      stuck = true;
      standard_target = l;
      standard_s = 0.0;
      break;
    }
    Eigen::Vector3d projected_move;
    if (w == 1) {
      const Eigen::Vector3d v0 = restriction.col(0);
      projected_move = m - m.dot(v0) * v0;
    } else {
      const Eigen::Vector3d u = restriction.col(0).cross(restriction.col(1)).normalized();
      projected_move = m.dot(u) * u;
    }
    r_k = l + projected_move;
    standard_target = l;  // Until a later phase moves.
    standard_s = 0.0;
    if (k == 2) stuck = true;  // Three phases used, still blocked at s = 0.
  }

  Eigen::Vector3d best_target = standard_target;
  double best_length = (standard_target - l).norm();
  double best_s = standard_s;

  // Special cases (Sec. 2.5.4): single constraints, and pairs with >= 3 normals.
  if (options_.special_cases && !reached_home_directly && out.num_normals >= 2) {
    const int n = out.num_normals;
    auto try_candidate = [&](const Eigen::Vector3d& d) {
      const double len = d.norm();
      if (!(len > best_length) || !(len > options_.min_move_mm)) return;
      // Cheap pre-check: a candidate entering a known constraint would stop at s = 0.
      for (int j = 0; j < n; ++j) {
        if (d.dot(out.normals[j]) < -sweep_options.inward_tolerance_mm) return;
      }
      sweep(l, l + d);
      if (sweep_.status == SweepStatus::kPenetrating ||
          sweep_.status == SweepStatus::kInvalidInput) {
        return;
      }
      const double s = sweep_.status == SweepStatus::kFree ? 1.0 : sweep_.s;
      if (s * len > best_length) {
        best_length = s * len;
        best_target = l + s * d;
        best_s = s;
        out.special_case = true;
      }
    };
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d& eta = out.normals[i];
      try_candidate(m - m.dot(eta) * eta);
    }
    if (n >= 3) {
      for (int i = 0; i < n; ++i) {
        for (int j = i + 1; j < n; ++j) {
          const Eigen::Vector3d u = out.normals[i].cross(out.normals[j]);
          const double un = u.norm();
          if (un <= options_.rank_tolerance) continue;  // Parallel pair: no line.
          const Eigen::Vector3d dir = u / un;
          try_candidate(m.dot(dir) * dir);
        }
      }
    }
  }

  out.target = best_target;
  out.s = best_s;
  last_valid_ = best_target;
  if (reached_home_directly) {
    out.status = ControlStatus::kFree;
  } else if (best_length <= options_.min_move_mm && m.norm() > options_.min_move_mm &&
             (stuck || out.num_normals > 0)) {
    out.status = ControlStatus::kStuck;
  } else {
    out.status = ControlStatus::kContact;
  }
  return out;
}

}  // namespace atc::control
