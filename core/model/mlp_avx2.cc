// The MLP forward pass's layer loop in AVX2 (core/model/internal/mlp_kernels.h): 8 units a
// register, four rows at a time sharing each weight load; products and sums rounded apart (built
// with -ffp-contract=off, and no FMA used), so the portable loop's bits.
#include "core/model/internal/mlp_kernels.h"

#if defined(__AVX2__)
#include <immintrin.h>

namespace astroconv::internal {
namespace {

#define AC_INLINE inline __attribute__((always_inline))

// Lanes [0, n) of a register set (n in [1, 8]).
AC_INLINE __m256i LaneMask(int n) {
  const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(n), lanes);
}

// Units [0, 8) of p, those of `mask` only when kTail (the rest read as 0).
template <bool kTail>
AC_INLINE __m256 Load(const float* p, __m256i mask) {
  if constexpr (kTail) return _mm256_maskload_ps(p, mask);
  return _mm256_loadu_ps(p);
}

// R rows x V registers of units [j, j + 8 V); with kTail, V is 1 and its lanes are `last`'s.
template <int R, int V, bool kTail>
AC_INLINE void Block(const float* in, int n_in, const float* w, const float* b, int n_out,
                     bool relu, float* out, int j, __m256i last) {
  static_assert(!kTail || V == 1, "a tail is one register");
  __m256 acc[R][V];
  for (int v = 0; v < V; ++v) {
    const __m256 bv = Load<kTail>(b + j + 8 * v, last);
    for (int r = 0; r < R; ++r) acc[r][v] = bv;
  }
  for (int k = 0; k < n_in; ++k) {
    const float* wk = w + static_cast<size_t>(k) * static_cast<size_t>(n_out) + j;
    __m256 wv[V];
    for (int v = 0; v < V; ++v) wv[v] = Load<kTail>(wk + 8 * v, last);
    for (int r = 0; r < R; ++r) {
      const __m256 x = _mm256_set1_ps(
          in[static_cast<size_t>(r) * static_cast<size_t>(n_in) + static_cast<size_t>(k)]);
      for (int v = 0; v < V; ++v) acc[r][v] = _mm256_add_ps(acc[r][v], _mm256_mul_ps(x, wv[v]));
    }
  }
  const __m256 zero = _mm256_setzero_ps();
  for (int r = 0; r < R; ++r) {
    float* o = out + static_cast<size_t>(r) * static_cast<size_t>(n_out) + j;
    for (int v = 0; v < V; ++v) {
      // max(x, 0) gives its second operand, 0, for a NaN: the portable loop's x > 0 ? x : 0.
      const __m256 y = relu ? _mm256_max_ps(acc[r][v], zero) : acc[r][v];
      if constexpr (kTail) {
        _mm256_maskstore_ps(o + 8 * v, last, y);
      } else {
        _mm256_storeu_ps(o + 8 * v, y);
      }
    }
  }
}

template <int R>
AC_INLINE void Rows(const float* in, int n_in, const float* w, const float* b, int n_out, bool relu,
                    float* out) {
  const __m256i full = _mm256_set1_epi32(-1);
  int j = 0;
  for (; j + 16 <= n_out; j += 16) Block<R, 2, false>(in, n_in, w, b, n_out, relu, out, j, full);
  for (; j + 8 <= n_out; j += 8) Block<R, 1, false>(in, n_in, w, b, n_out, relu, out, j, full);
  if (j < n_out) Block<R, 1, true>(in, n_in, w, b, n_out, relu, out, j, LaneMask(n_out - j));
}

}  // namespace

void MlpLayerAvx2(const float* in, size_t rows, int n_in, const float* w, const float* b, int n_out,
                  bool relu, float* out) {
  const auto si = static_cast<size_t>(n_in), so = static_cast<size_t>(n_out);
  size_t r = 0;
  for (; r + 4 <= rows; r += 4) Rows<4>(in + r * si, n_in, w, b, n_out, relu, out + r * so);
  for (; r < rows; ++r) Rows<1>(in + r * si, n_in, w, b, n_out, relu, out + r * so);
}
bool MlpAvx2Built() { return true; }

}  // namespace astroconv::internal

#else

namespace astroconv::internal {
void MlpLayerAvx2(const float*, size_t, int, const float*, const float*, int, bool, float*) {}
bool MlpAvx2Built() { return false; }
}  // namespace astroconv::internal

#endif
