#include "atc/eval/milling/test_trajectories.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "atc/common/burr.h"
#include "atc/common/error.h"
#include "atc/common/random.h"
#include "atc/eval/milling/dexel_block.h"

namespace atc::eval {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// A sum of sinusoids per axis, for one band.
struct Band {
  std::vector<double> freq_hz;
  std::vector<double> phase;
  double amplitude{0.0};
};

struct NoiseModel {
  Band bands[2][3];  // [tremor, drift][x, y, z]

  Eigen::Vector3d At(double t) const {
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    for (const auto& band_axes : bands) {
      for (int a = 0; a < 3; ++a) {
        const Band& b = band_axes[a];
        for (std::size_t k = 0; k < b.freq_hz.size(); ++k) {
          v[a] += b.amplitude * std::sin(kTwoPi * b.freq_hz[k] * t + b.phase[k]);
        }
      }
    }
    return v;
  }
};

NoiseModel MakeNoise(const HandNoiseOptions& o, std::mt19937_64& rng) {
  NoiseModel m;
  const double lo_hz[2] = {o.tremor_min_hz, o.drift_min_hz};
  const double hi_hz[2] = {o.tremor_max_hz, o.drift_max_hz};
  const double rms[2][3] = {{o.tremor_lateral_rms / std::sqrt(2.0),
                             o.tremor_lateral_rms / std::sqrt(2.0), o.tremor_axial_rms},
                            {o.drift_lateral_rms / std::sqrt(2.0),
                             o.drift_lateral_rms / std::sqrt(2.0), o.drift_axial_rms}};
  // The project's own uniform transform: the same draws on every standard library.
  for (int b = 0; b < 2; ++b) {
    for (int a = 0; a < 3; ++a) {
      Band& band = m.bands[b][a];
      // Each sinusoid has rms A / sqrt(2); n independent ones add in power.
      band.amplitude = rms[b][a] * std::sqrt(2.0 / o.components);
      for (int k = 0; k < o.components; ++k) {
        band.freq_hz.push_back(random::UniformReal(rng, lo_hz[b], hi_hz[b]));
        band.phase.push_back(random::UniformReal(rng, 0.0, kTwoPi));
      }
    }
  }
  return m;
}

// Samples the polyline at arc-length spacing `step` (the last partial step is
// dropped, so every step has the same length).
std::vector<Eigen::Vector3d> Resample(const std::vector<Eigen::Vector3d>& waypoints, double step) {
  std::vector<Eigen::Vector3d> out;
  if (waypoints.empty()) return out;
  out.push_back(waypoints.front());
  double carry = 0.0;  // arc length already walked since the last sample
  for (std::size_t k = 1; k < waypoints.size(); ++k) {
    const Eigen::Vector3d a = waypoints[k - 1];
    const Eigen::Vector3d seg = waypoints[k] - a;
    const double len = seg.norm();
    if (len <= 0.0) continue;
    double s = step - carry;
    while (s <= len) {
      out.push_back(a + seg * (s / len));
      s += step;
    }
    carry = len - (s - step);
  }
  return out;
}

BurrTrajectory Finish(const std::vector<Eigen::Vector3d>& waypoints, double speed, double dt,
                      double burr_radius, const HandNoiseOptions& noise_options,
                      std::mt19937_64& rng, const auto& project) {
  const NoiseModel noise = MakeNoise(noise_options, rng);
  BurrTrajectory t;
  t.dt = dt;
  t.burr_radius = burr_radius;
  t.p_KT = Resample(waypoints, speed * dt);
  for (std::size_t k = 0; k < t.p_KT.size(); ++k) {
    t.p_KT[k] = project(t.p_KT[k] + noise.At(dt * static_cast<double>(k)));
  }
  t.cutting.assign(t.p_KT.size(), 1);
  return t;
}

void ValidateCommon(const char* what, double burr_radius, double speed, double dt,
                    double stroke_spacing, int layers, double approach_height) {
  ATC_THROW_UNLESS(BurrRadiusRange().Contains(burr_radius),
                   what << ".burr_radius = " << burr_radius << ": must be "
                        << BurrRadiusRange().Text() << " mm");
  ATC_THROW_UNLESS(std::isfinite(speed) && speed > 0.0,
                   what << ".speed = " << speed << ": must be > 0");
  ATC_THROW_UNLESS(std::isfinite(dt) && dt > 0.0, what << ".dt = " << dt << ": must be > 0");
  ATC_THROW_UNLESS(std::isfinite(stroke_spacing) && stroke_spacing > 0.0,
                   what << ".stroke_spacing = " << stroke_spacing << ": must be > 0");
  ATC_THROW_UNLESS(layers >= 1 && layers <= 1000,
                   what << ".layers = " << layers << ": must be in [1, 1000]");
  ATC_THROW_UNLESS(std::isfinite(approach_height) && approach_height >= 0.0,
                   what << ".approach_height = " << approach_height << ": must be >= 0");
}

// Zig-zag lines along x over y in [y_lo, y_hi]; x_range(y) gives the extent.
void AppendRaster(double y_lo, double y_hi, double grid_origin, double spacing, double offset,
                  double z, bool reverse, const auto& x_range, std::vector<Eigen::Vector3d>* path) {
  // Lines on the grid grid_origin + offset + k * spacing shared by all layers
  // (so that a staggered layer really runs over the previous one's gaps),
  // plus both edges y_lo and y_hi, so that the walls are cut on every layer.
  std::vector<double> ys = {y_lo};
  const double first =
      grid_origin + offset + spacing * std::ceil((y_lo - grid_origin - offset) / spacing + 1e-9);
  for (double y = first; y < y_hi - 1e-9; y += spacing) {
    if (y > y_lo + 1e-9) ys.push_back(y);
  }
  if (y_hi > y_lo + 1e-9) ys.push_back(y_hi);
  if (reverse) std::reverse(ys.begin(), ys.end());
  // Start on the x side nearest to where the path is, so that the move into
  // the layer is a plunge, not a cut across the pocket.
  const auto [x0_first, x1_first] = x_range(ys.front());
  bool forward = path->empty() ||
                 std::abs(path->back().x() - x0_first) <= std::abs(path->back().x() - x1_first);
  for (double y : ys) {
    const auto [x0, x1] = x_range(y);
    path->emplace_back(forward ? x0 : x1, y, z);
    path->emplace_back(forward ? x1 : x0, y, z);
    forward = !forward;
  }
}

}  // namespace

void HandNoiseOptions::Validate() const {
  for (const auto& [name, value] : {std::pair{"tremor_lateral_rms", tremor_lateral_rms},
                                    {"tremor_axial_rms", tremor_axial_rms},
                                    {"drift_lateral_rms", drift_lateral_rms},
                                    {"drift_axial_rms", drift_axial_rms}}) {
    ATC_THROW_UNLESS(std::isfinite(value) && value >= 0.0,
                     "HandNoiseOptions." << name << " = " << value << ": must be >= 0");
  }
  ATC_THROW_UNLESS(tremor_min_hz > 0.0 && tremor_min_hz <= tremor_max_hz,
                   "HandNoiseOptions.tremor_min_hz = "
                       << tremor_min_hz << ": must be in (0, tremor_max_hz = " << tremor_max_hz
                       << "]");
  ATC_THROW_UNLESS(drift_min_hz > 0.0 && drift_min_hz <= drift_max_hz,
                   "HandNoiseOptions.drift_min_hz = "
                       << drift_min_hz << ": must be in (0, drift_max_hz = " << drift_max_hz
                       << "]");
  ATC_THROW_UNLESS(components >= 1 && components <= 1000,
                   "HandNoiseOptions.components = " << components << ": must be in [1, 1000]");
}

void PocketRasterOptions::Validate() const {
  ValidateCommon("PocketRasterOptions", burr_radius, speed, dt, stroke_spacing, layers,
                 approach_height);
  ATC_THROW_UNLESS(top_centre_K.allFinite(), "PocketRasterOptions.top_centre_K: not finite");
  ATC_THROW_UNLESS(std::isfinite(length_x) && length_x >= 2.0 * burr_radius,
                   "PocketRasterOptions.length_x = " << length_x << ": must be >= 2 * burr_radius");
  ATC_THROW_UNLESS(std::isfinite(length_y) && length_y >= 2.0 * burr_radius,
                   "PocketRasterOptions.length_y = " << length_y << ": must be >= 2 * burr_radius");
  ATC_THROW_UNLESS(std::isfinite(depth) && depth > 0.0,
                   "PocketRasterOptions.depth = " << depth << ": must be > 0");
  ATC_THROW_UNLESS(
      std::isfinite(finish_stock) && finish_stock >= 0.0 && finish_stock < depth,
      "PocketRasterOptions.finish_stock = " << finish_stock << ": must be in [0, depth)");
  noise.Validate();
}

void HemisphereMillingOptions::Validate() const {
  ValidateCommon("HemisphereMillingOptions", burr_radius, speed, dt, stroke_spacing, layers,
                 approach_height);
  ATC_THROW_UNLESS(centre_K.allFinite(), "HemisphereMillingOptions.centre_K: not finite");
  ATC_THROW_UNLESS(std::isfinite(radius) && radius > burr_radius,
                   "HemisphereMillingOptions.radius = " << radius << ": must be > burr_radius");
  ATC_THROW_UNLESS(
      std::isfinite(finish_spacing) && finish_spacing > 0.0,
      "HemisphereMillingOptions.finish_spacing = " << finish_spacing << ": must be > 0");
  noise.Validate();
}

BurrTrajectory GeneratePocketRaster(const PocketRasterOptions& o, std::mt19937_64& rng) {
  o.Validate();
  const double r = o.burr_radius;
  const double top = o.top_centre_K.z();
  const double x_lo = o.top_centre_K.x() - 0.5 * o.length_x + r;
  const double x_hi = o.top_centre_K.x() + 0.5 * o.length_x - r;
  const double y_lo = o.top_centre_K.y() - 0.5 * o.length_y + r;
  const double y_hi = o.top_centre_K.y() + 0.5 * o.length_y - r;
  const double z_floor = top - o.depth + r;  // lowest allowed centre
  std::vector<Eigen::Vector3d> path;
  path.emplace_back(x_lo, y_lo, top + r + o.approach_height);
  // Roughing layers in equal steps down to finish_stock above the floor, then
  // the finishing layer on the floor (one layer: straight to the floor).
  const double rough_depth = o.layers > 1 ? o.depth - o.finish_stock : o.depth;
  for (int layer = 1; layer <= o.layers; ++layer) {
    const double depth =
        layer == o.layers ? o.depth : rough_depth * layer / std::max(1, o.layers - 1);
    const double z = top - depth + r;
    // Odd layers go forward in y, even ones back, so a layer starts where the
    // previous one ended and the move between layers is a plunge; staggered
    // layers put their lines over the previous layer's gaps.
    const double offset = o.stagger_layers && layer % 2 == 0 ? 0.5 * o.stroke_spacing : 0.0;
    AppendRaster(
        y_lo, y_hi, y_lo, o.stroke_spacing, offset, z, layer % 2 == 0,
        [&](double) {
          return std::pair{x_lo, x_hi};
        },
        &path);
  }
  const auto project = [&](Eigen::Vector3d p) {
    if (o.constrain_to_pocket) {
      p.x() = std::clamp(p.x(), x_lo, x_hi);
      p.y() = std::clamp(p.y(), y_lo, y_hi);
      p.z() = std::max(p.z(), z_floor);
    }
    return p;
  };
  return Finish(path, o.speed, o.dt, r, o.noise, rng, project);
}

BurrTrajectory GenerateHemisphereMilling(const HemisphereMillingOptions& o, std::mt19937_64& rng) {
  o.Validate();
  const double r = o.burr_radius;
  const double rc = o.radius - r;  // radius of the allowed centre ball
  const Eigen::Vector3d& c = o.centre_K;
  std::vector<Eigen::Vector3d> path;
  path.emplace_back(c.x() - rc, c.y(), c.z() + r + o.approach_height);
  // Roughing: the centre stays within R - r - finish_stock, so the spiral
  // takes the last finish_stock off the surface.
  const double rough = std::max(0.0, rc - o.finish_stock);
  for (int layer = 1; layer <= o.layers; ++layer) {
    // Burr bottom at depth (R - finish_stock) * layer / layers below the opening.
    const double dz = std::min(rough, (o.radius - o.finish_stock) * layer / o.layers - r);
    const double rho = std::sqrt(std::max(0.0, rough * rough - dz * dz));
    const double z = c.z() - dz;
    if (rho < 1e-6) {
      path.emplace_back(c.x(), c.y(), z);
      continue;
    }
    const double offset = o.stagger_layers && layer % 2 == 0 ? 0.5 * o.stroke_spacing : 0.0;
    AppendRaster(
        c.y() - rho, c.y() + rho, c.y() - rough, o.stroke_spacing, offset, z, layer % 2 == 0,
        [&](double y) {
          const double dy = y - c.y();
          const double half = std::sqrt(std::max(0.0, rho * rho - dy * dy));
          return std::pair{c.x() - half, c.x() + half};
        },
        &path);
  }
  // Finishing spiral: polar angle from pi/2 (rim) to 0 (pole), pitch
  // finish_spacing along the surface of the centre sphere.
  const double turns = (0.5 * std::numbers::pi * rc) / o.finish_spacing;
  const double phi_end = kTwoPi * turns;
  // Waypoints no farther apart than 0.05 mm along the spiral.
  for (double phi = 0.0; phi <= phi_end;) {
    const double theta = 0.5 * std::numbers::pi * (1.0 - phi / phi_end);
    path.emplace_back(c.x() + rc * std::sin(theta) * std::cos(phi),
                      c.y() + rc * std::sin(theta) * std::sin(phi), c.z() - rc * std::cos(theta));
    const double dphi = 0.05 / (rc * std::max(std::sin(theta), 0.05));
    phi += dphi;
  }
  const auto project = [&](Eigen::Vector3d p) {
    if (o.constrain_to_sphere) {
      const Eigen::Vector3d q = p - c;
      const double n = q.norm();
      if (n > rc) p = c + q * (rc / n);
    }
    return p;
  };
  return Finish(path, o.speed, o.dt, r, o.noise, rng, project);
}

std::int64_t MillTrajectory(const BurrTrajectory& trajectory, DexelBlock* block) {
  std::int64_t cut = 0;
  for (std::size_t k = 1; k < trajectory.p_KT.size(); ++k) {
    if (block->Cut(trajectory.p_KT[k - 1], trajectory.p_KT[k], trajectory.burr_radius,
                   trajectory.cutting[k] != 0) == CutStatus::kCut) {
      ++cut;
    }
  }
  return cut;
}

}  // namespace atc::eval
