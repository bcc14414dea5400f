// astroconv: the offline program (layout, simulate, dataset, render; later train, evaluate,
// tune, bundle).
#include <cstdio>
#include <string>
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
    "  bundle     inspect | export-libsvm\n"
    "  field      a field of targets for the planner loop: generated, or import --csv\n";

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
  if (command == "layout") return astroconv::cli::LayoutCommand(args);
  if (command == "simulate") return astroconv::cli::SimulateCommand(args);
  if (command == "dataset") return astroconv::cli::DatasetCommand(args);
  if (command == "render") return astroconv::cli::RenderCommand(args);
  if (command == "train") return astroconv::cli::TrainCommand(args);
  if (command == "bundle") return astroconv::cli::BundleCommand(args);
  if (command == "evaluate") return astroconv::cli::EvaluateCommand(args);
  if (command == "tune") return astroconv::cli::TuneCommand(args);
  if (command == "field") return astroconv::cli::FieldCommand(args);
  std::fprintf(stderr, "astroconv: unknown command '%s'\n%s", command.c_str(), kUsage);
  return astroconv::cli::kExitUsage;
}
