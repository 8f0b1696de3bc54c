#include "atc/eval/fit/sphere_fit.h"

#include <cmath>
#include <limits>
#include <optional>

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include "atc/common/error.h"

#include "fit/fit_internal.h"

namespace atc::eval {
namespace {

// Geometric residuals r_i = |q_i - c| - R of points [begin, begin + count)
// of the centred cloud. Parameter blocks: c, and R unless the radius is
// fixed. One block for all points in the L2 fit, one per point with a loss.
class SphereResiduals final : public ceres::CostFunction {
 public:
  SphereResiduals(const Eigen::Matrix3Xd& q, Eigen::Index begin, int count,
                  std::optional<double> fixed_radius)
      : q_(q), begin_(begin), fixed_radius_(fixed_radius) {
    set_num_residuals(count);
    mutable_parameter_block_sizes()->push_back(3);
    if (!fixed_radius_) mutable_parameter_block_sizes()->push_back(1);
  }

  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> c(x[0]);
    const double radius = fixed_radius_ ? *fixed_radius_ : x[1][0];
    const int m = num_residuals();
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector3d v = q_.col(begin_ + i) - c;
      const double dist = v.norm();
      residuals[i] = dist - radius;
      if (jacobians == nullptr) continue;
      if (jacobians[0] != nullptr) {
        // d|q - c|/dc = -(q - c)/|q - c|; a point at the centre has no
        // direction, so it contributes no gradient.
        const Eigen::Vector3d u = dist > 0 ? Eigen::Vector3d(v / dist) : Eigen::Vector3d::Zero();
        jacobians[0][3 * i + 0] = -u(0);
        jacobians[0][3 * i + 1] = -u(1);
        jacobians[0][3 * i + 2] = -u(2);
      }
      if (!fixed_radius_ && jacobians[1] != nullptr) jacobians[1][i] = -1.0;
    }
    return true;
  }

 private:
  const Eigen::Matrix3Xd& q_;
  const Eigen::Index begin_;
  const std::optional<double> fixed_radius_;
};

void CheckNotCoplanar(const internal::CentredCloud& cc, const char* what) {
  const double spread = std::sqrt(cc.eigenvalues(2));
  ATC_THROW_UNLESS(spread > 0, what << ": all points coincide");
  ATC_THROW_UNLESS(std::sqrt(cc.eigenvalues(0)) > internal::kDegenerateRatio * spread,
                   what << ": the points are coplanar (or collinear), the sphere is not "
                           "determined");
}

// Kasa fit on centred data: 2 c.q + k = |q|^2, R^2 = k + |c|^2.
Sphere AlgebraicCentred(const Eigen::Matrix3Xd& q) {
  const Eigen::Index n = q.cols();
  Eigen::Matrix4d ata = Eigen::Matrix4d::Zero();
  Eigen::Vector4d atb = Eigen::Vector4d::Zero();
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector4d a(2 * q(0, i), 2 * q(1, i), 2 * q(2, i), 1.0);
    const double b = q.col(i).squaredNorm();
    ata.selfadjointView<Eigen::Lower>().rankUpdate(a);
    atb += a * b;
  }
  const Eigen::Vector4d s = ata.selfadjointView<Eigen::Lower>().ldlt().solve(atb);
  Sphere out;
  out.center_mm = s.head<3>();
  out.radius_mm = std::sqrt(std::max(0.0, s(3) + out.center_mm.squaredNorm()));
  return out;
}

// The normal equations of the sphere's residuals r_i = |q_i - c| - R at
// (c, R): J^T J (its lower triangle) and, when `jtr` is not null, J^T r. Rows
// of J: (-u_i, -1) with u_i = (q_i - c) / |q_i - c|; a point at the centre
// gives no row.
void SphereNormalEquations(const Eigen::Matrix3Xd& q, const Eigen::Vector3d& c, double radius,
                           Eigen::Matrix4d* jtj, Eigen::Vector4d* jtr) {
  jtj->setZero();
  if (jtr != nullptr) jtr->setZero();
  for (Eigen::Index i = 0; i < q.cols(); ++i) {
    const Eigen::Vector3d v = q.col(i) - c;
    const double dist = v.norm();
    if (!(dist > 0)) continue;
    const Eigen::Vector4d j(-v(0) / dist, -v(1) / dist, -v(2) / dist, -1.0);
    jtj->selfadjointView<Eigen::Lower>().rankUpdate(j);
    if (jtr != nullptr) *jtr += j * (dist - radius);
  }
}

// Gauss-Newton steps from a converged solution, accepted while they shrink.
// Ceres accepts steps by their cost reduction, which rounding hides once the
// parameters are within about sigma * sqrt(3 eps) (3e-9 mm at sigma = 0.15
// mm) of the minimum; Gauss-Newton steps use the gradient instead and close
// that gap to rounding of the gradient (about 1e-13 mm).
void PolishGaussNewton(const Eigen::Matrix3Xd& q, bool fix_radius, Eigen::Vector3d* c,
                       double* radius) {
  double previous = std::numeric_limits<double>::infinity();
  for (int step = 0; step < 4; ++step) {
    Eigen::Matrix4d jtj;
    Eigen::Vector4d jtr;
    SphereNormalEquations(q, *c, *radius, &jtj, &jtr);
    Eigen::Vector4d delta = Eigen::Vector4d::Zero();
    if (fix_radius) {
      delta.head<3>() =
          -jtj.topLeftCorner<3, 3>().selfadjointView<Eigen::Lower>().ldlt().solve(jtr.head<3>());
    } else {
      delta = -jtj.selfadjointView<Eigen::Lower>().ldlt().solve(jtr);
    }
    const double size = delta.norm();
    // Only a small, contracting correction: anything else means the
    // converged point is not in the quadratic basin, and Ceres' answer stays.
    if (!(size < 1e-6 * (1 + *radius)) || !(size < previous)) break;
    *c += delta.head<3>();
    if (!fix_radius) *radius += delta(3);
    previous = size;
    if (size < 1e-15 * (1 + *radius)) break;
  }
}

// The covariance of the centre (and the radius unless fixed), scaled by the
// residual variance: from Ceres for robust losses (or when asked), else from
// the closed-form normal matrix of the sphere's residuals. `c` and `radius`
// are the problem's parameter blocks.
void AddCovariance(ceres::Problem* problem, const Eigen::Matrix3Xd& q, bool radius_fixed,
                   const FitSolverOptions& solver, Eigen::Vector3d* c, double* radius,
                   SphereFitResult* out) {
  const int n_params = radius_fixed ? 3 : 4;
  std::vector<internal::CovarianceBlock> blocks = {{c->data(), 3, false}};
  if (!radius_fixed) blocks.push_back({radius, 1, false});
  Eigen::MatrixXd cov;
  bool ok = false;
  if (solver.loss != RobustLoss::kNone || solver.covariance_from_full_jacobian) {
    ok = internal::CeresCovariance(problem, blocks, &cov);
  } else {
    Eigen::Matrix4d jtj;
    SphereNormalEquations(q, *c, *radius, &jtj, nullptr);
    const Eigen::Matrix4d full = jtj.selfadjointView<Eigen::Lower>();
    ok = internal::CeresCovarianceFromNormalMatrix(full.topLeftCorner(n_params, n_params), blocks,
                                                   &cov);
  }
  if (ok) {
    out->covariance.setZero();
    out->covariance.topLeftCorner(n_params, n_params) =
        cov * (out->sigma_hat_mm * out->sigma_hat_mm);
    out->center_sigma_mm = out->covariance.diagonal().head<3>().cwiseMax(0).cwiseSqrt();
    out->radius_sigma_mm = std::sqrt(std::max(0.0, out->covariance(3, 3)));
  } else {
    out->summary.message += "; covariance not computed (rank-deficient Jacobian)";
  }
}

SphereFitResult FitSphereImpl(const Eigen::Ref<const Eigen::Matrix3Xd>& points_mm,
                              std::optional<double> fixed_radius, const SphereFitOptions& options) {
  options.Validate();
  const char* what = fixed_radius ? "sphere fit (given radius)" : "sphere fit (free radius)";
  if (fixed_radius) {
    ATC_THROW_UNLESS(std::isfinite(*fixed_radius) && *fixed_radius > 0,
                     what << ": radius " << *fixed_radius << " mm must be finite and > 0");
  }
  const int n_params = fixed_radius ? 3 : 4;
  internal::CheckCloud(points_mm, n_params, what);
  const internal::CentredCloud cc = internal::Centre(points_mm);
  CheckNotCoplanar(cc, what);
  const Eigen::Matrix3Xd& q = cc.q;
  const Eigen::Index n_pts = q.cols();

  Eigen::Vector3d c;
  double radius = fixed_radius.value_or(0.0);
  {
    const bool need_algebraic =
        !options.initial_center_mm || (!fixed_radius && !options.initial_radius_mm);
    const Sphere alg = need_algebraic ? AlgebraicCentred(q) : Sphere{};
    c = options.initial_center_mm ? Eigen::Vector3d(*options.initial_center_mm - cc.centroid)
                                  : alg.center_mm;
    if (!fixed_radius) radius = options.initial_radius_mm.value_or(alg.radius_mm);
  }

  ceres::Problem problem;
  const auto add_block = [&](Eigen::Index begin, int count, ceres::LossFunction* loss) {
    auto* cost = new SphereResiduals(q, begin, count, fixed_radius);
    if (fixed_radius) {
      problem.AddResidualBlock(cost, loss, c.data());
    } else {
      problem.AddResidualBlock(cost, loss, c.data(), &radius);
    }
  };
  if (options.solver.loss == RobustLoss::kNone) {
    add_block(0, static_cast<int>(n_pts), nullptr);
  } else {
    for (Eigen::Index i = 0; i < n_pts; ++i) add_block(i, 1, internal::MakeLoss(options.solver));
  }
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(internal::MakeSolverOptionsFor(options.solver, &problem), &problem, &ceres_summary);

  SphereFitResult out;
  out.summary = internal::ToFitSummary(ceres_summary, &problem);
  if (out.summary.IsUsable() && options.solver.loss == RobustLoss::kNone) {
    PolishGaussNewton(q, fixed_radius.has_value(), &c, &radius);
  }
  out.radius_fixed = fixed_radius.has_value();
  out.sphere.center_mm = c + cc.centroid;
  out.sphere.radius_mm = radius;
  if (!fixed_radius && radius <= 0 && out.summary.IsUsable()) {
    out.summary.termination = FitTermination::kFailure;
    out.summary.message += "; the fitted radius is not positive";
  }
  out.deviations_mm.resize(static_cast<std::size_t>(n_pts));
  double ssr = 0;
  for (Eigen::Index i = 0; i < n_pts; ++i) {
    const double r = (q.col(i) - c).norm() - radius;
    out.deviations_mm[static_cast<std::size_t>(i)] = r;
    ssr += r * r;
  }
  out.stats = ComputeDeviationStats(out.deviations_mm);
  if (n_pts > n_params) {
    out.sigma_hat_mm = std::sqrt(ssr / static_cast<double>(n_pts - n_params));
  }

  if (options.solver.compute_covariance && n_pts > n_params && out.summary.IsUsable()) {
    AddCovariance(&problem, q, fixed_radius.has_value(), options.solver, &c, &radius, &out);
  }

  if (options.solver.compute_min_zone) {
    out.min_zone = ComputeSphereMinZone(points_mm, out.sphere.center_mm);
    ATC_DEMAND(out.min_zone->pv_mm <= out.stats.pv * (1 + 1e-12) + 1e-12);
  }
  return out;
}

}  // namespace

void SphereFitOptions::Validate() const {
  solver.Validate();
  if (initial_center_mm) {
    ATC_THROW_UNLESS(initial_center_mm->allFinite(),
                     "SphereFitOptions.initial_center_mm must be finite");
  }
  if (initial_radius_mm) {
    ATC_THROW_UNLESS(std::isfinite(*initial_radius_mm) && *initial_radius_mm > 0,
                     "SphereFitOptions.initial_radius_mm = " << *initial_radius_mm
                                                             << ": must be finite and > 0");
  }
}

SphereFitResult FitSphereGivenRadius(const Eigen::Ref<const Eigen::Matrix3Xd>& points_mm,
                                     double radius_mm, const SphereFitOptions& options) {
  return FitSphereImpl(points_mm, radius_mm, options);
}

SphereFitResult FitSphereFreeRadius(const Eigen::Ref<const Eigen::Matrix3Xd>& points_mm,
                                    const SphereFitOptions& options) {
  return FitSphereImpl(points_mm, std::nullopt, options);
}

Sphere FitSphereAlgebraic(const Eigen::Ref<const Eigen::Matrix3Xd>& points_mm) {
  internal::CheckCloud(points_mm, 4, "algebraic sphere fit");
  const internal::CentredCloud cc = internal::Centre(points_mm);
  CheckNotCoplanar(cc, "algebraic sphere fit");
  Sphere s = AlgebraicCentred(cc.q);
  s.center_mm += cc.centroid;
  return s;
}

Sphere FitSphereGaussNewton(const Eigen::Ref<const Eigen::Matrix3Xd>& points_mm,
                            const Sphere& start, bool fix_radius, int max_iterations) {
  const char* what = "Gauss-Newton sphere fit";
  internal::CheckCloud(points_mm, fix_radius ? 3 : 4, what);
  ATC_THROW_UNLESS(
      start.center_mm.allFinite() && std::isfinite(start.radius_mm) && start.radius_mm > 0,
      what << ": the start must be finite with a positive radius");
  const internal::CentredCloud cc = internal::Centre(points_mm);
  CheckNotCoplanar(cc, what);
  const Eigen::Matrix3Xd& q = cc.q;
  const Eigen::Index n = q.cols();
  const int p = fix_radius ? 3 : 4;

  Eigen::Vector3d c = start.center_mm - cc.centroid;
  double radius = start.radius_mm;
  Eigen::MatrixXd J(n, p);
  Eigen::VectorXd r(n);
  const auto evaluate = [&](const Eigen::Vector3d& cc_, double rad, bool with_jacobian) {
    double cost = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector3d v = q.col(i) - cc_;
      const double dist = v.norm();
      r(i) = dist - rad;
      cost += r(i) * r(i);
      if (with_jacobian) {
        const Eigen::Vector3d u = dist > 0 ? Eigen::Vector3d(v / dist) : Eigen::Vector3d::Zero();
        J.row(i).head<3>() = -u.transpose();
        if (!fix_radius) J(i, 3) = -1;
      }
    }
    return cost;
  };
  double cost = evaluate(c, radius, true);
  double previous_small = std::numeric_limits<double>::infinity();
  for (int iter = 0; iter < max_iterations; ++iter) {
    // Householder QR of J: the Gauss-Newton step without squaring the
    // condition number.
    const Eigen::VectorXd step = J.colPivHouseholderQr().solve(-r);
    double t = 1;
    bool accepted = false;
    Eigen::Vector3d c_try;
    double r_try = radius;
    const double step_norm = step.norm();
    if (step_norm < 1e-6 * (1 + radius)) {
      // Near the minimum the cost change is below its rounding (see
      // PolishGaussNewton): take full steps while they contract.
      if (!(step_norm < previous_small)) break;
      previous_small = step_norm;
      c_try = c + step.head<3>();
      if (!fix_radius) r_try = radius + step(3);
      accepted = true;
    } else {
      for (int halving = 0; halving < 40; ++halving, t *= 0.5) {
        c_try = c + t * step.head<3>();
        if (!fix_radius) r_try = radius + t * step(3);
        const double cost_try = evaluate(c_try, r_try, false);
        if (cost_try <= cost) {
          accepted = true;
          break;
        }
      }
    }
    if (!accepted) break;  // Even tiny steps do not reduce the cost: converged.
    const double moved = t * step_norm;
    c = c_try;
    radius = r_try;
    cost = evaluate(c, radius, true);
    if (moved < 1e-15 * (1 + radius)) break;
  }
  return Sphere{c + cc.centroid, radius};
}

}  // namespace atc::eval
