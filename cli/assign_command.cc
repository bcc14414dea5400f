// astroconv assign: the baseline planner, what SDSS-V assigns without convergence knowledge
// (core/plan/baseline_planner.h).
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "core/base/json_writer.h"
#include "core/base/status_macros.h"
#include "core/plan/assignment_file.h"
#include "core/plan/baseline_planner.h"
#include "core/plan/field.h"

namespace astroconv::cli {

constexpr char kAssignUsage[] =
    "astroconv assign --field FIELD.csv --out ASSIGNMENT.csv [--layout ...] [--scenario "
    "constrained|generalized] [--parity 0|1] [--seed S] [--time-limit-s T] [--json]";

absl::Status AssignCommand(const std::vector<std::string>& args) {
  const std::string cmd = "assign";
  std::vector<FlagSpec> specs = LayoutFlagSpecs();
  for (FlagSpec s : std::vector<FlagSpec>{
           {"field", true, "the field: target_id,x_mm,y_mm,priority (astroconv field)"},
           {"out", true, "the assignment to write: robot_id,x_mm,y_mm,parity,target_id"},
           {"scenario", true,
            "constrained (every robot at --parity; default) or generalized (parities free)"},
           {"parity", true, "the parity of every robot when constrained: 0 (default) or 1"},
           {"seed", true, "seed of the tie-breaks and the sky positions (default 1)"},
           {"time-limit-s", true, "the solver's time limit in seconds (default 10)"},
           {"buffer-mm", true, "collision buffer radius of the beta arm (default 2.0)"},
           {"fiducial-radius-mm", true, "fiducial radius (default 1.5)"},
           {"json", false, "print one JSON summary object"},
       }) {
    specs.push_back(s);
  }
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on, ParseOrHelp(cmd, kAssignUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.positional().empty()) {
    return absl::InvalidArgumentError("unexpected argument '" + flags.positional()[0] + "'");
  }
  if (!flags.Has("field")) return absl::InvalidArgumentError("--field is required");
  if (!flags.Has("out")) return absl::InvalidArgumentError("--out is required");
  ASTROCONV_ASSIGN_OR_RETURN(auto plane, LayoutFromFlags(flags));
  ASTROCONV_ASSIGN_OR_RETURN(auto sim, SimulatorParamsFromFlags(flags));
  ASTROCONV_ASSIGN_OR_RETURN(
      auto scenario,
      ParseScenario(flags.Has("scenario") ? flags.Get("scenario") : std::string("constrained")));
  ASTROCONV_ASSIGN_OR_RETURN(
      auto parity, ParseParity(flags.Has("parity") ? flags.Get("parity") : std::string("0")));
  ASTROCONV_ASSIGN_OR_RETURN(auto seed, flags.UInt64("seed", 1));
  ASTROCONV_ASSIGN_OR_RETURN(auto limit, flags.Double("time-limit-s", 10.0, 1e-3, 86400.0));
  ASTROCONV_ASSIGN_OR_RETURN(auto field, Field::ReadCsv(flags.Get("field"), plane, sim.arms));
  const PlanGeometry geometry(plane, sim.arms, sim.collision, sim.steps_per_turn);
  BaselineOptions options;
  options.seed = seed;
  options.time_limit_s = limit;
  options.parity = parity;
  options.free_parity = scenario == Scenario::kGeneralized;
  ASTROCONV_ASSIGN_OR_RETURN(auto result, PlanBaseline(field, geometry, options));
  ASTROCONV_RETURN_IF_ERROR(geometry.Check(result.assignment, field));
  ASTROCONV_RETURN_IF_ERROR(WritePlannedCsv(flags.Get("out"), field, {result.assignment}));
  const int sky = plane.robot_count() - result.science;
  if (flags.Has("json")) {
    JsonWriter w;
    w.BeginObject()
        .Key("robots")
        .Int(plane.robot_count())
        .Key("targets")
        .Int(static_cast<long long>(field.targets().size()))
        .Key("science")
        .Int(result.science)
        .Key("sky")
        .Int(sky)
        .Key("per_priority")
        .BeginArray();
    for (int c : result.per_priority) w.Int(c);
    w.EndArray().Key("weights").BeginArray();
    for (int p = 1; p <= field.priorities(); ++p) w.Double(PriorityWeight(p, field.priorities()));
    w.EndArray()
        .Key("value")
        .Double(result.value)
        .Key("bound")
        .Double(result.bound)
        .Key("gap")
        .Double(result.gap)
        .Key("optimal")
        .Bool(result.optimal)
        .Key("variables")
        .Int(result.variables)
        .Key("conflicts")
        .Int(result.conflicts)
        .Key("scenario")
        .String(std::string(ScenarioName(scenario)))
        .Key("seed")
        .Int(static_cast<long long>(seed))
        .Key("solve_s")
        .Double(result.solve_s)
        .Key("out")
        .String(flags.Get("out"))
        .EndObject();
    std::printf("%s\n", w.str().c_str());
    return absl::OkStatus();
  }
  std::printf("%d of %d robots given a science target, %d sky; value %.0f (bound %.2f, gap %.3g%s)",
              result.science, plane.robot_count(), sky, result.value, result.bound, result.gap,
              result.optimal ? ", optimal" : "");
  std::printf("\nper priority:");
  for (size_t k = 0; k < result.per_priority.size(); ++k)
    std::printf(" %zu: %d", k + 1, result.per_priority[k]);
  std::printf("\n%d choices, %d colliding pairs, %.2f s -> %s\n", result.variables,
              result.conflicts, result.solve_s, flags.Get("out").c_str());
  return absl::OkStatus();
}

}  // namespace astroconv::cli
