#include "atc/eval/fit/plane_fit.h"

#include <cmath>
#include <memory>

#include <ceres/manifold.h>
#include <ceres/sphere_manifold.h>

#include "atc/common/error.h"

#include "fit/fit_internal.h"

namespace atc::eval {
namespace {

// Residuals r_i = n.q_i - d of points [begin, begin + count) of the centred
// cloud, analytic Jacobians (n is kept on the unit sphere by the manifold).
// The L2 fit uses one block of all points (one virtual call per iteration);
// a robust loss needs one block per point, because Ceres applies the loss
// to a block's squared norm.
class PlaneResiduals final : public ceres::CostFunction {
 public:
  PlaneResiduals(const Eigen::Matrix3Xd& q, Eigen::Index begin, int count) : q_(q), begin_(begin) {
    set_num_residuals(count);
    mutable_parameter_block_sizes()->push_back(3);
    mutable_parameter_block_sizes()->push_back(1);
  }

  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> n(x[0]);
    const double d = x[1][0];
    const int m = num_residuals();
    for (int i = 0; i < m; ++i) {
      const auto p = q_.col(begin_ + i);
      residuals[i] = n.dot(p) - d;
      if (jacobians != nullptr) {
        if (jacobians[0] != nullptr) {
          jacobians[0][3 * i + 0] = p(0);
          jacobians[0][3 * i + 1] = p(1);
          jacobians[0][3 * i + 2] = p(2);
        }
        if (jacobians[1] != nullptr) jacobians[1][i] = -1.0;
      }
    }
    return true;
  }

 private:
  const Eigen::Matrix3Xd& q_;
  const Eigen::Index begin_;
};

void CheckNotCollinear(const internal::CentredCloud& cc, const char* what) {
  const double spread = std::sqrt(cc.eigenvalues(2));
  ATC_THROW_UNLESS(spread > 0, what << ": all points coincide");
  ATC_THROW_UNLESS(std::sqrt(cc.eigenvalues(1)) > internal::kDegenerateRatio * spread,
                   what << ": the points are collinear, the plane is undefined");
}

}  // namespace

void PlaneFitOptions::Validate() const {
  solver.Validate();
  if (outward_hint) {
    ATC_THROW_UNLESS(outward_hint->allFinite() && outward_hint->norm() > 0,
                     "PlaneFitOptions.outward_hint must be finite and non-zero");
  }
  if (initial_guess) {
    ATC_THROW_UNLESS(initial_guess->normal.allFinite() && initial_guess->normal.norm() > 0 &&
                         std::isfinite(initial_guess->offset_mm),
                     "PlaneFitOptions.initial_guess must have a finite, non-zero normal and "
                     "a finite offset");
  }
}

Plane FitPlaneClosedForm(const Eigen::Ref<const Eigen::Matrix3Xd>& points_mm) {
  internal::CheckCloud(points_mm, 3, "plane fit");
  const internal::CentredCloud cc = internal::Centre(points_mm);
  CheckNotCollinear(cc, "plane fit");
  Plane plane;
  plane.normal = cc.eigenvectors.col(0).normalized();
  internal::OrientNormal(&plane.normal, nullptr);
  plane.offset_mm = plane.normal.dot(cc.centroid);
  return plane;
}

PlaneFitResult FitPlane(const Eigen::Ref<const Eigen::Matrix3Xd>& points_mm,
                        const PlaneFitOptions& options) {
  options.Validate();
  internal::CheckCloud(points_mm, 3, "plane fit");
  const internal::CentredCloud cc = internal::Centre(points_mm);
  CheckNotCollinear(cc, "plane fit");
  const Eigen::Matrix3Xd& q = cc.q;
  const Eigen::Index n_pts = q.cols();

  // Parameters in the centred frame: normal n and offset d at the centroid.
  Eigen::Vector3d n;
  double d = 0;
  if (options.initial_guess) {
    n = options.initial_guess->normal.normalized();
    d = options.initial_guess->offset_mm - n.dot(cc.centroid);
  } else {
    n = cc.eigenvectors.col(0).normalized();
  }

  ceres::Problem::Options problem_options;
  problem_options.enable_fast_removal = false;
  ceres::Problem problem(problem_options);
  if (options.solver.loss == RobustLoss::kNone) {
    problem.AddResidualBlock(new PlaneResiduals(q, 0, static_cast<int>(n_pts)), nullptr, n.data(),
                             &d);
  } else {
    for (Eigen::Index i = 0; i < n_pts; ++i) {
      problem.AddResidualBlock(new PlaneResiduals(q, i, 1), internal::MakeLoss(options.solver),
                               n.data(), &d);
    }
  }
  problem.SetManifold(n.data(), new ceres::SphereManifold<3>());
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(internal::MakeSolverOptionsFor(options.solver, &problem), &problem, &ceres_summary);

  PlaneFitResult out;
  out.summary = internal::ToFitSummary(ceres_summary, &problem);
  n.normalize();  // Already unit to rounding; exact for the statistics.
  const Eigen::Vector3d* hint = options.outward_hint ? &*options.outward_hint : nullptr;
  // Flipping (n, d) together leaves the covariance unchanged.
  Eigen::Vector3d n_out = n;
  const double flip = internal::OrientNormal(&n_out, hint) ? -1.0 : 1.0;
  const double d_out = flip * d;

  out.centroid_mm = cc.centroid;
  out.plane.normal = n_out;
  out.plane.offset_mm = d_out + n_out.dot(cc.centroid);
  out.deviations_mm.resize(static_cast<std::size_t>(n_pts));
  double ssr = 0;
  for (Eigen::Index i = 0; i < n_pts; ++i) {
    const double r = n_out.dot(q.col(i)) - d_out;  // Centred: no cancellation.
    out.deviations_mm[static_cast<std::size_t>(i)] = r;
    ssr += r * r;
  }
  out.stats = ComputeDeviationStats(out.deviations_mm);
  constexpr int kParameters = 3;  // Two for the direction, one for the offset.
  if (n_pts > kParameters) out.sigma_hat_mm = std::sqrt(ssr / static_cast<double>(n_pts - 3));

  if (options.solver.compute_covariance && n_pts > kParameters && out.summary.IsUsable()) {
    const std::vector<internal::CovarianceBlock> blocks = {{n.data(), 3, true}, {&d, 1, false}};
    Eigen::MatrixXd c_centred;
    bool ok = false;
    if (options.solver.loss != RobustLoss::kNone || options.solver.covariance_from_full_jacobian) {
      ok = internal::CeresCovariance(&problem, blocks, &c_centred);
    } else {
      // Rows of J are (q_i, -1) whatever n is.
      Eigen::MatrixXd jtj(4, 4);
      jtj.topLeftCorner<3, 3>() = q * q.transpose();
      jtj.topRightCorner<3, 1>() = -q.rowwise().sum();
      jtj.bottomLeftCorner<1, 3>() = jtj.topRightCorner<3, 1>().transpose();
      jtj(3, 3) = static_cast<double>(n_pts);
      ok = internal::CeresCovarianceFromNormalMatrix(jtj, blocks, &c_centred);
    }
    if (ok) {
      // Centred parameters (n, d) -> input-frame (n, offset = d + n.centroid).
      const Eigen::Matrix4d c_local = c_centred * (out.sigma_hat_mm * out.sigma_hat_mm);
      Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
      T.block<1, 3>(3, 0) = cc.centroid.transpose();
      out.covariance = T * c_local * T.transpose();
      out.normal_sigma = out.covariance.diagonal().head<3>().cwiseMax(0).cwiseSqrt();
      out.offset_sigma_mm = std::sqrt(std::max(0.0, out.covariance(3, 3)));
      out.offset_at_centroid_sigma_mm = std::sqrt(std::max(0.0, c_local(3, 3)));
      out.tilt_sigma_rad = std::sqrt(std::max(0.0, c_local.topLeftCorner<3, 3>().trace()));
    } else {
      out.summary.message += "; covariance not computed (rank-deficient Jacobian)";
    }
  }

  if (options.solver.compute_min_zone) {
    out.min_zone = ComputePlaneMinZone(points_mm, n_out);
    // The zone is searched from the LS plane, so it can only be thinner.
    ATC_DEMAND(out.min_zone->pv_mm <= out.stats.pv * (1 + 1e-12) + 1e-12);
  }
  return out;
}

}  // namespace atc::eval
