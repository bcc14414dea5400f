// The assignment optimizer (issue 13 §4): a local search, from the baseline or any valid
// assignment, for the assignment of highest expected value
//   V = sum over robots with a science target of PriorityWeight(priority) * P(converge),
// P from the bundle's calibrated models through the serving evaluator.
//
// Moves, each keeping every static rule of the baseline (PlanGeometry): retarget a robot to an
// unused target it reaches (in keep-counts mode, where that would lower a priority's count, with
// a neighbour moved from a target of the new priority to one of the old); swap two robots' targets
// where each reaches the other's; give a robot's target up for a sky position (its neighbours may
// gain more); draw a sky robot a new sky position; retarget two neighbours together (each to an
// unused target or the other's, where neither could move alone); flip a robot's parity (only where
// parities are free: generalized bundles). Each move is drawn around the least likely to converge
// of a few random robots. Search: batches of random moves (seeded) are evaluated
// together as variants of the current assignment (FastEvaluator::EvaluateVariants: only the models
// whose neighbourhood a move changed are computed), and the best of a batch is taken when it raises
// V: the best first, then every other improving move of the batch that touches none of the
// models the moves taken before it touched (their gains add up exactly) and still keeps every
// rule, so that one evaluation may take several moves far apart on the plane.
//
// Modes: kKeepCounts keeps, for every priority, at least as many assigned targets as the initial
// assignment (so the baseline's science is never traded); kTrade may give targets up or change
// their priorities when V rises: it maximises expected converged weight, not assigned weight.
//
// Repair (the telescope's case, where jaeger gives up a random deadlocked robot): given an
// assignment and the robots that deadlocked in a real run, choose the change among the
// deadlocked robots (give up for sky, or retarget) that maximises V.
//
// Budgets: `max_moves` moves tried, or `budget_ms` of wall time, whichever ends first. The same
// seed and move budget give the same assignment; a time budget cuts the same sequence of moves
// wherever time runs out.
#ifndef ASTROCONV_CORE_PLAN_OPTIMIZER_H_
#define ASTROCONV_CORE_PLAN_OPTIMIZER_H_

#include <cstdint>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/eval/fast_evaluator.h"
#include "core/plan/field.h"
#include "core/plan/plan_geometry.h"

namespace astroconv {

enum class OptimizeMode { kKeepCounts, kTrade };
std::string_view OptimizeModeName(OptimizeMode mode);  // "keep-counts", "trade"
// Error: INVALID_ARGUMENT naming the accepted values.
absl::StatusOr<OptimizeMode> ParseOptimizeMode(std::string_view text);

struct OptimizerOptions {
  OptimizeMode mode = OptimizeMode::kKeepCounts;
  std::uint64_t seed = 1;
  long long max_moves = 0;   // moves to try; 0: no limit (budget_ms decides)
  double budget_ms = 150.0;  // 0: no limit (max_moves decides); both 0 is an error
  int batch = 16;            // moves evaluated together, 1..64
};

struct OptimizeResult {
  PlannedAssignment assignment;
  double objective_before = 0.0;  // V of the initial assignment
  double objective_after = 0.0;
  long long moves_tried = 0;
  long long moves_accepted = 0;  // may exceed evaluations: a batch's compatible moves
  long long evaluations = 0;     // batches of moves evaluated
  double elapsed_ms = 0.0;
  std::vector<double> probability;  // P(converge) of every robot in the result
};

struct RepairChange {
  int robot = 0;
  bool give_up = false;  // true: to sky; false: retargeted to new_target
  int old_target = kSky;
  int new_target = kSky;
};

struct RepairResult {
  PlannedAssignment assignment;
  std::vector<RepairChange> changes;
  double objective_before = 0.0;
  double objective_after = 0.0;
};

class AssignmentOptimizer {
 public:
  // `evaluator`, `field` and `geometry` must outlive the optimizer; the evaluator's bundle must
  // be for geometry's layout. `free_parity`: flips allowed and sky draws of either parity (a
  // generalized bundle).
  AssignmentOptimizer(const FastEvaluator& evaluator, const Field& field,
                      const PlanGeometry& geometry, bool free_parity);

  // Errors: INVALID_ARGUMENT for an initial assignment that breaks a static rule (naming the
  // robot) or options out of range.
  absl::StatusOr<OptimizeResult> Optimize(const PlannedAssignment& initial,
                                          const OptimizerOptions& options) const;

  // Up to `changes` changes, one at a time, each the best over the deadlocked robots with a
  // science target (give up: `sky_draws` sky positions tried; retarget: every unused target in
  // reach). Errors: INVALID_ARGUMENT for an invalid assignment or a robot id out of range.
  absl::StatusOr<RepairResult> Repair(const PlannedAssignment& assignment,
                                      const std::vector<int>& deadlocked, int changes,
                                      std::uint64_t seed, int sky_draws = 4) const;

  // V of an assignment, and its robots' probabilities in `probability` when not null.
  double Objective(const PlannedAssignment& a, std::vector<double>* probability = nullptr) const;

 private:
  const FastEvaluator* evaluator_;
  const Field* field_;
  const PlanGeometry* geometry_;
  bool free_parity_;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PLAN_OPTIMIZER_H_
