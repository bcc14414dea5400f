#include "core/learn/svm_training.h"

#include <libsvm/svm.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"

namespace astroconv {
namespace {

struct ModelDeleter {
  void operator()(svm_model* m) const { svm_free_and_destroy_model(&m); }
};
using ModelPtr = std::unique_ptr<svm_model, ModelDeleter>;

void Quiet(const char*) {}

}  // namespace

void SilenceLibsvm() {
  static std::once_flag once;
  std::call_once(once, [] { svm_set_print_string_function(&Quiet); });
}

absl::StatusOr<RbfSvm> TrainRbfSvm(const std::vector<double>& rows, int dimension,
                                   const std::vector<std::uint8_t>& labels, const SvmParams& p) {
  if (dimension < 1) return absl::InvalidArgumentError("feature dimension must be >= 1");
  const size_t d = static_cast<size_t>(dimension);
  const size_t n = labels.size();
  if (rows.size() != n * d) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%d feature values for %d rows of %d", rows.size(), n, d));
  }
  if (n == 0) return absl::InvalidArgumentError("no training rows");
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
  // Dense rows as libsvm nodes: (index 1..d, value), then the terminator.
  std::vector<svm_node> nodes(n * (d + 1));
  std::vector<svm_node*> x(n);
  std::vector<double> y(n);
  for (size_t i = 0; i < n; ++i) {
    svm_node* row = &nodes[i * (d + 1)];
    for (size_t k = 0; k < d; ++k) row[k] = {static_cast<int>(k + 1), rows[i * d + k]};
    row[d] = {-1, 0.0};
    x[i] = row;
    y[i] = labels[i] ? 1.0 : -1.0;
  }
  svm_problem prob;
  prob.l = static_cast<int>(n);
  prob.y = y.data();
  prob.x = x.data();
  int weight_label[1] = {1};
  double weight[1] = {p.omega1};
  svm_parameter param{};
  param.svm_type = C_SVC;
  param.kernel_type = RBF;
  param.gamma = out.gamma;
  param.C = p.c;
  param.cache_size = p.cache_mb;
  param.eps = p.tolerance;
  param.shrinking = 1;
  param.probability = 0;
  param.nr_weight = 1;
  param.weight_label = weight_label;
  param.weight = weight;
  if (const char* err = svm_check_parameter(&prob, &param)) {
    return absl::InvalidArgumentError(absl::StrFormat("libsvm: %s", err));
  }
  ModelPtr model(svm_train(&prob, &param));
  if (!model) return absl::InternalError("libsvm training failed");
  const int nsv = svm_get_nr_sv(model.get());
  std::vector<int> indices(static_cast<size_t>(nsv));
  svm_get_sv_indices(model.get(), indices.data());
  int labels_out[2] = {0, 0};
  svm_get_labels(model.get(), labels_out);
  // libsvm's decision is positive for its first label; make positive mean "converged".
  const double sign = labels_out[0] == 1 ? 1.0 : -1.0;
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
  return out;
}

}  // namespace astroconv
