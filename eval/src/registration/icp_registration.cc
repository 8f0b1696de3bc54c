#include "atc/eval/registration/icp_registration.h"

#include <cmath>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "atc/common/error.h"

namespace atc::eval::registration {
namespace {

// The used correspondences at one pose.
struct Correspondences {
  std::vector<Eigen::Vector3d> p_K;  // Transformed points.
  std::vector<Eigen::Vector3d> n_K;  // Pseudo-normals at the closest points.
  std::vector<double> d_mm;          // Signed distances.
  double rms_mm{0.0};
};

Correspondences Match(const SignedSurfaceDistance& surface, const Eigen::Matrix3Xd& p_SQ,
                      const geometry::RigidTransform& X_KS, const std::vector<bool>& face_used,
                      double max_distance_mm) {
  Correspondences c;
  double sum2 = 0;
  for (Eigen::Index i = 0; i < p_SQ.cols(); ++i) {
    const Eigen::Vector3d p = X_KS * Eigen::Vector3d(p_SQ.col(i));
    const SurfaceQuery q = surface.Query(p);
    if (std::abs(q.signed_distance_mm) > max_distance_mm) continue;
    if (!face_used.empty() && !face_used[q.face]) continue;
    c.p_K.push_back(p);
    c.n_K.push_back(q.normal_K);
    c.d_mm.push_back(q.signed_distance_mm);
    sum2 += q.signed_distance_mm * q.signed_distance_mm;
  }
  if (!c.d_mm.empty()) c.rms_mm = std::sqrt(sum2 / static_cast<double>(c.d_mm.size()));
  return c;
}

}  // namespace

void IcpOptions::Validate() const {
  ATC_THROW_UNLESS(max_iterations > 0,
                   "icp: max_iterations = " << max_iterations << " must be > 0");
  ATC_THROW_UNLESS(std::isfinite(max_distance_mm) && max_distance_mm > 0,
                   "icp: max_distance_mm = " << max_distance_mm << " must be finite and > 0");
  ATC_THROW_UNLESS(std::isfinite(tolerance_mm) && tolerance_mm > 0,
                   "icp: tolerance_mm = " << tolerance_mm << " must be finite and > 0");
  ATC_THROW_UNLESS(min_conditioning > 0 && min_conditioning < 1,
                   "icp: min_conditioning = " << min_conditioning << " must be in (0, 1)");
  ATC_THROW_UNLESS(min_points >= 6, "icp: min_points = " << min_points << " must be >= 6");
}

IcpResult RefineByIcp(const SignedSurfaceDistance& surface, const Eigen::Matrix3Xd& p_SQ,
                      const geometry::RigidTransform& X_KS_initial,
                      const std::vector<bool>& face_used, const IcpOptions& options,
                      const std::string& cloud_name) {
  options.Validate();
  ATC_THROW_UNLESS(face_used.empty() || face_used.size() == surface.mesh().num_triangles(),
                   "icp: face_used has " << face_used.size() << " entries for "
                                         << surface.mesh().num_triangles() << " faces");
  IcpResult r;
  r.X_KS = X_KS_initial;
  for (r.iterations = 1; r.iterations <= options.max_iterations; ++r.iterations) {
    const Correspondences c = Match(surface, p_SQ, r.X_KS, face_used, options.max_distance_mm);
    r.points_used = c.d_mm.size();
    r.rms_mm = c.rms_mm;
    if (c.d_mm.size() < options.min_points) {
      std::ostringstream m;
      m << cloud_name << ": ICP has " << c.d_mm.size() << " points within "
        << options.max_distance_mm << " mm of the surface (at least " << options.min_points
        << " needed): the initial pose is too far off";
      r.message = m.str();
      return r;
    }
    // Rotation about the centroid, scaled by the RMS radius so that the six
    // unknowns are all in mm and the conditioning test is unit-free.
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& p : c.p_K) centroid += p;
    centroid /= static_cast<double>(c.p_K.size());
    double radius2 = 0;
    for (const auto& p : c.p_K) radius2 += (p - centroid).squaredNorm();
    const double L = std::max(1e-9, std::sqrt(radius2 / static_cast<double>(c.p_K.size())));
    Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> Jtr = Eigen::Matrix<double, 6, 1>::Zero();
    double max_arm = 0;
    for (std::size_t i = 0; i < c.p_K.size(); ++i) {
      const Eigen::Vector3d arm = c.p_K[i] - centroid;
      max_arm = std::max(max_arm, arm.norm());
      Eigen::Matrix<double, 6, 1> j;
      j << arm.cross(c.n_K[i]) / L, c.n_K[i];
      JtJ += j * j.transpose();
      Jtr += j * c.d_mm[i];
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(JtJ);
    const double conditioning = eig.eigenvalues()[0] / eig.eigenvalues()[5];
    if (!(conditioning >= options.min_conditioning)) {
      std::ostringstream m;
      m << cloud_name << ": ICP is ill-conditioned (eigenvalue ratio " << conditioning << " below "
        << options.min_conditioning
        << "): the used surface does not fix all six degrees of freedom (a single plane leaves "
           "three free, a sphere its rotations about the centre); register with fiducials "
           "alone or choose regions that fix the pose";
      r.message = m.str();
      return r;
    }
    const Eigen::Matrix<double, 6, 1> x =
        -(eig.eigenvectors() *
          (eig.eigenvectors().transpose() * Jtr).cwiseQuotient(eig.eigenvalues()));
    const Eigen::Vector3d omega = x.head<3>() / L;
    const Eigen::Vector3d t = x.tail<3>();
    const double angle = omega.norm();
    const Eigen::Matrix3d R = angle > 0 ? Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix()
                                        : Eigen::Matrix3d::Identity().eval();
    // p' = R (p - centroid) + centroid + t.
    const geometry::RigidTransform X_delta(R, centroid + t - R * centroid);
    r.X_KS = X_delta * r.X_KS;
    if (t.norm() + angle * max_arm < options.tolerance_mm) {
      const Correspondences last = Match(surface, p_SQ, r.X_KS, face_used, options.max_distance_mm);
      r.points_used = last.d_mm.size();
      r.rms_mm = last.rms_mm;
      r.converged = true;
      return r;
    }
  }
  r.iterations = options.max_iterations;
  std::ostringstream m;
  m << cloud_name << ": ICP did not converge in " << options.max_iterations
    << " iterations (tolerance " << options.tolerance_mm << " mm)";
  r.message = m.str();
  return r;
}

}  // namespace atc::eval::registration
