// Behaviour-controller benchmarks (issue: BM_ControllerIteration/N,
// BM_Sweep_Atc/N, BM_Sweep_Brute/N, BM_Sweep_Bullet/N with N the triangle
// count; p99 as the user counter p99_us). Every sweep family runs the identical
// queries: the phase-0 sweeps (l -> home) of a recorded controller run of a
// hand sliding, pushing into the surface, turning and jumping over a terrain.
// The _Dataset families run the shipped constraint meshes of the paper's
// geometries (datasets/geometries) with the simulated operator's hand.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "atc/control/position_controller.h"
#include "atc/geometry/collision_world.h"
#include "atc/geometry/primitives.h"
#include "atc/geometry/triangle_mesh.h"

#ifdef ATC_HAVE_EVAL
#include "atc/eval/operator/operator.h"
#endif

#ifdef ATC_HAVE_BULLET
#include <btBulletCollisionCommon.h>
#endif

namespace {

using Eigen::Vector3d;
constexpr double kRadius = 2.5;
constexpr int kSteps = 6000;

double Terrain(double x, double y) {
  return 2.0 * std::sin(0.21 * x) * std::cos(0.17 * y) + 0.6 * std::sin(0.9 * x + 0.4 * y) +
         0.15 * std::sin(3.1 * x) * std::sin(2.7 * y);
}

struct Scene {
  atc::geometry::TriangleMesh mesh;
  std::unique_ptr<atc::geometry::CollisionWorld> world;
  std::vector<Vector3d> homes;                        // Hand trajectory (1 kHz).
  std::vector<std::pair<Vector3d, Vector3d>> sweeps;  // Recorded l -> home queries.
  double build_s = 0;
};

// A terrain of about n triangles over 60 x 60 mm and a hand that rasters over
// it at 30 mm/s pressing 1 mm into it, with 10 Hz tremor, a turn at each end of a
// stroke (corner-like direction changes) and a 6 mm jump every 500 ms.
Scene& GetScene(int n, bool jumps = true) {
  static std::map<std::pair<int, bool>, std::unique_ptr<Scene>> cache;
  auto& slot = cache[{n, jumps}];
  if (slot) return *slot;
  slot = std::make_unique<Scene>();
  Scene& s = *slot;
  const int cells = std::max(2, static_cast<int>(std::lround(std::sqrt(n / 2.0))));
  s.mesh = atc::geometry::MakeHeightField(-30, 30, -30, 30, cells, Terrain);
  const auto t0 = std::chrono::steady_clock::now();
  s.world = std::make_unique<atc::geometry::CollisionWorld>(s.mesh);
  s.build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::mt19937_64 rng(42);
  std::normal_distribution<double> g(0, 1);
  for (int i = 0; i < kSteps; ++i) {
    const double t = i * 1e-3;
    double x = -20 + std::fmod(30.0 * t, 40.0);
    const double stroke = std::floor(30.0 * t / 40.0);
    if (static_cast<int>(stroke) % 2 == 1) x = 20 - std::fmod(30.0 * t, 40.0);
    double y = -20 + 4.0 * stroke + 0.2 * std::sin(2 * M_PI * 10 * t);
    if (jumps && i % 500 > 480) x += 6.0;  // Jump (3.8 % of the steps, 6 mm in 1 ms).
    x += 0.05 * g(rng);
    y += 0.05 * g(rng);
    s.homes.emplace_back(x, y, Terrain(x, y) + kRadius - 1.0 + 0.05 * g(rng));
  }
  atc::control::PositionController ctrl(s.world.get(), {});
  ctrl.Step(s.homes.front() + Vector3d(0, 0, 10));
  for (const auto& home : s.homes) {
    s.sweeps.emplace_back(ctrl.last_valid(), home);
    ctrl.Step(home);
  }
  return s;
}

// Inside an icosphere of radius 15 mm (the half-sphere pocket, closed) of n
// triangles (20 * 4^k): a hand that spirals over the lower half at 30 mm/s
// pressing 1 mm past the wall, with 10 Hz tremor. The sphere is convex from
// inside, so every contact is a concave corner of the tessellation.
Scene& GetSphereScene(int n) {
  static std::map<int, std::unique_ptr<Scene>> cache;
  auto& slot = cache[n];
  if (slot) return *slot;
  slot = std::make_unique<Scene>();
  Scene& s = *slot;
  int k = 0;
  while (20 * (1 << (2 * k)) < n) ++k;
  constexpr double kSphereR = 15.0;
  s.mesh = atc::geometry::MakeIcosphere(Vector3d::Zero(), kSphereR, k);
  const auto t0 = std::chrono::steady_clock::now();
  s.world = std::make_unique<atc::geometry::CollisionWorld>(s.mesh);
  s.build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::mt19937_64 rng(43);
  std::normal_distribution<double> g(0, 1);
  const double reach = kSphereR - kRadius + 1.0;
  double azimuth = 0.0;
  for (int i = 0; i < kSteps; ++i) {
    const double t = i * 1e-3;
    const double polar = (10.0 + 70.0 * t / (kSteps * 1e-3)) * M_PI / 180.0;  // From the pole.
    azimuth += 30.0e-3 / std::max(1.0, reach * std::sin(polar));  // 30 mm/s along the wall.
    const Vector3d u(std::sin(polar) * std::cos(azimuth), std::sin(polar) * std::sin(azimuth),
                     -std::cos(polar));
    const Vector3d tremor{0.2 * std::sin(2 * M_PI * 10 * t) + 0.05 * g(rng), 0.05 * g(rng),
                          0.05 * g(rng)};
    s.homes.push_back(reach * u + tremor);
  }
  atc::control::PositionController ctrl(s.world.get(), {});
  ctrl.Step(Vector3d::Zero());
  for (const auto& home : s.homes) {
    s.sweeps.emplace_back(ctrl.last_valid(), home);
    ctrl.Step(home);
  }
  return s;
}

#ifdef ATC_HAVE_EVAL
constexpr const char* kDatasetNames[] = {"cuboid_pocket", "half_sphere"};

// The committed constraint mesh of a paper geometry and the nominal operator's
// free hand over the whole milling path at 1 kHz: what the behaviour controller
// receives in EM (the hand follows its intent; the controller keeps the burr
// out of the walls, the floor and their corners).
Scene& GetDatasetScene(int which) {
  static std::map<int, std::unique_ptr<Scene>> cache;
  auto& slot = cache[which];
  if (slot) return *slot;
  auto scene = std::make_unique<Scene>();
  Scene& s = *scene;
  // The source tree's datasets/, or $ATC_DATASETS_DIR for a relocated binary.
  const char* env = std::getenv("ATC_DATASETS_DIR");
  const std::string dir = env != nullptr && *env != '\0' ? env : ATC_DATASETS_DIR;
  s.mesh =
      atc::geometry::LoadMesh(dir + "/geometries/" + kDatasetNames[which] + "/constraint.stl").mesh;
  const auto t0 = std::chrono::steady_clock::now();
  s.world = std::make_unique<atc::geometry::CollisionWorld>(s.mesh);
  s.build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  atc::eval::MillingTaskOptions task;
  task.geometry =
      which == 0 ? atc::eval::TaskGeometry::kCuboidPocket : atc::eval::TaskGeometry::kHalfSphere;
  const atc::eval::OperatorProfile profile = atc::eval::MakeOperatorProfile("nominal");
  std::mt19937_64 rng(44);
  const atc::eval::Operator op(atc::eval::PlanMillingPath(task, profile), profile, rng);
  for (const auto& pose : atc::eval::SampleFreeHand(op, 1000.0)) s.homes.push_back(pose.home_K());
  atc::control::PositionController ctrl(s.world.get(), {});
  ctrl.Step(s.homes.front());
  for (const auto& home : s.homes) {
    s.sweeps.emplace_back(ctrl.last_valid(), home);
    ctrl.Step(home);
  }
  slot = std::move(scene);
  return *slot;
}

// The scene, or null with the benchmark skipped and the reason (e.g. the
// mesh file not found) in its error.
const Scene* DatasetSceneOrSkip(benchmark::State& state, int which) {
  try {
    return &GetDatasetScene(which);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return nullptr;
  }
}
#endif

void ReportPercentiles(benchmark::State& state, std::vector<double>& us) {
  if (us.empty()) return;
  std::sort(us.begin(), us.end());
  state.counters["median_us"] = us[us.size() / 2];
  state.counters["p99_us"] =
      us[std::min(us.size() - 1, static_cast<std::size_t>(0.99 * us.size()))];
  state.counters["max_us"] = us.back();
}

template <typename F>
void TimedQueries(benchmark::State& state, const Scene& scene, F&& query) {
  std::vector<double> us;
  us.reserve(1 << 16);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& q = scene.sweeps[i++ % scene.sweeps.size()];
    const auto t0 = std::chrono::steady_clock::now();
    query(q.first, q.second);
    const auto t1 = std::chrono::steady_clock::now();
    us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  ReportPercentiles(state, us);
  state.counters["triangles"] = static_cast<double>(scene.mesh.num_triangles());
}

void BM_Sweep_Atc(benchmark::State& state) {
  const Scene& scene = GetScene(static_cast<int>(state.range(0)));
  atc::geometry::SweepResult r;
  TimedQueries(state, scene, [&](const Vector3d& l, const Vector3d& p) {
    scene.world->SweepSphere(l, p, kRadius, &r);
    benchmark::DoNotOptimize(r.s);
  });
}

void BM_Sweep_Atc_Sphere(benchmark::State& state) {
  const Scene& scene = GetSphereScene(static_cast<int>(state.range(0)));
  atc::geometry::SweepResult r;
  TimedQueries(state, scene, [&](const Vector3d& l, const Vector3d& p) {
    scene.world->SweepSphere(l, p, kRadius, &r);
    benchmark::DoNotOptimize(r.s);
  });
}

void BM_Sweep_Brute_Sphere(benchmark::State& state) {
  const Scene& scene = GetSphereScene(static_cast<int>(state.range(0)));
  atc::geometry::SweepResult r;
  TimedQueries(state, scene, [&](const Vector3d& l, const Vector3d& p) {
    scene.world->SweepSphereBruteForce(l, p, kRadius, &r);
    benchmark::DoNotOptimize(r.s);
  });
}

void BM_Sweep_Brute(benchmark::State& state) {
  const Scene& scene = GetScene(static_cast<int>(state.range(0)));
  atc::geometry::SweepResult r;
  TimedQueries(state, scene, [&](const Vector3d& l, const Vector3d& p) {
    scene.world->SweepSphereBruteForce(l, p, kRadius, &r);
    benchmark::DoNotOptimize(r.s);
  });
}

// True when the iteration from l left the target where it was although home
// is more than 1 um away and a 0.02 mm slide toward home is free: straight
// toward home, or along the plane of one of the move plane normals the
// iteration touched (a lower bound of the stuck iterations: lines of two
// planes are not tried). Outside the timed part of the benchmark.
bool StuckIteration(const atc::geometry::CollisionWorld& world, double radius, const Vector3d& l,
                    const Vector3d& home, const atc::control::ControlOutput& o,
                    atc::geometry::SweepResult* probe) {
  const Vector3d m = home - l;
  if ((o.target - l).norm() > 1e-9 || m.norm() <= 1e-3) return false;
  auto free_slide = [&](const Vector3d& d) {
    const double len = d.norm();
    if (!(len > 1e-12) || d.dot(m) <= 0.0) return false;
    world.SweepSphere(l, l + (0.02 / len) * d, radius, probe);
    return probe->status == atc::geometry::SweepStatus::kFree;
  };
  if (free_slide(m)) return true;
  for (int k = 0; k < o.num_normals; ++k) {
    if (free_slide(m - m.dot(o.normals[k]) * o.normals[k])) return true;
  }
  return false;
}

void ControllerIteration(benchmark::State& state, const Scene& scene,
                         const atc::control::PositionControllerOptions& options = {}) {
  atc::control::PositionController ctrl(scene.world.get(), options);
  ctrl.Step(scene.sweeps.front().first);  // Where the recording started: free.
  std::vector<double> us, tested_counts;
  us.reserve(1 << 16);
  tested_counts.reserve(1 << 16);
  std::size_t i = 0;
  double sweeps = 0, cached = 0, gathers = 0, contact = 0, special = 0, tested = 0, stuck = 0;
  atc::geometry::SweepResult probe;
  for (auto _ : state) {
    const Vector3d& home = scene.homes[i++ % scene.homes.size()];
    const Vector3d l = ctrl.last_valid();
    const auto t0 = std::chrono::steady_clock::now();
    const auto& o = ctrl.Step(home);
    const auto t1 = std::chrono::steady_clock::now();
    stuck += StuckIteration(*scene.world, options.radius_mm, l, home, o, &probe);
    benchmark::DoNotOptimize(o.target);
    sweeps += o.sweeps;
    cached += o.cached_sweeps;
    gathers += o.gathered;
    contact += o.status != atc::control::ControlStatus::kFree;
    special += o.special_case;
    tested += o.triangles_tested;
    tested_counts.push_back(o.triangles_tested);
    us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  ReportPercentiles(state, us);
  const double n = std::max<double>(1.0, us.size());
  state.counters["sweeps_per_iteration"] = sweeps / n;
  state.counters["cached_sweep_fraction"] = sweeps > 0 ? cached / sweeps : 0.0;
  state.counters["gathers_per_iteration"] = gathers / n;
  state.counters["triangles_tested_per_iteration"] = tested / n;
  // The work of the tail without the timer's noise: the p99 of the per-iteration count.
  if (!tested_counts.empty()) {
    std::sort(tested_counts.begin(), tested_counts.end());
    state.counters["triangles_tested_p99"] = tested_counts[std::min(
        tested_counts.size() - 1, static_cast<std::size_t>(0.99 * tested_counts.size()))];
  }
  // What the trajectory asks of the controller: iterations not simply free,
  // and those whose move came from the special cases of Sec. 2.5.4.
  state.counters["contact_fraction"] = contact / n;
  state.counters["special_case_fraction"] = special / n;
  // Iterations whose target stayed put although a 0.02 mm slide toward home
  // was free (0 expected; see StuckIteration).
  state.counters["stuck_fraction"] = stuck / n;
}

// With the 6 mm jumps of the sweep queries.
void BM_ControllerIteration(benchmark::State& state) {
  ControllerIteration(state, GetScene(static_cast<int>(state.range(0)), true));
}
// The same iterations without the sweep cache (every sweep descends the
// hierarchy): the baseline of BM_ControllerIteration in the same run.
void BM_ControllerIteration_NoCache(benchmark::State& state) {
  atc::control::PositionControllerOptions options;
  options.cache_margin_mm = 0.0;
  ControllerIteration(state, GetScene(static_cast<int>(state.range(0)), true), options);
}
// The same iterations with the casts one at a time (SweepOptions::vector_casts
// off): the baseline of the four-wide casts in the same run.
void BM_ControllerIteration_ScalarCasts(benchmark::State& state) {
  atc::control::PositionControllerOptions options;
  options.sweep.vector_casts = false;
  ControllerIteration(state, GetScene(static_cast<int>(state.range(0)), true), options);
}
// The same iterations with PositionControllerOptions::slide_after_contact on
// (the slide goes on after a first contact with s > 0): its cost against
// BM_ControllerIteration in the same run.
void BM_ControllerIteration_SlideAfterContact(benchmark::State& state) {
  atc::control::PositionControllerOptions options;
  options.slide_after_contact = true;
  ControllerIteration(state, GetScene(static_cast<int>(state.range(0)), true), options);
}
// The same hand without jumps: sliding and turning only (30 mm/s, tremor).
void BM_ControllerIteration_Slide(benchmark::State& state) {
  ControllerIteration(state, GetScene(static_cast<int>(state.range(0)), false));
}
// Inside the tessellated sphere (concave contacts, up to three planes).
void BM_ControllerIteration_Sphere(benchmark::State& state) {
  ControllerIteration(state, GetSphereScene(static_cast<int>(state.range(0))));
}
void BM_ControllerIteration_Sphere_NoCache(benchmark::State& state) {
  atc::control::PositionControllerOptions options;
  options.cache_margin_mm = 0.0;
  ControllerIteration(state, GetSphereScene(static_cast<int>(state.range(0))), options);
}

// The same iterations as BM_ControllerIteration, each timed as the best of three
// runs from the same controller state: what the algorithm costs without the
// host's interrupts (see BM_TimerNoise) and with the predictors trained on the
// query, so its p99 is the algorithm's own tail.
void BM_ControllerIteration_Best3(benchmark::State& state) {
  const Scene& scene = GetScene(static_cast<int>(state.range(0)), true);
  atc::control::PositionController ctrl(scene.world.get(), {});
  ctrl.Step(scene.homes.front() + Vector3d(0, 0, 10));
  std::vector<double> us;
  us.reserve(1 << 16);
  std::size_t i = 0;
  for (auto _ : state) {
    const Vector3d& home = scene.homes[i++ % scene.homes.size()];
    double best = std::numeric_limits<double>::infinity();
    for (int rep = 0; rep < 3; ++rep) {
      atc::control::PositionController copy = ctrl;  // Outside the timed span.
      const auto t0 = std::chrono::steady_clock::now();
      const auto& o = copy.Step(home);
      const auto t1 = std::chrono::steady_clock::now();
      benchmark::DoNotOptimize(o.target);
      best = std::min(best, std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    ctrl.Step(home);
    us.push_back(best);
  }
  ReportPercentiles(state, us);
}

// The iterations of BM_ControllerIteration, in passes over the whole hand
// trajectory from the same start: the controller is deterministic, so every
// pass runs the same iterations after the same history. Each iteration counts
// with the smaller of its times in two passes. Unlike Best3, no iteration runs
// right after itself (predictors and caches are as in BM_ControllerIteration),
// while a host interrupt (BM_TimerNoise: about every 750 us for about 20 us
// here) seldom hits the same iteration in both passes.
void BM_ControllerIteration_Min2(benchmark::State& state) {
  const Scene& scene = GetScene(static_cast<int>(state.range(0)), true);
  atc::control::PositionController start(scene.world.get(), {});
  start.Step(scene.sweeps.front().first);  // As in BM_ControllerIteration.
  atc::control::PositionController ctrl = start;
  const std::size_t steps = scene.homes.size();
  std::vector<double> first_pass(steps, 0.0), us;
  us.reserve(1 << 16);
  std::size_t i = 0;
  bool second_pass = false;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto& o = ctrl.Step(scene.homes[i]);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(o.target);
    const double t = std::chrono::duration<double, std::micro>(t1 - t0).count();
    if (second_pass) {
      us.push_back(std::min(first_pass[i], t));
    } else {
      first_pass[i] = t;
    }
    if (++i == steps) {
      state.PauseTiming();
      i = 0;
      second_pass = !second_pass;
      ctrl = start;
      state.ResumeTiming();
    }
  }
  ReportPercentiles(state, us);
  state.counters["samples"] = static_cast<double>(us.size());
}

// The timing floor of this machine: a fixed arithmetic chain (no memory, no
// branches) of about the median controller iteration, timed like it. Its p99
// above its median is what host interrupts add to any p99 measured here.
void BM_TimerNoise(benchmark::State& state) {
  const int chain = static_cast<int>(state.range(0));
  std::vector<double> us;
  us.reserve(1 << 16);
  double x = 1.0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    double a = x;
    for (int k = 0; k < chain; ++k) a = std::sqrt(a + 1.0);
    benchmark::DoNotOptimize(a);
    const auto t1 = std::chrono::steady_clock::now();
    x = a > 0.0 ? 1.0 : 2.0;
    us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  ReportPercentiles(state, us);
  // The work is fixed, so a run well above the median was interrupted: how
  // often that happens (per microsecond of work) and what it adds.
  if (us.empty()) return;
  const double median = us[us.size() / 2];
  std::vector<double> excess;
  for (double u : us) {
    if (u > 1.5 * median) excess.push_back(u - median);
  }
  state.counters["interrupted_fraction"] = static_cast<double>(excess.size()) / us.size();
  if (!excess.empty()) {
    std::sort(excess.begin(), excess.end());
    state.counters["interrupt_us"] = excess[excess.size() / 2];
    state.counters["us_between_interrupts"] =
        median * static_cast<double>(us.size()) / static_cast<double>(excess.size());
  }
}

void BM_BvhBuild(benchmark::State& state) {
  const Scene& scene = GetScene(static_cast<int>(state.range(0)));
  std::size_t bytes = 0;
  for (auto _ : state) {
    atc::geometry::CollisionWorld world(scene.mesh);
    bytes = world.memory_bytes();
    benchmark::DoNotOptimize(bytes);
  }
  state.counters["memory_MB"] = bytes / 1e6;
  state.counters["bytes_per_triangle"] = static_cast<double>(bytes) / scene.mesh.num_triangles();
}

#ifdef ATC_HAVE_BULLET
struct BulletScene {
  std::unique_ptr<btTriangleMesh> tri_mesh;
  std::unique_ptr<btBvhTriangleMeshShape> shape;
  std::unique_ptr<btCollisionObject> object;
  std::unique_ptr<btDefaultCollisionConfiguration> config;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  std::unique_ptr<btDbvtBroadphase> broadphase;
  std::unique_ptr<btCollisionWorld> world;
  std::unique_ptr<btSphereShape> sphere;
};

BulletScene& GetBullet(const Scene& scene) {
  static std::map<const Scene*, std::unique_ptr<BulletScene>> cache;
  auto& slot = cache[&scene];
  if (slot) return *slot;
  slot = std::make_unique<BulletScene>();
  BulletScene& b = *slot;
  b.tri_mesh =
      std::make_unique<btTriangleMesh>(/*use32bitIndices=*/true, /*use4componentVertices=*/false);
  for (std::size_t i = 0; i < scene.mesh.num_triangles(); ++i) {
    const auto t = scene.mesh.triangle(i);
    b.tri_mesh->addTriangle(
        btVector3(t.a.x(), t.a.y(), t.a.z()), btVector3(t.b.x(), t.b.y(), t.b.z()),
        btVector3(t.c.x(), t.c.y(), t.c.z()), /*removeDuplicateVertices=*/false);
  }
  b.shape = std::make_unique<btBvhTriangleMeshShape>(b.tri_mesh.get(),
                                                     /*useQuantizedAabbCompression=*/true);
  b.object = std::make_unique<btCollisionObject>();
  b.object->setCollisionShape(b.shape.get());
  b.config = std::make_unique<btDefaultCollisionConfiguration>();
  b.dispatcher = std::make_unique<btCollisionDispatcher>(b.config.get());
  b.broadphase = std::make_unique<btDbvtBroadphase>();
  b.world =
      std::make_unique<btCollisionWorld>(b.dispatcher.get(), b.broadphase.get(), b.config.get());
  b.world->addCollisionObject(b.object.get());
  b.world->updateAabbs();
  b.sphere = std::make_unique<btSphereShape>(kRadius);
  return b;
}

void BulletSweeps(benchmark::State& state, const Scene& scene) {
  BulletScene& b = GetBullet(scene);
  TimedQueries(state, scene, [&](const Vector3d& l, const Vector3d& p) {
    const btVector3 from(l.x(), l.y(), l.z()), to(p.x(), p.y(), p.z());
    btCollisionWorld::ClosestConvexResultCallback cb(from, to);
    btTransform tf_from, tf_to;
    tf_from.setIdentity();
    tf_to.setIdentity();
    tf_from.setOrigin(from);
    tf_to.setOrigin(to);
    b.world->convexSweepTest(b.sphere.get(), tf_from, tf_to, cb);
    benchmark::DoNotOptimize(cb.m_closestHitFraction);
  });
}

void BM_Sweep_Bullet(benchmark::State& state) {
  BulletSweeps(state, GetScene(static_cast<int>(state.range(0))));
}
void BM_Sweep_Bullet_Sphere(benchmark::State& state) {
  BulletSweeps(state, GetSphereScene(static_cast<int>(state.range(0))));
}
// Icospheres of 20 * 4^k triangles: k = 3, 5, 6, 8.
BENCHMARK(BM_Sweep_Bullet_Sphere)
    ->Arg(1280)
    ->Arg(20480)
    ->Arg(81920)
    ->Arg(1310720)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sweep_Bullet)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMicrosecond);
#endif

BENCHMARK(BM_Sweep_Atc)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sweep_Atc_Sphere)
    ->Arg(1280)
    ->Arg(20480)
    ->Arg(81920)
    ->Arg(1310720)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sweep_Brute_Sphere)->Arg(1280)->Arg(20480)->Arg(81920)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ControllerIteration_Sphere)
    ->Arg(1280)
    ->Arg(20480)
    ->Arg(81920)
    ->Arg(1310720)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ControllerIteration_Sphere_NoCache)
    ->Arg(1280)
    ->Arg(20480)
    ->Arg(81920)
    ->Arg(1310720)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sweep_Brute)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ControllerIteration)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ControllerIteration_NoCache)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ControllerIteration_Slide)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ControllerIteration_SlideAfterContact)->Arg(100000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ControllerIteration_ScalarCasts)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMicrosecond);

#ifdef ATC_HAVE_EVAL
// BM_{ControllerIteration,Sweep_Atc,Sweep_Brute,Sweep_Bullet}_Dataset/<geometry>,
// geometry one of kDatasetNames; the sweep families run the phase-0 queries of
// the recorded controller run, as on the terrain.
const bool kDatasetBenchmarksRegistered = [] {
  for (int g = 0; g < 2; ++g) {
    const std::string suffix = std::string("_Dataset/") + kDatasetNames[g];
    benchmark::RegisterBenchmark(("BM_ControllerIteration" + suffix).c_str(), [g](benchmark::State&
                                                                                      st) {
      const Scene* scene = DatasetSceneOrSkip(st, g);
      if (scene == nullptr) return;
      ControllerIteration(st, *scene);
      st.counters["triangles"] = static_cast<double>(scene->mesh.num_triangles());
      st.counters["path_steps"] = static_cast<double>(scene->homes.size());
    })->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("BM_Sweep_Atc" + suffix).c_str(), [g](benchmark::State& st) {
      const Scene* scene = DatasetSceneOrSkip(st, g);
      if (scene == nullptr) return;
      atc::geometry::SweepResult r;
      TimedQueries(st, *scene, [&](const Vector3d& l, const Vector3d& p) {
        scene->world->SweepSphere(l, p, kRadius, &r);
        benchmark::DoNotOptimize(r.s);
      });
    })->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("BM_Sweep_Brute" + suffix).c_str(), [g](benchmark::State& st) {
      const Scene* scene = DatasetSceneOrSkip(st, g);
      if (scene == nullptr) return;
      atc::geometry::SweepResult r;
      TimedQueries(st, *scene, [&](const Vector3d& l, const Vector3d& p) {
        scene->world->SweepSphereBruteForce(l, p, kRadius, &r);
        benchmark::DoNotOptimize(r.s);
      });
    })->Unit(benchmark::kMicrosecond);
#ifdef ATC_HAVE_BULLET
    benchmark::RegisterBenchmark(("BM_Sweep_Bullet" + suffix).c_str(), [g](benchmark::State& st) {
      const Scene* scene = DatasetSceneOrSkip(st, g);
      if (scene != nullptr) BulletSweeps(st, *scene);
    })->Unit(benchmark::kMicrosecond);
#endif
  }
  return true;
}();
#endif
BENCHMARK(BM_ControllerIteration_Best3)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMicrosecond);
// Counts only pairs of whole passes (12,000 steps; the timing run has several).
BENCHMARK(BM_ControllerIteration_Min2)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMicrosecond);
// Chains of 250 to 2,000 square roots: about 1.7 to 19 us here, with the host.
BENCHMARK(BM_TimerNoise)
    ->Arg(250)
    ->Arg(500)
    ->Arg(800)
    ->Arg(1000)
    ->Arg(2000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BvhBuild)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMillisecond);

}  // namespace
