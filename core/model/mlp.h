// A multilayer perceptron's served forward pass (issue 14: the pooled MLP whose logits carry the
// swarm signal; core/learn/mlp.h fits one). ReLU hidden layers, one logit out, single precision.
//
// Each row's logit is computed alone, in one fixed order: every unit is its bias, then plus each
// input times its weight in input order, a product and a sum each rounded (never fused), then
// the ReLU. So a row's logit does not depend on the rows beside it, on how many there are, or on
// the instruction set the loops are built for (portable, AVX2, AVX-512: bit for bit the same),
// and a logit computed for one row in training is the one a batch of 487 gives when served.
#ifndef ASTROCONV_CORE_MODEL_MLP_H_
#define ASTROCONV_CORE_MODEL_MLP_H_

#include <cstddef>
#include <vector>

namespace astroconv {

// The forward pass's inner loops: every one gives the same bits; they differ in speed only.
enum class MlpKernel { kPortable = 0, kAvx2 = 1, kAvx512 = 2 };
const char* MlpKernelName(MlpKernel k);  // "portable", "avx2", "avx512"
// Whether this build has the kernel's loops and this CPU can run them.
bool MlpKernelAvailable(MlpKernel k);
// The fastest available (AVX-512, then AVX2, then portable).
MlpKernel BestMlpKernel();

struct Mlp {
  // Layer widths, input first, 1 last.
  std::vector<int> sizes;
  // Per layer k: W_k (sizes[k] x sizes[k+1], row-major), then b_k (sizes[k+1]).
  std::vector<float> params;

  int inputs() const { return sizes.empty() ? 0 : sizes.front(); }
  // The parameters a layout of `sizes` has.
  static size_t ParamCount(const std::vector<int>& sizes);
  // Logits of n rows (n x inputs(), row-major) into out[0..n), by BestMlpKernel(). Requires
  // sizes of >= 2 layers ending in 1 and params of ParamCount(sizes).
  void Logits(const float* rows, size_t n, float* out) const;
  // The same by `kernel` (MlpKernelAvailable(kernel) must hold): the same bits.
  void Logits(MlpKernel kernel, const float* rows, size_t n, float* out) const;
  // The same with the activations in `scratch` (grown when too small, else not allocated: a
  // server's per-query buffers).
  void Logits(MlpKernel kernel, const float* rows, size_t n, float* out,
              std::vector<float>& scratch) const;
  // Logits of n rows of doubles (the pooled rows): narrowed to float into `narrowed` (room for
  // n x inputs()), then as above. The one place the rows are narrowed.
  void LogitsOfDoubleRows(MlpKernel kernel, const double* rows, size_t n, float* narrowed,
                          float* out, std::vector<float>& scratch) const;
  // The activations' floats Logits needs for n rows (a scratch of this size is not grown).
  size_t ScratchFloats(size_t n) const;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_MODEL_MLP_H_
