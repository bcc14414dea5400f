#include "core/learn/rbf_ridge.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"

namespace astroconv {

absl::StatusOr<RbfSvm> FitRbfRidge(const std::vector<double>& centres,
                                   const std::vector<double>& rows,
                                   const std::vector<double>& targets, int dimension,
                                   const RbfRidgeParams& p) {
  if (dimension < 1) return absl::InvalidArgumentError("a dimension >= 1 is needed");
  const size_t d = static_cast<size_t>(dimension);
  const size_t m = centres.size() / d, n = targets.size();
  if (m == 0 || n == 0) return absl::InvalidArgumentError("a ridge fit needs centres and rows");
  if (centres.size() != m * d || rows.size() != n * d)
    return absl::InvalidArgumentError("the centres or rows do not match the dimension");
  if (!(p.gamma > 0.0) || !std::isfinite(p.gamma) || !(p.lambda >= 0.0) ||
      !std::isfinite(p.lambda)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("bad ridge parameters: gamma %g, lambda %g", p.gamma, p.lambda));
  }
  for (double v : centres)
    if (!std::isfinite(v)) return absl::InvalidArgumentError("a centre is not finite");
  for (double v : rows)
    if (!std::isfinite(v)) return absl::InvalidArgumentError("a row is not finite");
  for (double v : targets)
    if (!std::isfinite(v)) return absl::InvalidArgumentError("a target is not finite");

  using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const auto mi = static_cast<Eigen::Index>(m), di = static_cast<Eigen::Index>(d);
  const Eigen::Map<const Matrix> c(centres.data(), mi, di);
  const Eigen::VectorXd c2 = c.rowwise().squaredNorm();
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(mi + 1, mi + 1);
  Eigen::VectorXd h = Eigen::VectorXd::Zero(mi + 1);
  constexpr size_t kChunk = 2048;
  Eigen::MatrixXd k;
  for (size_t r0 = 0; r0 < n; r0 += kChunk) {
    const auto b = static_cast<Eigen::Index>(std::min(kChunk, n - r0));
    const Eigen::Map<const Matrix> x(rows.data() + r0 * d, b, di);
    // |x - c|^2 = |x|^2 + |c|^2 - 2 x.c, clamped at 0 against cancellation.
    k.resize(b, mi + 1);
    k.leftCols(mi).noalias() = -2.0 * x * c.transpose();
    const Eigen::VectorXd x2 = x.rowwise().squaredNorm();
    for (Eigen::Index j = 0; j < mi; ++j) {
      for (Eigen::Index i = 0; i < b; ++i)
        k(i, j) = std::exp(-p.gamma * std::max(0.0, k(i, j) + x2(i) + c2(j)));
    }
    k.col(mi).setOnes();
    g.selfadjointView<Eigen::Lower>().rankUpdate(k.transpose());
    h.noalias() += k.transpose() * Eigen::Map<const Eigen::VectorXd>(targets.data() + r0, b);
  }
  g = g.selfadjointView<Eigen::Lower>();
  const double ridge = p.lambda * g.diagonal().head(mi).mean();
  g.diagonal().head(mi).array() += ridge;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(g);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive())
    return absl::FailedPreconditionError("the ridge fit's normal equations are singular");
  const Eigen::VectorXd a = ldlt.solve(h);
  if (!a.allFinite())
    return absl::FailedPreconditionError("the ridge fit's normal equations are singular");
  RbfSvm out;
  out.dimension = dimension;
  out.gamma = p.gamma;
  out.rho = -a(mi);
  out.sv_rows.resize(m);
  out.coef.resize(m);
  for (size_t j = 0; j < m; ++j) {
    out.sv_rows[j] = static_cast<int>(j);
    out.coef[j] = a(static_cast<Eigen::Index>(j));
  }
  return out;
}

}  // namespace astroconv
