#include "utils/test_meshes.h"

#include <sstream>

namespace atc::testing {

::testing::AssertionResult CompareMatrices(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                                           double tol) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    return ::testing::AssertionFailure() << "size mismatch: " << a.rows() << "x" << a.cols()
                                         << " vs " << b.rows() << "x" << b.cols();
  }
  const double err = (a - b).cwiseAbs().maxCoeff();
  if (err <= tol) return ::testing::AssertionSuccess();
  std::ostringstream os;
  os << "max difference " << err << " > " << tol << "\n a = " << a.transpose()
     << "\n b = " << b.transpose();
  return ::testing::AssertionFailure() << os.str();
}

Eigen::Vector3d RandomUnitVector(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d{n(rng), n(rng), n(rng)};
  } while (v.norm() < 1e-6);
  return v.normalized();
}

}  // namespace atc::testing
