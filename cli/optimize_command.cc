// astroconv optimize: the assignment optimizer on a bundle, offline (core/plan/optimizer.h);
// astroconv-client optimize asks the server for the same.
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "core/base/csv.h"
#include "core/base/json_writer.h"
#include "core/base/status_macros.h"
#include "core/plan/assignment_file.h"
#include "core/plan/baseline_planner.h"
#include "core/plan/optimizer.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv optimize --bundle B --field FIELD.csv [--initial A.csv] [--repair D.csv "
    "[--changes K]] [--mode keep-counts|trade] [--seed S] [--budget-ms MS] [--max-moves M] "
    "[--batch N] --out "
    "OUT.csv [--json]";

// The deadlocked robots of a repair file: robot_id, and converged (0/1) when given.
absl::StatusOr<std::vector<int>> ReadDeadlocked(const std::string& path) {
  ASTROCONV_ASSIGN_OR_RETURN(auto table, internal::ReadCsv(path));
  ASTROCONV_ASSIGN_OR_RETURN(auto robot_col, table.Column("robot_id"));
  auto conv = table.Column("converged");
  std::vector<int> out;
  for (size_t r = 0; r < table.rows.size(); ++r) {
    ASTROCONV_ASSIGN_OR_RETURN(auto id, table.Integer(r, robot_col));
    if (conv.ok()) {
      ASTROCONV_ASSIGN_OR_RETURN(auto c, table.Integer(r, *conv));
      if (c != 0) continue;
    }
    out.push_back(static_cast<int>(id));
  }
  return out;
}

}  // namespace

absl::Status OptimizeCommand(const std::vector<std::string>& args) {
  const std::string cmd = "optimize";
  std::vector<FlagSpec> specs = LayoutFlagSpecs();
  for (FlagSpec s : std::vector<FlagSpec>{
           {"bundle", true, "the model bundle"},
           {"field", true, "the field: target_id,x_mm,y_mm,priority"},
           {"initial", true, "start from this assignment (default: the baseline planner's)"},
           {"repair", true,
            "repair: the robots that deadlocked (robot_id[,converged]); changes among them"},
           {"changes", true, "repair: changes to make (default 1)"},
           {"mode", true, "keep-counts (default) or trade"},
           {"seed", true, "seed of the search (default 1)"},
           {"budget-ms", true, "time budget (default 150; 0: --max-moves decides)"},
           {"max-moves", true, "moves to try (default 0: --budget-ms decides)"},
           {"batch", true, "moves evaluated together, 1..64 (default 16)"},
           {"out", true, "the assignment to write: robot_id,x_mm,y_mm,parity,target_id"},
           {"json", false, "print one JSON summary object"},
       }) {
    specs.push_back(s);
  }
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on, ParseOrHelp(cmd, kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();
  if (!flags.positional().empty()) {
    return absl::InvalidArgumentError("unexpected argument '" + flags.positional()[0] + "'");
  }
  for (const char* req : {"bundle", "field", "out"}) {
    if (!flags.Has(req))
      return absl::InvalidArgumentError(absl::StrFormat("--%s is required", req));
  }
  ASTROCONV_ASSIGN_OR_RETURN(auto mode, ParseOptimizeMode(flags.Get("mode", "keep-counts")));
  ASTROCONV_ASSIGN_OR_RETURN(auto seed, flags.UInt64("seed", 1));
  ASTROCONV_ASSIGN_OR_RETURN(auto budget, flags.Double("budget-ms", 150.0, 0.0, 1e9));
  ASTROCONV_ASSIGN_OR_RETURN(auto max_moves, flags.Int("max-moves", 0, 0, 1000000000));
  ASTROCONV_ASSIGN_OR_RETURN(auto batch, flags.Int("batch", 16, 1, 64));
  ASTROCONV_ASSIGN_OR_RETURN(auto changes, flags.Int("changes", 1, 1, 10000));
  if (budget == 0.0 && max_moves == 0)
    return absl::InvalidArgumentError("give --budget-ms or --max-moves a value > 0");
  ASTROCONV_ASSIGN_OR_RETURN(auto bundle, LoadServableBundle(flags.Get("bundle")));
  ASTROCONV_ASSIGN_OR_RETURN(auto plane, LayoutForBundle(flags, *bundle));
  const ArmLengths arms = bundle->info().features.arms;
  const CollisionModel collision = bundle->info().features.collision;
  const bool free_parity = bundle->info().scenario == Scenario::kGeneralized;
  ASTROCONV_ASSIGN_OR_RETURN(auto field, Field::ReadCsv(flags.Get("field"), plane, arms));
  const PlanGeometry geometry(plane, arms, collision);
  ASTROCONV_ASSIGN_OR_RETURN(
      auto evaluator,
      FastEvaluator::Create(bundle, {.threads = 1, .isa = std::nullopt, .prefetch = std::nullopt}));
  PlannedAssignment initial;
  if (flags.Has("initial")) {
    ASTROCONV_ASSIGN_OR_RETURN(auto file,
                               ReadAssignmentCsv(flags.Get("initial"), plane, Parity::kClockwise));
    if (file.assignments.size() != 1) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s holds %d assignments; --initial takes one", flags.Get("initial"),
                          file.assignments.size()));
    }
    ASTROCONV_ASSIGN_OR_RETURN(initial, ToPlanned(file.assignments[0], file.target_ids[0], field));
  } else {
    BaselineOptions bo;
    bo.seed = seed;
    bo.free_parity = free_parity;
    ASTROCONV_ASSIGN_OR_RETURN(auto base, PlanBaseline(field, geometry, bo));
    initial = std::move(base.assignment);
  }
  const AssignmentOptimizer optimizer(*evaluator, field, geometry, free_parity);
  PlannedAssignment result;
  double before = 0, after = 0;
  long long tried = 0, accepted = 0;
  double ms = 0;
  std::vector<RepairChange> repairs;
  if (flags.Has("repair")) {
    ASTROCONV_ASSIGN_OR_RETURN(auto dead, ReadDeadlocked(flags.Get("repair")));
    ASTROCONV_ASSIGN_OR_RETURN(auto r,
                               optimizer.Repair(initial, dead, static_cast<int>(changes), seed));
    result = std::move(r.assignment);
    before = r.objective_before;
    after = r.objective_after;
    repairs = std::move(r.changes);
  } else {
    OptimizerOptions oo;
    oo.mode = mode;
    oo.seed = seed;
    oo.budget_ms = budget;
    oo.max_moves = max_moves;
    oo.batch = static_cast<int>(batch);
    ASTROCONV_ASSIGN_OR_RETURN(auto r, optimizer.Optimize(initial, oo));
    result = std::move(r.assignment);
    before = r.objective_before;
    after = r.objective_after;
    tried = r.moves_tried;
    accepted = r.moves_accepted;
    ms = r.elapsed_ms;
  }
  ASTROCONV_RETURN_IF_ERROR(geometry.Check(result, field));
  ASTROCONV_RETURN_IF_ERROR(WritePlannedCsv(flags.Get("out"), field, {result}));
  const auto counts_before = CountPerPriority(initial, field);
  const auto counts_after = CountPerPriority(result, field);
  if (flags.Has("json")) {
    JsonWriter w;
    w.BeginObject()
        .Key("objective_before")
        .Double(before)
        .Key("objective_after")
        .Double(after)
        .Key("moves_tried")
        .Int(tried)
        .Key("moves_accepted")
        .Int(accepted)
        .Key("elapsed_ms")
        .Double(ms)
        .Key("mode")
        .String(flags.Has("repair") ? "repair" : std::string(OptimizeModeName(mode)))
        .Key("per_priority_before")
        .BeginArray();
    for (int c : counts_before) w.Int(c);
    w.EndArray().Key("per_priority_after").BeginArray();
    for (int c : counts_after) w.Int(c);
    w.EndArray();
    if (flags.Has("repair")) {
      w.Key("changes").BeginArray();
      for (const RepairChange& c : repairs) {
        w.BeginObject().Key("robot").Int(c.robot).Key("action").String(c.give_up ? "give_up"
                                                                                 : "retarget");
        if (!c.give_up)
          w.Key("target_id").Int(field.targets()[static_cast<size_t>(c.new_target)].id);
        w.EndObject();
      }
      w.EndArray();
    }
    w.Key("out").String(flags.Get("out")).EndObject();
    std::printf("%s\n", w.str().c_str());
    return absl::OkStatus();
  }
  std::printf("objective %.3f -> %.3f (%lld moves tried, %lld accepted, %.1f ms) -> %s\n", before,
              after, tried, accepted, ms, flags.Get("out").c_str());
  for (const RepairChange& c : repairs) {
    if (c.give_up)
      std::printf("robot %d: give up its target\n", c.robot);
    else
      std::printf("robot %d: retarget to %lld\n", c.robot,
                  field.targets()[static_cast<size_t>(c.new_target)].id);
  }
  return absl::OkStatus();
}

}  // namespace astroconv::cli
