// One robot's classifier: an RBF-kernel C-SVC trained by libsvm (SMO), C = 1, class weight
// omega_1 on class 1 (converged), gamma = 1 / (2 sigma^2) (paper §3.3), kept in astroconv's own
// form so that a bundle can store support vectors as run indices and evaluate them fast:
//   decision(x) = sum_k coef_k * exp(-gamma * |x - sv_k|^2) - rho,   > 0 means "converges".
#ifndef ASTROCONV_CORE_SVM_H_
#define ASTROCONV_CORE_SVM_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"

namespace astroconv {

struct SvmParams {
  double omega1 = 1.0;   // weight of class 1 (converged)
  double sigma = 1.0;    // RBF width; gamma = 1 / (2 sigma^2)
  double c = 1.0;
  double cache_mb = 256;
  double tolerance = 1e-3;  // libsvm's eps (stopping tolerance)

  double gamma() const { return 1.0 / (2.0 * sigma * sigma); }
};

struct RbfSvm {
  int dimension = 0;
  double gamma = 1.0;
  double rho = 0.0;
  // Rows of the training matrix that are support vectors, ascending, and their coefficients
  // (y_k * alpha_k, signed so that a positive decision means converged).
  std::vector<int> sv_rows;
  std::vector<double> coef;
};

// Trains on `rows` (row-major, `dimension` features each, already scaled) with labels 0/1.
// When every label is the same, the model is the constant decision +1 or -1 (no support
// vectors). Errors: INVALID_ARGUMENT for inconsistent sizes or bad parameters (named).
absl::StatusOr<RbfSvm> TrainRbfSvm(const std::vector<double>& rows, int dimension,
                                   const std::vector<std::uint8_t>& labels, const SvmParams& params);

// The decision value of `x` given the support vectors' features (sv_count x dimension,
// row-major, in the order of model.sv_rows). Straightforward reference implementation.
double DecisionValue(const RbfSvm& model, const double* sv_features, const double* x);

// Turns libsvm's progress output off (TrainRbfSvm does it on first use; thread-safe).
void SilenceLibsvm();

}  // namespace astroconv

#endif  // ASTROCONV_CORE_SVM_H_
