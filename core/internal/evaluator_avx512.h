// What the fast evaluator's inner loops share (core/fast_evaluator.cc holds the AVX2 and the
// portable ones; core/internal/evaluator_avx512.cc, built with -march=x86-64-v4, the AVX-512
// one, chosen at run time).
#ifndef ASTROCONV_CORE_INTERNAL_EVALUATOR_AVX512_H_
#define ASTROCONV_CORE_INTERNAL_EVALUATOR_AVX512_H_

#include <cstdint>

namespace astroconv::internal {

// Runs per block: one bit per run in the masks below.
constexpr int kBlockRuns = 64;

// One model's coefficients over one block of runs. Most of a C-SVC's coefficients sit at one of
// its two bounds (93 % of them in the 10,100-run bundle), so each model keeps its two most
// common values (`pos_value`, `neg_value` in ModelArgs) and, per block, which runs have them; the
// rest are listed in order. 32 bytes a model and block instead of 256 as dense floats.
struct CoefBlock {
  std::uint64_t pos = 0;    // runs whose coefficient is the model's pos_value
  std::uint64_t neg = 0;    // runs whose coefficient is the model's neg_value
  std::uint64_t other = 0;  // runs with another non-zero coefficient, in `others` from first_other
  std::uint32_t first_other = 0;
  std::uint32_t unused = 0;
};
static_assert(sizeof(CoefBlock) == 32);

// The squared distances D are fixed-point int32 (FastEvaluator::Init chooses the unit so that
// any model's sum of them fits), so every model's sum over its sources is exact.
//
// One model over one block: sum over the block's runs r of coef[r] * 2^(scale * s_r), with
// s_r = sum_t rows[t][r] and scale = -gamma * log2(e) per D unit. The exponent is formed from
// s_r's high and low parts, (s_r >> 12) * (scale * 2^12) + (s_r & 4095) * scale, with the first
// factor a sum of two floats, so that it is exact to a float rounding of its fractional part.
struct ModelArgs {
  const int* offsets;  // ns: where the model's source rows start in a candidate's D buffer
  int ns;
  const CoefBlock* coef;
  const float* others;  // the bundle's list of other coefficients (padded by 16 zeros)
  float pos_value, neg_value;
  float high_hi, high_lo;  // scale * 2^12 = high_hi + high_lo
  float low;               // scale
};

// 2^f for |f| <= 1/2: the degree-6 polynomial interpolating 2^f at the Chebyshev nodes of
// [-1/2, 1/2] (relative error 2.5e-9, below float rounding), lowest degree first.
inline constexpr float kExp2Poly[7] = {1.0f,
                                       0.6931472067028324f,
                                       0.2402265092228873f,
                                       0.05550327226670846f,
                                       0.00961805667853236f,
                                       0.0013400428177416093f,
                                       0.00015461444695632573f};

// Whether the AVX-512 loops were compiled in (x86-64 builds); the CPU must also have AVX-512F.
bool Avx512Built();

// The block's sum for `count` candidates at once (their D buffers at bases[j]; the coefficients
// decoded once), added to *out[j].
void ModelBlocksAvx512(const ModelArgs& a, int count, const std::int32_t* const* bases, double* const* out);

// One source's squared distances over a block, in the fixed point, for `count` candidates: the
// source's `components` (1 to 3) rows of kBlockRuns int16 quanta (read once) against each
// candidate's q[j][0..components) (quanta), each difference times root_unit (a power of two:
// the fixed-point unit is its square), rounded to int32 into out[j][0..kBlockRuns). The caller
// makes sure that no sum can overflow (FastEvaluator::FitsFixedPoint).
void SourceBlocksAvx512(const std::int16_t* v, int components, int count, const double* const* q, float root_unit,
                        std::int32_t* const* out);

// Candidates evaluated together (D buffers and decoded coefficients shared).
inline constexpr int kMaxGroup = 4;

}  // namespace astroconv::internal

#endif  // ASTROCONV_CORE_INTERNAL_EVALUATOR_AVX512_H_
