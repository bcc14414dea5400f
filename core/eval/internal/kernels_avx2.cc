// The fast evaluator's AVX2 + FMA inner loops (built with -march=x86-64-v3; used only where the
// CPU has AVX2 and FMA: FastEvaluator::Create checks). The arithmetic is the AVX-512 loops',
// 8 runs a step instead of 16 (core/eval/internal/kernels.h).
#include "core/eval/internal/kernels.h"

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>

#include <cstdint>

namespace astroconv::internal {
namespace {

constexpr int kB = kBlockRuns;
static_assert(kB % 16 == 0, "blocks are processed 16 runs at a time");
#define AC_INLINE inline __attribute__((always_inline))

// 2^f for |f| <= 1/2 (internal::kExp2Poly, the AVX-512 loop's polynomial).
AC_INLINE __m256 Exp2Reduced(__m256 f) {
  __m256 p = _mm256_set1_ps(internal::kExp2Poly[6]);
  for (int k = 5; k >= 0; --k) p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(internal::kExp2Poly[k]));
  return p;
}

// For an 8-bit mask m, the lane permutation that puts the first popcount(m) floats of a
// register on m's lanes (AVX2 has no vexpandps).
struct ExpandTable {
  alignas(32) std::int32_t index[256][8];
  constexpr ExpandTable() : index{} {
    for (int m = 0; m < 256; ++m) {
      int k = 0;
      for (int lane = 0; lane < 8; ++lane) index[m][lane] = ((m >> lane) & 1) ? k++ : 0;
    }
  }
};
constexpr ExpandTable kExpand;

// The lanes of an 8-bit mask, as a float mask.
AC_INLINE __m256 LaneMask(unsigned bits) {
  const __m256i bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
  const __m256i b = _mm256_and_si256(_mm256_set1_epi32(static_cast<int>(bits)), bit);
  return _mm256_castsi256_ps(_mm256_cmpeq_epi32(b, bit));
}
// SourceBlocksAvx512's arithmetic, 8 runs a step.
template <int NC>
void SourceD(const std::int16_t* v, int count, const double* const* q, float root_unit,
             std::int32_t* const* out) {
  const __m256 ru = _mm256_set1_ps(root_unit);
  __m256 qv[internal::kMaxGroup][NC];
  for (int j = 0; j < count; ++j) {
    for (int k = 0; k < NC; ++k)
      qv[j][k] = _mm256_set1_ps(static_cast<float>(q[j][k] * static_cast<double>(root_unit)));
  }
  for (int r = 0; r < kB; r += 8) {
    __m256 x[NC];
    for (int k = 0; k < NC; ++k) {
      x[k] = _mm256_cvtepi32_ps(
          _mm256_cvtepi16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(v + k * kB + r))));
    }
    if (count == 1) {  // as SourceBlocksAvx512: the same differences, one op fewer
      __m256 acc = _mm256_setzero_ps();
      for (int k = 0; k < NC; ++k) {
        const __m256 d = _mm256_fmsub_ps(x[k], ru, qv[0][k]);
        acc = _mm256_fmadd_ps(d, d, acc);
      }
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out[0] + r), _mm256_cvtps_epi32(acc));
      continue;
    }
    for (int k = 0; k < NC; ++k) x[k] = _mm256_mul_ps(x[k], ru);
    for (int j = 0; j < count; ++j) {
      __m256 acc = _mm256_setzero_ps();
      for (int k = 0; k < NC; ++k) {
        const __m256 d = _mm256_sub_ps(x[k], qv[j][k]);
        acc = _mm256_fmadd_ps(d, d, acc);
      }
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out[j] + r), _mm256_cvtps_epi32(acc));
    }
  }
}

// A model's coefficients over a block, 8 runs a register: its two common values by the masks,
// the listed others spread by a permutation.
AC_INLINE void DecodeCoefs(const internal::ModelArgs& a, __m256* coef) {
  const __m256 pos = _mm256_set1_ps(a.pos_value), neg = _mm256_set1_ps(a.neg_value);
  const internal::CoefBlock& cb = *a.coef;
  const float* others = a.others + cb.first_other;
  for (int g = 0; g < kB / 8; ++g) {
    const unsigned mp = static_cast<unsigned>(cb.pos >> (8 * g)) & 0xFFu;
    const unsigned mn = static_cast<unsigned>(cb.neg >> (8 * g)) & 0xFFu;
    const unsigned mo = static_cast<unsigned>(cb.other >> (8 * g)) & 0xFFu;
    const __m256 c =
        _mm256_or_ps(_mm256_and_ps(LaneMask(mp), pos), _mm256_and_ps(LaneMask(mn), neg));
    const __m256 spread = _mm256_permutevar8x32_ps(
        _mm256_loadu_ps(others),
        _mm256_load_si256(reinterpret_cast<const __m256i*>(kExpand.index[mo])));
    coef[g] = _mm256_blendv_ps(c, spread, LaneMask(mo));
    others += __builtin_popcount(mo);
  }
}

// ModelBlocksAvx512's arithmetic for the 8 runs of group g: the model's sum of its ns source
// rows, 2^(scale * s) with 2^n put into the exponent bits (n clamped at -125, where 2^n is below
// anything a sum can hold), times the coefficients, added to sum.
template <int NS>
AC_INLINE void Step(const internal::ModelArgs& a, const std::int32_t* const* rows, int ns, int g,
                    __m256 coef, __m256& sum) {
  const __m256 sh = _mm256_set1_ps(a.scale_hi), sl = _mm256_set1_ps(a.scale_lo);
  const int r = 8 * g;
  __m256i s = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rows[0] + r));
  if constexpr (NS > 0) {
#pragma GCC unroll 16
    for (int t = 1; t < NS; ++t)
      s = _mm256_add_epi32(s, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rows[t] + r)));
  } else {
    for (int t = 1; t < ns; ++t)
      s = _mm256_add_epi32(s, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rows[t] + r)));
  }
  const __m256 sf = _mm256_cvtepi32_ps(s);
  const __m256 n = _mm256_max_ps(
      _mm256_round_ps(_mm256_mul_ps(sf, sh), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC),
      _mm256_set1_ps(-125.0f));
  __m256 f = _mm256_fmsub_ps(sf, sh, n);
  f = _mm256_fmadd_ps(sf, sl, f);
  const __m256i k = _mm256_add_epi32(_mm256_castps_si256(Exp2Reduced(f)),
                                     _mm256_slli_epi32(_mm256_cvtps_epi32(n), 23));
  sum = _mm256_fmadd_ps(coef, _mm256_castsi256_ps(k), sum);
}

// The block's sum from the two chains (even and odd groups), in double.
AC_INLINE double Reduce(__m256 sum0, __m256 sum1) {
  const __m256d wide =
      _mm256_add_pd(_mm256_add_pd(_mm256_cvtps_pd(_mm256_castps256_ps128(sum0)),
                                  _mm256_cvtps_pd(_mm256_extractf128_ps(sum0, 1))),
                    _mm256_add_pd(_mm256_cvtps_pd(_mm256_castps256_ps128(sum1)),
                                  _mm256_cvtps_pd(_mm256_extractf128_ps(sum1, 1))));
  const __m128d h = _mm_add_pd(_mm256_castpd256_pd128(wide), _mm256_extractf128_pd(wide, 1));
  return _mm_cvtsd_f64(_mm_add_sd(h, _mm_unpackhi_pd(h, h)));
}

// One model over a block for `count` candidates (coefficients decoded once), two chains each
// (even and odd groups); NS the source count known at compile time (0: any, a.ns).
template <int NS>
void ModelBlocksN(const internal::ModelArgs& a, int count, const std::int32_t* const* bases,
                  double* const* out) {
  __m256 coef[kB / 8];
  DecodeCoefs(a, coef);
  const int ns = NS > 0 ? NS : a.ns;
  for (int j = 0; j < count; ++j) {
    const std::int32_t* rows[64];
    for (int t = 0; t < ns; ++t) rows[t] = bases[j] + a.offsets[t];
    __m256 sum0 = _mm256_setzero_ps(), sum1 = _mm256_setzero_ps();
    for (int g = 0; g < kB / 8; g += 2) {
      Step<NS>(a, rows, ns, g, coef[g], sum0);
      Step<NS>(a, rows, ns, g + 1, coef[g + 1], sum1);
    }
    *out[j] += Reduce(sum0, sum1);
  }
}

// Two models with the same source count over a block, each for one candidate: four chains side
// by side, each model's the same operations as ModelBlocksN's (the same bits as alone).
template <int NS>
void PairBlocks(const internal::ModelArgs& a0, const internal::ModelArgs& a1,
                const std::int32_t* base0, const std::int32_t* base1, double* out0, double* out1) {
  __m256 coef0[kB / 8], coef1[kB / 8];
  DecodeCoefs(a0, coef0);
  DecodeCoefs(a1, coef1);
  const int ns = NS > 0 ? NS : a0.ns;
  const std::int32_t* rows0[64];
  const std::int32_t* rows1[64];
  for (int t = 0; t < ns; ++t) {
    rows0[t] = base0 + a0.offsets[t];
    rows1[t] = base1 + a1.offsets[t];
  }
  __m256 s00 = _mm256_setzero_ps(), s01 = _mm256_setzero_ps();
  __m256 s10 = _mm256_setzero_ps(), s11 = _mm256_setzero_ps();
  for (int g = 0; g < kB / 8; g += 2) {
    Step<NS>(a0, rows0, ns, g, coef0[g], s00);
    Step<NS>(a1, rows1, ns, g, coef1[g], s10);
    Step<NS>(a0, rows0, ns, g + 1, coef0[g + 1], s01);
    Step<NS>(a1, rows1, ns, g + 1, coef1[g + 1], s11);
  }
  *out0 += Reduce(s00, s01);
  *out1 += Reduce(s10, s11);
}

}  // namespace

bool Avx2Built() { return true; }

void SourceBlocksAvx2(const std::int16_t* v, int components, int count, const double* const* q,
                      float root_unit, std::int32_t* const* out) {
  switch (components) {
    case 1:
      return SourceD<1>(v, count, q, root_unit, out);
    case 2:
      return SourceD<2>(v, count, q, root_unit, out);
    default:
      return SourceD<3>(v, count, q, root_unit, out);
  }
}

void ModelBlocksAvx2(const ModelArgs& a, int count, const std::int32_t* const* bases,
                     double* const* out) {
  switch (a.ns) {
    case 1:
      return ModelBlocksN<1>(a, count, bases, out);
    case 2:
      return ModelBlocksN<2>(a, count, bases, out);
    case 3:
      return ModelBlocksN<3>(a, count, bases, out);
    case 4:
      return ModelBlocksN<4>(a, count, bases, out);
    case 5:
      return ModelBlocksN<5>(a, count, bases, out);
    case 6:
      return ModelBlocksN<6>(a, count, bases, out);
    case 7:
      return ModelBlocksN<7>(a, count, bases, out);
    case 9:
      return ModelBlocksN<9>(a, count, bases, out);
    case 11:
      return ModelBlocksN<11>(a, count, bases, out);
    case 13:
      return ModelBlocksN<13>(a, count, bases, out);
    default:
      return ModelBlocksN<0>(a, count, bases, out);
  }
}

void ModelPairAvx2(const ModelArgs& a0, const ModelArgs& a1, const std::int32_t* base0,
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

}  // namespace astroconv::internal

#else  // a build without AVX2: never chosen

namespace astroconv::internal {

bool Avx2Built() { return false; }
void SourceBlocksAvx2(const std::int16_t*, int, int, const double* const*, float,
                      std::int32_t* const*) {}
void ModelBlocksAvx2(const ModelArgs&, int, const std::int32_t* const*, double* const*) {}
void ModelPairAvx2(const ModelArgs&, const ModelArgs&, const std::int32_t*, const std::int32_t*,
                   double*, double*) {}

}  // namespace astroconv::internal

#endif
