// The AVX-512 build of the fast evaluator's inner loop (core/internal/evaluator_avx512.cc).
#ifndef ASTROCONV_CORE_INTERNAL_EVALUATOR_AVX512_H_
#define ASTROCONV_CORE_INTERNAL_EVALUATOR_AVX512_H_

namespace astroconv::internal {

// Whether the AVX-512 loop was compiled in (x86-64 builds); the CPU must also have AVX-512F.
bool Avx512Built();

// sum over r < runs (a multiple of 16) of cf[r] * exp(neg_gamma * sum_t rows[t][r]).
double ModelBlockAvx512(const double* const* rows, int ns, const float* cf, double neg_gamma, int runs);

}  // namespace astroconv::internal

#endif  // ASTROCONV_CORE_INTERNAL_EVALUATOR_AVX512_H_
