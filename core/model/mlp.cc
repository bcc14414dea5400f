#include "core/model/mlp.h"

#include <algorithm>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/base/check.h"
#include "core/base/cpu.h"
#include "core/model/internal/mlp_kernels.h"

namespace astroconv {

// Rows a chunk of Logits: its activations stay in the first cache levels (64 x 128 floats =
// 32 KB).
constexpr size_t kLogitsChunk = 64;
namespace internal {

namespace {

#if defined(__SSE2__)
// Units [j, j + 8) of R rows with SSE2 (every x86-64 CPU has it), each weight load serving R
// rows; elsewhere PortableTail takes every unit (the same sums in the same order).
template <int R>
void PortableBlock(const float* x, int n_in, const float* w, const float* b, size_t n_out, size_t j,
                   bool relu, float* o) {
  const auto si = static_cast<size_t>(n_in);
  __m128 acc[R][2];
  const __m128 b0 = _mm_loadu_ps(b + j), b1 = _mm_loadu_ps(b + j + 4);
  for (int r = 0; r < R; ++r) {
    acc[r][0] = b0;
    acc[r][1] = b1;
  }
  for (int k = 0; k < n_in; ++k) {
    const float* wk = w + static_cast<size_t>(k) * n_out + j;
    const __m128 w0 = _mm_loadu_ps(wk), w1 = _mm_loadu_ps(wk + 4);
    for (int r = 0; r < R; ++r) {
      const __m128 xk = _mm_set1_ps(x[static_cast<size_t>(r) * si + static_cast<size_t>(k)]);
      acc[r][0] = _mm_add_ps(acc[r][0], _mm_mul_ps(xk, w0));
      acc[r][1] = _mm_add_ps(acc[r][1], _mm_mul_ps(xk, w1));
    }
  }
  const __m128 zero = _mm_setzero_ps();
  for (int r = 0; r < R; ++r) {
    float* orow = o + static_cast<size_t>(r) * n_out + j;
    // max(x, 0) gives its second operand, 0, for a NaN: x > 0 ? x : 0.
    _mm_storeu_ps(orow, relu ? _mm_max_ps(acc[r][0], zero) : acc[r][0]);
    _mm_storeu_ps(orow + 4, relu ? _mm_max_ps(acc[r][1], zero) : acc[r][1]);
  }
}
#endif

// The units past the last whole block, one row: any width.
void PortableTail(const float* x, int n_in, const float* w, const float* b, size_t n_out, size_t j,
                  bool relu, float* o) {
  for (size_t u = j; u < n_out; ++u) {
    float acc = b[u];
    for (int k = 0; k < n_in; ++k) {
      const float p = x[k] * w[static_cast<size_t>(k) * n_out + u];
      acc = acc + p;
    }
    o[u] = relu ? (acc > 0.0f ? acc : 0.0f) : acc;
  }
}

template <int R>
void PortableRows(const float* x, int n_in, const float* w, const float* b, size_t n_out, bool relu,
                  float* o) {
  size_t j = 0;
#if defined(__SSE2__)
  for (; j + 8 <= n_out; j += 8) PortableBlock<R>(x, n_in, w, b, n_out, j, relu, o);
#endif
  for (int r = 0; r < R; ++r)
    PortableTail(x + static_cast<size_t>(r) * static_cast<size_t>(n_in), n_in, w, b, n_out, j, relu,
                 o + static_cast<size_t>(r) * n_out);
}

}  // namespace

void MlpLayerPortable(const float* in, size_t rows, int n_in, const float* w, const float* b,
                      int n_out, bool relu, float* out) {
  const auto si = static_cast<size_t>(n_in), so = static_cast<size_t>(n_out);
  size_t r = 0;
  for (; r + 4 <= rows; r += 4) PortableRows<4>(in + r * si, n_in, w, b, so, relu, out + r * so);
  for (; r < rows; ++r) PortableRows<1>(in + r * si, n_in, w, b, so, relu, out + r * so);
}

}  // namespace internal

const char* MlpKernelName(MlpKernel k) {
  switch (k) {
    case MlpKernel::kAvx512:
      return "avx512";
    case MlpKernel::kAvx2:
      return "avx2";
    case MlpKernel::kPortable:
      return "portable";
  }
  return "portable";
}

bool MlpKernelAvailable(MlpKernel k) {
  switch (k) {
    // What the files are built for (x86-64-v4, x86-64-v3), as far as both GCC and clang can
    // ask: the compiler may use any of it, not only the loops' instructions.
    case MlpKernel::kAvx512:
      return internal::MlpAvx512Built() && CpuHasX86_64V4();
    case MlpKernel::kAvx2:
      return internal::MlpAvx2Built() && CpuHasX86_64V3();
    case MlpKernel::kPortable:
      return true;
  }
  return false;
}

MlpKernel BestMlpKernel() {
  static const MlpKernel best = [] {
    for (MlpKernel k : {MlpKernel::kAvx512, MlpKernel::kAvx2})
      if (MlpKernelAvailable(k)) return k;
    return MlpKernel::kPortable;
  }();
  return best;
}

size_t Mlp::ParamCount(const std::vector<int>& sizes) {
  size_t n = 0;
  for (size_t k = 0; k + 1 < sizes.size(); ++k)
    n += static_cast<size_t>(sizes[k] + 1) * static_cast<size_t>(sizes[k + 1]);
  return n;
}

void Mlp::Logits(const float* rows, size_t n, float* out) const {
  Logits(BestMlpKernel(), rows, n, out);
}

void Mlp::Logits(MlpKernel kernel, const float* rows, size_t n, float* out) const {
  std::vector<float> scratch;
  Logits(kernel, rows, n, out, scratch);
}

size_t Mlp::ScratchFloats(size_t n) const {
  const int widest = *std::max_element(sizes.begin() + 1, sizes.end());
  return 2 * std::min(kLogitsChunk, n) * static_cast<size_t>(widest);
}

void Mlp::LogitsOfDoubleRows(MlpKernel kernel, const double* rows, size_t n, float* narrowed,
                             float* out, std::vector<float>& scratch) const {
  std::copy(rows, rows + n * static_cast<size_t>(inputs()), narrowed);
  Logits(kernel, narrowed, n, out, scratch);
}

void Mlp::Logits(MlpKernel kernel, const float* rows, size_t n, float* out,
                 std::vector<float>& scratch) const {
  ASTROCONV_CHECK(sizes.size() >= 2 && sizes.back() == 1 && params.size() == ParamCount(sizes));
  ASTROCONV_CHECK(MlpKernelAvailable(kernel));
  const internal::MlpLayerFn layer = kernel == MlpKernel::kAvx512 ? internal::MlpLayerAvx512
                                     : kernel == MlpKernel::kAvx2 ? internal::MlpLayerAvx2
                                                                  : internal::MlpLayerPortable;
  const size_t layers = sizes.size() - 1;
  const size_t need = ScratchFloats(n);
  if (scratch.size() < need) scratch.resize(need);
  float* const a = scratch.data();
  float* const b = a + need / 2;
  for (size_t r0 = 0; r0 < n; r0 += kLogitsChunk) {
    const size_t m = std::min(kLogitsChunk, n - r0);
    const float* in = rows + r0 * static_cast<size_t>(sizes[0]);
    const float* p = params.data();
    for (size_t k = 0; k < layers; ++k) {
      const int ni = sizes[k], no = sizes[k + 1];
      const float* w = p;
      const float* bias = w + static_cast<size_t>(ni) * static_cast<size_t>(no);
      p = bias + no;
      const bool last = k + 1 == layers;
      float* o = last ? out + r0 : (k % 2 == 0 ? a : b);
      layer(in, m, ni, w, bias, no, !last, o);
      in = o;
    }
  }
}

}  // namespace astroconv
