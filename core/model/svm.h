// One robot's classifier as a bundle stores it: an RBF-kernel C-SVC (trained by libsvm in
// core/learn/svm_training.h), kept in astroconv's own form so that a bundle can store support
// vectors as run indices and evaluate them fast:
//   decision(x) = sum_k coef_k * exp(-gamma * |x - sv_k|^2) - rho,   > 0 means "converges".
#ifndef ASTROCONV_CORE_MODEL_SVM_H_
#define ASTROCONV_CORE_MODEL_SVM_H_

#include <vector>

namespace astroconv {

struct RbfSvm {
  int dimension = 0;
  double gamma = 1.0;
  double rho = 0.0;
  // Rows of the training matrix that are support vectors, ascending, and their coefficients
  // (y_k * alpha_k, signed so that a positive decision means converged).
  std::vector<int> sv_rows;
  std::vector<double> coef;
};

// The decision value of `x` given the support vectors' features (sv_count x dimension,
// row-major, in the order of model.sv_rows). Straightforward reference implementation.
double DecisionValue(const RbfSvm& model, const double* sv_features, const double* x);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_MODEL_SVM_H_
