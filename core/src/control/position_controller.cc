#include "atc/control/position_controller.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Geometry>

#include "atc/common/burr.h"
#include "atc/common/error.h"
#include "atc/geometry/tolerances.h"

namespace atc::control {
namespace {

using geometry::SweepStatus;
namespace tol = geometry::tolerances;
// Below this the sweep cache would be refilled in nearly every iteration.
constexpr double kMinCacheMarginMm = 1e-3;
// Sweeps of the straight path at most (the first, then lifted ones): each
// lifted chord keeps out of every contact the earlier ones met, so more than
// a few are only needed where several convex creases meet the chord.
constexpr int kChordSweeps = 4;

// Pushes d out of every plane n_k . d >= 0 that it enters as computed (by
// rounding or by up to the feasibility slack), a little beyond the plane so
// that the recomputed dot product is not negative. Returns false when a few
// rounds do not settle it (then the candidate is not used).
bool PushOut(const Eigen::Vector3d* n, int count, Eigen::Vector3d* d) {
  for (int round = 0; round < 4; ++round) {
    bool clean = true;
    for (int k = 0; k < count; ++k) {
      const double v = n[k].dot(*d);
      if (v < 0.0) {
        *d += (tol::kPushOutRel * d->norm() - v) * n[k];
        clean = false;
      }
    }
    if (clean) return true;
  }
  for (int k = 0; k < count; ++k) {
    if (n[k].dot(*d) < 0.0) return false;
  }
  return true;
}

// Rank of the normals that m enters (n . m < 0): what the paper's standard
// path would project onto.
int EnteredRank(const Eigen::Vector3d& m, const Eigen::Vector3d* n, int count) {
  int idx[ControlOutput::kMaxNormals];
  int e = 0;
  for (int k = 0; k < count; ++k) {
    if (n[k].dot(m) < 0.0) idx[e++] = k;
  }
  if (e == 0) return 0;
  int rank = 1;
  for (int i = 0; i < e; ++i) {
    for (int j = i + 1; j < e; ++j) {
      const Eigen::Vector3d u = n[idx[i]].cross(n[idx[j]]);
      if (u.norm() <= tol::kParallelSin) continue;
      rank = 2;
      for (int k = 0; k < e; ++k) {
        if (std::abs(u.dot(n[idx[k]])) > tol::kParallelSin * u.norm()) return 3;
      }
    }
  }
  return rank;
}

// An edge or vertex contact whose point lies in the plane of a face contact
// of the same sweep (a coplanar neighbour's edge next to the face the burr
// rests on) adds nothing: a move that keeps the burr on its side of that
// plane keeps it at least r from every point of the plane. Its linearisation,
// tilted by (distance of the burr's foot from the edge) / r, would push the
// burr sideways by that angle times the press at every iteration.
bool ImpliedByAFace(const geometry::SweepResult& sweep, int i) {
  const geometry::SweepContact& c = sweep.contacts[i];
  if (c.feature == geometry::ContactFeature::kFace) return false;
  const double in_plane =
      tol::kCoplanarPointMm + tol::kCoordinateRoundingRel * c.point.cwiseAbs().maxCoeff();
  for (int j = 0; j < sweep.num_contacts; ++j) {
    const geometry::SweepContact& f = sweep.contacts[j];
    if (f.feature != geometry::ContactFeature::kFace) continue;
    if (std::abs(f.eta.dot(c.point - f.point)) <= in_plane) return true;
  }
  return false;
}

struct Projection {
  Eigen::Vector3d d{Eigen::Vector3d::Zero()};
  int rank{3};
};

// argmin |d - m| subject to n_k . d >= 0 for k < count: the projection of m
// onto the cone of allowed directions. The optimum is the projection of m onto
// the span of one face of the cone (the cone itself, a plane, the line of two
// planes or the apex), so the closest candidate that is allowed is the exact
// solution; candidates are tested with a slack (tol::kFeasibleRel) and then
// pushed out, see docs/controller.md.
Projection ProjectOntoCone(const Eigen::Vector3d& m, const Eigen::Vector3d* n, int count) {
  const double slack = tol::kFeasibleRel * m.norm();
  Projection best;  // The zero move: always allowed.
  double best_dist2 = m.squaredNorm();
  auto consider = [&](Eigen::Vector3d d, int rank) {
    for (int k = 0; k < count; ++k) {
      if (n[k].dot(d) < -slack) return;
    }
    if (!PushOut(n, count, &d)) return;
    const double dist2 = (d - m).squaredNorm();
    // Lower ranks first and kept on ties: a plane move of length 0 is a
    // plane contact, not a corner.
    if (dist2 < best_dist2 || (dist2 == best_dist2 && rank < best.rank)) {
      best_dist2 = dist2;
      best.d = d;
      best.rank = rank;
    }
  };
  consider(m, 0);
  if (best.rank == 0 && best_dist2 == 0.0) return best;
  for (int i = 0; i < count; ++i) consider(m - m.dot(n[i]) * n[i], 1);
  for (int i = 0; i < count; ++i) {
    for (int j = i + 1; j < count; ++j) {
      const Eigen::Vector3d c = n[i].cross(n[j]);
      const double c_len = c.norm();
      if (c_len <= tol::kParallelSin) continue;  // One plane as far as rounding can tell.
      // The computed line direction errs by ~eps / c_len; removing its n_i
      // component keeps that error out of the two planes (it then lies within
      // them to a few eps, whatever the angle).
      Eigen::Vector3d u = c / c_len;
      u -= u.dot(n[i]) * n[i];
      u.normalize();
      consider(m.dot(u) * u, 2);
    }
  }
  return best;
}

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
  ATC_THROW_UNLESS(BurrRadiusRange().Contains(radius_mm),
                   "PositionControllerOptions: field 'radius_mm' = "
                       << radius_mm << " must be " << BurrRadiusRange().Text() << " mm");
  ATC_THROW_UNLESS(
      max_sweeps >= 2 && max_sweeps <= 64,
      "PositionControllerOptions: field 'max_sweeps' = " << max_sweeps << " must be in [2, 64]");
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

// The state of one iteration's slide from the last valid position toward
// home (Step's loop over sweeps).
struct PositionController::Slide {
  Eigen::Vector3d l;  ///< The burr centre after the sweeps so far.
  Eigen::Vector3d d;  ///< The next move (home - l, projected after a contact).
  bool reached_home{false};
  /// The position after the first move of more than near_contact_mm, and the
  /// number of such moves: with two or more the path is a polyline.
  Eigen::Vector3d first_stop;
  int moves{0};
};

// How one sweep of the slide ended.
enum class PositionController::PhaseEnd : std::uint8_t {
  kContinue,     ///< Projected along the constraints touched: sweep again.
  kStop,         ///< Free, at a first contact, or out of room for normals.
  kPenetrating,  ///< The output is the safe state; nothing more to do.
};

const ControlOutput& PositionController::Step(const Eigen::Vector3d& home) noexcept {
  ControlOutput& out = out_;
  ResetOutput();
  if (!home.allFinite()) {
    out.status = ControlStatus::kInvalidInput;
    out.target = has_last_valid_ ? last_valid_ : out.target;
    return out;
  }
  if (!has_last_valid_) return StartAt(home);

  const Eigen::Vector3d start = last_valid_;
  RefillCache(start, &out);
  const geometry::SweepCache* cache = cache_.valid() ? &cache_ : nullptr;
  Slide slide{start, home - start, false, start, 0};
  slide.reached_home = slide.d.norm() <= options_.min_move_mm;
  while (!slide.reached_home && slide.d.norm() > options_.min_move_mm &&
         out.phases < options_.max_sweeps) {
    const PhaseEnd end = SlidePhase(home, cache, &slide);
    if (end == PhaseEnd::kPenetrating) return out;
    if (end == PhaseEnd::kStop) break;
  }
  if (slide.moves >= 2) slide.l = ChordTarget(start, slide.first_stop, slide.l, home, cache, &out);

  out.target = slide.l;
  last_valid_ = slide.l;
  if (slide.reached_home) {
    out.status = ControlStatus::kFree;
  } else if ((slide.l - start).norm() <= options_.min_move_mm) {
    out.status = ControlStatus::kStuck;
  } else {
    out.status = ControlStatus::kContact;
  }
  return out;
}

void PositionController::ResetOutput() noexcept {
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
}

// Start (or restart after a penetration): home must be free of the
// constraints; until it is, the target follows home with the power off.
const ControlOutput& PositionController::StartAt(const Eigen::Vector3d& home) noexcept {
  ControlOutput& out = out_;
  world_->SweepSphere(home, home, options_.radius_mm, &sweep_, options_.sweep);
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

// One sweep of the slide along slide->d, then the projection of the rest of
// the way home onto the constraints touched where it stopped.
PositionController::PhaseEnd PositionController::SlidePhase(const Eigen::Vector3d& home,
                                                            const geometry::SweepCache* cache,
                                                            Slide* slide) noexcept {
  ControlOutput& out = out_;
  Eigen::Vector3d& l = slide->l;
  const Eigen::Vector3d& d = slide->d;
  // The unprojected move ends at home itself (no rounding of l + (home - l)).
  const Eigen::Vector3d to = out.phases == 0 ? home : Eigen::Vector3d(l + d);
  world_->SweepSphere(l, to, options_.radius_mm, cache, &sweep_, options_.sweep);
  ++out.sweeps;
  ++out.phases;
  out.cached_sweeps += sweep_.from_cache ? 1 : 0;
  out.triangles_tested += sweep_.triangles_tested;
  if (sweep_.status == SweepStatus::kPenetrating || sweep_.status == SweepStatus::kInvalidInput) {
    // l was valid when it was set; this happens only if the constraints moved
    // under it. Fall to the safe state and restart from a free home.
    out.status = ControlStatus::kPenetrating;
    out.penetration_mm = sweep_.penetration_mm;
    out.target = home;
    out.s = 0.0;
    has_last_valid_ = false;
    return PhaseEnd::kPenetrating;
  }
  const double travel = (sweep_.status == SweepStatus::kFree ? 1.0 : sweep_.s) * d.norm();
  if (travel > options_.near_contact_mm && slide->moves++ == 0) {
    slide->first_stop =
        sweep_.status == SweepStatus::kFree ? to : Eigen::Vector3d(l + sweep_.s * (to - l));
  }
  if (sweep_.status == SweepStatus::kFree) {
    l = to;
    out.s = 1.0;
    slide->reached_home = out.phases == 1;
    if (out.phases == 1) out.rank = 0;
    return PhaseEnd::kStop;
  }
  out.s = sweep_.s;
  // A first contact after more than near_contact_mm of travel: slide on from
  // it with the constraints touched there. Closer than that it counts as
  // s = 0 (a burr lifted by rounding): l steps onto it and the constraints
  // of l are kept.
  if (sweep_.s > 0.0) {
    l = l + sweep_.s * (to - l);
    if (travel > options_.near_contact_mm) {
      if (!options_.slide_after_contact) return PhaseEnd::kStop;
      KeepTouchedFaces(l);
    }
  }
  // More constraints than the projection holds: stay (allowed).
  if (!AddContactNormals(d.norm())) return PhaseEnd::kStop;
  const Eigen::Vector3d m = home - l;
  const Projection proj = ProjectOntoCone(m, out.normals.data(), out.num_normals);
  out.rank = proj.rank;
  out.special_case |= proj.rank < EnteredRank(m, out.normals.data(), out.num_normals);
  slide->d = proj.d;
  return PhaseEnd::kContinue;
}

// Only the contacts tied with the first one: the sweep may report a few more
// within the tie window of an earlier, larger s, depending on the order it
// met them in (the cache and the hierarchy differ there). False when the
// normals do not fit.
bool PositionController::AddContactNormals(double move_mm) noexcept {
  const double tie_s = move_mm > 0.0 ? options_.sweep.tie_tolerance_mm / move_mm : 0.0;
  bool full = false;
  for (int i = 0; i < sweep_.num_contacts; ++i) {
    if (sweep_.contacts[i].s > sweep_.s + tie_s || ImpliedByAFace(sweep_, i)) continue;
    const geometry::SweepContact& c = sweep_.contacts[i];
    full |= !AddNormal(c.eta, c.feature == geometry::ContactFeature::kFace ? c.triangle : -1);
  }
  return !full;
}

// Constraints touched at l: move plane normals that the next move must not
// enter. Only normals equal up to rounding are merged (tol::kSameNormal).
bool PositionController::AddNormal(const Eigen::Vector3d& eta, std::int32_t face) noexcept {
  ControlOutput& out = out_;
  for (int i = 0; i < out.num_normals; ++i) {
    if ((out.normals[i] - eta).squaredNorm() <= tol::kSameNormal * tol::kSameNormal) {
      // The lexicographically smallest represents the group, so the
      // projection does not depend on the order of the contacts.
      if (std::lexicographical_compare(eta.data(), eta.data() + 3, out.normals[i].data(),
                                       out.normals[i].data() + 3)) {
        out.normals[i] = eta;
      }
      if (normal_faces_[i] < 0) normal_faces_[i] = face;
      return true;
    }
  }
  if (out.num_normals >= ControlOutput::kMaxNormals) return false;
  normal_faces_[out.num_normals] = face;
  out.normals[out.num_normals++] = eta;
  return true;
}

// Sliding on from a first contact at s > 0 starts a new set of normals at
// the contact l. A face the slide moved along (its projection kept the move
// in or above that face's plane) may still hold the burr there: the sweep
// from l would report it at s = 0 as soon as the next move entered it, one
// sweep per crease crossed. So the faces of the set that the sphere at l
// still touches as a sweep from l would classify them (face interior, within
// r + contact_tolerance) stay in the set with their exact normal. Their
// constraints are then active at l, so the cone's projection is the one the
// extra sweep would have led to; edge and vertex contacts, whose move plane
// normal turns as the burr moves, are left to the sweeps.
void PositionController::KeepTouchedFaces(const Eigen::Vector3d& l) noexcept {
  ControlOutput& out = out_;
  int kept = 0;
  for (int i = 0; i < out.num_normals; ++i) {
    const std::int32_t face = normal_faces_[i];
    if (face < 0 || !world_->TouchesFace(face, l, options_.radius_mm, options_.sweep)) continue;
    out.normals[kept] = out.normals[i];
    normal_faces_[kept++] = face;
  }
  out.num_normals = kept;
}

Eigen::Vector3d PositionController::ChordTarget(
    const Eigen::Vector3d& start, const Eigen::Vector3d& first_stop, const Eigen::Vector3d& end,
    const Eigen::Vector3d& home, const geometry::SweepCache* cache, ControlOutput* out) noexcept {
  // The stage moves straight from the last target to the next, not along the
  // polyline the slide took: around a convex edge the chord cuts the corner.
  // It is swept too. When it is not free it usually grazes a crease that
  // float32 rounding made slightly convex, entering the contact's plane at an
  // angle of about ulp / cell: the chord is then projected onto the cone of
  // the contacts it met (n . (p - start) >= 0 for each, which keeps the burr
  // out of their planes since start is valid) and swept again, lifting the
  // target off the end of the slide by that angle times the chord. The target
  // is the closest to home of the free chord, each chord's first contact and
  // the first stop (whose straight path from start was swept).
  Eigen::Vector3d normals[ControlOutput::kMaxNormals];
  int count = 0;
  Eigen::Vector3d best = first_stop;
  const auto closer = [&home](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return (a - home).squaredNorm() < (b - home).squaredNorm();
  };
  Eigen::Vector3d m = end - start;
  for (int k = 0; k < kChordSweeps; ++k) {
    const Eigen::Vector3d to = k == 0 ? end : Eigen::Vector3d(start + m);
    world_->SweepSphere(start, to, options_.radius_mm, cache, &sweep_, options_.sweep);
    ++out->sweeps;
    out->cached_sweeps += sweep_.from_cache ? 1 : 0;
    out->triangles_tested += sweep_.triangles_tested;
    if (sweep_.status == SweepStatus::kFree) return k == 0 || closer(to, best) ? to : best;
    if (sweep_.status != SweepStatus::kHit) break;
    const Eigen::Vector3d cut = start + sweep_.s * (to - start);
    if (closer(cut, best)) best = cut;
    const double len = (to - start).norm();
    const double tie_s = len > 0.0 ? options_.sweep.tie_tolerance_mm / len : 0.0;
    bool full = false;
    for (int i = 0; i < sweep_.num_contacts && !full; ++i) {
      if (sweep_.contacts[i].s > sweep_.s + tie_s || ImpliedByAFace(sweep_, i)) continue;
      const Eigen::Vector3d& eta = sweep_.contacts[i].eta;
      bool known = false;
      for (int j = 0; j < count && !known; ++j) {
        known = (normals[j] - eta).squaredNorm() <= tol::kSameNormal * tol::kSameNormal;
      }
      if (known) continue;
      if (count == ControlOutput::kMaxNormals)
        full = true;
      else
        normals[count++] = eta;
    }
    if (full) break;
    m = ProjectOntoCone(end - start, normals, count).d;
    if (m.norm() <= options_.min_move_mm) break;
  }
  return best;
}

void PositionController::RefillCache(const Eigen::Vector3d& l, ControlOutput* out) noexcept {
  if (options_.cache_margin_mm <= 0.0) return;
  // Refill the sweep cache once l has moved half its margin from the gather.
  const double touch = options_.radius_mm + options_.sweep.contact_tolerance_mm;
  const double margin = cache_.radius_mm() - touch;
  if (cache_.valid() && (l - cache_.centre()).norm() <= 0.5 * margin) return;
  out->gathered = true;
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

}  // namespace atc::control
