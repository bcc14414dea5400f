#include "core/learn/svm_training.h"

#include <libsvm/svm.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "core/base/status_macros.h"

namespace astroconv {
namespace {

struct ModelDeleter {
  void operator()(svm_model* m) const { svm_free_and_destroy_model(&m); }
};
using ModelPtr = std::unique_ptr<svm_model, ModelDeleter>;

void Quiet(const char*) {}

// The rows as libsvm's problem (dense nodes: index 1..d, value, then the terminator).
struct Problem {
  Problem() = default;
  Problem(const Problem&) = delete;  // prob points into the vectors
  Problem& operator=(const Problem&) = delete;
  std::vector<svm_node> nodes;
  std::vector<svm_node*> x;
  std::vector<double> y;
  svm_problem prob{};
};

absl::Status CheckRows(const std::vector<double>& rows, int dimension, size_t n) {
  if (dimension < 1) return absl::InvalidArgumentError("feature dimension must be >= 1");
  if (rows.size() != n * static_cast<size_t>(dimension)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%d feature values for %d rows of %d", rows.size(), n, dimension));
  }
  if (n == 0) return absl::InvalidArgumentError("no training rows");
  return absl::OkStatus();
}

void FillProblem(const std::vector<double>& rows, size_t d, std::vector<double> y, Problem& p) {
  const size_t n = y.size();
  p.nodes.resize(n * (d + 1));
  p.x.resize(n);
  for (size_t i = 0; i < n; ++i) {
    svm_node* row = &p.nodes[i * (d + 1)];
    for (size_t k = 0; k < d; ++k) row[k] = {static_cast<int>(k + 1), rows[i * d + k]};
    row[d] = {-1, 0.0};
    p.x[i] = row;
  }
  p.y = std::move(y);
  p.prob.l = static_cast<int>(n);
  p.prob.y = p.y.data();
  p.prob.x = p.x.data();
}

svm_parameter RbfParameter(int svm_type, double gamma, const SvmParams& p) {
  svm_parameter param{};
  param.svm_type = svm_type;
  param.kernel_type = RBF;
  param.gamma = gamma;
  param.C = p.c;
  param.cache_size = p.cache_mb;
  param.eps = p.tolerance;
  param.shrinking = 1;
  param.probability = 0;
  return param;
}

// Trains and converts libsvm's model: decision `sign` * (libsvm's value), support vectors in row
// order.
absl::Status Train(const Problem& problem, const svm_parameter& param, bool flip_by_label,
                   RbfSvm& out) {
  if (const char* err = svm_check_parameter(&problem.prob, &param)) {
    return absl::InvalidArgumentError(absl::StrFormat("libsvm: %s", err));
  }
  ModelPtr model(svm_train(&problem.prob, &param));
  if (!model) return absl::InternalError("libsvm training failed");
  const int nsv = svm_get_nr_sv(model.get());
  std::vector<int> indices(static_cast<size_t>(nsv));
  svm_get_sv_indices(model.get(), indices.data());
  double sign = 1.0;
  if (flip_by_label) {
    int labels_out[2] = {0, 0};
    svm_get_labels(model.get(), labels_out);
    // libsvm's decision is positive for its first label; make positive mean "converged".
    sign = labels_out[0] == 1 ? 1.0 : -1.0;
  }
  out.rho = sign * model->rho[0];
  out.sv_rows.resize(static_cast<size_t>(nsv));
  out.coef.resize(static_cast<size_t>(nsv));
  // libsvm groups support vectors by class; astroconv keeps them in row order.
  std::vector<std::pair<int, double>> sv(static_cast<size_t>(nsv));
  for (int k = 0; k < nsv; ++k)
    sv[static_cast<size_t>(k)] = {indices[static_cast<size_t>(k)] - 1, sign * model->sv_coef[0][k]};
  std::sort(sv.begin(), sv.end());
  for (size_t k = 0; k < sv.size(); ++k) {
    out.sv_rows[k] = sv[k].first;
    out.coef[k] = sv[k].second;
  }
  return absl::OkStatus();
}

}  // namespace

void SilenceLibsvm() {
  static std::once_flag once;
  std::call_once(once, [] { svm_set_print_string_function(&Quiet); });
}

absl::StatusOr<RbfSvm> TrainRbfSvm(const std::vector<double>& rows, int dimension,
                                   const std::vector<std::uint8_t>& labels, const SvmParams& p) {
  const size_t n = labels.size();
  ASTROCONV_RETURN_IF_ERROR(CheckRows(rows, dimension, n));
  if (!(p.omega1 > 0) || !(p.sigma > 0) || !(p.c > 0)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("bad SVM parameters: omega1 %g, sigma %g, C %g", p.omega1, p.sigma, p.c));
  }
  SilenceLibsvm();
  RbfSvm out;
  out.dimension = dimension;
  out.gamma = p.gamma();
  size_t positives = 0;
  for (std::uint8_t l : labels) positives += l ? 1 : 0;
  if (positives == 0 || positives == n) {
    out.rho = positives == 0 ? 1.0 : -1.0;  // decision = -rho: the only class seen
    return out;
  }
  std::vector<double> y(n);
  for (size_t i = 0; i < n; ++i) y[i] = labels[i] ? 1.0 : -1.0;
  Problem problem;
  FillProblem(rows, static_cast<size_t>(dimension), std::move(y), problem);
  int weight_label[1] = {1};
  double weight[1] = {p.omega1};
  svm_parameter param = RbfParameter(C_SVC, out.gamma, p);
  param.nr_weight = 1;
  param.weight_label = weight_label;
  param.weight = weight;
  ASTROCONV_RETURN_IF_ERROR(Train(problem, param, /*flip_by_label=*/true, out));
  return out;
}

absl::StatusOr<RbfSvm> TrainRbfSvr(const std::vector<double>& rows, int dimension,
                                   const std::vector<double>& targets, const SvmParams& p,
                                   double epsilon) {
  const size_t n = targets.size();
  ASTROCONV_RETURN_IF_ERROR(CheckRows(rows, dimension, n));
  if (!(p.sigma > 0) || !(p.c > 0) || !(epsilon >= 0) || !std::isfinite(epsilon)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("bad SVR parameters: sigma %g, C %g, epsilon %g", p.sigma, p.c, epsilon));
  }
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(targets[i]))
      return absl::InvalidArgumentError(absl::StrFormat("target %d is not finite", i));
  }
  SilenceLibsvm();
  RbfSvm out;
  out.dimension = dimension;
  out.gamma = p.gamma();
  Problem problem;
  FillProblem(rows, static_cast<size_t>(dimension), targets, problem);
  svm_parameter param = RbfParameter(EPSILON_SVR, out.gamma, p);
  param.p = epsilon;
  // libsvm's regression value is sum coef K - rho already: no sign to fix.
  ASTROCONV_RETURN_IF_ERROR(Train(problem, param, /*flip_by_label=*/false, out));
  return out;
}

}  // namespace astroconv
