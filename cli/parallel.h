// A fixed pool of worker threads over a list of independent tasks, for the offline commands
// (thread pools live at the program edges, not in core types).
#ifndef ASTROCONV_CLI_PARALLEL_H_
#define ASTROCONV_CLI_PARALLEL_H_

#include <algorithm>
#include <atomic>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "cli/progress.h"

namespace astroconv::cli {

// Runs task(k) for k in [0, count) on `threads` threads. `progress` (may be null) is updated
// by whichever worker finishes a task, under a lock.
inline void ParallelFor(int count, int threads, const std::function<void(int)>& task, Progress* progress,
                        long already = 0) {
  std::atomic<int> next{0};
  std::atomic<long> done{0};
  std::mutex mu;
  auto worker = [&] {
    while (true) {
      const int k = next.fetch_add(1);
      if (k >= count) break;
      task(k);
      const long d = done.fetch_add(1) + 1;
      if (progress) {
        std::lock_guard<std::mutex> lock(mu);
        progress->Update(already + d);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, std::min(threads, count)); ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (progress) progress->Finish(already + done.load());
}

}  // namespace astroconv::cli

#endif  // ASTROCONV_CLI_PARALLEL_H_
