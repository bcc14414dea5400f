// The subcommands of the offline `astroconv` program. Each takes its arguments (after the
// subcommand name) and returns the process exit code (cli/common.h).
#ifndef ASTROCONV_CLI_COMMANDS_H_
#define ASTROCONV_CLI_COMMANDS_H_

#include <cstdint>
#include <string>
#include <vector>

namespace astroconv::cli {

int LayoutCommand(const std::vector<std::string>& args);
int SimulateCommand(const std::vector<std::string>& args);
int DatasetCommand(const std::vector<std::string>& args);
int RenderCommand(const std::vector<std::string>& args);
int TrainCommand(const std::vector<std::string>& args);
int EvaluateCommand(const std::vector<std::string>& args);
int BundleCommand(const std::vector<std::string>& args);
int TuneCommand(const std::vector<std::string>& args);
int FieldCommand(const std::vector<std::string>& args);

// Splits runs 0..n-1 by a seeded shuffle: `fraction` of them held out, the rest for training
// (both ascending).
void SplitRuns(int n, double fraction, std::uint64_t seed, std::vector<int>& train, std::vector<int>& held_out);

}  // namespace astroconv::cli

#endif  // ASTROCONV_CLI_COMMANDS_H_
