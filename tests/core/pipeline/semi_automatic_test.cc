// The semi-automatic mode in the closed loop (fake tracker, fake motors, xyz
// stage), against an independent flood fill of the lattice by brute-force
// distances.
#include "atc/pipeline/semi_automatic.h"

#include <cmath>
#include <deque>
#include <functional>
#include <memory>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/geometry/primitives.h"
#include "atc/kinematics/xyz_stage.h"
#include "atc/pipeline/atc_pipeline.h"
#include "atc/pipeline/fakes.h"

#include "utils/brute_force.h"
#include "utils/error_of.h"

namespace atc::pipeline {
namespace {

using Eigen::Vector3d;
using geometry::RigidTransform;
constexpr double kR = 2.5;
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

class SamRig {
 public:
  SamRig(geometry::TriangleMesh mesh, const SemiAutomaticOptions& sam,
         std::function<Vector3d(double)> hand)
      : mesh_(std::move(mesh)),
        world_(mesh_),
        brute_(mesh_),
        hand_(std::move(hand)),
        X_WK_(Eigen::AngleAxisd(0.3, Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
              Vector3d(100, -50, 900)),
        R_KD_(Eigen::AngleAxisd(0.1, Vector3d(0, 1, 0)).toRotationMatrix()),
        tracker_([this](TrackedBody b, double t) { return Pose(b, t); }) {
    calibration_.X_CD = RigidTransform(
        Eigen::AngleAxisd(-0.5, Vector3d(0, 0, 1)).toRotationMatrix(), Vector3d(5, 6, 7));
    calibration_.p_DH_D = Vector3d(10, 20, -150);
    kinematics::XyzStageOptions stage;
    stage.p_CH_C = calibration_.X_CD * calibration_.p_DH_D;
    stage.shaft_axis_C = calibration_.X_CD.rotation() * (R_KD_.transpose() * Vector3d(0, 0, 1));
    model_ = std::make_unique<kinematics::XyzStage>(stage);
    motors_.set_position(model_->home_joints());
    options_.mode = control::Mode::kSam;
    options_.controller.radius_mm = kR;
    options_.sam = sam;
  }
  RigidTransform Pose(TrackedBody body, double t) const {
    if (body == TrackedBody::kBone) return X_WK_;
    return X_WK_ * X_KD(t);
  }
  RigidTransform X_KD(double t) const {
    return RigidTransform(R_KD_, hand_(t) - R_KD_ * calibration_.p_DH_D);
  }
  /// X_CK at time t (what the pipeline computes from the poses).
  RigidTransform X_CK(double t) const { return calibration_.X_CD * X_KD(t).inverse(); }
  AtcPipeline& pipeline() {
    if (!pipeline_) {
      pipeline_ = std::make_unique<AtcPipeline>(&world_, model_.get(), &motors_, &tracker_,
                                                calibration_, options_);
    }
    return *pipeline_;
  }
  const atc::testing::BruteForce& brute() const { return brute_; }
  const kinematics::XyzStage& model() const { return *model_; }

 private:
  geometry::TriangleMesh mesh_;
  geometry::CollisionWorld world_;
  atc::testing::BruteForce brute_;
  std::function<Vector3d(double)> hand_;
  RigidTransform X_WK_;
  Eigen::Matrix3d R_KD_;
  FakeTracker tracker_;
  FakeMotorBus motors_;
  PipelineCalibration calibration_;
  std::unique_ptr<kinematics::XyzStage> model_;
  PipelineOptions options_;
  std::unique_ptr<AtcPipeline> pipeline_;
};

// The oracle: the lattice cells free by brute-force distance, inside the
// joints' limits with the station's margin, 6-connected to `seed_K`'s cell.
std::vector<Vector3d> ReachableCells(const SamRig& rig, const SemiAutomaticOptions& o,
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

RunLog RunUntilDone(SamRig& rig, double t_end) {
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
  SamRig rig(Pocket(a, depth), o, [&](double) { return station; });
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
  SamRig rig(Pocket(a, depth), o, [&](double t) {
    if (t < moved_at) return first;
    const double u = std::min(1.0, (t - moved_at) / 0.8);  // 15 mm/s.
    return Vector3d((1 - u) * first + u * second);
  });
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
  SamRig rig(Pocket(a, depth), o, [&](double t) {
    return t < leave_at ? station : Vector3d(station + Vector3d(0, 0, 4.0));
  });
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
  SamRig rig(Pocket(5.0, 6.0), o, [](double) { return Vector3d(0, 0, -1); });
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
