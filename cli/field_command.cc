// astroconv field: a field of targets for the planner loop, generated or imported
// (core/plan/field.h).
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "core/base/json_writer.h"
#include "core/base/status_macros.h"
#include "core/plan/field.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv field [--layout ...] [--targets-per-robot D] [--priorities K] [--seed S] --out "
    "FIELD.csv [--json]\n"
    "       astroconv field import --csv FILE [--layout ...] [--out FIELD.csv] [--json]";

// The summary both forms print: counts, and the targets per priority.
void PrintSummary(const Field& field, const std::string& out, bool json, bool imported) {
  std::vector<long long> per_priority(static_cast<size_t>(field.priorities()), 0);
  for (const FieldTarget& t : field.targets()) ++per_priority[static_cast<size_t>(t.priority - 1)];
  const int n = static_cast<int>(field.targets().size());
  const double mean = n > 0 ? static_cast<double>(field.reachable_pairs()) / n : 0.0;
  if (json) {
    JsonWriter w;
    w.BeginObject()
        .Key("targets")
        .Int(n)
        .Key("robots")
        .Int(field.robots())
        .Key("reachable_pairs")
        .Int(field.reachable_pairs())
        .Key("mean_robots_per_target")
        .Double(mean)
        .Key("priorities")
        .Int(field.priorities())
        .Key("targets_per_priority")
        .BeginArray();
    for (long long c : per_priority) w.Int(c);
    w.EndArray();
    if (imported) w.Key("skipped").Int(field.skipped());
    if (!out.empty()) w.Key("out").String(out);
    w.EndObject();
    std::printf("%s\n", w.str().c_str());
    return;
  }
  std::printf(
      "field of %d targets for %d robots: %lld reachable (robot, target) pairs, %.2f robots per "
      "target",
      n, field.robots(), field.reachable_pairs(), mean);
  if (imported) std::printf("; %d targets out of every robot's reach skipped", field.skipped());
  std::printf("\ntargets per priority (1 = most wanted):");
  for (size_t k = 0; k < per_priority.size(); ++k)
    std::printf(" %zu: %lld", k + 1, per_priority[k]);
  std::printf("%s\n", out.empty() ? "" : (" -> " + out).c_str());
}

absl::Status Import(const std::vector<std::string>& args) {
  const std::string cmd = "field import";
  std::vector<FlagSpec> specs = LayoutFlagSpecs();
  specs.push_back({"csv", true, "the field: target_id,x_mm,y_mm,priority (1 = most wanted)"});
  specs.push_back({"out", true, "write the field without the targets no robot reaches"});
  specs.push_back({"json", false, "print one JSON summary object"});
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on, ParseOrHelp(cmd, kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.positional().empty()) {
    return absl::InvalidArgumentError("unexpected argument '" + flags.positional()[0] + "'");
  }
  if (!flags.Has("csv")) return absl::InvalidArgumentError("--csv is required");
  ASTROCONV_ASSIGN_OR_RETURN(auto plane, LayoutFromFlags(flags));
  auto field = Field::ReadCsv(flags.Get("csv"), plane, ArmLengths{});
  // A malformed row exits 2 (INVALID_ARGUMENT, as dataset import's), a missing file 1.
  if (!field.ok()) return field.status();
  if (flags.Has("out")) {
    ASTROCONV_RETURN_IF_ERROR(field->WriteCsv(flags.Get("out")));
  }
  PrintSummary(*field, flags.Get("out"), flags.Has("json"), true);
  return absl::OkStatus();
}

}  // namespace

absl::Status FieldCommand(const std::vector<std::string>& args) {
  if (!args.empty() && args[0] == "import")
    return Import(std::vector<std::string>(args.begin() + 1, args.end()));
  const std::string cmd = "field";
  std::vector<FlagSpec> specs = LayoutFlagSpecs();
  for (FlagSpec s : std::vector<FlagSpec>{
           {"targets-per-robot", true,
            "targets in the field per robot (default 2: ~3 robots reach a point)"},
           {"priorities", true,
            "priority levels, 1 = most wanted; level k drawn with weight k (default 3)"},
           {"seed", true, "seed of the field (default 1)"},
           {"out", true, "the field CSV to write: target_id,x_mm,y_mm,priority"},
           {"json", false, "print one JSON summary object"},
       }) {
    specs.push_back(s);
  }
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on, ParseOrHelp(cmd, kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.positional().empty()) {
    return absl::InvalidArgumentError("unexpected argument '" + flags.positional()[0] + "'");
  }
  if (!flags.Has("out")) return absl::InvalidArgumentError("--out is required");
  ASTROCONV_ASSIGN_OR_RETURN(auto plane, LayoutFromFlags(flags));
  ASTROCONV_ASSIGN_OR_RETURN(auto per_robot, flags.Double("targets-per-robot", 2.0, 1e-3, 1000.0));
  ASTROCONV_ASSIGN_OR_RETURN(auto priorities, flags.Int("priorities", 3, 1, 100));
  ASTROCONV_ASSIGN_OR_RETURN(auto seed, flags.UInt64("seed", 1));
  FieldOptions options;
  options.targets_per_robot = per_robot;
  options.priorities = static_cast<int>(priorities);
  ASTROCONV_ASSIGN_OR_RETURN(auto field, Field::Generate(plane, ArmLengths{}, options, seed));
  ASTROCONV_RETURN_IF_ERROR(field.WriteCsv(flags.Get("out")));
  PrintSummary(field, flags.Get("out"), flags.Has("json"), false);
  return absl::OkStatus();
}

}  // namespace astroconv::cli
