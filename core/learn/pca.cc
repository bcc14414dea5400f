#include "core/learn/pca.h"

#include <Eigen/Dense>
#include <algorithm>
#include <functional>

namespace astroconv {

std::vector<double> ExplainedVarianceRatios(const std::vector<double>& rows, int dimension) {
  const Eigen::Index d = dimension;
  const Eigen::Index n = d > 0 ? static_cast<Eigen::Index>(rows.size()) / d : 0;
  if (n < 2) return {};
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> x(
      rows.data(), n, d);
  const Eigen::MatrixXd centred = x.rowwise() - x.colwise().mean();
  const Eigen::MatrixXd cov = (centred.transpose() * centred) / static_cast<double>(n - 1);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(cov, Eigen::EigenvaluesOnly);
  std::vector<double> values(solver.eigenvalues().data(), solver.eigenvalues().data() + d);
  for (double& v : values) v = std::max(v, 0.0);
  std::sort(values.begin(), values.end(), std::greater<>());
  double total = 0.0;
  for (double v : values) total += v;
  if (total > 0) {
    for (double& v : values) v /= total;
  }
  return values;
}

}  // namespace astroconv
