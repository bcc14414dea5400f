#include "core/proof/planner_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include "absl/strings/str_format.h"
#include "core/base/random.h"
#include "core/base/status_macros.h"

namespace astroconv {
namespace {

std::vector<double> Ranks(const std::vector<double>& v) {
  std::vector<int> idx(v.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(),
            [&](int a, int b) { return v[static_cast<size_t>(a)] < v[static_cast<size_t>(b)]; });
  std::vector<double> r(v.size());
  for (size_t k = 0; k < idx.size();) {
    size_t e = k;
    while (e + 1 < idx.size() &&
           v[static_cast<size_t>(idx[e + 1])] == v[static_cast<size_t>(idx[k])])
      ++e;
    for (size_t m = k; m <= e; ++m)
      r[static_cast<size_t>(idx[m])] = 0.5 * static_cast<double>(k + e);
    k = e + 1;
  }
  return r;
}

// What one field's work needs.
struct Bench {
  const PlanGeometry& geo;
  const Simulator& sim;
  const FastEvaluator& ev;
  const PlannerBenchOptions& opt;
};

absl::StatusOr<RunResult> Simulate(const Bench& b, const PlannedAssignment& a) {
  return b.sim.Run(a.ToAssignment());
}

// The figures of assignment a, simulated (`run`) and predicted.
ArmOutcome Outcome(const Field& field, const PlannedAssignment& a, const RunResult& run,
                   const AssignmentOptimizer& opt) {
  ArmOutcome o;
  std::vector<double> p;
  o.predicted_value = opt.Objective(a, &p);
  o.per_priority = CountPerPriority(a, field);
  double all = 0.0;
  for (int i = 0; i < a.robots(); ++i) {
    const size_t u = static_cast<size_t>(i);
    all += p[u];
    const bool conv = run.robots[u].converged;
    o.converged += conv ? 1 : 0;
    if (a.target[u] == kSky) continue;
    ++o.science;
    o.predicted_science += p[u];
    if (conv) {
      ++o.converged_science;
      o.converged_weight += PriorityWeight(
          field.targets()[static_cast<size_t>(a.target[u])].priority, field.priorities());
    }
  }
  o.predicted_rate = all / a.robots();
  return o;
}

int FinishedScience(const PlannedAssignment& a, const RunResult& run) {
  int n = 0;
  for (int i = 0; i < a.robots(); ++i)
    n += a.target[static_cast<size_t>(i)] != kSky && run.robots[static_cast<size_t>(i)].converged;
  return n;
}

std::vector<int> Deadlocked(const RunResult& run) {
  std::vector<int> d;
  for (size_t i = 0; i < run.robots.size(); ++i)
    if (!run.robots[i].converged) d.push_back(static_cast<int>(i));
  return d;
}

absl::StatusOr<FieldOutcome> RunField(const Bench& b, int k) {
  const PlannerBenchOptions& o = b.opt;
  FieldOutcome out;
  out.seed = RunSeed(o.seed, static_cast<std::uint64_t>(k));
  ASTROCONV_ASSIGN_OR_RETURN(auto field,
                             Field::Generate(b.geo.plane(), b.geo.arms(), o.field, out.seed));
  BaselineOptions bo;
  bo.seed = out.seed;
  bo.time_limit_s = o.baseline_time_limit_s;
  bo.parity = o.parity;
  bo.free_parity = o.free_parity;
  ASTROCONV_ASSIGN_OR_RETURN(auto base, PlanBaseline(field, b.geo, bo));
  out.baseline_gap = base.gap;
  const AssignmentOptimizer opt(b.ev, field, b.geo, o.free_parity);

  // The variants, their predictions and simulations.
  std::vector<PlannedAssignment> variants{base.assignment};
  for (int v = 1; v < o.variants; ++v) {
    ASTROCONV_ASSIGN_OR_RETURN(
        auto a,
        BaselineVariant(base.assignment, field, b.geo, o.parity, o.free_parity,
                        RunSeed(out.seed, static_cast<std::uint64_t>(v)), b.geo.robots() / 4));
    variants.push_back(std::move(a));
  }
  std::vector<ArmOutcome> outcomes;
  std::vector<RunResult> runs;
  for (const PlannedAssignment& a : variants) {
    ASTROCONV_ASSIGN_OR_RETURN(auto run, Simulate(b, a));
    outcomes.push_back(Outcome(field, a, run, opt));
    runs.push_back(std::move(run));
  }
  out.baseline = outcomes[0];
  size_t ranked = 0, oracle = 0;
  std::vector<double> pred, simulated;
  for (size_t v = 0; v < outcomes.size(); ++v) {
    if (outcomes[v].predicted_rate > outcomes[ranked].predicted_rate) ranked = v;
    if (outcomes[v].converged_weight > outcomes[oracle].converged_weight) oracle = v;
    pred.push_back(outcomes[v].predicted_value);
    simulated.push_back(outcomes[v].converged_weight);
  }
  out.ranked = outcomes[ranked];
  out.oracle = outcomes[oracle];
  out.spearman = Spearman(pred, simulated);

  // The optimizer, from the baseline.
  OptimizerOptions oo = o.optimizer;
  oo.seed = out.seed;
  ASTROCONV_ASSIGN_OR_RETURN(auto best, opt.Optimize(base.assignment, oo));
  ASTROCONV_RETURN_IF_ERROR(b.geo.Check(best.assignment, field));
  out.optimize_ms = best.elapsed_ms;
  out.moves_tried = best.moves_tried;
  out.moves_accepted = best.moves_accepted;
  ASTROCONV_ASSIGN_OR_RETURN(auto best_run, Simulate(b, best.assignment));
  out.optimized = Outcome(field, best.assignment, best_run, opt);

  // Repair, from the baseline's run: jaeger's random give-up against the optimizer's choice.
  out.repair_start = FinishedScience(base.assignment, runs[0]);
  out.repair_random = out.repair_optimized = out.repair_start;
  if (o.repair_rounds > 0) {
    Rng rng(RunSeed(out.seed, 0x5e9a1full));
    PlannedAssignment a = base.assignment;
    RunResult run = runs[0];
    for (int r = 0; r < o.repair_rounds; ++r) {
      const std::vector<int> dead = Deadlocked(run);
      if (dead.empty()) break;
      const int robot = dead[rng.Below(dead.size())];
      ASTROCONV_ASSIGN_OR_RETURN(auto arms, b.geo.Arms(a));
      std::vector<char> placed(static_cast<size_t>(a.robots()), 1);
      const auto sky = b.geo.DrawSky(robot, a.parity[static_cast<size_t>(robot)], o.free_parity,
                                     arms, placed, rng, 2000);
      if (!sky) break;
      a.target[static_cast<size_t>(robot)] = kSky;
      a.position[static_cast<size_t>(robot)] = sky->position;
      a.parity[static_cast<size_t>(robot)] = sky->parity;
      ASTROCONV_ASSIGN_OR_RETURN(run, Simulate(b, a));
      ++out.repair_rounds_random;
    }
    out.repair_random = FinishedScience(a, run);
    a = base.assignment;
    run = runs[0];
    for (int r = 0; r < o.repair_rounds; ++r) {
      const std::vector<int> dead = Deadlocked(run);
      if (dead.empty()) break;
      ASTROCONV_ASSIGN_OR_RETURN(
          auto fixed,
          opt.Repair(a, dead, 1, RunSeed(out.seed, static_cast<std::uint64_t>(100 + r))));
      if (fixed.changes.empty()) break;
      a = fixed.assignment;
      ASTROCONV_ASSIGN_OR_RETURN(run, Simulate(b, a));
      ++out.repair_rounds_optimized;
    }
    out.repair_optimized = FinishedScience(a, run);
  }
  return out;
}

}  // namespace

double Spearman(const std::vector<double>& a, const std::vector<double>& b) {
  const size_t n = a.size();
  if (n < 2 || b.size() != n) return std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> ra = Ranks(a), rb = Ranks(b);
  const double ma = std::accumulate(ra.begin(), ra.end(), 0.0) / static_cast<double>(n);
  const double mb = std::accumulate(rb.begin(), rb.end(), 0.0) / static_cast<double>(n);
  double sab = 0, saa = 0, sbb = 0;
  for (size_t k = 0; k < n; ++k) {
    sab += (ra[k] - ma) * (rb[k] - mb);
    saa += (ra[k] - ma) * (ra[k] - ma);
    sbb += (rb[k] - mb) * (rb[k] - mb);
  }
  if (saa == 0.0 || sbb == 0.0) return std::numeric_limits<double>::quiet_NaN();
  return sab / std::sqrt(saa * sbb);
}

absl::StatusOr<std::vector<FieldOutcome>> RunPlannerBench(const PlanGeometry& geometry,
                                                          const Simulator& simulator,
                                                          const FastEvaluator& evaluator,
                                                          const PlannerBenchOptions& options,
                                                          const ParallelRunner& runner) {
  if (options.fields < 1) return absl::InvalidArgumentError("planner-bench needs >= 1 field");
  if (options.variants < 1 || options.variants > 256)
    return absl::InvalidArgumentError("planner-bench's variants must be 1..256");
  if (evaluator.robots() != geometry.robots()) {
    return absl::InvalidArgumentError(absl::StrFormat("the bundle has %d robots; the layout %d",
                                                      evaluator.robots(), geometry.robots()));
  }
  const Bench b{geometry, simulator, evaluator, options};
  std::vector<FieldOutcome> out(static_cast<size_t>(options.fields));
  ASTROCONV_RETURN_IF_ERROR(runner("fields", options.fields, [&](int k) -> absl::Status {
    ASTROCONV_ASSIGN_OR_RETURN(out[static_cast<size_t>(k)], RunField(b, k));
    return absl::OkStatus();
  }));
  return out;
}

}  // namespace astroconv
