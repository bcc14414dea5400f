// The subcommands of the offline `astroconv` program. Each takes its arguments (after the
// subcommand name) and returns the process exit code (offline/common.h).
#ifndef ASTROCONV_OFFLINE_COMMANDS_H_
#define ASTROCONV_OFFLINE_COMMANDS_H_

#include <string>
#include <vector>

namespace astroconv::cli {

int LayoutCommand(const std::vector<std::string>& args);
int SimulateCommand(const std::vector<std::string>& args);
int DatasetCommand(const std::vector<std::string>& args);
int RenderCommand(const std::vector<std::string>& args);

}  // namespace astroconv::cli

#endif  // ASTROCONV_OFFLINE_COMMANDS_H_
