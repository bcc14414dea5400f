// planner-bench's computation (core/proof/planner_bench.h) on a small layout: every arm's
// figures are consistent with its definition.
#include "core/proof/planner_bench.h"

#include <cmath>
#include <functional>
#include <thread>
#include <vector>

#include "gtest/gtest.h"
#include "tests/synthetic_bundle.h"

namespace astroconv {
namespace {

TEST(Spearman, RanksWithTies) {
  EXPECT_DOUBLE_EQ(Spearman({1, 2, 3, 4}, {10, 20, 30, 40}), 1.0);
  EXPECT_DOUBLE_EQ(Spearman({1, 2, 3, 4}, {4, 3, 2, 1}), -1.0);
  // Ranks (0.5, 0.5, 2) against (0, 1, 2): r = 0.866.
  EXPECT_NEAR(Spearman({1, 1, 2}, {1, 2, 3}), std::sqrt(3.0) / 2.0, 1e-12);
  EXPECT_TRUE(std::isnan(Spearman({1, 1, 1}, {1, 2, 3})));
  EXPECT_TRUE(std::isnan(Spearman({1}, {1})));
}

TEST(PlannerBench, ArmsAreWhatTheyClaim) {
  const FocalPlane plane = *FocalPlane::Hexagonal(19);
  const auto bundle =
      TrainSyntheticBundle(plane, Scenario::kConstrained, FeatureSet::kPaper, true, 240);
  auto evaluator = FastEvaluator::Create(bundle);
  ASSERT_TRUE(evaluator.ok());
  auto sim = Simulator::Create(plane, SimulatorParams{});
  ASSERT_TRUE(sim.ok());
  const PlanGeometry geo(plane, ArmLengths{}, CollisionModel{});
  PlannerBenchOptions o;
  o.fields = 3;
  o.variants = 4;
  o.optimizer.max_moves = 300;
  o.optimizer.budget_ms = 0;
  o.repair_rounds = 2;
  auto f = RunPlannerBench(geo, *sim, **evaluator, o, SequentialRunner);
  ASSERT_TRUE(f.ok()) << f.status();
  ASSERT_EQ(f->size(), 3u);
  for (const FieldOutcome& x : *f) {
    // The oracle is the best variant by simulation, the ranked one by predicted rate; the
    // baseline is a variant.
    EXPECT_GE(x.oracle.converged_weight, x.baseline.converged_weight);
    EXPECT_GE(x.oracle.converged_weight, x.ranked.converged_weight);
    EXPECT_GE(x.ranked.predicted_rate, x.baseline.predicted_rate);
    // Keep-counts: the optimizer's science is the baseline's, its predicted value no lower.
    EXPECT_EQ(x.optimized.per_priority, x.baseline.per_priority);
    EXPECT_GE(x.optimized.predicted_value, x.baseline.predicted_value);
    EXPECT_EQ(x.optimized.science, x.baseline.science);
    EXPECT_LE(x.optimized.converged_science, x.optimized.science);
    EXPECT_EQ(x.moves_tried, 300);
    EXPECT_LE(x.repair_rounds_random, 2);
    EXPECT_LE(x.repair_rounds_optimized, 2);
    EXPECT_EQ(x.repair_start, x.baseline.converged_science);
  }
  // Fields in parallel give the same figures as in order.
  ParallelRunner two = [](std::string_view, int count,
                          const std::function<absl::Status(int)>& task) {
    std::vector<absl::Status> s(static_cast<size_t>(count));
    std::thread a([&] {
      for (int k = 0; k < count; k += 2) s[static_cast<size_t>(k)] = task(k);
    });
    for (int k = 1; k < count; k += 2) s[static_cast<size_t>(k)] = task(k);
    a.join();
    for (const auto& x : s)
      if (!x.ok()) return x;
    return absl::OkStatus();
  };
  auto g = RunPlannerBench(geo, *sim, **evaluator, o, two);
  ASSERT_TRUE(g.ok());
  for (size_t k = 0; k < f->size(); ++k) {
    EXPECT_EQ((*g)[k].optimized.converged_science, (*f)[k].optimized.converged_science);
    EXPECT_EQ((*g)[k].repair_optimized, (*f)[k].repair_optimized);
    EXPECT_EQ((*g)[k].repair_random, (*f)[k].repair_random);
  }
}

}  // namespace
}  // namespace astroconv
