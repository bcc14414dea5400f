// core/model/mlp: the served forward pass gives every row's logit alone, in one order: each
// instruction set's loops give the portable loop's bits, a row's logit is the same in any batch,
// and all of them agree with a double-precision forward pass to float rounding.
#include "core/model/mlp.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include "gtest/gtest.h"

namespace astroconv {
namespace {

Mlp RandomMlp(const std::vector<int>& sizes, std::uint32_t seed) {
  Mlp m;
  m.sizes = sizes;
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, 0.4f);
  m.params.resize(Mlp::ParamCount(sizes));
  for (float& v : m.params) v = g(rng);
  return m;
}

std::vector<float> RandomRows(size_t n, int d, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<float> rows(n * static_cast<size_t>(d));
  for (float& v : rows) v = u(rng);
  return rows;
}

// The forward pass in double, layer by layer (the reference the float loops round).
double ReferenceLogit(const Mlp& m, const float* row) {
  std::vector<double> h(row, row + m.inputs());
  const float* p = m.params.data();
  for (size_t k = 0; k + 1 < m.sizes.size(); ++k) {
    const int ni = m.sizes[k], no = m.sizes[k + 1];
    const float* w = p;
    const float* b = p + static_cast<size_t>(ni) * static_cast<size_t>(no);
    p = b + no;
    std::vector<double> o(static_cast<size_t>(no));
    for (int j = 0; j < no; ++j) {
      double s = b[j];
      for (int i = 0; i < ni; ++i) s += h[static_cast<size_t>(i)] * w[i * no + j];
      o[static_cast<size_t>(j)] = k + 2 < m.sizes.size() ? std::max(s, 0.0) : s;
    }
    h = std::move(o);
  }
  return h[0];
}

const MlpKernel kKernels[] = {MlpKernel::kPortable, MlpKernel::kAvx2, MlpKernel::kAvx512};

TEST(ServedMlp, EveryKernelGivesThePortableBitsForAnyWidthAndRowCount) {
  // Widths on both sides of each loop's register and block sizes (8 for the portable loop's
  // block, 8 and 16 for AVX2's, 16 and 64 for AVX-512's), row counts on both sides of the row
  // groups (4) and of the 64-row chunks.
  const std::vector<std::vector<int>> layouts = {
      {3, 1, 1},           {5, 7, 1},    {32, 128, 128, 64, 1}, {9, 8, 16, 1},
      {17, 33, 65, 15, 1}, {40, 130, 1}, {1, 200, 31, 1}};
  int kernels_run = 0;
  for (size_t l = 0; l < layouts.size(); ++l) {
    const Mlp m = RandomMlp(layouts[l], 11 + static_cast<std::uint32_t>(l));
    for (const size_t n : std::vector<size_t>{1, 2, 3, 4, 5, 9, 63, 64, 65, 130}) {
      const std::vector<float> rows = RandomRows(n, m.inputs(), 7 + static_cast<std::uint32_t>(n));
      std::vector<float> want(n);
      m.Logits(MlpKernel::kPortable, rows.data(), n, want.data());
      for (MlpKernel k : kKernels) {
        if (!MlpKernelAvailable(k)) continue;
        ++kernels_run;
        std::vector<float> got(n, -1.0f);
        m.Logits(k, rows.data(), n, got.data());
        ASSERT_EQ(0, std::memcmp(got.data(), want.data(), n * sizeof(float)))
            << MlpKernelName(k) << " layout " << l << " rows " << n;
      }
      for (size_t r = 0; r < n; ++r) {
        const double ref = ReferenceLogit(m, rows.data() + r * static_cast<size_t>(m.inputs()));
        ASSERT_NEAR(want[r], ref, 1e-4 * (1.0 + std::abs(ref))) << "layout " << l << " row " << r;
      }
    }
  }
  EXPECT_GE(kernels_run, 70);  // the portable loop at least, for every case
}

TEST(ServedMlp, ARowsLogitIsTheSameAloneAsInABatch) {
  const Mlp m = RandomMlp({32, 128, 128, 64, 1}, 3);
  const size_t n = 487;
  const std::vector<float> rows = RandomRows(n, m.inputs(), 5);
  for (MlpKernel k : kKernels) {
    if (!MlpKernelAvailable(k)) continue;
    std::vector<float> batch(n);
    m.Logits(k, rows.data(), n, batch.data());
    for (size_t r = 0; r < n; r += 37) {
      float alone = 0.0f;
      m.Logits(k, rows.data() + r * 32, 1, &alone);
      ASSERT_EQ(0, std::memcmp(&alone, &batch[r], sizeof(float))) << MlpKernelName(k) << " " << r;
    }
    // And a batch that starts elsewhere (other row groups, other chunks).
    std::vector<float> shifted(n - 3);
    m.Logits(k, rows.data() + 3 * 32, n - 3, shifted.data());
    ASSERT_EQ(0, std::memcmp(shifted.data(), batch.data() + 3, (n - 3) * sizeof(float)))
        << MlpKernelName(k);
  }
}

TEST(ServedMlp, TheReluOfANegativeZeroOrANanIsPositiveZero) {
  // 1 -> 1 (ReLU) -> 1 with w 1, b -0, then w 1, b -0: the hidden unit is -0 + x, so a -0 input
  // reaches the ReLU as -0, and the logit is -0 + relu(x): +0 only if the ReLU gave +0.
  Mlp m;
  m.sizes = {1, 1, 1};
  m.params = {1.0f, -0.0f, 1.0f, -0.0f};
  const float rows[] = {-0.0f, std::nanf(""), -2.0f, 3.0f};
  for (MlpKernel k : kKernels) {
    if (!MlpKernelAvailable(k)) continue;
    float out[4];
    m.Logits(k, rows, 4, out);
    for (int r = 0; r < 3; ++r) {
      EXPECT_EQ(out[r], 0.0f) << MlpKernelName(k) << " row " << r;
      EXPECT_FALSE(std::signbit(out[r])) << MlpKernelName(k) << " row " << r;
    }
    EXPECT_EQ(out[3], 3.0f) << MlpKernelName(k);
  }
}

TEST(ServedMlp, KernelsAreNamedAndThePortableOneIsAlwaysThere) {
  EXPECT_STREQ(MlpKernelName(MlpKernel::kPortable), "portable");
  EXPECT_STREQ(MlpKernelName(MlpKernel::kAvx2), "avx2");
  EXPECT_STREQ(MlpKernelName(MlpKernel::kAvx512), "avx512");
  EXPECT_TRUE(MlpKernelAvailable(MlpKernel::kPortable));
  EXPECT_TRUE(MlpKernelAvailable(BestMlpKernel()));
}

}  // namespace
}  // namespace astroconv
