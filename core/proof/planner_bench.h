// The proof by simulation (issue 13 §5): for each of N random fields, the assignments a planner
// could send, each simulated with the coordination simulator, so that what the predictions buy
// is measured in converged science targets, not in predicted ones.
//
// Per field (seed: the bench's seed and the field's index):
//   baseline   the baseline planner's assignment (core/plan/baseline_planner.h);
//   variants   16 equally good baseline assignments: the baseline and 15 others with other
//              tie-breaks and sky draws (BaselineVariant);
//   ranked     the variant RankAssignments would put first (highest predicted convergence
//              rate: the mean P(converge) over all robots);
//   optimized  the optimizer's assignment from the baseline (core/plan/optimizer.h);
//   oracle     the variant with the most simulated converged science targets (weighted);
//   repair     from the baseline's simulated run: up to `repair_rounds` rounds of one change
//              among the deadlocked robots and a new simulation, by jaeger's rule (a random
//              deadlocked robot given up to a random sky position) and by the optimizer's
//              Repair (the best give-up or retarget by prediction).
// The layer sits above plan and sim: the server links plan, never this.
#ifndef ASTROCONV_CORE_PROOF_PLANNER_BENCH_H_
#define ASTROCONV_CORE_PROOF_PLANNER_BENCH_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/parallel_runner.h"
#include "core/eval/fast_evaluator.h"
#include "core/plan/baseline_planner.h"
#include "core/plan/field.h"
#include "core/plan/optimizer.h"
#include "core/plan/plan_geometry.h"
#include "core/sim/simulator.h"

namespace astroconv {

struct PlannerBenchOptions {
  int fields = 200;
  std::uint64_t seed = 1;
  FieldOptions field;
  int variants = 16;
  double baseline_time_limit_s = 10.0;
  Parity parity = Parity::kClockwise;  // the constrained bundles' parity
  bool free_parity = false;            // generalized bundles
  OptimizerOptions optimizer;          // its seed is replaced by the field's
  int repair_rounds = 5;               // 0: no repair comparison
};

// One assignment's figures.
struct ArmOutcome {
  int science = 0;                // robots given a science target
  int converged_science = 0;      // of those, converged in the simulation
  double converged_weight = 0;    // their priority weights, summed
  int converged = 0;              // every robot converged (sky robots too)
  double predicted_value = 0;     // V = sum w * P over science robots
  double predicted_science = 0;   // sum P over science robots
  double predicted_rate = 0;      // mean P over all robots (RankAssignments' score)
  std::vector<int> per_priority;  // assigned science targets per priority
};

struct FieldOutcome {
  std::uint64_t seed = 0;
  ArmOutcome baseline, ranked, optimized, oracle;
  double spearman = 0.0;  // predicted V vs simulated converged weight over the variants
  double optimize_ms = 0.0;
  long long moves_tried = 0, moves_accepted = 0;
  double baseline_gap = 0.0;
  // Repair: science targets finished after the rounds, and the rounds run.
  int repair_start = 0;  // the baseline's converged science (the deadlocked run)
  int repair_random = 0;
  int repair_optimized = 0;
  int repair_rounds_random = 0, repair_rounds_optimized = 0;
};

// Runs the bench, fields in parallel through `runner`. `evaluator` is the bundle's (created with
// one thread: fields run side by side). Errors: the first failing field's.
absl::StatusOr<std::vector<FieldOutcome>> RunPlannerBench(const PlanGeometry& geometry,
                                                          const Simulator& simulator,
                                                          const FastEvaluator& evaluator,
                                                          const PlannerBenchOptions& options,
                                                          const ParallelRunner& runner);

// Spearman's rank correlation of two samples (average ranks for ties); NaN when either is
// constant or n < 2.
double Spearman(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PROOF_PLANNER_BENCH_H_
