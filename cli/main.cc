// astroconv: the offline program (layout, simulate, dataset, render, train, evaluate, tune,
// bundle, field, assign, optimize, planner-bench, pool): each command returns a Status, which main
// turns into the exit code.
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "cli/commands.h"
#include "cli/common.h"

namespace {

constexpr char kUsage[] =
    "usage: astroconv COMMAND [flags]   (astroconv COMMAND --help for its flags)\n"
    "commands:\n"
    "  layout     the focal plane: robots, fiducials, neighbourhood types (JSON, CSV)\n"
    "  simulate   coordination runs -> a labelled dataset (HDF5)\n"
    "  dataset    summary | export --csv | import --csv\n"
    "  render     draw one run as PNG or SVG\n"
    "  train      one SVM per robot from a dataset -> a model bundle\n"
    "  evaluate   k-fold cross-validation, SVM vs k-NN, swarm-rate error -> report\n"
    "  tune       grid search of the hyperparameters per neighbourhood type\n"
    "  bundle     inspect | merge | export-libsvm | score\n"
    "  field      a field of targets for the planner loop: generated, or import --csv\n"
    "  assign     the baseline planner: a field -> an assignment (integer program, CBC)\n"
    "  optimize   the assignment optimizer on a bundle: a field -> a better assignment\n"
    "  planner-bench  baseline vs ranked vs optimized vs oracle, simulated -> report\n"
    "  pool       train | decisions: one SVM of the interior robots' pooled rows, a teacher\n"
    "             for train --teacher\n";

}  // namespace

int main(int argc, char** argv) {
  astroconv::cli::SetCommandLine(argc, argv);
  if (argc < 2) {
    std::fputs(kUsage, stderr);
    return astroconv::cli::kExitUsage;
  }
  const std::string command = argv[1];
  const std::vector<std::string> args(argv + 2, argv + argc);
  if (command == "--help" || command == "-h" || command == "help") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  // The name a failure is reported under: the command, with its action where it has actions.
  std::string name = command;
  if (!args.empty() &&
      ((command == "dataset" && (args[0] == "summary" || args[0] == "export" ||
                                 args[0] == "import" || args[0] == "merge")) ||
       (command == "bundle" &&
        (args[0] == "inspect" || args[0] == "export-libsvm" || args[0] == "merge")) ||
       (command == "field" && args[0] == "import"))) {
    name += " " + args[0];
  }
  using Command = absl::Status (*)(const std::vector<std::string>&);
  const std::vector<std::pair<const char*, Command>> commands = {
      {"layout", astroconv::cli::LayoutCommand},
      {"simulate", astroconv::cli::SimulateCommand},
      {"dataset", astroconv::cli::DatasetCommand},
      {"render", astroconv::cli::RenderCommand},
      {"train", astroconv::cli::TrainCommand},
      {"bundle", astroconv::cli::BundleCommand},
      {"evaluate", astroconv::cli::EvaluateCommand},
      {"tune", astroconv::cli::TuneCommand},
      {"field", astroconv::cli::FieldCommand},
      {"assign", astroconv::cli::AssignCommand},
      {"optimize", astroconv::cli::OptimizeCommand},
      {"planner-bench", astroconv::cli::PlannerBenchCommand},
      {"pool", astroconv::cli::PoolCommand},
  };
  for (const auto& [word, run] : commands) {
    if (command == word) return astroconv::cli::ExitCode(name, run(args));
  }
  std::fprintf(stderr, "astroconv: unknown command '%s'\n%s", command.c_str(), kUsage);
  return astroconv::cli::kExitUsage;
}
