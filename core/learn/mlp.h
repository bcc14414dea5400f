// Fitting a small multilayer perceptron for binary outcomes (issue 14: the pooled teacher that
// sees every pooled row; docs/LEARNING.md, "Pooled teachers"; the model and its served forward
// pass are core/model/mlp.h). ReLU hidden layers, one logit out, fitted by minibatch Adam on the
// log-loss with a cosine learning-rate decay; the epoch with the least validation log-loss is
// kept. Single precision, deterministic for a seed on one machine (Eigen sizes its matrix
// products' blocks by the CPU's caches, so another CPU may round the fit differently; the
// fitted model's logits do not depend on the CPU).
#ifndef ASTROCONV_CORE_LEARN_MLP_H_
#define ASTROCONV_CORE_LEARN_MLP_H_

#include <cstdint>
#include <functional>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/parallel_runner.h"
#include "core/model/mlp.h"

namespace astroconv {

// Layer widths written "128,128,64": each in [1, kMaxMlpWidth]. Error: INVALID_ARGUMENT
// "'TEXT' is not a list of widths in [1, 4096]".
inline constexpr int kMaxMlpWidth = 4096;
absl::StatusOr<std::vector<int>> ParseMlpWidths(std::string_view text);

struct MlpParams {
  std::vector<int> hidden = {128, 128, 64};
  int epochs = 8;
  int batch = 1024;
  double learning_rate = 2e-3;
  std::uint64_t seed = 1;
};

struct MlpEpoch {
  double seconds = 0.0;
  double validation_logloss = 0.0;
  double validation_auc = 0.0;
};

struct MlpFit {
  Mlp mlp;
  std::vector<MlpEpoch> epochs;
  int best_epoch = 0;  // 1-based
};

// Fits on n rows of `inputs` features (row-major) with 0/1 labels; validation rows pick the
// epoch. `on_epoch` (may be empty) hears each epoch as it ends; `runner` computes the two halves
// of each batch (the same result on one thread or two). Errors: INVALID_ARGUMENT for
// empty training or validation sets, sizes that do not match, or parameters out of range.
absl::StatusOr<MlpFit> TrainMlp(const std::vector<float>& rows,
                                const std::vector<std::uint8_t>& labels,
                                const std::vector<float>& validation_rows,
                                const std::vector<std::uint8_t>& validation_labels, int inputs,
                                const MlpParams& params,
                                const std::function<void(int, const MlpEpoch&)>& on_epoch,
                                const ParallelRunner& runner = SequentialRunner);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_MLP_H_
