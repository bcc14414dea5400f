// A fixed pool of worker threads over a list of independent tasks, for the offline commands
// (thread pools live at the program edges, not in core types).
#ifndef ASTROCONV_CLI_PARALLEL_H_
#define ASTROCONV_CLI_PARALLEL_H_

#include <algorithm>
#include <atomic>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "cli/progress.h"
#include "core/base/parallel_runner.h"

namespace astroconv::cli {

// Runs task(k) for k in [0, count) on `threads` threads, in increasing k. `progress` (may be
// null) is updated by whichever worker finishes a task, under a lock. After a task fails no new
// task starts; the result is the failure of the lowest k (every lower k has run by then, so it
// is the same whatever the threads), or OK.
inline absl::Status ParallelFor(int count, int threads,
                                const std::function<absl::Status(int)>& task, Progress* progress,
                                long already = 0) {
  std::atomic<int> next{0};
  std::atomic<long> done{0};
  std::atomic<bool> failed{false};
  std::mutex mu;
  int first_failed = count;
  absl::Status failure;
  auto worker = [&] {
    while (!failed.load()) {
      const int k = next.fetch_add(1);
      if (k >= count) break;
      absl::Status s = task(k);
      std::lock_guard<std::mutex> lock(mu);
      if (!s.ok()) {
        failed.store(true);
        if (k < first_failed) {
          first_failed = k;
          failure = std::move(s);
        }
        continue;
      }
      const long d = done.fetch_add(1) + 1;
      if (progress) progress->Update(already + d);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, std::min(threads, count)); ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (progress) progress->Finish(already + done.load());
  return failure;
}

// A ParallelRunner for the core's computations: ParallelFor on `threads` threads, with a
// progress line per stage (none when `show` is false).
inline ParallelRunner ProgressRunner(int threads, bool show) {
  return [threads, show](std::string_view stage, int count,
                         const std::function<absl::Status(int)>& task) {
    Progress progress(std::string(stage), count, 0, show);
    return ParallelFor(count, threads, task, &progress);
  };
}

}  // namespace astroconv::cli

#endif  // ASTROCONV_CLI_PARALLEL_H_
