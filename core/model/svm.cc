#include "core/model/svm.h"

#include <cmath>

namespace astroconv {

double DecisionValue(const RbfSvm& model, const double* sv_features, const double* x) {
  const size_t d = static_cast<size_t>(model.dimension);
  double sum = 0.0;
  for (size_t k = 0; k < model.coef.size(); ++k) {
    const double* s = sv_features + k * d;
    double dist2 = 0.0;
    for (size_t j = 0; j < d; ++j) {
      const double diff = x[j] - s[j];
      dist2 += diff * diff;
    }
    sum += model.coef[k] * std::exp(-model.gamma * dist2);
  }
  return sum - model.rho;
}

}  // namespace astroconv
