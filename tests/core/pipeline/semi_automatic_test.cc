// The semi-automatic mode in the closed loop (fake tracker, fake motors, xyz
// stage), against an independent flood fill of the lattice by brute-force
// distances.
#include "atc/pipeline/semi_automatic.h"

#include <cmath>
#include <deque>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/geometry/primitives.h"
#include "atc/kinematics/xyz_stage.h"
#include "atc/pipeline/atc_pipeline.h"

#include "utils/brute_force.h"
#include "utils/error_of.h"
#include "utils/pipeline_rig.h"

namespace atc::pipeline {
namespace {

using ::atc::testing::PipelineRig;
using ::atc::testing::PipelineRigOptions;
using Eigen::Vector3d;
using geometry::RigidTransform;
constexpr double kR = PipelineRig::kRadiusMm;
constexpr double kDt = 1e-3;

// An open-topped pocket [-a, a]^2 x [-depth, 0] in K with the block top
// around its opening, K far from the camera, the device tilted and the
// stage's frame C turned against K: every frame letter is exercised.
geometry::TriangleMesh Pocket(double a, double depth) {
  geometry::TriangleMesh m = geometry::MakeBox({-a, -a, -depth}, {a, a, 0}, 4, true);
  const double b = a + 10.0;
  m.Append(geometry::MakeQuadPatch({-b, -b, 0}, {2 * b, 0, 0}, {0, b - a, 0}, 4, 2));
  m.Append(geometry::MakeQuadPatch({-b, a, 0}, {2 * b, 0, 0}, {0, b - a, 0}, 4, 2));
  m.Append(geometry::MakeQuadPatch({-b, -a, 0}, {b - a, 0, 0}, {0, 2 * a, 0}, 2, 4));
  m.Append(geometry::MakeQuadPatch({a, -a, 0}, {b - a, 0, 0}, {0, 2 * a, 0}, 2, 4));
  return m;
}

// The SAM rig: the device tilted 0.1 rad about K's y.
PipelineRigOptions SamRigOptions(const SemiAutomaticOptions& sam) {
  return {.device_tilt_rad = 0.1, .mode = control::Mode::kSam, .sam = sam};
}

// The oracle: the lattice cells free by brute-force distance, inside the
// joints' limits with the station's margin, 6-connected to `seed_K`'s cell.
std::vector<Vector3d> ReachableCells(const PipelineRig& rig, const SemiAutomaticOptions& o,
                                     const RigidTransform& X_CK, const Vector3d& seed_K) {
  Eigen::Vector3i n;
  for (int a = 0; a < 3; ++a) {
    n[a] =
        static_cast<int>(std::floor((o.region_max_K[a] - o.region_min_K[a]) / o.step_mm + 1e-9)) +
        1;
  }
  const auto centre = [&](const Eigen::Vector3i& c) {
    return Vector3d(o.region_min_K + o.step_mm * c.cast<double>());
  };
  const auto ok = [&](const Eigen::Vector3i& c) {
    if ((c.array() < 0).any() || (c.array() >= n.array()).any()) return false;
    const Vector3d p = centre(c);
    if (!(rig.brute().Distance(p) > kR + 1e-6)) return false;
    const kinematics::IkResult ik = rig.model().Inverse(X_CK * p);
    return ik.ok() && ik.margin_mm >= o.hold_margin_mm + o.overshoot_mm;
  };
  std::vector<char> seen(static_cast<std::size_t>(n.prod()), 0);
  const auto index = [&](const Eigen::Vector3i& c) {
    return static_cast<std::size_t>((c.z() * n.y() + c.y()) * n.x() + c.x());
  };
  std::deque<Eigen::Vector3i> queue;
  const Eigen::Vector3i s =
      ((seed_K - o.region_min_K) / o.step_mm).array().round().cast<int>().matrix();
  if (ok(s)) {
    queue.push_back(s);
    seen[index(s)] = 1;
  }
  std::vector<Vector3d> cells;
  while (!queue.empty()) {
    const Eigen::Vector3i c = queue.front();
    queue.pop_front();
    cells.push_back(centre(c));
    for (int a = 0; a < 3; ++a) {
      for (int d : {-1, 1}) {
        Eigen::Vector3i m = c;
        m[a] += d;
        if (ok(m) && !seen[index(m)]) {
          seen[index(m)] = 1;
          queue.push_back(m);
        }
      }
    }
  }
  return cells;
}

SemiAutomaticOptions FastOptions(const Vector3d& lo, const Vector3d& hi) {
  SemiAutomaticOptions o;
  o.region_min_K = lo;
  o.region_max_K = hi;
  o.step_mm = 0.5;  // Finer than the default: more cells, more cases.
  o.overshoot_mm = 0.75;
  o.feed_mm_per_s = 50.0;
  o.still_time_s = 0.2;
  return o;
}

// What a run saw: extremes of the targets and whether one penetrated.
struct RunLog {
  double min_clearance_mm{INFINITY};
  Vector3d lo{Vector3d::Constant(INFINITY)};
  Vector3d hi{Vector3d::Constant(-INFINITY)};
  double done_at_s{-1.0};
  bool unpowered_milling{false};
};

RunLog RunUntilDone(PipelineRig& rig, double t_end) {
  RunLog log;
  AtcPipeline& atc = rig.pipeline();
  for (double t = 0.0; t < t_end; t += kDt) {
    const TickResult& r = atc.Tick(t);
    const Vector3d target(r.record.target_K);
    if (r.safe_cause == SafeCause::kNone) {
      log.min_clearance_mm = std::min(log.min_clearance_mm, rig.brute().Distance(target) - kR);
      log.lo = log.lo.cwiseMin(target);
      log.hi = log.hi.cwiseMax(target);
    }
    if (r.sam_state == SamState::kMilling && r.safe_cause == SafeCause::kNone && !r.powered) {
      log.unpowered_milling = true;
    }
    if (r.sam_state == SamState::kDone) {
      log.done_at_s = t;
      break;
    }
  }
  return log;
}

// The burr alone removes everything reachable in a pocket within the stage's
// reach, lands on the walls and the floor exactly, and never penetrates.
TEST(SemiAutomatic, ClearsAPocketAndFinishesItsWallsAndFloor) {
  const double a = 5.0, depth = 6.0;
  const SemiAutomaticOptions o = FastOptions({-a, -a, -depth}, {a, a, 0.0});
  const Vector3d station(0.0, 0.0, -1.0);
  PipelineRig rig(
      Pocket(a, depth), [&](double) { return station; }, SamRigOptions(o));
  const RunLog log = RunUntilDone(rig, 120.0);
  ASSERT_GT(log.done_at_s, 0.0) << "SAM never said it was done";
  const SemiAutomaticMode& sam = *rig.pipeline().semi_automatic();
  EXPECT_EQ(sam.status().stations, 1);
  EXPECT_EQ(sam.status().skipped_cells, 0);
  EXPECT_FALSE(log.unpowered_milling);
  // Never into a constraint, and onto each of them.
  EXPECT_GE(log.min_clearance_mm, -1e-6);
  EXPECT_NEAR(log.lo.z(), -depth + kR, 1e-6);
  EXPECT_NEAR(log.lo.x(), -a + kR, 1e-6);
  EXPECT_NEAR(log.hi.x(), a - kR, 1e-6);
  EXPECT_NEAR(log.lo.y(), -a + kR, 1e-6);
  EXPECT_NEAR(log.hi.y(), a - kR, 1e-6);
  // Every reachable cell done, and only those.
  const std::vector<Vector3d> cells = ReachableCells(rig, o, rig.X_CK(0.0), station);
  ASSERT_GT(cells.size(), 100u);
  for (const Vector3d& c : cells) EXPECT_TRUE(sam.IsDone(c)) << c.transpose();
  EXPECT_EQ(sam.status().done_cells, static_cast<std::int64_t>(cells.size()));
  // The whole free volume is within this station's reach: all of it done.
  const SemiAutomaticMode::FreeVolume v = sam.FindFreeVolume(station);
  EXPECT_EQ(v.cells, static_cast<std::int64_t>(cells.size()));
  EXPECT_EQ(v.done_cells, v.cells);
}

// A pocket wider than the stage's reach: one station clears what it reaches
// with the drift margin and nothing beyond; a second station clears the rest
// of its own reach and redoes nothing.
TEST(SemiAutomatic, AStationClearsOnlyItsReachAndTheNextGoesOn) {
  const double a = 20.0, depth = 3.0;
  const SemiAutomaticOptions o = FastOptions({-a, -a, -depth}, {a, a, 0.0});
  const Vector3d first(-6.0, 0.0, 0.0), second(6.0, 0.0, 0.0);
  double moved_at = 1e9;
  PipelineRig rig(
      Pocket(a, depth),
      [&](double t) {
        if (t < moved_at) return first;
        const double u = std::min(1.0, (t - moved_at) / 0.8);  // 15 mm/s.
        return Vector3d((1 - u) * first + u * second);
      },
      SamRigOptions(o));
  const RunLog log1 = RunUntilDone(rig, 200.0);
  ASSERT_GT(log1.done_at_s, 0.0);
  const SemiAutomaticMode& sam = *rig.pipeline().semi_automatic();
  const std::vector<Vector3d> cells1 = ReachableCells(rig, o, rig.X_CK(0.0), first);
  EXPECT_EQ(sam.status().done_cells, static_cast<std::int64_t>(cells1.size()));
  for (const Vector3d& c : cells1) EXPECT_TRUE(sam.IsDone(c)) << c.transpose();
  EXPECT_FALSE(sam.IsDone(Vector3d(a - kR - 0.5, 0.0, -1.0))) << "beyond the first reach";
  // Told, the hand moves on; the second station starts once it is still.
  moved_at = log1.done_at_s + kDt;
  AtcPipeline& atc = rig.pipeline();
  double t = moved_at;
  for (; t < moved_at + 0.5; t += kDt) {
    EXPECT_NE(atc.Tick(t).sam_state, SamState::kMilling);
  }
  RunLog log2;
  for (; t < moved_at + 200.0; t += kDt) {
    const TickResult& r = atc.Tick(t);
    log2.min_clearance_mm =
        std::min(log2.min_clearance_mm, rig.brute().Distance(Vector3d(r.record.target_K)) - kR);
    if (r.sam_state == SamState::kDone) break;
  }
  EXPECT_EQ(atc.last().sam_state, SamState::kDone);
  EXPECT_EQ(sam.status().stations, 2);
  EXPECT_GE(log2.min_clearance_mm, -1e-6);
  std::vector<Vector3d> cells2 = ReachableCells(rig, o, rig.X_CK(t), second);
  std::int64_t both = 0;
  for (const Vector3d& c : cells2) {
    EXPECT_TRUE(sam.IsDone(c)) << c.transpose();
    for (const Vector3d& d : cells1) both += (c - d).norm() < 1e-9;
  }
  // Nothing done twice: the second station did only the new cells.
  EXPECT_EQ(sam.status().done_cells,
            static_cast<std::int64_t>(cells1.size() + cells2.size()) - both);
  EXPECT_GT(both, 0) << "the two reaches were meant to overlap";
}

// A hand that leaves the station while the burr mills takes the burr back: the
// home returns to the hand's at the hand-back speed (no jump), then follows it.
TEST(SemiAutomatic, AHandLeavingTheStationTakesTheBurrBack) {
  const double a = 5.0, depth = 6.0;
  const SemiAutomaticOptions o = FastOptions({-a, -a, -depth}, {a, a, 0.0});
  double leave_at = 1e9;
  const Vector3d station(0.0, 0.0, -1.0);
  PipelineRig rig(
      Pocket(a, depth),
      [&](double t) { return t < leave_at ? station : Vector3d(station + Vector3d(0, 0, 4.0)); },
      SamRigOptions(o));
  AtcPipeline& atc = rig.pipeline();
  double t = 0.0;
  for (; t < 5.0 && atc.last().sam_state != SamState::kMilling; t += kDt) atc.Tick(t);
  ASSERT_EQ(atc.last().sam_state, SamState::kMilling);
  for (int k = 0; k < 500; ++k, t += kDt) atc.Tick(t);
  leave_at = t;
  const Vector3d hand = station + Vector3d(0, 0, 4.0);
  Vector3d previous(atc.last().record.home_K);
  const double start_gap = (previous - hand).norm();
  ASSERT_GT(start_gap, 0.5);
  const double step = o.handback_speed_mm_per_s * kDt;
  int ticks = 0;
  for (; ticks < 1000; ++ticks, t += kDt) {
    const TickResult& r = atc.Tick(t);
    EXPECT_EQ(r.sam_state, SamState::kFollowing);
    const Vector3d home(r.record.home_K);
    EXPECT_LE((home - previous).norm(), step + 1e-9) << "the home jumped";
    previous = home;
    if ((home - hand).norm() < 1e-9) break;  // The poses' rounding, ~1e-14.
  }
  EXPECT_LE(ticks, static_cast<int>(std::ceil(start_gap / step)) + 1);
  for (int k = 0; k < 10; ++k, t += kDt) {
    EXPECT_LT((Vector3d(atc.Tick(t).record.home_K) - hand).norm(), 1e-9) << "the hand drives";
  }
}

// The plan's volume as the burr's centre fills it: the pocket's inside only,
// although the region box also holds free cells behind its walls.
TEST(SemiAutomatic, TheFreeVolumeStopsAtTheConstraints) {
  const SemiAutomaticOptions o = FastOptions({-10, -10, -8}, {10, 10, 0});
  PipelineRig rig(
      Pocket(5.0, 6.0), [](double) { return Vector3d(0, 0, -1); }, SamRigOptions(o));
  const SemiAutomaticMode& sam = *rig.pipeline().semi_automatic();
  const SemiAutomaticMode::FreeVolume v = sam.FindFreeVolume(Vector3d(0.2, -0.1, -1.0));
  // Free centres: more than r from the walls at +-5 and the floor at -6, on
  // the 0.5 mm lattice from -10 and -8: x, y in [-2, 2], z in [-3, 0].
  EXPECT_EQ(v.min_K, Vector3d(-2, -2, -3));
  EXPECT_EQ(v.max_K, Vector3d(2, 2, 0));
  EXPECT_EQ(v.cells, 9 * 9 * 7);
  EXPECT_EQ(v.done_cells, 0);
  EXPECT_GT(rig.brute().Distance(Vector3d(8, 8, -4)), kR) << "free, but behind a wall";
  const SemiAutomaticMode::FreeVolume none = sam.FindFreeVolume(Vector3d(8, 0, 0));  // Block top.
  EXPECT_EQ(none.cells, 0);
  EXPECT_TRUE(std::isnan(none.min_K.x()) && std::isnan(none.max_K.x()));
}

// The push must reach a lattice step: SetStep raises a shorter one to the
// step and keeps a longer one.
TEST(SemiAutomatic, SetStepRaisesThePushToAStep) {
  SemiAutomaticOptions o;
  o.region_max_K = Vector3d::Ones();
  const double push = o.overshoot_mm;
  o.SetStep(0.5 * push);
  EXPECT_EQ(o.step_mm, 0.5 * push);
  EXPECT_EQ(o.overshoot_mm, push);
  o.SetStep(2.0);
  EXPECT_EQ(o.step_mm, 2.0);
  EXPECT_EQ(o.overshoot_mm, 2.0);
  EXPECT_NO_THROW(o.Validate(kR));
}

TEST(SemiAutomatic, OptionsNameTheField) {
  SemiAutomaticOptions o = FastOptions({-5, -5, -5}, {5, 5, 0});
  EXPECT_NO_THROW(o.Validate(kR));
  SemiAutomaticOptions bad = o;
  bad.step_mm = kR;
  EXPECT_THAT(atc::testing::ErrorOf([&] { bad.Validate(kR); }),
              ::testing::HasSubstr("field 'step_mm'"));
  bad = o;
  bad.overshoot_mm = 0.5 * o.step_mm;
  EXPECT_THAT(atc::testing::ErrorOf([&] { bad.Validate(kR); }),
              ::testing::HasSubstr("field 'overshoot_mm'"));
  bad = o;
  bad.hold_margin_mm = o.still_radius_mm;
  EXPECT_THAT(atc::testing::ErrorOf([&] { bad.Validate(kR); }),
              ::testing::HasSubstr("field 'hold_margin_mm'"));
  // Mode SAM needs the plan's volume.
  PipelineOptions p;
  p.mode = control::Mode::kSam;
  EXPECT_THAT(atc::testing::ErrorOf([&] { p.Validate(); }),
              ::testing::HasSubstr("field 'region_min_K'"));
  p.mode = control::Mode::kEm;
  EXPECT_NO_THROW(p.Validate());
}

}  // namespace
}  // namespace atc::pipeline
