// Progress of a long job on stderr: a bar with rate and ETA on a terminal, a plain line every
// few seconds otherwise (logs, CI, Slurm).
#ifndef ASTROCONV_CLI_PROGRESS_H_
#define ASTROCONV_CLI_PROGRESS_H_

#include <chrono>
#include <string>

namespace astroconv::cli {

class Progress {
 public:
  // `total` units of work, `already` of them done before this process started.
  Progress(std::string label, long total, long already, bool enabled);
  // Reports that `done` units are now complete (including `already`).
  void Update(long done);
  // Final line.
  void Finish(long done);

 private:
  void Print(long done, bool final_line);

  std::string label_;
  long total_;
  long already_;
  bool enabled_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
};

}  // namespace astroconv::cli

#endif  // ASTROCONV_CLI_PROGRESS_H_
