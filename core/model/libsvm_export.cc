#include "core/model/libsvm_export.h"

#include <fstream>

#include "absl/strings/str_format.h"

namespace astroconv {

std::string LibsvmModelText(const ModelBundle& bundle, int robot) {
  const RobotModel& m = bundle.model(robot);
  const std::vector<double> sv = bundle.SupportVectorFeatures(robot);
  const size_t d = static_cast<size_t>(m.svm.dimension);
  size_t positive = 0, negative = 0;
  for (double c : m.svm.coef) (c > 0 ? positive : negative) += 1;
  std::string out = "svm_type c_svc\nkernel_type rbf\n";
  out += absl::StrFormat("gamma %.17g\nnr_class 2\ntotal_sv %d\nrho %.17g\n", m.svm.gamma,
                         m.svm.coef.size(), m.svm.rho);
  out += absl::StrFormat("label 1 -1\nnr_sv %d %d\nSV\n", positive, negative);
  // libsvm lists the support vectors of its first label (1) first.
  for (int pass = 0; pass < 2; ++pass) {
    for (size_t k = 0; k < m.svm.coef.size(); ++k) {
      if ((m.svm.coef[k] > 0) != (pass == 0)) continue;
      out += absl::StrFormat("%.17g", m.svm.coef[k]);
      for (size_t j = 0; j < d; ++j) out += absl::StrFormat(" %d:%.17g", j + 1, sv[k * d + j]);
      out += '\n';
    }
  }
  return out;
}

absl::Status WriteLibsvmModel(const ModelBundle& bundle, int robot, const std::string& path) {
  if (robot < 0 || robot >= bundle.robots()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("robot %d is not in the bundle (0..%d)", robot, bundle.robots() - 1));
  }
  std::ofstream out(path);
  if (!out) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", path));
  out << LibsvmModelText(bundle, robot);
  return out ? absl::OkStatus() : absl::DataLossError(absl::StrFormat("%s: write failed", path));
}

}  // namespace astroconv
