// The synthetic study shipped as datasets/studies/example (scan_study.h):
// scans of milled blocks as a lab would take them, with known mode and user
// effects, so that `atc eval study` can be tried and tested without a lab.
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include <Eigen/Geometry>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/experiment/scan_study.h"
#include "atc/geometry/rigid_transform.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector3d;

// Uniform and normal deviates defined by the 64-bit Mersenne Twister's raw
// output (fixed by the standard), so the files are the same on every
// platform; std::normal_distribution's algorithm is unspecified.
class Deviates {
 public:
  explicit Deviates(unsigned long long seed) : rng_(seed) {}
  double Uniform() { return static_cast<double>(rng_() >> 11) * 0x1p-53; }  // [0, 1).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  double Normal() {                     // Box-Muller, one deviate per pair.
    const double u1 = 1.0 - Uniform();  // (0, 1].
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }

 private:
  std::mt19937_64 rng_;
};

// The milled surface's deviation from the nominal (d > 0: material left):
// a uniform overcut and a waviness of 12 mm wavelength, both scaled by mode
// and user (PCM cuts deepest and roughest, SM least, as in the paper's
// Tables 1 and 2), with a trial-to-trial scatter.
struct SurfaceError {
  double bias_mm{0};
  double amplitude_mm{0};
  double phase_x{0}, phase_y{0};
  double operator()(double s, double t) const {
    constexpr double kWavelengthMm = 12.0;
    return bias_mm + amplitude_mm * std::sin(2 * M_PI * s / kWavelengthMm + phase_x) *
                         std::cos(2 * M_PI * t / kWavelengthMm + phase_y);
  }
};

SurfaceError MakeSurfaceError(const std::string& mode, int user, Deviates& dev) {
  const double bias = mode == "PCM" ? -0.20 : (mode == "EM" ? -0.08 : -0.05);
  const double amplitude = mode == "PCM" ? 0.25 : (mode == "EM" ? 0.15 : 0.10);
  const double skill = 1.0 + 0.3 * (user - 1);
  const double scatter = std::exp(0.15 * dev.Normal());
  return {bias * skill * scatter, amplitude * skill * scatter, dev.Uniform(0, 2 * M_PI),
          dev.Uniform(0, 2 * M_PI)};
}

constexpr double kNoiseMm = 0.05;  // Pointer or scanner noise per point.

// Points of one milled block in K: the patch, walls, top and strays.
std::vector<Vector3d> MilledBlock(const std::string& geometry, const SurfaceError& e, int n,
                                  Deviates& dev) {
  std::vector<Vector3d> p;
  if (geometry == "cuboid") {
    for (int i = 0; i < n; ++i) {
      const double x = dev.Uniform(-14.5, 14.5);
      const double y = dev.Uniform(-14.5, 14.5);
      p.emplace_back(x, y, -15.0 + e(x, y) + kNoiseMm * dev.Normal());
    }
    for (int i = 0; i < n / 8; ++i) {  // Walls x = +-15, y = +-15.
      const double s = dev.Uniform(-15, 15);
      const double z = dev.Uniform(-14, -1);
      const double w = (i % 2 ? 15.0 : -15.0) - e(s, z) + kNoiseMm * dev.Normal();
      p.emplace_back(i % 4 < 2 ? Vector3d(w, s, z) : Vector3d(s, w, z));
    }
  } else {
    for (int i = 0; i < n; ++i) {  // Uniform by area up to a polar angle of 89 deg.
      const double cos_polar = dev.Uniform(std::cos(89.0 * M_PI / 180.0), 1.0);
      const double azimuth = dev.Uniform(0, 2 * M_PI);
      const double sin_polar = std::sqrt(1.0 - cos_polar * cos_polar);
      const Vector3d u(sin_polar * std::cos(azimuth), sin_polar * std::sin(azimuth), -cos_polar);
      const double d = e(15.0 * u.x(), 15.0 * u.y()) + kNoiseMm * dev.Normal();
      p.push_back((15.0 - d) * u);
    }
  }
  for (int i = 0; i < n / 8; ++i) {  // Block top around the opening.
    double x = 0;
    double y = 0;
    do {
      x = dev.Uniform(-30, 30);
      y = dev.Uniform(-30, 30);
    } while (std::max(std::abs(x), std::abs(y)) < 16.0);
    p.emplace_back(x, y, kNoiseMm * dev.Normal());
  }
  for (int i = 0; i < 3; ++i) {  // Dust or a finger: 5 mm off the patch.
    const bool cuboid = geometry == "cuboid";
    const double half = cuboid ? 8.0 : 4.0;
    const double y = dev.Uniform(-half, half);  // y before x, as the shipped files were made.
    const double x = dev.Uniform(-half, half);
    p.emplace_back(x, y, cuboid ? -10.0 : -5.0);
  }
  return p;
}

// A scanner pose X_SK: a rotation of up to 30 deg about a random axis and a
// translation of a few hundred mm.
// Draws z, then y, then x: the order the shipped example files were made with
// (an explicit order, so that every compiler makes the same files).
Vector3d NormalVector(Deviates& dev) {
  const double z = dev.Normal();
  const double y = dev.Normal();
  const double x = dev.Normal();
  return {x, y, z};
}

geometry::RigidTransform RandomPose(Deviates& dev) {
  const Vector3d axis = NormalVector(dev).normalized();
  const double angle = dev.Uniform(0, 30.0 * M_PI / 180.0);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  const double z = dev.Uniform(300, 500);  // z, y, x: see NormalVector.
  const double y = dev.Uniform(-200, 200);
  const double x = dev.Uniform(-200, 200);
  return geometry::RigidTransform(R, Vector3d(x, y, z));
}

// Fiducial divots on the block top, not collinear.
const Vector3d kFiducials_K[] = {{25, 25, 0}, {-25, 25, 0}, {-25, -25, 0}, {25, -20, 0}};

std::string PointsCsv(const std::vector<Vector3d>& points) {
  std::string s = "x_mm,y_mm,z_mm\n";
  char buf[96];
  for (const Vector3d& p : points) {
    std::snprintf(buf, sizeof(buf), "%.4f,%.4f,%.4f\n", p.x(), p.y(), p.z());
    s += buf;
  }
  return s;
}

}  // namespace

void ExampleStudyOptions::Validate() const {
  ATC_THROW_UNLESS(users >= 1 && users <= 50, "users must be in [1, 50], got " << users);
  ATC_THROW_UNLESS(trials >= 1 && trials <= 50, "trials must be in [1, 50], got " << trials);
  ATC_THROW_UNLESS(points >= 50 && points <= 1000000,
                   "points must be in [50, 1e6], got " << points);
}

void WriteExampleStudy(const fs::path& dir, const ExampleStudyOptions& options) {
  options.Validate();
  Deviates dev(options.seed);
  std::string manifest =
      "# Synthetic study written by `atc eval study --write-example` (scan_study.h).\n"
      "user,mode,geometry,trial,cloud,fiducials\n";
  const std::vector<Vector3d> nominal(std::begin(kFiducials_K), std::end(kFiducials_K));
  for (const std::string geometry : {"cuboid", "half_sphere"}) {
    const std::string nominal_csv = "fiducials_" + geometry + ".csv";
    WriteFileAtomically(dir / nominal_csv, PointsCsv(nominal));
    for (int user = 1; user <= options.users; ++user) {
      for (int trial = 1; trial <= options.trials; ++trial) {
        for (const std::string mode : {"PCM", "EM", "SM"}) {
          const std::string stem = "clouds/" + geometry + "_u" + std::to_string(user) + "_" + mode +
                                   "_" + std::to_string(trial);
          const SurfaceError e = MakeSurfaceError(mode, user, dev);
          const geometry::RigidTransform X_SK = RandomPose(dev);
          std::vector<Vector3d> cloud = MilledBlock(geometry, e, options.points, dev);
          for (Vector3d& p : cloud) p = X_SK * p;
          std::vector<Vector3d> fiducials;
          for (const Vector3d& f : nominal) {
            fiducials.push_back(X_SK * f + 0.02 * NormalVector(dev));
          }
          WriteFileAtomically(dir / (stem + ".csv"), PointsCsv(cloud));
          WriteFileAtomically(dir / (stem + "_fiducials.csv"), PointsCsv(fiducials));
          manifest += "u" + std::to_string(user) + "," + mode + "," + geometry + "," +
                      std::to_string(trial) + "," + stem + ".csv," + nominal_csv + ":" + stem +
                      "_fiducials.csv\n";
        }
      }
    }
  }
  WriteFileAtomically(dir / "manifest.csv", manifest);
}

}  // namespace atc::experiment
