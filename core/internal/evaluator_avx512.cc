// The fast evaluator's inner loop in AVX-512 (8 doubles a register, vscalefpd for 2^n), built
// with -march=x86-64-v4 and chosen at run time when the CPU has AVX-512F (core/fast_evaluator.cc).
// Same arithmetic as the AVX2 loop there: one model over one block of runs.
#include "core/internal/evaluator_avx512.h"

#if defined(__AVX512F__)
#include <immintrin.h>

namespace astroconv::internal {
namespace {

#define AC_INLINE inline __attribute__((always_inline))

// exp(z), z <= 0, relative error ~1e-11 (the AVX2 version's range reduction and degree-9
// Taylor polynomial; 2^n applied by vscalefpd).
AC_INLINE __m512d Exp8(__m512d z) {
  z = _mm512_max_pd(z, _mm512_set1_pd(-700.0));
  const __m512d shifter = _mm512_set1_pd(6755399441055744.0);
  const __m512d n = _mm512_sub_pd(_mm512_fmadd_pd(z, _mm512_set1_pd(1.4426950408889634), shifter), shifter);
  __m512d r = _mm512_fnmadd_pd(n, _mm512_set1_pd(0.693145751953125), z);
  r = _mm512_fnmadd_pd(n, _mm512_set1_pd(1.42860682030941723212e-6), r);
  __m512d p = _mm512_set1_pd(1.0 / 362880.0);
  p = _mm512_fmadd_pd(p, r, _mm512_set1_pd(1.0 / 40320.0));
  p = _mm512_fmadd_pd(p, r, _mm512_set1_pd(1.0 / 5040.0));
  p = _mm512_fmadd_pd(p, r, _mm512_set1_pd(1.0 / 720.0));
  p = _mm512_fmadd_pd(p, r, _mm512_set1_pd(1.0 / 120.0));
  p = _mm512_fmadd_pd(p, r, _mm512_set1_pd(1.0 / 24.0));
  p = _mm512_fmadd_pd(p, r, _mm512_set1_pd(1.0 / 6.0));
  p = _mm512_fmadd_pd(p, r, _mm512_set1_pd(0.5));
  p = _mm512_fmadd_pd(p, r, _mm512_set1_pd(1.0));
  p = _mm512_fmadd_pd(p, r, _mm512_set1_pd(1.0));
  return _mm512_scalef_pd(p, n);
}

AC_INLINE __m512d LoadF8(const float* p) { return _mm512_cvtps_pd(_mm256_loadu_ps(p)); }

template <int NS>
double BlockN(const double* const* rows, const float* cf, double neg_gamma, int runs) {
  const __m512d ng = _mm512_set1_pd(neg_gamma);
  __m512d sum0 = _mm512_setzero_pd(), sum1 = _mm512_setzero_pd();
  for (int r = 0; r < runs; r += 16) {
    __m512d s0 = _mm512_loadu_pd(rows[0] + r), s1 = _mm512_loadu_pd(rows[0] + r + 8);
#pragma GCC unroll 16
    for (int t = 1; t < NS; ++t) {
      s0 = _mm512_add_pd(s0, _mm512_loadu_pd(rows[t] + r));
      s1 = _mm512_add_pd(s1, _mm512_loadu_pd(rows[t] + r + 8));
    }
    sum0 = _mm512_fmadd_pd(LoadF8(cf + r), Exp8(_mm512_mul_pd(s0, ng)), sum0);
    sum1 = _mm512_fmadd_pd(LoadF8(cf + r + 8), Exp8(_mm512_mul_pd(s1, ng)), sum1);
  }
  return _mm512_reduce_add_pd(_mm512_add_pd(sum0, sum1));
}

double BlockAny(const double* const* rows, int ns, const float* cf, double neg_gamma, int runs) {
  const __m512d ng = _mm512_set1_pd(neg_gamma);
  __m512d sum = _mm512_setzero_pd();
  for (int r = 0; r < runs; r += 8) {
    __m512d s = _mm512_loadu_pd(rows[0] + r);
    for (int t = 1; t < ns; ++t) s = _mm512_add_pd(s, _mm512_loadu_pd(rows[t] + r));
    sum = _mm512_fmadd_pd(LoadF8(cf + r), Exp8(_mm512_mul_pd(s, ng)), sum);
  }
  return _mm512_reduce_add_pd(sum);
}

}  // namespace

bool Avx512Built() { return true; }

double ModelBlockAvx512(const double* const* rows, int ns, const float* cf, double neg_gamma, int runs) {
  switch (ns) {
    case 1: return BlockN<1>(rows, cf, neg_gamma, runs);
    case 2: return BlockN<2>(rows, cf, neg_gamma, runs);
    case 3: return BlockN<3>(rows, cf, neg_gamma, runs);
    case 4: return BlockN<4>(rows, cf, neg_gamma, runs);
    case 5: return BlockN<5>(rows, cf, neg_gamma, runs);
    case 6: return BlockN<6>(rows, cf, neg_gamma, runs);
    case 7: return BlockN<7>(rows, cf, neg_gamma, runs);
    case 9: return BlockN<9>(rows, cf, neg_gamma, runs);
    case 11: return BlockN<11>(rows, cf, neg_gamma, runs);
    case 13: return BlockN<13>(rows, cf, neg_gamma, runs);
    default: return BlockAny(rows, ns, cf, neg_gamma, runs);
  }
}

}  // namespace astroconv::internal

#else

namespace astroconv::internal {
bool Avx512Built() { return false; }
double ModelBlockAvx512(const double* const*, int, const float*, double, int) { return 0.0; }
}  // namespace astroconv::internal

#endif
