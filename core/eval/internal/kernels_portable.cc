// The fast evaluator's portable inner loops, built for the compiler's baseline: any CPU, and the
// reference the vector loops are tested against (tests/core/eval/evaluator_test.cc).
#include <cmath>
#include <cstdint>

#include "core/eval/internal/kernels.h"

namespace astroconv::internal {
namespace {

constexpr int kB = kBlockRuns;

// Run r's squared distance in double, squared quanta: `components` rows kB apart against q.
double SquaredDistance(const std::int16_t* v, int components, const double* q, int r) {
  double sum = 0.0;
  for (int k = 0; k < components; ++k) {
    const double diff = static_cast<double>(v[k * kB + r]) - q[k];
    sum += diff * diff;
  }
  return sum;
}

}  // namespace

void SourceBlocksPortable(const std::int16_t* v, int components, int count, const double* const* q,
                          float root_unit, std::int32_t* const* out) {
  const double unit = static_cast<double>(root_unit) * static_cast<double>(root_unit);
  for (int j = 0; j < count; ++j) {
    for (int r = 0; r < kB; ++r)
      out[j][r] =
          static_cast<std::int32_t>(std::nearbyint(SquaredDistance(v, components, q[j], r) * unit));
  }
}

void SourceBlockExact(const std::int16_t* v, int components, const double* q, double* out) {
  for (int r = 0; r < kB; ++r) out[r] = SquaredDistance(v, components, q, r);
}

float CoefAt(const CoefBlock& cb, int r, float pos, float neg, const float*& others) {
  const std::uint64_t bit = std::uint64_t{1} << r;
  if (cb.pos & bit) return pos;
  if (cb.neg & bit) return neg;
  if (cb.other & bit) return *others++;
  return 0.0f;
}

// The same exact sums as the vector loops, exp in double.
void ModelBlocksPortable(const ModelArgs& a, int count, const std::int32_t* const* bases,
                         double* const* out) {
  for (int j = 0; j < count; ++j) {
    const float* others = a.others + a.coef->first_other;
    double sum = 0.0;
    for (int r = 0; r < kB; ++r) {
      const float coef = CoefAt(*a.coef, r, a.pos_value, a.neg_value, others);
      if (coef == 0.0f) continue;
      std::int32_t s = 0;
      for (int t = 0; t < a.ns; ++t) s += bases[j][a.offsets[t] + r];
      sum += static_cast<double>(coef) * std::exp(static_cast<double>(s) * a.neg_gamma_fixed);
    }
    *out[j] += sum;
  }
}

}  // namespace astroconv::internal
