// How a core computation runs independent tasks without owning threads: the caller passes a
// ParallelRunner (thread pools live at the program edges: cli/parallel.h ProgressRunner).
#ifndef ASTROCONV_CORE_BASE_PARALLEL_RUNNER_H_
#define ASTROCONV_CORE_BASE_PARALLEL_RUNNER_H_

#include <functional>
#include <string_view>

#include "absl/status/status.h"

namespace astroconv {

// Runs task(k) for k in [0, count), in any order and on any threads, and returns the first
// failure (by k) or OK; `stage` names the work for progress reports.
using ParallelRunner = std::function<absl::Status(std::string_view stage, int count,
                                                  const std::function<absl::Status(int)>& task)>;

// Runs the tasks in order on the caller's thread, stopping at the first failure.
inline absl::Status SequentialRunner(std::string_view, int count,
                                     const std::function<absl::Status(int)>& task) {
  for (int k = 0; k < count; ++k) {
    if (absl::Status s = task(k); !s.ok()) return s;
  }
  return absl::OkStatus();
}

}  // namespace astroconv

#endif  // ASTROCONV_CORE_BASE_PARALLEL_RUNNER_H_
