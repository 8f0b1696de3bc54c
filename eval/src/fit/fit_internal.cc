#include "fit/fit_internal.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <ceres/sphere_manifold.h>

#include "atc/common/error.h"

namespace atc::eval::internal {

void CheckCloud(const Eigen::Ref<const Eigen::Matrix3Xd>& points_mm, Eigen::Index min_points,
                std::string_view what) {
  ATC_THROW_UNLESS(points_mm.cols() >= min_points, what << ": needs at least " << min_points
                                                        << " points, got " << points_mm.cols());
  for (Eigen::Index i = 0; i < points_mm.cols(); ++i) {
    ATC_THROW_UNLESS(points_mm.col(i).allFinite(),
                     what << ": point " << i << " has a non-finite coordinate");
  }
}

CentredCloud Centre(const Eigen::Ref<const Eigen::Matrix3Xd>& points_mm) {
  CentredCloud out;
  const double n = static_cast<double>(points_mm.cols());
  Eigen::Vector3d mean = points_mm.rowwise().sum() / n;
  // Second pass: the mean of the residuals corrects the rounding of the
  // first sum (which grows with the offset from the origin).
  mean += (points_mm.colwise() - mean).rowwise().sum() / n;
  out.centroid = mean;
  out.q = points_mm.colwise() - mean;
  const Eigen::Matrix3d cov = out.q * out.q.transpose() / n;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  out.eigenvalues = eig.eigenvalues().cwiseMax(0.0);
  out.eigenvectors = eig.eigenvectors();
  return out;
}

bool OrientNormal(Eigen::Vector3d* normal, const Eigen::Vector3d* hint) {
  bool flip = false;
  if (hint != nullptr) {
    flip = normal->dot(*hint) < 0;
  } else {
    Eigen::Index k = 0;
    normal->cwiseAbs().maxCoeff(&k);
    flip = (*normal)(k) < 0;
  }
  if (flip) *normal = -*normal;
  return flip;
}

ceres::Solver::Options MakeSolverOptions(const FitSolverOptions& options) {
  ceres::Solver::Options o;
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = options.max_iterations;
  o.function_tolerance = options.function_tolerance;
  o.gradient_tolerance = options.gradient_tolerance;
  o.parameter_tolerance = options.parameter_tolerance;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  return o;
}

namespace {

// The rounding level of the gradient at the problem's current parameters,
// max_j sum_i |J_ij r_i|, and the gradient's largest entry (both in the
// tangent space). False if the problem cannot be evaluated there.
bool GradientAndRounding(ceres::Problem* problem, double* gradient_max, double* rounding) {
  double cost = 0;
  std::vector<double> residuals, gradient;
  ceres::CRSMatrix jacobian;
  if (!problem->Evaluate(ceres::Problem::EvaluateOptions(), &cost, &residuals, &gradient,
                         &jacobian)) {
    return false;
  }
  std::vector<double> column_sum(static_cast<std::size_t>(jacobian.num_cols), 0.0);
  for (int row = 0; row < jacobian.num_rows; ++row) {
    const double r = std::abs(residuals[static_cast<std::size_t>(row)]);
    for (int k = jacobian.rows[row]; k < jacobian.rows[row + 1]; ++k) {
      column_sum[static_cast<std::size_t>(jacobian.cols[k])] += std::abs(jacobian.values[k]) * r;
    }
  }
  *rounding = 0;
  for (const double s : column_sum) *rounding = std::max(*rounding, s);
  *gradient_max = 0;
  for (const double g : gradient) *gradient_max = std::max(*gradient_max, std::abs(g));
  return true;
}

}  // namespace

ceres::Solver::Options MakeSolverOptionsFor(const FitSolverOptions& options,
                                            ceres::Problem* problem) {
  ceres::Solver::Options o = MakeSolverOptions(options);
  double gradient_max = 0, rounding = 0;
  if (!GradientAndRounding(problem, &gradient_max, &rounding)) {
    return o;  // The solve reports the failing evaluation itself.
  }
  constexpr double kUlps = 64.0;
  o.gradient_tolerance =
      std::max(o.gradient_tolerance, kUlps * std::numeric_limits<double>::epsilon() * rounding);
  return o;
}

FitSummary ToFitSummary(const ceres::Solver::Summary& summary, ceres::Problem* problem) {
  FitSummary out = ToFitSummary(summary);
  // Ceres gives up after consecutive invalid steps, "typically the case when
  // the problem is at the solution with numerical issues" (its documentation):
  // the predicted decrease of every step is rounding. Seen with plane fits
  // started at the closed-form optimum whose computed gradient was 168 ulps of
  // the rounding level, above the 64 of the gradient tolerance. Such a fit is
  // converged when no step was lost (final cost <= initial) and the gradient
  // is within 1024 ulps of the rounding level; anything else stays a failure.
  constexpr double kStationaryUlps = 1024.0;
  double gradient_max = 0, rounding = 0;
  if (out.termination == FitTermination::kFailure && summary.final_cost <= summary.initial_cost &&
      summary.message.find("invalid steps") != std::string::npos &&
      GradientAndRounding(problem, &gradient_max, &rounding) &&
      gradient_max <= kStationaryUlps * std::numeric_limits<double>::epsilon() * rounding) {
    out.termination = FitTermination::kConverged;
    out.message += " (at the solution to rounding: converged)";
  }
  return out;
}

ceres::LossFunction* MakeLoss(const FitSolverOptions& options) {
  const double a = options.loss_scale_mm;
  switch (options.loss) {
    case RobustLoss::kNone:
      return nullptr;
    case RobustLoss::kHuber:
      return new ceres::HuberLoss(a);
    case RobustLoss::kSoftLOne:
      return new ceres::SoftLOneLoss(a);
    case RobustLoss::kCauchy:
      return new ceres::CauchyLoss(a);
  }
  return nullptr;
}

FitSummary ToFitSummary(const ceres::Solver::Summary& summary) {
  FitSummary out;
  switch (summary.termination_type) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS:
      out.termination = FitTermination::kConverged;
      break;
    case ceres::NO_CONVERGENCE:
      out.termination = FitTermination::kNoConvergence;
      break;
    default:
      out.termination = FitTermination::kFailure;
      break;
  }
  out.message = summary.message;
  out.iterations = static_cast<int>(summary.iterations.size());
  // iterations[0] is the evaluation at the start, not a step.
  if (out.iterations > 0) --out.iterations;
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  return out;
}

ceres::Covariance::Options MakeCovarianceOptions() {
  ceres::Covariance::Options o;
  o.algorithm_type = ceres::DENSE_SVD;
  o.min_reciprocal_condition_number = 1e-14;
  o.null_space_rank = 0;
  o.apply_loss_function = true;
  o.num_threads = 1;
  return o;
}

namespace {

// r = S (x - x0) over the concatenated parameter blocks.
class SquareRootResidual final : public ceres::CostFunction {
 public:
  SquareRootResidual(Eigen::MatrixXd s, Eigen::VectorXd x0, std::vector<int> sizes)
      : s_(std::move(s)), x0_(std::move(x0)), sizes_(std::move(sizes)) {
    set_num_residuals(static_cast<int>(s_.rows()));
    for (int size : sizes_) mutable_parameter_block_sizes()->push_back(size);
  }

  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    Eigen::VectorXd v(x0_.size());
    int offset = 0;
    for (std::size_t b = 0; b < sizes_.size(); ++b) {
      for (int k = 0; k < sizes_[b]; ++k) v(offset + k) = x[b][k];
      offset += sizes_[b];
    }
    Eigen::Map<Eigen::VectorXd>(residuals, s_.rows()) = s_ * (v - x0_);
    if (jacobians == nullptr) return true;
    offset = 0;
    for (std::size_t b = 0; b < sizes_.size(); ++b) {
      if (jacobians[b] != nullptr) {
        for (int r = 0; r < s_.rows(); ++r) {
          for (int k = 0; k < sizes_[b]; ++k) jacobians[b][r * sizes_[b] + k] = s_(r, offset + k);
        }
      }
      offset += sizes_[b];
    }
    return true;
  }

 private:
  const Eigen::MatrixXd s_;
  const Eigen::VectorXd x0_;
  const std::vector<int> sizes_;
};

}  // namespace

bool CeresCovariance(ceres::Problem* problem, const std::vector<CovarianceBlock>& blocks,
                     Eigen::MatrixXd* covariance) {
  std::vector<std::pair<const double*, const double*>> pairs;
  for (std::size_t a = 0; a < blocks.size(); ++a) {
    for (std::size_t b = a; b < blocks.size(); ++b) {
      pairs.emplace_back(blocks[a].values, blocks[b].values);
    }
  }
  ceres::Covariance cov(MakeCovarianceOptions());
  if (!cov.Compute(pairs, problem)) return false;
  int m = 0;
  for (const auto& b : blocks) m += b.size;
  covariance->setZero(m, m);
  int oa = 0;
  for (std::size_t a = 0; a < blocks.size(); ++a) {
    int ob = oa;
    for (std::size_t b = a; b < blocks.size(); ++b) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> block(blocks[a].size,
                                                                                   blocks[b].size);
      if (!cov.GetCovarianceBlock(blocks[a].values, blocks[b].values, block.data())) return false;
      covariance->block(oa, ob, blocks[a].size, blocks[b].size) = block;
      covariance->block(ob, oa, blocks[b].size, blocks[a].size) = block.transpose();
      ob += blocks[b].size;
    }
    oa += blocks[a].size;
  }
  return true;
}

bool CeresCovarianceFromNormalMatrix(const Eigen::MatrixXd& jtj,
                                     const std::vector<CovarianceBlock>& blocks,
                                     Eigen::MatrixXd* covariance) {
  // Symmetric square root: S = Lambda^(1/2) V^T, so S^T S = V Lambda V^T.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(jtj);
  const Eigen::MatrixXd s =
      eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal() * eig.eigenvectors().transpose();
  // Copies of the parameters, so the caller's problem is untouched.
  std::vector<Eigen::VectorXd> copies;
  std::vector<int> sizes;
  Eigen::VectorXd x0(jtj.rows());
  int offset = 0;
  for (const auto& b : blocks) {
    copies.emplace_back(Eigen::Map<const Eigen::VectorXd>(b.values, b.size));
    sizes.push_back(b.size);
    x0.segment(offset, b.size) = copies.back();
    offset += b.size;
  }
  ceres::Problem problem;
  std::vector<double*> pointers;
  for (auto& c : copies) pointers.push_back(c.data());
  problem.AddResidualBlock(new SquareRootResidual(s, x0, sizes), nullptr, pointers);
  std::vector<CovarianceBlock> local = blocks;
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    local[b].values = pointers[b];
    if (blocks[b].unit_sphere) problem.SetManifold(pointers[b], new ceres::SphereManifold<3>());
  }
  return CeresCovariance(&problem, local, covariance);
}

}  // namespace atc::eval::internal
