#include "cli/progress.h"

#include <unistd.h>

#include <cstdio>

#include "absl/strings/str_format.h"

namespace astroconv::cli {
namespace {

std::string Duration(double s) {
  if (!(s >= 0) || s > 1e7) return "?";
  const long t = static_cast<long>(s + 0.5);
  if (t >= 3600) return absl::StrFormat("%dh%02dm", t / 3600, (t / 60) % 60);
  if (t >= 60) return absl::StrFormat("%dm%02ds", t / 60, t % 60);
  return absl::StrFormat("%ds", t);
}

}  // namespace

Progress::Progress(std::string label, long total, long already, bool enabled)
    : label_(std::move(label)),
      total_(total),
      already_(already),
      enabled_(enabled),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

void Progress::Update(long done) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_print_).count();
  if (since < (tty_ ? 0.2 : 10.0)) return;
  last_print_ = now;
  Print(done, false);
}

void Progress::Finish(long done) {
  if (!enabled_) return;
  Print(done, true);
}

void Progress::Print(long done, bool final_line) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? static_cast<double>(done - already_) / elapsed : 0.0;
  const double eta = rate > 0 ? static_cast<double>(total_ - done) / rate : -1.0;
  const double frac = total_ > 0 ? static_cast<double>(done) / static_cast<double>(total_) : 1.0;
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(frac * kWidth);
    std::string bar(static_cast<size_t>(filled), '#');
    bar += std::string(static_cast<size_t>(kWidth - filled), '.');
    std::fprintf(stderr, "\r%s [%s] %ld/%ld %5.1f%%  %.1f/s  ETA %s   %s", label_.c_str(),
                 bar.c_str(), done, total_, 100.0 * frac, rate,
                 final_line ? Duration(0).c_str() : Duration(eta).c_str(), final_line ? "\n" : "");
  } else {
    std::fprintf(stderr, "%s: %ld/%ld (%.1f%%), %.1f/s, elapsed %s, ETA %s\n", label_.c_str(), done,
                 total_, 100.0 * frac, rate, Duration(elapsed).c_str(),
                 final_line ? "0s" : Duration(eta).c_str());
  }
  std::fflush(stderr);
}

}  // namespace astroconv::cli
