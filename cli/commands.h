// The subcommands of the offline `astroconv` program. Each takes its arguments (after the
// subcommand name) and returns its Status; main turns it into the exit code (cli/common.h
// ExitCode).
#ifndef ASTROCONV_CLI_COMMANDS_H_
#define ASTROCONV_CLI_COMMANDS_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace astroconv::cli {

absl::Status LayoutCommand(const std::vector<std::string>& args);
absl::Status SimulateCommand(const std::vector<std::string>& args);
absl::Status DatasetCommand(const std::vector<std::string>& args);
absl::Status RenderCommand(const std::vector<std::string>& args);
absl::Status TrainCommand(const std::vector<std::string>& args);
absl::Status EvaluateCommand(const std::vector<std::string>& args);
absl::Status BundleCommand(const std::vector<std::string>& args);
absl::Status TuneCommand(const std::vector<std::string>& args);
absl::Status FieldCommand(const std::vector<std::string>& args);
absl::Status AssignCommand(const std::vector<std::string>& args);
absl::Status OptimizeCommand(const std::vector<std::string>& args);
absl::Status PlannerBenchCommand(const std::vector<std::string>& args);
absl::Status PoolCommand(const std::vector<std::string>& args);
absl::Status PoolCommand(const std::vector<std::string>& args);

}  // namespace astroconv::cli

#endif  // ASTROCONV_CLI_COMMANDS_H_
