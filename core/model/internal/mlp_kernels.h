// The MLP forward pass's per-layer loops (core/model/mlp.h gives the arithmetic they share):
//   mlp.cc          portable C++, the compiler's baseline;
//   mlp_avx2.cc     -march=x86-64-v3, 8 units a register;
//   mlp_avx512.cc   -march=x86-64-v4, 16 units a register.
// Each file is built with -ffp-contract=off: a product and a sum are never fused into one
// rounding, so that every loop gives the portable loop's bits.
#ifndef ASTROCONV_CORE_MODEL_INTERNAL_MLP_KERNELS_H_
#define ASTROCONV_CORE_MODEL_INTERNAL_MLP_KERNELS_H_

#include <cstddef>

namespace astroconv::internal {

// One layer of `rows` rows: out[r][j] = act(b[j] + in[r][0] w[0][j] + ... + in[r][n_in-1]
// w[n_in-1][j]), summed left to right; act the ReLU (x > 0 ? x : 0) when `relu`, else none.
// in: rows x n_in, w: n_in x n_out, out: rows x n_out, all row-major.
using MlpLayerFn = void (*)(const float* in, size_t rows, int n_in, const float* w, const float* b,
                            int n_out, bool relu, float* out);
void MlpLayerPortable(const float* in, size_t rows, int n_in, const float* w, const float* b,
                      int n_out, bool relu, float* out);
void MlpLayerAvx2(const float* in, size_t rows, int n_in, const float* w, const float* b, int n_out,
                  bool relu, float* out);
void MlpLayerAvx512(const float* in, size_t rows, int n_in, const float* w, const float* b,
                    int n_out, bool relu, float* out);
// Whether this build has the AVX2 and AVX-512 loops (false: the functions are not to be called).
bool MlpAvx2Built();
bool MlpAvx512Built();

}  // namespace astroconv::internal

#endif  // ASTROCONV_CORE_MODEL_INTERNAL_MLP_KERNELS_H_
