// The fast evaluator's inner loops, one file per instruction set, each built for its own (the
// rest of the evaluator for the compiler's baseline), chosen at run time by FastEvaluator::Create:
//   kernels_portable.cc  any CPU (the reference: exp in double);
//   kernels_avx2.cc      -march=x86-64-v3 (AVX2 + FMA), 8 runs a step, and model pairs;
//   kernels_avx512.cc    -march=x86-64-v4 (AVX-512F), 16 runs a step, and model pairs.
// The vector loops give the same bits as each other (the same operations on wider registers).
#ifndef ASTROCONV_CORE_EVAL_INTERNAL_KERNELS_H_
#define ASTROCONV_CORE_EVAL_INTERNAL_KERNELS_H_

#include <cstdint>

namespace astroconv::internal {

// Runs per block: one bit per run in the masks below.
constexpr int kBlockRuns = 64;

// One model's coefficients over one block of runs. Most of a C-SVC's coefficients sit at one of
// its two bounds (93 % of them in the 10,100-run bundle), so each model keeps its two most
// common values (`pos_value`, `neg_value` in ModelArgs) and, per block, which runs have them; the
// rest are listed in order. 32 bytes a model and block instead of 256 as dense floats. (A
// distilled model's SVR coefficients mostly lie between its bounds: listed, 4 bytes each.)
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
// s_r = sum_t rows[t][r] and scale = -gamma * log2(e) per D unit (a sum of two floats,
// scale_hi + scale_lo). s_r is converted to float (exact below 2^24; above, the conversion's
// relative error 2^-24 changes the exponent by at most x * 2^-24 for a term exp(-x), so the term
// by at most 2^-24 * x * exp(-x) <= 0.37 * 2^-24 of its coefficient: D >= 2^24 units is D >= 1 in
// the scaled space); n = round(s_r * scale_hi) and f = s_r * scale - n by two FMAs, one rounding
// each.
struct ModelArgs {
  const int* offsets;  // ns: where the model's source rows start in a candidate's D buffer
  int ns;
  const CoefBlock* coef;
  const float* others;  // the bundle's list of other coefficients (padded by 16 zeros)
  float pos_value, neg_value;
  float scale_hi, scale_lo;  // scale = scale_hi + scale_lo
  double neg_gamma_fixed;    // the portable loop's exp(s * neg_gamma_fixed), in double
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

// The portable loops: the squared distances of any number of components, in the fixed point
// (as SourceBlocksAvx512), and a model's block sum with the exp in double.
void SourceBlocksPortable(const std::int16_t* v, int components, int count, const double* const* q,
                          float root_unit, std::int32_t* const* out);
void ModelBlocksPortable(const ModelArgs& a, int count, const std::int32_t* const* bases,
                         double* const* out);
// One source's squared distances over a block in double, squared quanta (far-out queries).
void SourceBlockExact(const std::int16_t* v, int components, const double* q, double* out);
// Run r's coefficient in a block (`others` advanced past it when it is listed).
float CoefAt(const CoefBlock& cb, int r, float pos, float neg, const float*& others);

// Whether the AVX2 loops were compiled in (x86-64 builds); the CPU must also have AVX2 and FMA.
bool Avx2Built();
// As the portable loops, for 1 to 3 components and a.ns <= 64.
void SourceBlocksAvx2(const std::int16_t* v, int components, int count, const double* const* q,
                      float root_unit, std::int32_t* const* out);
void ModelBlocksAvx2(const ModelArgs& a, int count, const std::int32_t* const* bases,
                     double* const* out);
// As ModelPairAvx512, 8 runs a step (the same sums as ModelBlocksAvx2 gives each model).
void ModelPairAvx2(const ModelArgs& a0, const ModelArgs& a1, const std::int32_t* base0,
                   const std::int32_t* base1, double* out0, double* out1);

// Whether the AVX-512 loops were compiled in (x86-64 builds); the CPU must also have AVX-512F.
bool Avx512Built();

// The block's sum for `count` candidates at once (their D buffers at bases[j]; the coefficients
// decoded once), added to *out[j].
void ModelBlocksAvx512(const ModelArgs& a, int count, const std::int32_t* const* bases,
                       double* const* out);

// Two models with the same source count (a0.ns == a1.ns) over a block, each for one candidate
// (the D buffers at base0, base1: the same candidate or two), interleaved; the same sums as
// ModelBlocksAvx512 gives each, added to *out0, *out1.
void ModelPairAvx512(const ModelArgs& a0, const ModelArgs& a1, const std::int32_t* base0,
                     const std::int32_t* base1, double* out0, double* out1);

// One source's squared distances over a block, in the fixed point, for `count` candidates: the
// source's `components` (1 to 3) rows of kBlockRuns int16 quanta (read once) against each
// candidate's q[j][0..components) (quanta), each difference times root_unit (a power of two:
// the fixed-point unit is its square), rounded to int32 into out[j][0..kBlockRuns). The caller
// makes sure that no sum can overflow (FastEvaluator::FitsFixedPoint).
void SourceBlocksAvx512(const std::int16_t* v, int components, int count, const double* const* q,
                        float root_unit, std::int32_t* const* out);

// Candidates evaluated together (D buffers and decoded coefficients shared).
inline constexpr int kMaxGroup = 4;

}  // namespace astroconv::internal

#endif  // ASTROCONV_CORE_EVAL_INTERNAL_KERNELS_H_
