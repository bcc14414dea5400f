// astroconv planner-bench: the proof by simulation that the predictions buy converged science
// targets (core/proof/planner_bench.h), with a report (report.md, figures) and one JSON object.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/parallel.h"
#include "cli/report.h"
#include "core/base/json_writer.h"
#include "core/base/status_macros.h"
#include "core/proof/planner_bench.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv planner-bench --bundle B [--fields N] [--seed S] [--report DIR] [--mode "
    "keep-counts|trade] [--max-moves M] [--budget-ms MS] [--batch N] [--variants V] "
    "[--repair-rounds R] "
    "[--threads T] [--json]";

struct Stat {
  double mean = 0.0, lo = 0.0, hi = 0.0;
};
// Mean and normal 95 % interval of the mean.
Stat MeanCi(const std::vector<double>& v) {
  Stat s;
  if (v.empty()) return s;
  const double n = static_cast<double>(v.size());
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / n;
  double ss = 0.0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  const double se = v.size() > 1 ? std::sqrt(ss / (n - 1.0) / n) : 0.0;
  s.lo = s.mean - 1.96 * se;
  s.hi = s.mean + 1.96 * se;
  return s;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

template <typename F>
std::vector<double> Per(const std::vector<FieldOutcome>& f, F get) {
  std::vector<double> out;
  for (const FieldOutcome& x : f) out.push_back(get(x));
  return out;
}

void ArmJson(JsonWriter& w, const char* name, const std::vector<FieldOutcome>& f,
             const ArmOutcome FieldOutcome::*arm, int robots) {
  auto mean = [&](auto get) {
    return MeanCi(Per(f, [&](const FieldOutcome& x) { return get(x.*arm); })).mean;
  };
  w.Key(name)
      .BeginObject()
      .Key("science")
      .Double(mean([](const ArmOutcome& a) { return a.science; }))
      .Key("converged_science")
      .Double(mean([](const ArmOutcome& a) { return a.converged_science; }))
      .Key("converged_weight")
      .Double(mean([](const ArmOutcome& a) { return a.converged_weight; }))
      .Key("science_rate")
      .Double(mean(
          [&](const ArmOutcome& a) { return static_cast<double>(a.converged_science) / robots; }))
      .Key("convergence_rate")
      .Double(mean([&](const ArmOutcome& a) { return static_cast<double>(a.converged) / robots; }))
      .Key("predicted_science")
      .Double(mean([](const ArmOutcome& a) { return a.predicted_science; }))
      .Key("predicted_value")
      .Double(mean([](const ArmOutcome& a) { return a.predicted_value; }))
      .Key("priority1")
      .Double(
          mean([](const ArmOutcome& a) { return a.per_priority.empty() ? 0 : a.per_priority[0]; }))
      .EndObject();
}

// Relative gains of `arm` over the baseline per field, in % of the baseline's figure.
std::vector<double> Gains(const std::vector<FieldOutcome>& f, const ArmOutcome FieldOutcome::*arm,
                          bool weighted) {
  return Per(f, [&](const FieldOutcome& x) {
    const double b = weighted ? x.baseline.converged_weight : x.baseline.converged_science;
    const double a = weighted ? (x.*arm).converged_weight : (x.*arm).converged_science;
    return b > 0 ? 100.0 * (a - b) / b : 0.0;
  });
}

}  // namespace

absl::Status PlannerBenchCommand(const std::vector<std::string>& args) {
  const std::string cmd = "planner-bench";
  std::vector<FlagSpec> specs = LayoutFlagSpecs();
  for (FlagSpec s : std::vector<FlagSpec>{
           {"bundle", true, "the model bundle the optimizer and the ranking use"},
           {"fields", true, "random fields (default 200)"},
           {"seed", true, "seed of the fields (default 1)"},
           {"targets-per-robot", true, "targets per robot in each field (default 2)"},
           {"priorities", true, "priority levels (default 3)"},
           {"variants", true, "baseline variants per field for ranked and oracle (default 16)"},
           {"mode", true, "optimizer mode: keep-counts (default) or trade"},
           {"max-moves", true, "optimizer moves per field (default 4000; 0: --budget-ms decides)"},
           {"budget-ms", true, "optimizer time per field (default 0: --max-moves decides)"},
           {"batch", true, "optimizer moves evaluated together, 1..64 (default 16)"},
           {"repair-rounds", true, "rounds of the repair comparison (default 5; 0: none)"},
           {"time-limit-s", true, "the baseline solver's time limit (default 10)"},
           {"report", true, "write report.md, data files and figures to this directory"},
       }) {
    specs.push_back(s);
  }
  for (FlagSpec s : SimulatorFlagSpecs()) specs.push_back(s);
  for (FlagSpec s : JobFlagSpecs()) specs.push_back(s);
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on, ParseOrHelp(cmd, kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();
  if (!flags.positional().empty()) {
    return absl::InvalidArgumentError("unexpected argument '" + flags.positional()[0] + "'");
  }
  if (!flags.Has("bundle")) return absl::InvalidArgumentError("--bundle is required");
  PlannerBenchOptions o;
  ASTROCONV_ASSIGN_OR_RETURN(auto fields, flags.Int("fields", 200, 1, 100000));
  ASTROCONV_ASSIGN_OR_RETURN(auto seed, flags.UInt64("seed", 1));
  ASTROCONV_ASSIGN_OR_RETURN(auto per_robot, flags.Double("targets-per-robot", 2.0, 1e-3, 1000.0));
  ASTROCONV_ASSIGN_OR_RETURN(auto priorities, flags.Int("priorities", 3, 1, 100));
  ASTROCONV_ASSIGN_OR_RETURN(auto variants, flags.Int("variants", 16, 1, 256));
  ASTROCONV_ASSIGN_OR_RETURN(auto mode, ParseOptimizeMode(flags.Get("mode", "keep-counts")));
  ASTROCONV_ASSIGN_OR_RETURN(auto max_moves, flags.Int("max-moves", 4000, 0, 100000000));
  ASTROCONV_ASSIGN_OR_RETURN(auto budget, flags.Double("budget-ms", 0.0, 0.0, 1e9));
  ASTROCONV_ASSIGN_OR_RETURN(auto batch, flags.Int("batch", 16, 1, 64));
  ASTROCONV_ASSIGN_OR_RETURN(auto rounds, flags.Int("repair-rounds", 5, 0, 1000));
  ASTROCONV_ASSIGN_OR_RETURN(auto limit, flags.Double("time-limit-s", 10.0, 1e-3, 86400.0));
  ASTROCONV_ASSIGN_OR_RETURN(auto threads, ThreadsFromFlags(flags));
  if (max_moves == 0 && budget == 0.0)
    return absl::InvalidArgumentError("give --max-moves or --budget-ms a value > 0");
  o.fields = static_cast<int>(fields);
  o.seed = seed;
  o.field.targets_per_robot = per_robot;
  o.field.priorities = static_cast<int>(priorities);
  o.variants = static_cast<int>(variants);
  o.optimizer.mode = mode;
  o.optimizer.max_moves = max_moves;
  o.optimizer.budget_ms = budget;
  o.optimizer.batch = static_cast<int>(batch);
  o.repair_rounds = static_cast<int>(rounds);
  o.baseline_time_limit_s = limit;

  ASTROCONV_ASSIGN_OR_RETURN(auto bundle, LoadServableBundle(flags.Get("bundle")));
  const Scenario scenario = bundle->info().scenario;
  o.free_parity = scenario == Scenario::kGeneralized;
  ASTROCONV_ASSIGN_OR_RETURN(auto plane, LayoutForBundle(flags, *bundle));
  ASTROCONV_ASSIGN_OR_RETURN(auto params, SimulatorParamsFromFlags(flags));
  if (params.collision.buffer_mm != bundle->info().features.collision.buffer_mm) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--buffer-mm %.3g differs from the bundle's %.3g",
                        params.collision.buffer_mm, bundle->info().features.collision.buffer_mm));
  }
  ASTROCONV_ASSIGN_OR_RETURN(auto sim, Simulator::Create(plane, params));
  ASTROCONV_ASSIGN_OR_RETURN(
      auto evaluator,
      FastEvaluator::Create(bundle, {.threads = 1, .isa = std::nullopt, .prefetch = std::nullopt}));
  const PlanGeometry geometry(plane, params.arms, params.collision, params.steps_per_turn);
  const bool json = flags.Has("json");
  ASTROCONV_ASSIGN_OR_RETURN(
      auto f, RunPlannerBench(geometry, sim, *evaluator, o,
                              ProgressRunner(threads, !json && !flags.Has("quiet"))));
  const int n = plane.robot_count();

  // The figures.
  const Stat gain = MeanCi(Gains(f, &FieldOutcome::optimized, false));
  const Stat wgain = MeanCi(Gains(f, &FieldOutcome::optimized, true));
  const Stat ranked = MeanCi(Gains(f, &FieldOutcome::ranked, false));
  const Stat oracle = MeanCi(Gains(f, &FieldOutcome::oracle, false));
  const Stat gain_pp = MeanCi(Per(f, [&](const FieldOutcome& x) {
    return 100.0 * (x.optimized.converged_science - x.baseline.converged_science) / n;
  }));
  const Stat pred_pp = MeanCi(Per(f, [&](const FieldOutcome& x) {
    return 100.0 * (x.optimized.predicted_science - x.baseline.predicted_science) / n;
  }));
  const Stat repair = MeanCi(Per(f, [](const FieldOutcome& x) {
    return static_cast<double>(x.repair_optimized - x.repair_random);
  }));
  std::vector<double> rho;
  for (const FieldOutcome& x : f)
    if (std::isfinite(x.spearman)) rho.push_back(x.spearman);
  const double spearman = MeanCi(rho).mean;
  const double ms_p50 = Median(Per(f, [](const FieldOutcome& x) { return x.optimize_ms; }));
  int p1_lost = 0;
  for (const FieldOutcome& x : f)
    if (!x.baseline.per_priority.empty() &&
        x.optimized.per_priority[0] < x.baseline.per_priority[0])
      ++p1_lost;

  if (flags.Has("report")) {
    const std::string dir = flags.Get("report");
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) return absl::PermissionDeniedError(absl::StrFormat("%s: %s", dir, ec.message()));
    std::vector<std::vector<double>> rows;
    for (size_t k = 0; k < f.size(); ++k) {
      const FieldOutcome& x = f[k];
      rows.push_back(
          {static_cast<double>(k), static_cast<double>(x.baseline.converged_science),
           static_cast<double>(x.ranked.converged_science),
           static_cast<double>(x.optimized.converged_science),
           static_cast<double>(x.oracle.converged_science),
           x.optimized.predicted_science - x.baseline.predicted_science,
           static_cast<double>(x.optimized.converged_science - x.baseline.converged_science),
           static_cast<double>(x.repair_random), static_cast<double>(x.repair_optimized),
           x.spearman, x.optimize_ms});
    }
    ASTROCONV_RETURN_IF_ERROR(WriteDataFile(
        dir + "/fields.dat",
        "field baseline ranked optimized oracle predicted_gain simulated_gain repair_random "
        "repair_optimized spearman optimize_ms (converged science targets)",
        rows));
    bool figures = RunGnuplot(
        dir + "/gain.gp",
        absl::StrFormat("set terminal pngcairo size 900,600 noenhanced\nset output '%s/gain.png'\n"
                        "set title 'Converged science targets, optimized - baseline, per field "
                        "(mean %+.2f %%, 95%% CI %+.2f..%+.2f)'\nset xlabel 'field'\nset ylabel "
                        "'gain (targets)'\nset grid y\nset style fill solid 0.7 border -1\n"
                        "set boxwidth 0.8\nset xrange [-0.6:%d.4]\nplot '%s/fields.dat' u 1:7 "
                        "w boxes fc rgb '#22aa77' t 'simulated gain', 0 w l lc 'black' t ''\n",
                        dir, gain.mean, gain.lo, gain.hi, o.fields - 1, dir));
    figures = RunGnuplot(dir + "/predicted.gp",
                         absl::StrFormat(
                             "set terminal pngcairo size 800,700 noenhanced\nset output "
                             "'%s/predicted.png'\nset title 'Gain per field: predicted vs "
                             "simulated (converged science targets)'\nset xlabel 'predicted gain "
                             "(sum of P)'\nset ylabel 'simulated gain'\nset grid\nplot "
                             "'%s/fields.dat' u 6:7 w p pt 7 ps 0.7 t 'fields', x w l dt 2 lc "
                             "'grey' t 'y = x'\n",
                             dir, dir)) &&
              figures;
    std::ofstream md(dir + "/report.md");
    md << absl::StrFormat(
        "# Planner bench\n\n%d fields (seed %d) of %g targets a robot, %d priorities, on %s "
        "(%d robots); bundle `%s` (%s, %d training runs, %ld support vectors); optimizer %s, "
        "%d moves a field; %d baseline variants; %d repair rounds.\n\n",
        o.fields, o.seed, per_robot, o.field.priorities, plane.name(), n, flags.Get("bundle"),
        ScenarioName(scenario), bundle->info().training_runs, bundle->support_vectors(),
        OptimizeModeName(mode), max_moves, o.variants, o.repair_rounds);
    md << "| assignment | science targets | converged science | converged weight | priority-1 "
          "assigned | predicted converged science |\n| --- | --- | --- | --- | --- | --- |\n";
    auto row = [&](const char* name, const ArmOutcome FieldOutcome::*arm) {
      auto m = [&](auto get) {
        return MeanCi(Per(f, [&](const FieldOutcome& x) { return get(x.*arm); })).mean;
      };
      md << absl::StrFormat(
          "| %s | %.1f | %.1f | %.1f | %.1f | %.1f |\n", name,
          m([](const ArmOutcome& a) { return a.science; }),
          m([](const ArmOutcome& a) { return a.converged_science; }),
          m([](const ArmOutcome& a) { return a.converged_weight; }),
          m([](const ArmOutcome& a) { return a.per_priority.empty() ? 0 : a.per_priority[0]; }),
          m([](const ArmOutcome& a) { return a.predicted_science; }));
    };
    row("baseline", &FieldOutcome::baseline);
    row("ranked (best of variants by prediction)", &FieldOutcome::ranked);
    row("optimized", &FieldOutcome::optimized);
    row("oracle (best of variants by simulation)", &FieldOutcome::oracle);
    md << absl::StrFormat(
        "\nGains over the baseline, mean of per-field relative gains with 95 %% CI:\n\n"
        "- optimized: **%+.2f %%** converged science targets (%+.2f..%+.2f), weighted %+.2f %% "
        "(%+.2f..%+.2f); %+.2f pp of the robots (%+.2f..%+.2f); predicted %+.2f pp\n"
        "- ranked: %+.2f %% (%+.2f..%+.2f); oracle: %+.2f %% (%+.2f..%+.2f)\n"
        "- Spearman, predicted value vs simulated weight over each field's variants: %.3f\n"
        "- repair, optimizer's choice - random give-up: %+.2f targets a field (%+.2f..%+.2f)\n"
        "- fields that lost a priority-1 target: %d\n- optimizer time p50: %.1f ms a field\n\n"
        "![gain](gain.png)\n\n![predicted vs simulated](predicted.png)\n",
        gain.mean, gain.lo, gain.hi, wgain.mean, wgain.lo, wgain.hi, gain_pp.mean, gain_pp.lo,
        gain_pp.hi, pred_pp.mean, ranked.mean, ranked.lo, ranked.hi, oracle.mean, oracle.lo,
        oracle.hi, spearman, repair.mean, repair.lo, repair.hi, p1_lost, ms_p50);
    if (!figures) md << "\n(gnuplot failed: figures missing; the data is in fields.dat)\n";
  }

  if (json) {
    JsonWriter w;
    w.BeginObject().Key("fields").Int(o.fields).Key("robots").Int(n);
    ArmJson(w, "baseline", f, &FieldOutcome::baseline, n);
    ArmJson(w, "ranked", f, &FieldOutcome::ranked, n);
    ArmJson(w, "optimized", f, &FieldOutcome::optimized, n);
    ArmJson(w, "oracle", f, &FieldOutcome::oracle, n);
    w.Key("gain_pp")
        .Double(gain_pp.mean)
        .Key("gain_ci95")
        .BeginArray()
        .Double(gain_pp.lo)
        .Double(gain_pp.hi)
        .EndArray();
    w.Key("gain_pct")
        .Double(gain.mean)
        .Key("gain_pct_ci95")
        .BeginArray()
        .Double(gain.lo)
        .Double(gain.hi)
        .EndArray();
    w.Key("weighted_gain_pct")
        .Double(wgain.mean)
        .Key("weighted_gain_pct_ci95")
        .BeginArray()
        .Double(wgain.lo)
        .Double(wgain.hi)
        .EndArray();
    w.Key("ranked_gain_pct").Double(ranked.mean).Key("oracle_gain_pct").Double(oracle.mean);
    w.Key("predicted_gain_pp").Double(pred_pp.mean);
    w.Key("spearman_within_field").Double(spearman);
    w.Key("repair")
        .BeginObject()
        .Key("random")
        .Double(MeanCi(Per(f, [](const FieldOutcome& x) { return double(x.repair_random); })).mean)
        .Key("optimized")
        .Double(
            MeanCi(Per(f, [](const FieldOutcome& x) { return double(x.repair_optimized); })).mean)
        .Key("gain")
        .Double(repair.mean)
        .Key("gain_ci95")
        .BeginArray()
        .Double(repair.lo)
        .Double(repair.hi)
        .EndArray()
        .EndObject();
    w.Key("priority1_lost_fields").Int(p1_lost);
    w.Key("optimize_ms_p50").Double(ms_p50);
    w.Key("mode").String(std::string(OptimizeModeName(mode)));
    w.Key("scenario").String(std::string(ScenarioName(scenario)));
    w.EndObject();
    std::printf("%s\n", w.str().c_str());
  } else {
    std::printf(
        "%d fields: optimized %+.2f %% converged science targets (95%% CI %+.2f..%+.2f), ranked "
        "%+.2f %%, oracle %+.2f %%; predicted %+.2f pp, simulated %+.2f pp; Spearman %.3f; "
        "repair %+.2f targets (%+.2f..%+.2f); optimizer p50 %.1f ms\n",
        o.fields, gain.mean, gain.lo, gain.hi, ranked.mean, oracle.mean, pred_pp.mean, gain_pp.mean,
        spearman, repair.mean, repair.lo, repair.hi, ms_p50);
  }
  return absl::OkStatus();
}

}  // namespace astroconv::cli
