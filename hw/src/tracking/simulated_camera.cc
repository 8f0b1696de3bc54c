#include "atc/hw/tracking/simulated_camera.h"

#include <cmath>
#include <numbers>
#include <sstream>
#include <utility>

#include <Eigen/Geometry>

#include "atc/common/error.h"
#include "atc/hw/tracking/tracking_common.h"

namespace atc::hw {
using pipeline::HwStatus;
using pipeline::TrackedBody;
using pipeline::TrackedPose;

namespace {

// Random streams of one frame.
enum Stream : std::uint64_t {
  kDropoutStream = 0,
  kPositionStream = 1,  // 1..3: x, y, z
  kRotationStream = 4,  // 4..6
};

// SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective mixer, used
// here as a counter-based generator keyed by (seed, body, frame, stream).
constexpr std::uint64_t Mix(std::uint64_t x) noexcept {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

std::uint64_t Key(std::uint64_t seed, TrackedBody body, std::int64_t k, std::uint64_t stream,
                  std::uint64_t draw) noexcept {
  std::uint64_t h = Mix(seed);
  h = Mix(h ^ static_cast<std::uint64_t>(body));
  h = Mix(h ^ static_cast<std::uint64_t>(k));
  h = Mix(h ^ (stream << 8 | draw));
  return h;
}

// Uniform in [0, 1) from the top 53 bits.
double Uniform(std::uint64_t h) noexcept { return static_cast<double>(h >> 11) * 0x1p-53; }

// Standard normal by Box-Muller from two independent draws.
double Gaussian(std::uint64_t seed, TrackedBody body, std::int64_t k,
                std::uint64_t stream) noexcept {
  const double u1 = 1.0 - Uniform(Key(seed, body, k, stream, 0));  // (0, 1]
  const double u2 = Uniform(Key(seed, body, k, stream, 1));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace

void SimulatedCameraOptions::Validate() const {
  auto finite = [](double v) { return std::isfinite(v); };
  ATC_THROW_UNLESS(finite(rate_hz) && rate_hz > 0.0 && rate_hz <= 10000.0,
                   "SimulatedCameraOptions.rate_hz = " << rate_hz << ": must be in (0, 10000]");
  ATC_THROW_UNLESS(finite(first_frame_s), "SimulatedCameraOptions.first_frame_s = "
                                              << first_frame_s << ": must be finite");
  ATC_THROW_UNLESS(finite(latency_s) && latency_s >= 0.0 && latency_s < 10.0,
                   "SimulatedCameraOptions.latency_s = " << latency_s << ": must be in [0, 10)");
  ATC_THROW_UNLESS(
      finite(stamp_error_s) && std::abs(stamp_error_s) < 10.0,
      "SimulatedCameraOptions.stamp_error_s = " << stamp_error_s << ": must be in (-10, 10)");
  ATC_THROW_UNLESS(
      finite(position_noise_mm) && position_noise_mm >= 0.0 && position_noise_mm <= 100.0,
      "SimulatedCameraOptions.position_noise_mm = " << position_noise_mm
                                                    << ": must be in [0, 100]");
  ATC_THROW_UNLESS(
      finite(rotation_noise_rad) && rotation_noise_rad >= 0.0 && rotation_noise_rad <= 1.0,
      "SimulatedCameraOptions.rotation_noise_rad = " << rotation_noise_rad
                                                     << ": must be in [0, 1]");
  ATC_THROW_UNLESS(dropout_probability >= 0.0 && dropout_probability <= 1.0,
                   "SimulatedCameraOptions.dropout_probability = " << dropout_probability
                                                                   << ": must be in [0, 1]");
  ATC_THROW_UNLESS(dropout_burst_frames >= 1 && dropout_burst_frames <= 100000,
                   "SimulatedCameraOptions.dropout_burst_frames = " << dropout_burst_frames
                                                                    << ": must be in [1, 100000]");
  ATC_THROW_UNLESS(!bodies.empty(), "SimulatedCameraOptions.bodies is empty");
  std::array<bool, pipeline::kNumTrackedBodies> seen{};
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    ATC_THROW_UNLESS(IsValidTrackedBody(bodies[i]),
                     "SimulatedCameraOptions.bodies[" << i << "] = " << static_cast<int>(bodies[i])
                                                      << ": not a TrackedBody");
    ATC_THROW_UNLESS(!seen[static_cast<int>(bodies[i])],
                     "SimulatedCameraOptions.bodies[" << i << "] = " << TrackedBodyName(bodies[i])
                                                      << ": listed twice");
    seen[static_cast<int>(bodies[i])] = true;
  }
}

SimulatedCamera::SimulatedCamera(SimulatedCameraOptions options, GroundTruthTrajectory trajectory)
    : options_(std::move(options)), trajectory_(std::move(trajectory)) {
  options_.Validate();
  ATC_THROW_UNLESS(static_cast<bool>(trajectory_), "SimulatedCamera: trajectory is empty");
  for (TrackedBody b : options_.bodies) has_markers_[static_cast<int>(b)] = true;
}

std::string SimulatedCamera::Describe() const {
  std::ostringstream out;
  out << "simulated camera " << options_.rate_hz << " Hz, latency " << options_.latency_s
      << " s, noise " << options_.position_noise_mm << " mm / " << options_.rotation_noise_rad
      << " rad, dropout " << options_.dropout_probability << " x " << options_.dropout_burst_frames
      << " frames, seed " << options_.seed;
  return out.str();
}

void SimulatedCamera::Start() { started_ = true; }

void SimulatedCamera::Stop() noexcept { started_ = false; }

double SimulatedCamera::AcquisitionTime(std::int64_t k) const noexcept {
  return options_.first_frame_s + static_cast<double>(k) / options_.rate_hz;
}

std::int64_t SimulatedCamera::NewestFrameIndex(double t_s) const noexcept {
  const double available = t_s - options_.latency_s - options_.first_frame_s;
  if (!std::isfinite(available) || available < 0.0) return -1;
  // 2^52 frames is ~470 years at 300 Hz; beyond it k / rate loses integers.
  const double k_real = std::floor(available * options_.rate_hz);
  if (k_real >= 0x1p52) return -1;
  auto k = static_cast<std::int64_t>(k_real);
  // floor() of a product can be off by one near frame boundaries; the
  // definition is AcquisitionTime(k) + latency <= t.
  while (k >= 0 && AcquisitionTime(k) + options_.latency_s > t_s) --k;
  while (AcquisitionTime(k + 1) + options_.latency_s <= t_s) ++k;
  return k;
}

bool SimulatedCamera::InDropout(TrackedBody body, std::int64_t k) const noexcept {
  const double p = options_.dropout_probability;
  if (p <= 0.0 || k < 0) return false;
  for (std::int64_t j = k; j > k - options_.dropout_burst_frames && j >= 0; --j) {
    if (Uniform(Key(options_.seed, body, j, kDropoutStream, 0)) < p) return true;
  }
  return false;
}

HwStatus SimulatedCamera::Frame(TrackedBody body, std::int64_t k,
                                TrackedPose* pose) const noexcept {
  if (pose == nullptr || !IsValidTrackedBody(body)) return HwStatus::kError;
  if (k < 0 || !has_markers_[static_cast<int>(body)]) return HwStatus::kNoData;
  const double t_k = AcquisitionTime(k);
  TrackedPose out;
  out.stamp_s = t_k + options_.stamp_error_s;
  out.sequence = static_cast<std::uint64_t>(k) + 1;
  out.visible = false;
  if (!InDropout(body, k)) {
    const std::optional<geometry::RigidTransform> X_WM = trajectory_(body, t_k);
    if (X_WM.has_value()) {
      out.visible = true;
      out.X_WM = *X_WM;
      const std::uint64_t seed = options_.seed;
      if (options_.position_noise_mm > 0.0) {
        const Eigen::Vector3d n(Gaussian(seed, body, k, kPositionStream + 0),
                                Gaussian(seed, body, k, kPositionStream + 1),
                                Gaussian(seed, body, k, kPositionStream + 2));
        out.X_WM = geometry::RigidTransform(
            out.X_WM.rotation(), out.X_WM.translation() + options_.position_noise_mm * n);
      }
      if (options_.rotation_noise_rad > 0.0) {
        const Eigen::Vector3d w = options_.rotation_noise_rad *
                                  Eigen::Vector3d(Gaussian(seed, body, k, kRotationStream + 0),
                                                  Gaussian(seed, body, k, kRotationStream + 1),
                                                  Gaussian(seed, body, k, kRotationStream + 2));
        const double angle = w.norm();
        if (angle > 0.0) {
          const Eigen::Matrix3d dR = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
          out.X_WM = geometry::RigidTransform(out.X_WM.rotation() * dR, out.X_WM.translation());
        }
      }
    }
  }
  *pose = out;
  return HwStatus::kOk;
}

HwStatus SimulatedCamera::Latest(TrackedBody body, double t_s, TrackedPose* pose) noexcept {
  if (pose == nullptr || !IsValidTrackedBody(body)) return HwStatus::kError;
  if (!started_) return HwStatus::kNoData;
  const std::int64_t k = NewestFrameIndex(t_s);
  if (k < 0) return HwStatus::kNoData;
  return Frame(body, k, pose);
}

}  // namespace atc::hw
