// A kernel expansion on given centres fitted by least squares (issue 14: a student of a served
// budget fitted to a teacher's values on many more rows than it stores; docs/LEARNING.md,
// "Ridge distillation"). With K the RBF kernel between the n fit rows and the m centres,
//   f(x) = sum_k a_k exp(-gamma |x - c_k|^2) + b,
//   (a, b) = argmin |[K 1] (a, b) - y|^2 + lambda * mean(diag K^T K) * |a|^2
// (the intercept is not penalized), solved through the normal equations (m + 1)^2, accumulated
// over chunks of rows so that n is limited by time only. The result is an RbfSvm whose support
// vectors are the centres (sv_rows 0..m-1) and rho = -b, served and exported as any other.
#ifndef ASTROCONV_CORE_LEARN_RBF_RIDGE_H_
#define ASTROCONV_CORE_LEARN_RBF_RIDGE_H_

#include <vector>

#include "absl/status/statusor.h"
#include "core/model/svm.h"

namespace astroconv {

struct RbfRidgeParams {
  double gamma = 1.0;
  double lambda = 1e-5;  // relative to the mean diagonal of K^T K
};

// `centres` m x dimension and `rows` n x dimension (row-major), `targets` n values.
// Errors: INVALID_ARGUMENT for no centre or no row, sizes that do not match, non-finite values,
// gamma <= 0 or lambda < 0; FAILED_PRECONDITION when the normal equations are singular (lambda 0
// with duplicate centres).
absl::StatusOr<RbfSvm> FitRbfRidge(const std::vector<double>& centres,
                                   const std::vector<double>& rows,
                                   const std::vector<double>& targets, int dimension,
                                   const RbfRidgeParams& params);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_RBF_RIDGE_H_
