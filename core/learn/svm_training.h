// Training one robot's model with libsvm (SMO), returned in the form a bundle stores
// (core/model/svm.h): an RBF-kernel C-SVC, C = 1, class weight omega_1 on class 1 (converged),
// gamma = 1 / (2 sigma^2) (paper §3.3); or, for distillation, an RBF epsilon-SVR of real targets.
#ifndef ASTROCONV_CORE_LEARN_SVM_TRAINING_H_
#define ASTROCONV_CORE_LEARN_SVM_TRAINING_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/model/svm.h"

namespace astroconv {

struct SvmParams {
  double omega1 = 1.0;  // weight of class 1 (converged)
  double sigma = 1.0;   // RBF width; gamma = 1 / (2 sigma^2)
  double c = 1.0;
  double cache_mb = 256;
  double tolerance = 1e-3;  // libsvm's eps (stopping tolerance)

  double gamma() const { return 1.0 / (2.0 * sigma * sigma); }
};

// Trains on `rows` (row-major, `dimension` features each, already scaled) with labels 0/1.
// When every label is the same, the model is the constant decision +1 or -1 (no support
// vectors). Errors: INVALID_ARGUMENT for inconsistent sizes or bad parameters (named).
absl::StatusOr<RbfSvm> TrainRbfSvm(const std::vector<double>& rows, int dimension,
                                   const std::vector<std::uint8_t>& labels,
                                   const SvmParams& params);

// Distillation (issue 14): an RBF epsilon-SVR fitted to real `targets` (a teacher bundle's
// decision values), C = params.c, gamma from params.sigma (omega1 unused), no penalty inside
// the tube |f(x) - target| <= epsilon (a wider tube: fewer support vectors). Returned in the
// same form: decision(x) = sum_k coef_k exp(-gamma |x - sv_k|^2) - rho, the fitted value.
// Errors: INVALID_ARGUMENT for inconsistent sizes, bad parameters or a non-finite target.
absl::StatusOr<RbfSvm> TrainRbfSvr(const std::vector<double>& rows, int dimension,
                                   const std::vector<double>& targets, const SvmParams& params,
                                   double epsilon);

// Turns libsvm's progress output off (the training functions do it on first use; thread-safe).
void SilenceLibsvm();

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_SVM_TRAINING_H_
