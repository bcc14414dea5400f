// The baseline planner (issue 13 §2): what SDSS-V's robostrategy does without convergence
// knowledge. It maximises the priority-weighted number of assigned science targets
// (PriorityWeight, core/plan/plan_geometry.h) with each target at most once, each robot at most
// one, and no two robots' target poses within the collision buffer (robostrategy's `w1 + w2 <= 1`
// for every colliding (robot, target) pair), solved exactly as an integer program by COIN-OR CBC
// (Debian's coinor-libcbc-dev; EPL-2.0, so the binaries keep their licence, where GLPK's GPL would
// not; and CBC's clique cuts and probing suit a conflict-graph model, docs/PLANNER.md). Every robot
// left without a science target then gets a random collision-free reachable "sky" position, as
// jaeger gives a robot it gives up.
//
// Ties: robostrategy's solver breaks ties among equal-value assignments as it happens to; here a
// seeded perturbation of at most 1e-3 per variable (below the weights' step of 1 summed over
// every robot) chooses one, so that seeds give the "baseline variants" planner-bench compares.
#ifndef ASTROCONV_CORE_PLAN_BASELINE_PLANNER_H_
#define ASTROCONV_CORE_PLAN_BASELINE_PLANNER_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/plan/field.h"
#include "core/plan/plan_geometry.h"

namespace astroconv {

struct BaselineOptions {
  std::uint64_t seed = 1;  // tie-breaks and sky draws
  // CBC's limit, in CPU seconds of the process times its cores (baseline_planner.cc says
  // why); the best assignment found by then is used.
  double time_limit_s = 10.0;
  Parity parity = Parity::kClockwise;  // every robot's, unless free_parity
  bool free_parity = false;            // generalized bundles: the solver picks each robot's parity
};

struct BaselineResult {
  PlannedAssignment assignment;
  double value = 0.0;             // sum of the assigned targets' weights (no perturbation)
  double bound = 0.0;             // CBC's bound on that value (perturbation removed)
  double gap = 0.0;               // (bound - value) / value, 0 when proven optimal
  bool optimal = false;           // CBC proved it optimal within its tolerance
  int variables = 0;              // (robot, target, parity) choices
  int conflicts = 0;              // colliding pairs of choices
  int science = 0;                // robots with a science target
  std::vector<int> per_priority;  // assigned targets of priority 1..K (index 0: priority 1)
  double solve_s = 0.0;
};

// Errors: INVALID_ARGUMENT for options out of range; INTERNAL when CBC fails or a robot has no
// collision-free sky position.
absl::StatusOr<BaselineResult> PlanBaseline(const Field& field, const PlanGeometry& geometry,
                                            const BaselineOptions& options);

// Gives every robot of `a` whose target is kSky a sky position (the others fixed), in a random
// order drawn from `rng`. Error: INTERNAL naming a robot with no clear position after many draws.
absl::Status PlaceSky(PlannedAssignment& a, const PlanGeometry& geometry, Parity parity,
                      bool free_parity, Rng& rng);

// Another assignment of the baseline's value, as another tie-break of its integer program would
// give: `exchanges` random exchanges that keep every priority's count and every static rule (a
// robot retargeted to an unused target of the same priority, or two robots' targets swapped),
// then every sky robot drawn a new sky position. Seeded; the same seed, the same variant.
absl::StatusOr<PlannedAssignment> BaselineVariant(const PlannedAssignment& baseline,
                                                  const Field& field, const PlanGeometry& geometry,
                                                  Parity parity, bool free_parity,
                                                  std::uint64_t seed, int exchanges);

// Counts of assigned targets per priority 1..K.
std::vector<int> CountPerPriority(const PlannedAssignment& a, const Field& field);
// Sum of the assigned targets' weights.
double AssignedValue(const PlannedAssignment& a, const Field& field);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PLAN_BASELINE_PLANNER_H_
