// The MLP forward pass's layer loop in AVX-512 (core/model/internal/mlp_kernels.h): 16 units a
// register, four rows at a time sharing each weight load; products and sums rounded apart
// (built with -ffp-contract=off), so the portable loop's bits.
#include "core/model/internal/mlp_kernels.h"

#if defined(__AVX512F__)
#include <immintrin.h>

namespace astroconv::internal {
namespace {

#define AC_INLINE inline __attribute__((always_inline))

// R rows x V registers of units [j, j + 16 V); the last register's lanes by `last` (the rest
// full).
template <int R, int V>
AC_INLINE void Block(const float* in, int n_in, const float* w, const float* b, int n_out,
                     bool relu, float* out, int j, __mmask16 last) {
  __mmask16 mask[V];
  for (int v = 0; v < V; ++v) mask[v] = v + 1 == V ? last : static_cast<__mmask16>(0xFFFF);
  __m512 acc[R][V];
  for (int v = 0; v < V; ++v) {
    const __m512 bv = _mm512_maskz_loadu_ps(mask[v], b + j + 16 * v);
    for (int r = 0; r < R; ++r) acc[r][v] = bv;
  }
  for (int k = 0; k < n_in; ++k) {
    const float* wk = w + static_cast<size_t>(k) * static_cast<size_t>(n_out) + j;
    __m512 wv[V];
    for (int v = 0; v < V; ++v) wv[v] = _mm512_maskz_loadu_ps(mask[v], wk + 16 * v);
    for (int r = 0; r < R; ++r) {
      const __m512 x = _mm512_set1_ps(
          in[static_cast<size_t>(r) * static_cast<size_t>(n_in) + static_cast<size_t>(k)]);
      for (int v = 0; v < V; ++v) acc[r][v] = _mm512_add_ps(acc[r][v], _mm512_mul_ps(x, wv[v]));
    }
  }
  const __m512 zero = _mm512_setzero_ps();
  for (int r = 0; r < R; ++r) {
    float* o = out + static_cast<size_t>(r) * static_cast<size_t>(n_out) + j;
    for (int v = 0; v < V; ++v) {
      // max(x, 0) gives its second operand, 0, for a NaN: the portable loop's x > 0 ? x : 0.
      const __m512 y = relu ? _mm512_max_ps(acc[r][v], zero) : acc[r][v];
      _mm512_mask_storeu_ps(o + 16 * v, mask[v], y);
    }
  }
}

template <int R>
AC_INLINE void Rows(const float* in, int n_in, const float* w, const float* b, int n_out, bool relu,
                    float* out) {
  int j = 0;
  for (; j + 64 <= n_out; j += 64) Block<R, 4>(in, n_in, w, b, n_out, relu, out, j, 0xFFFF);
  for (; j < n_out; j += 16) {
    const int left = n_out - j;
    const auto last = static_cast<__mmask16>(left >= 16 ? 0xFFFF : (1u << left) - 1u);
    Block<R, 1>(in, n_in, w, b, n_out, relu, out, j, last);
  }
}

}  // namespace

void MlpLayerAvx512(const float* in, size_t rows, int n_in, const float* w, const float* b,
                    int n_out, bool relu, float* out) {
  const auto si = static_cast<size_t>(n_in), so = static_cast<size_t>(n_out);
  size_t r = 0;
  for (; r + 4 <= rows; r += 4) Rows<4>(in + r * si, n_in, w, b, n_out, relu, out + r * so);
  for (; r < rows; ++r) Rows<1>(in + r * si, n_in, w, b, n_out, relu, out + r * so);
}
bool MlpAvx512Built() { return true; }

}  // namespace astroconv::internal

#else

namespace astroconv::internal {
void MlpLayerAvx512(const float*, size_t, int, const float*, const float*, int, bool, float*) {}
bool MlpAvx512Built() { return false; }
}  // namespace astroconv::internal

#endif
