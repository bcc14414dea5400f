// The fast evaluator's inner loops in AVX-512 (16 lanes a register, vscalefps for 2^n,
// vexpandps for the listed coefficients), built with -march=x86-64-v4 and chosen at run time
// when the CPU has AVX-512F (core/fast_evaluator.cc). The same arithmetic as the AVX2 loops there.
#include "core/internal/evaluator_avx512.h"

#if defined(__AVX512F__)
#include <immintrin.h>

namespace astroconv::internal {
namespace {

#define AC_INLINE inline __attribute__((always_inline))

static_assert(kBlockRuns == 64, "a block is four registers of 16 runs");

AC_INLINE __m512 Exp2Reduced(__m512 f) {
  __m512 p = _mm512_set1_ps(kExp2Poly[6]);
  for (int k = 5; k >= 0; --k) p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(kExp2Poly[k]));
  return p;
}

// The coefficients of 16 runs (bits `shift`..shift+15 of the block's masks).
AC_INLINE __m512 Coefs(const CoefBlock& cb, int shift, __m512 pos, __m512 neg, const float*& others) {
  const __mmask16 mp = static_cast<__mmask16>(cb.pos >> shift);
  const __mmask16 mn = static_cast<__mmask16>(cb.neg >> shift);
  const __mmask16 mo = static_cast<__mmask16>(cb.other >> shift);
  __m512 c = _mm512_mask_mov_ps(_mm512_maskz_mov_ps(mp, pos), mn, neg);
  c = _mm512_mask_expand_ps(c, mo, _mm512_loadu_ps(others));
  others += __builtin_popcount(static_cast<unsigned>(mo));
  return c;
}

// coef * 2^(scale * s) for the 16 runs from r, the model's source rows at rows[0..ns).
template <int NS>
AC_INLINE __m512 Group(const ModelArgs& a, const std::int32_t* const* rows, int r, __m512 coef) {
  __m512i s = _mm512_loadu_si512(rows[0] + r);
  if constexpr (NS > 0) {
#pragma GCC unroll 16
    for (int t = 1; t < NS; ++t) s = _mm512_add_epi32(s, _mm512_loadu_si512(rows[t] + r));
  } else {
    for (int t = 1; t < a.ns; ++t) s = _mm512_add_epi32(s, _mm512_loadu_si512(rows[t] + r));
  }
  const __m512 high = _mm512_cvtepi32_ps(_mm512_srai_epi32(s, 12));  // exact: < 2^19
  const __m512 low = _mm512_cvtepi32_ps(_mm512_and_si512(s, _mm512_set1_epi32(4095)));
  const __m512 hh = _mm512_set1_ps(a.high_hi);
  const __m512 n = _mm512_roundscale_ps(_mm512_mul_ps(high, hh), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m512 f = _mm512_fmsub_ps(high, hh, n);  // exact product minus n, one rounding
  f = _mm512_fmadd_ps(high, _mm512_set1_ps(a.high_lo), f);
  f = _mm512_fmadd_ps(low, _mm512_set1_ps(a.low), f);
  return _mm512_mul_ps(coef, _mm512_scalef_ps(Exp2Reduced(f), n));
}

AC_INLINE __m512d Widen(__m512 v) {
  return _mm512_add_pd(_mm512_cvtps_pd(_mm512_castps512_ps256(v)),
                       _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(v), 1))));
}

template <int NS, bool kSingle>
void Blocks(const ModelArgs& a, int count, const std::int32_t* const* bases, double* const* out) {
  if constexpr (kSingle) count = 1;
  const __m512 pos = _mm512_set1_ps(a.pos_value), neg = _mm512_set1_ps(a.neg_value);
  const CoefBlock& cb = *a.coef;
  const float* others = a.others + cb.first_other;
  const __m512 c0 = Coefs(cb, 0, pos, neg, others);
  const __m512 c1 = Coefs(cb, 16, pos, neg, others);
  const __m512 c2 = Coefs(cb, 32, pos, neg, others);
  const __m512 c3 = Coefs(cb, 48, pos, neg, others);
  const int ns = NS > 0 ? NS : a.ns;
  for (int j = 0; j < count; ++j) {
    const std::int32_t* rows[64];
    for (int t = 0; t < ns; ++t) rows[t] = bases[j] + a.offsets[t];
    // Two products a lane summed in float, then double.
    const __m512 t01 = _mm512_add_ps(Group<NS>(a, rows, 0, c0), Group<NS>(a, rows, 16, c1));
    const __m512 t23 = _mm512_add_ps(Group<NS>(a, rows, 32, c2), Group<NS>(a, rows, 48, c3));
    *out[j] += _mm512_reduce_add_pd(_mm512_add_pd(Widen(t01), Widen(t23)));
  }
}

template <int NC, bool kSingle>
void SourceD(const std::int16_t* v, int count, const double* const* q, float root_unit, std::int32_t* const* out) {
  if constexpr (kSingle) count = 1;
  const __m512 ru = _mm512_set1_ps(root_unit);
  __m512 qv[kMaxGroup][NC];
  for (int j = 0; j < count; ++j) {
    for (int k = 0; k < NC; ++k) qv[j][k] = _mm512_set1_ps(static_cast<float>(q[j][k] * static_cast<double>(root_unit)));
  }
  for (int r = 0; r < kBlockRuns; r += 16) {
    __m512 x[NC];
    for (int k = 0; k < NC; ++k) {
      x[k] = _mm512_cvtepi32_ps(_mm512_cvtepi16_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(v + k * kBlockRuns + r))));
    }
    if constexpr (kSingle) {  // v * ru is exact (a power of two): the same differences as below, one op fewer
      __m512 acc = _mm512_setzero_ps();
      for (int k = 0; k < NC; ++k) {
        const __m512 d = _mm512_fmsub_ps(x[k], ru, qv[0][k]);
        acc = _mm512_fmadd_ps(d, d, acc);
      }
      _mm512_storeu_si512(out[0] + r, _mm512_cvtps_epi32(acc));
    } else {
      for (int k = 0; k < NC; ++k) x[k] = _mm512_mul_ps(x[k], ru);
      for (int j = 0; j < count; ++j) {
        __m512 acc = _mm512_setzero_ps();
        for (int k = 0; k < NC; ++k) {
          const __m512 d = _mm512_sub_ps(x[k], qv[j][k]);
          acc = _mm512_fmadd_ps(d, d, acc);
        }
        _mm512_storeu_si512(out[j] + r, _mm512_cvtps_epi32(acc));
      }
    }
  }
}

}  // namespace

bool Avx512Built() { return true; }

template <bool kSingle>
void ModelBlocksFor(const ModelArgs& a, int count, const std::int32_t* const* bases, double* const* out) {
  switch (a.ns) {
    case 1: return Blocks<1, kSingle>(a, count, bases, out);
    case 2: return Blocks<2, kSingle>(a, count, bases, out);
    case 3: return Blocks<3, kSingle>(a, count, bases, out);
    case 4: return Blocks<4, kSingle>(a, count, bases, out);
    case 5: return Blocks<5, kSingle>(a, count, bases, out);
    case 6: return Blocks<6, kSingle>(a, count, bases, out);
    case 7: return Blocks<7, kSingle>(a, count, bases, out);
    case 9: return Blocks<9, kSingle>(a, count, bases, out);
    case 11: return Blocks<11, kSingle>(a, count, bases, out);
    case 13: return Blocks<13, kSingle>(a, count, bases, out);
    default: return Blocks<0, kSingle>(a, count, bases, out);
  }
}

void ModelBlocksAvx512(const ModelArgs& a, int count, const std::int32_t* const* bases, double* const* out) {
  // One candidate (every single query) gets loops compiled for one.
  if (count == 1) return ModelBlocksFor<true>(a, count, bases, out);
  ModelBlocksFor<false>(a, count, bases, out);
}

void SourceBlocksAvx512(const std::int16_t* v, int components, int count, const double* const* q, float root_unit,
                        std::int32_t* const* out) {
  if (count == 1) {
    switch (components) {
      case 1: return SourceD<1, true>(v, count, q, root_unit, out);
      case 2: return SourceD<2, true>(v, count, q, root_unit, out);
      default: return SourceD<3, true>(v, count, q, root_unit, out);
    }
  }
  switch (components) {
    case 1: return SourceD<1, false>(v, count, q, root_unit, out);
    case 2: return SourceD<2, false>(v, count, q, root_unit, out);
    default: return SourceD<3, false>(v, count, q, root_unit, out);
  }
}

}  // namespace astroconv::internal

#else

namespace astroconv::internal {
bool Avx512Built() { return false; }
void ModelBlocksAvx512(const ModelArgs&, int, const std::int32_t* const*, double* const*) {}
void SourceBlocksAvx512(const std::int16_t*, int, int, const double* const*, float, std::int32_t* const*) {}
}  // namespace astroconv::internal

#endif
