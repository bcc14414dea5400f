// core/learn/mlp: the forward pass against a hand-computed network, a rule no linear model
// separates learnt from its rows, determinism for a seed, and the errors.
#include "core/learn/mlp.h"

#include <cmath>
#include <random>
#include <thread>

#include "core/learn/metrics.h"
#include "gtest/gtest.h"

namespace astroconv {
namespace {

TEST(Mlp, LogitsOfAHandSetNetwork) {
  // 2 -> 2 (ReLU) -> 1. W0 = [[1, -1], [2, 0.5]], b0 = [0, -1]; W1 = [[3], [-2]], b1 = [0.25].
  Mlp m;
  m.sizes = {2, 2, 1};
  m.params = {1, -1, 2, 0.5f, 0, -1, 3, -2, 0.25f};
  ASSERT_EQ(Mlp::ParamCount(m.sizes), m.params.size());
  const float rows[] = {1, 1, -1, 2, 0, 0};
  float out[3];
  m.Logits(rows, 3, out);
  // (1, 1): hidden (3, -0.5) -> (3, 0): 9.25. (-1, 2): hidden (3, 1) -> (3, 1): 7.25.
  // (0, 0): hidden (0, -1) -> (0, 0): 0.25.
  EXPECT_FLOAT_EQ(out[0], 9.25f);
  EXPECT_FLOAT_EQ(out[1], 7.25f);
  EXPECT_FLOAT_EQ(out[2], 0.25f);
}

// y = 1 when x0 and x1 have the same sign (XOR of the signs: no line separates it).
void SignRule(size_t n, std::uint64_t seed, std::vector<float>& rows,
              std::vector<std::uint8_t>& labels) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  rows.clear();
  labels.clear();
  for (size_t i = 0; i < n; ++i) {
    const float a = u(rng), b = u(rng), noise = u(rng);
    rows.insert(rows.end(), {a, b, noise});
    labels.push_back(a * b > 0 ? 1 : 0);
  }
}

TEST(Mlp, LearnsARuleNoLineSeparatesAndIsDeterministic) {
  std::vector<float> rows, vrows;
  std::vector<std::uint8_t> labels, vlabels;
  SignRule(20000, 1, rows, labels);
  SignRule(2000, 2, vrows, vlabels);
  MlpParams p;
  p.hidden = {16, 16};
  p.epochs = 10;
  p.batch = 64;
  p.learning_rate = 5e-3;
  int heard = 0;
  auto fit = TrainMlp(rows, labels, vrows, vlabels, 3, p, [&](int epoch, const MlpEpoch& e) {
    EXPECT_EQ(epoch, ++heard);
    EXPECT_GE(e.validation_auc, 0.0);
  });
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_EQ(heard, 10);
  ASSERT_EQ(fit->epochs.size(), 10u);
  ASSERT_GE(fit->best_epoch, 1);
  ASSERT_LE(fit->best_epoch, 10);
  const MlpEpoch& best = fit->epochs[static_cast<size_t>(fit->best_epoch - 1)];
  for (const MlpEpoch& e : fit->epochs) EXPECT_GE(e.validation_logloss, best.validation_logloss);
  EXPECT_GT(best.validation_auc, 0.98);
  // The kept parameters are the best epoch's: their validation AUC is the one recorded.
  std::vector<float> z(vlabels.size());
  fit->mlp.Logits(vrows.data(), vlabels.size(), z.data());
  EXPECT_NEAR(RocAuc(std::vector<double>(z.begin(), z.end()), vlabels), best.validation_auc, 1e-9);
  // Fresh rows of the rule.
  std::vector<float> trows;
  std::vector<std::uint8_t> tlabels;
  SignRule(2000, 3, trows, tlabels);
  std::vector<float> tz(tlabels.size());
  fit->mlp.Logits(trows.data(), tlabels.size(), tz.data());
  int right = 0;
  for (size_t i = 0; i < tz.size(); ++i) right += (tz[i] > 0) == (tlabels[i] == 1) ? 1 : 0;
  EXPECT_GT(right, 1850) << right << " of 2000";
  // The same seed, the same parameters, on one thread or two; another seed, others.
  auto again = TrainMlp(rows, labels, vrows, vlabels, 3, p, {});
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->mlp.params, fit->mlp.params);
  const ParallelRunner two_threads = [](std::string_view, int count,
                                        const std::function<absl::Status(int)>& task) {
    std::vector<absl::Status> status(static_cast<size_t>(count));
    std::vector<std::thread> threads;
    for (int k = 0; k < count; ++k)
      threads.emplace_back([&, k] { status[static_cast<size_t>(k)] = task(k); });
    for (std::thread& t : threads) t.join();
    for (const absl::Status& s : status)
      if (!s.ok()) return s;
    return absl::OkStatus();
  };
  auto threaded = TrainMlp(rows, labels, vrows, vlabels, 3, p, {}, two_threads);
  ASSERT_TRUE(threaded.ok());
  EXPECT_EQ(threaded->mlp.params, fit->mlp.params);
  p.seed = 2;
  auto other = TrainMlp(rows, labels, vrows, vlabels, 3, p, {});
  ASSERT_TRUE(other.ok());
  EXPECT_NE(other->mlp.params, fit->mlp.params);
}

TEST(Mlp, RefusesWhatItCannotFit) {
  std::vector<float> rows, vrows;
  std::vector<std::uint8_t> labels, vlabels;
  SignRule(100, 1, rows, labels);
  SignRule(10, 2, vrows, vlabels);
  const MlpParams ok;
  EXPECT_TRUE(TrainMlp(rows, labels, vrows, vlabels, 3, MlpParams{{4}, 1, 10, 1e-3, 1}, {}).ok());
  EXPECT_EQ(TrainMlp({}, {}, vrows, vlabels, 3, ok, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(TrainMlp(rows, labels, {}, {}, 3, ok, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(TrainMlp(rows, labels, vrows, vlabels, 2, ok, {}).status().code(),
            absl::StatusCode::kInvalidArgument);  // 300 values are not 100 rows of 2
  for (const MlpParams& bad : {MlpParams{{}, 1, 10, 1e-3, 1}, MlpParams{{4}, 0, 10, 1e-3, 1},
                               MlpParams{{4}, 1, 0, 1e-3, 1}, MlpParams{{4}, 1, 10, 0.0, 1},
                               MlpParams{{0}, 1, 10, 1e-3, 1}}) {
    EXPECT_EQ(TrainMlp(rows, labels, vrows, vlabels, 3, bad, {}).status().code(),
              absl::StatusCode::kInvalidArgument);
  }
  // A learning rate that blows the weights up is reported, not returned as a model.
  auto diverged = TrainMlp(rows, labels, vrows, vlabels, 3, MlpParams{{8}, 2, 10, 1e30, 1}, {});
  EXPECT_EQ(diverged.status().code(), absl::StatusCode::kInternal) << diverged.status();
}

}  // namespace
}  // namespace astroconv
