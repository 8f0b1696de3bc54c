#pragma once
// Internal helpers shared by the fits: input checks, centring, and the
// translation between FitSolverOptions / FitSummary and Ceres.

#include <memory>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <ceres/ceres.h>

#include "atc/eval/fit/fit_common.h"

namespace atc::eval::internal {

/// Throws atc::Error "<what>: ..." unless there are at least `min_points`
/// columns and every coordinate is finite (the message names the first bad
/// point's index).
void CheckCloud(const Eigen::Ref<const Eigen::Matrix3Xd>& points_mm, Eigen::Index min_points,
                std::string_view what);

/// The cloud shifted to its centroid, with the centred covariance (divisor n)
/// and its eigen decomposition (ascending eigenvalues).
struct CentredCloud {
  Eigen::Vector3d centroid{Eigen::Vector3d::Zero()};
  Eigen::Matrix3Xd q{};  // p_i - centroid.
  Eigen::Vector3d eigenvalues{Eigen::Vector3d::Zero()};
  Eigen::Matrix3d eigenvectors{Eigen::Matrix3d::Identity()};  // Columns.
};

/// Centres the cloud (two-pass mean, so that a 1000 mm offset costs no
/// digits) and decomposes its covariance. Call CheckCloud first.
CentredCloud Centre(const Eigen::Ref<const Eigen::Matrix3Xd>& points_mm);

/// Relative spread below which a principal direction counts as absent:
/// sqrt(lambda) <= kDegenerateRatio * sqrt(lambda_max). Eigenvalues of the
/// covariance carry an absolute rounding error of about eps * lambda_max,
/// so exactly collinear points show sqrt(lambda) ~ 1e-8 sqrt(lambda_max);
/// 1e-6 (a 24 nm thickness over a 24 mm floor) is safely above that.
inline constexpr double kDegenerateRatio = 1e-6;

/// Orients a unit normal: along the hint when given, otherwise with its
/// largest-magnitude component positive. Returns true when it was flipped.
bool OrientNormal(Eigen::Vector3d* normal, const Eigen::Vector3d* hint);

ceres::Solver::Options MakeSolverOptions(const FitSolverOptions& options);

/// Solver options for `problem` at its current parameters: MakeSolverOptions,
/// with the gradient tolerance raised to the rounding level of the gradient
/// itself (a few ulps of sum_i |J_ij r_i|). Below that level the computed
/// gradient is noise: a start at the optimum (the closed-form plane, which
/// FitPlane uses) would otherwise make only steps whose predicted decrease is
/// rounding, which Ceres counts as invalid until it gives up with FAILURE on a
/// fit that is already exact (clouds with large residuals, e.g. wall points).
ceres::Solver::Options MakeSolverOptionsFor(const FitSolverOptions& options,
                                            ceres::Problem* problem);

/// A new loss function (owned by the caller / the Problem), or nullptr for L2.
ceres::LossFunction* MakeLoss(const FitSolverOptions& options);

FitSummary ToFitSummary(const ceres::Solver::Summary& summary);
/// As above, and a FAILURE after consecutive invalid steps at a point where
/// the gradient of `problem` (at its final parameters) is rounding counts as
/// converged (see fit_internal.cc).
FitSummary ToFitSummary(const ceres::Solver::Summary& summary, ceres::Problem* problem);

/// Covariance options used by every fit: DENSE_SVD (the problems have 3-4
/// parameters), failing rather than guessing on rank deficiency.
ceres::Covariance::Options MakeCovarianceOptions();

/// One parameter block of a covariance request.
struct CovarianceBlock {
  double* values;  // Current values (read only here).
  int size;
  bool unit_sphere;  // Carries ceres::SphereManifold<3> (size 3).
};

/// Ceres' covariance of `blocks` in `problem`, assembled into one ambient
/// matrix (unit residual variance). Returns false when Ceres rejects the
/// Jacobian as rank deficient.
bool CeresCovariance(ceres::Problem* problem, const std::vector<CovarianceBlock>& blocks,
                     Eigen::MatrixXd* covariance);

/// The same covariance from the normal matrix J^T J of the L2 problem
/// (ambient, blocks concatenated): Ceres' Covariance is given a problem
/// whose only residual block is r = S (x - x0) with S^T S = J^T J, so its
/// tangent-space inverse, rank test and manifold lifting are exactly those
/// of the full problem, without the n-row Jacobian (at n = 3500 that is
/// ~1 ms of DENSE_SVD work). A covariance depends on the Jacobian only
/// through J^T J.
bool CeresCovarianceFromNormalMatrix(const Eigen::MatrixXd& jtj,
                                     const std::vector<CovarianceBlock>& blocks,
                                     Eigen::MatrixXd* covariance);

}  // namespace atc::eval::internal
