// The fast evaluator's inner loops in AVX-512 (16 lanes a register, vscalefps for 2^n,
// vexpandps for the listed coefficients), built with -march=x86-64-v4 and chosen at run time
// when the CPU has AVX-512F (FastEvaluator::Create). The same arithmetic as the AVX2 loops in
// kernels_avx2.cc.
#include "core/eval/internal/kernels.h"

#if defined(__AVX512F__)
#include <immintrin.h>

#include <cstddef>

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
AC_INLINE __m512 Coefs(const CoefBlock& cb, int shift, __m512 pos, __m512 neg,
                       const float*& others) {
  const __mmask16 mp = static_cast<__mmask16>(cb.pos >> shift);
  const __mmask16 mn = static_cast<__mmask16>(cb.neg >> shift);
  const __mmask16 mo = static_cast<__mmask16>(cb.other >> shift);
  __m512 c = _mm512_mask_mov_ps(_mm512_maskz_mov_ps(mp, pos), mn, neg);
  c = _mm512_mask_expand_ps(c, mo, _mm512_loadu_ps(others));
  others += __builtin_popcount(static_cast<unsigned>(mo));
  return c;
}

// acc + coef * 2^(scale * s) for the 16 runs from r, the model's source rows at rows[0..ns).
template <int NS>
AC_INLINE __m512 Group(const ModelArgs& a, const std::int32_t* const* rows, std::ptrdiff_t r,
                       __m512 coef, __m512 acc) {
  __m512i s = _mm512_loadu_si512(rows[0] + r);
  if constexpr (NS > 0) {
#pragma GCC unroll 16
    for (int t = 1; t < NS; ++t) s = _mm512_add_epi32(s, _mm512_loadu_si512(rows[t] + r));
  } else {
    for (int t = 1; t < a.ns; ++t) s = _mm512_add_epi32(s, _mm512_loadu_si512(rows[t] + r));
  }
  const __m512 sf = _mm512_cvtepi32_ps(s);  // ModelArgs: exact below 2^24
  const __m512 sh = _mm512_set1_ps(a.scale_hi);
  const __m512 n =
      _mm512_roundscale_ps(_mm512_mul_ps(sf, sh), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m512 f = _mm512_fmsub_ps(sf, sh, n);  // exact product minus n, one rounding
  f = _mm512_fmadd_ps(sf, _mm512_set1_ps(a.scale_lo), f);
  return _mm512_fmadd_ps(coef, _mm512_scalef_ps(Exp2Reduced(f), n), acc);
}

AC_INLINE __m512d Widen(__m512 v) {
  return _mm512_add_pd(
      _mm512_cvtps_pd(_mm512_castps512_ps256(v)),
      _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(v), 1))));
}

// The four partial sums w[0..3] (8 lanes each) reduced to one value each, in
// _mm512_reduce_add_pd's order ((l0 + l4) + (l2 + l6)) + ((l1 + l5) + (l3 + l7)), so that a
// candidate evaluated with others gets the bits it gets alone; returned in lanes 0, 2, 4, 6.
AC_INLINE __m512d Reduce4(const __m512d* w) {
  const __m512d ab = _mm512_add_pd(_mm512_shuffle_f64x2(w[0], w[1], _MM_SHUFFLE(1, 0, 1, 0)),
                                   _mm512_shuffle_f64x2(w[0], w[1], _MM_SHUFFLE(3, 2, 3, 2)));
  const __m512d cd = _mm512_add_pd(_mm512_shuffle_f64x2(w[2], w[3], _MM_SHUFFLE(1, 0, 1, 0)),
                                   _mm512_shuffle_f64x2(w[2], w[3], _MM_SHUFFLE(3, 2, 3, 2)));
  const __m512d t = _mm512_add_pd(_mm512_shuffle_f64x2(ab, cd, _MM_SHUFFLE(2, 0, 2, 0)),
                                  _mm512_shuffle_f64x2(ab, cd, _MM_SHUFFLE(3, 1, 3, 1)));
  return _mm512_add_pd(t, _mm512_permute_pd(t, 0x55));
}

// C candidates over one block, their D buffers at bases[0..C), interleaved so that the four
// (or two) independent exp chains overlap; each candidate's arithmetic is the single one's.
template <int NS, int C>
AC_INLINE void Candidates(const ModelArgs& a, const std::int32_t* const* bases, const __m512* coef,
                          double* const* out) {
  const int ns = NS > 0 ? NS : a.ns;
  const std::int32_t* rows[64];
  for (int t = 0; t < ns; ++t) rows[t] = bases[0] + a.offsets[t];
  std::ptrdiff_t delta[C];
  for (int j = 0; j < C; ++j) delta[j] = bases[j] - bases[0];
  // Two products a lane summed in float, then double.
  __m512 lo[C], hi[C];
  for (int j = 0; j < C; ++j) lo[j] = Group<NS>(a, rows, delta[j], coef[0], _mm512_setzero_ps());
  for (int j = 0; j < C; ++j) lo[j] = Group<NS>(a, rows, delta[j] + 16, coef[1], lo[j]);
  for (int j = 0; j < C; ++j)
    hi[j] = Group<NS>(a, rows, delta[j] + 32, coef[2], _mm512_setzero_ps());
  for (int j = 0; j < C; ++j) hi[j] = Group<NS>(a, rows, delta[j] + 48, coef[3], hi[j]);
  __m512d w[C];
  for (int j = 0; j < C; ++j) w[j] = _mm512_add_pd(Widen(lo[j]), Widen(hi[j]));
  if constexpr (C == 4) {
    alignas(64) double sums[8];
    _mm512_store_pd(sums, Reduce4(w));
    for (int j = 0; j < C; ++j) *out[j] += sums[2 * j];
  } else {
    for (int j = 0; j < C; ++j) *out[j] += _mm512_reduce_add_pd(w[j]);
  }
}

template <int NS, bool kSingle>
void Blocks(const ModelArgs& a, int count, const std::int32_t* const* bases, double* const* out) {
  if constexpr (kSingle) count = 1;
  const __m512 pos = _mm512_set1_ps(a.pos_value), neg = _mm512_set1_ps(a.neg_value);
  const CoefBlock& cb = *a.coef;
  const float* others = a.others + cb.first_other;
  __m512 coef[4];
  for (int g = 0; g < 4; ++g) coef[g] = Coefs(cb, 16 * g, pos, neg, others);
  if constexpr (kSingle) {
    Candidates<NS, 1>(a, bases, coef, out);
  } else {
    int j = 0;
    for (; j + 4 <= count; j += 4) Candidates<NS, 4>(a, bases + j, coef, out + j);
    if (j + 2 <= count) {
      Candidates<NS, 2>(a, bases + j, coef, out + j);
      j += 2;
    }
    if (j < count) Candidates<NS, 1>(a, bases + j, coef, out + j);
  }
}

// Two models of one candidate over one block, interleaved as Candidates interleaves candidates;
// each model's arithmetic is Blocks' (the same bits as alone).
template <int NS>
void PairBlocks(const ModelArgs& a0, const ModelArgs& a1, const std::int32_t* base0,
                const std::int32_t* base1, double* out0, double* out1) {
  const ModelArgs* args[2] = {&a0, &a1};
  const std::int32_t* base[2] = {base0, base1};
  __m512 coef[2][4];
  const std::int32_t* rows[2][NS > 0 ? NS : 64];
  const int ns = NS > 0 ? NS : a0.ns;
  for (int m = 0; m < 2; ++m) {
    const ModelArgs& a = *args[m];
    const __m512 pos = _mm512_set1_ps(a.pos_value), neg = _mm512_set1_ps(a.neg_value);
    const float* others = a.others + a.coef->first_other;
    for (int g = 0; g < 4; ++g) coef[m][g] = Coefs(*a.coef, 16 * g, pos, neg, others);
    for (int t = 0; t < ns; ++t) rows[m][t] = base[m] + a.offsets[t];
  }
  __m512 lo[2], hi[2];
  for (int m = 0; m < 2; ++m)
    lo[m] = Group<NS>(*args[m], rows[m], 0, coef[m][0], _mm512_setzero_ps());
  for (int m = 0; m < 2; ++m) lo[m] = Group<NS>(*args[m], rows[m], 16, coef[m][1], lo[m]);
  for (int m = 0; m < 2; ++m)
    hi[m] = Group<NS>(*args[m], rows[m], 32, coef[m][2], _mm512_setzero_ps());
  for (int m = 0; m < 2; ++m) hi[m] = Group<NS>(*args[m], rows[m], 48, coef[m][3], hi[m]);
  *out0 += _mm512_reduce_add_pd(_mm512_add_pd(Widen(lo[0]), Widen(hi[0])));
  *out1 += _mm512_reduce_add_pd(_mm512_add_pd(Widen(lo[1]), Widen(hi[1])));
}

template <int NC, bool kSingle>
void SourceD(const std::int16_t* v, int count, const double* const* q, float root_unit,
             std::int32_t* const* out) {
  if constexpr (kSingle) count = 1;
  const __m512 ru = _mm512_set1_ps(root_unit);
  __m512 qv[kMaxGroup][NC];
  for (int j = 0; j < count; ++j) {
    for (int k = 0; k < NC; ++k)
      qv[j][k] = _mm512_set1_ps(static_cast<float>(q[j][k] * static_cast<double>(root_unit)));
  }
  for (int r = 0; r < kBlockRuns; r += 16) {
    __m512 x[NC];
    for (int k = 0; k < NC; ++k) {
      x[k] = _mm512_cvtepi32_ps(_mm512_cvtepi16_epi32(
          _mm256_loadu_si256(reinterpret_cast<const __m256i*>(v + k * kBlockRuns + r))));
    }
    if constexpr (kSingle) {  // v * ru is exact (a power of two): the same differences as below,
                              // one op fewer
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
void ModelBlocksFor(const ModelArgs& a, int count, const std::int32_t* const* bases,
                    double* const* out) {
  switch (a.ns) {
    case 1:
      return Blocks<1, kSingle>(a, count, bases, out);
    case 2:
      return Blocks<2, kSingle>(a, count, bases, out);
    case 3:
      return Blocks<3, kSingle>(a, count, bases, out);
    case 4:
      return Blocks<4, kSingle>(a, count, bases, out);
    case 5:
      return Blocks<5, kSingle>(a, count, bases, out);
    case 6:
      return Blocks<6, kSingle>(a, count, bases, out);
    case 7:
      return Blocks<7, kSingle>(a, count, bases, out);
    case 9:
      return Blocks<9, kSingle>(a, count, bases, out);
    case 11:
      return Blocks<11, kSingle>(a, count, bases, out);
    case 13:
      return Blocks<13, kSingle>(a, count, bases, out);
    default:
      return Blocks<0, kSingle>(a, count, bases, out);
  }
}

void ModelBlocksAvx512(const ModelArgs& a, int count, const std::int32_t* const* bases,
                       double* const* out) {
  // One candidate (every single query) gets loops compiled for one.
  if (count == 1) return ModelBlocksFor<true>(a, count, bases, out);
  ModelBlocksFor<false>(a, count, bases, out);
}

void ModelPairAvx512(const ModelArgs& a0, const ModelArgs& a1, const std::int32_t* base0,
                     const std::int32_t* base1, double* out0, double* out1) {
  switch (a0.ns) {
    case 4:
      return PairBlocks<4>(a0, a1, base0, base1, out0, out1);
    case 5:
      return PairBlocks<5>(a0, a1, base0, base1, out0, out1);
    case 6:
      return PairBlocks<6>(a0, a1, base0, base1, out0, out1);
    case 7:
      return PairBlocks<7>(a0, a1, base0, base1, out0, out1);
    case 13:
      return PairBlocks<13>(a0, a1, base0, base1, out0, out1);
    default:
      return PairBlocks<0>(a0, a1, base0, base1, out0, out1);
  }
}

void SourceBlocksAvx512(const std::int16_t* v, int components, int count, const double* const* q,
                        float root_unit, std::int32_t* const* out) {
  if (count == 1) {
    switch (components) {
      case 1:
        return SourceD<1, true>(v, count, q, root_unit, out);
      case 2:
        return SourceD<2, true>(v, count, q, root_unit, out);
      default:
        return SourceD<3, true>(v, count, q, root_unit, out);
    }
  }
  switch (components) {
    case 1:
      return SourceD<1, false>(v, count, q, root_unit, out);
    case 2:
      return SourceD<2, false>(v, count, q, root_unit, out);
    default:
      return SourceD<3, false>(v, count, q, root_unit, out);
  }
}

}  // namespace astroconv::internal

#else

namespace astroconv::internal {
bool Avx512Built() { return false; }
void ModelBlocksAvx512(const ModelArgs&, int, const std::int32_t* const*, double* const*) {}
void ModelPairAvx512(const ModelArgs&, const ModelArgs&, const std::int32_t*, const std::int32_t*,
                     double*, double*) {}
void SourceBlocksAvx512(const std::int16_t*, int, int, const double* const*, float,
                        std::int32_t* const*) {}
}  // namespace astroconv::internal

#endif
