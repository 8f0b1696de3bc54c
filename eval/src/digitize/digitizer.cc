#include "atc/eval/digitize/digitizer.h"

#include <cmath>

#include "atc/common/error.h"
#include "atc/common/random.h"

namespace atc::eval {

void DigitizerOptions::Validate() const {
  ATC_THROW_UNLESS(min_points >= 1,
                   "DigitizerOptions.min_points = " << min_points << ": must be >= 1");
  ATC_THROW_UNLESS(max_points >= min_points && max_points <= 10'000'000,
                   "DigitizerOptions.max_points = " << max_points << ": must be in [min_points = "
                                                    << min_points << ", 1e7]");
  ATC_THROW_UNLESS(std::isfinite(noise_sigma) && noise_sigma >= 0.0,
                   "DigitizerOptions.noise_sigma = " << noise_sigma << ": must be >= 0");
  ATC_THROW_UNLESS(std::isfinite(standoff) && standoff > 0.0,
                   "DigitizerOptions.standoff = " << standoff << ": must be > 0");
  ATC_THROW_UNLESS(std::isfinite(max_depth) && max_depth > 0.0,
                   "DigitizerOptions.max_depth = " << max_depth << ": must be > 0");
  ATC_THROW_UNLESS(max_attempts_per_point >= 1, "DigitizerOptions.max_attempts_per_point = "
                                                    << max_attempts_per_point << ": must be >= 1");
}

double DigitizedCloud::ContactDeviation(std::size_t i) const {
  return (contact_points_K[i] - nominal[i].p_K).dot(nominal[i].n_K);
}

DigitizedCloud Digitize(const DexelBlock& block, const NominalSurface& surface,
                        const DigitizerOptions& options, std::mt19937_64& rng) {
  options.Validate();
  DigitizedCloud cloud;
  cloud.requested = random::UniformInt(rng, options.min_points, options.max_points);
  cloud.points_K.reserve(cloud.requested);
  cloud.contact_points_K.reserve(cloud.requested);
  cloud.nominal.reserve(cloud.requested);
  random::NormalSampler noise(0.0, 1.0);
  const long long max_attempts =
      static_cast<long long>(cloud.requested) * options.max_attempts_per_point;
  while (static_cast<int>(cloud.points_K.size()) < cloud.requested &&
         cloud.attempts < max_attempts) {
    ++cloud.attempts;
    const SurfacePoint nominal = surface.Sample(rng);
    const Eigen::Vector3d start = nominal.p_K + options.standoff * nominal.n_K;
    const ProbeHit hit = block.FirstHit(start, -nominal.n_K, options.standoff + options.max_depth,
                                        options.probe_mode);
    if (!hit.hit) {
      ++cloud.misses;
      continue;
    }
    if (hit.distance <= 0.0) {
      ++cloud.started_inside;
      continue;
    }
    const double nx = noise(rng);
    const double ny = noise(rng);
    const double nz = noise(rng);
    cloud.contact_points_K.push_back(hit.p_K);
    cloud.points_K.push_back(hit.p_K + options.noise_sigma * Eigen::Vector3d(nx, ny, nz));
    cloud.nominal.push_back(nominal);
  }
  return cloud;
}

}  // namespace atc::eval
