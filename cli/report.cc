#include "cli/report.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "absl/strings/str_format.h"

namespace astroconv::cli {

absl::Status WriteDataFile(const std::string& path, const std::string& header,
                           const std::vector<std::vector<double>>& rows) {
  std::ofstream out(path);
  if (!out) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", path));
  out << "# " << header << "\n";
  for (const auto& row : rows) {
    for (size_t k = 0; k < row.size(); ++k)
      out << (k ? " " : "") << absl::StrFormat("%.6g", row[k]);
    out << "\n";
  }
  return out ? absl::OkStatus() : absl::DataLossError(absl::StrFormat("%s: write failed", path));
}

bool RunGnuplot(const std::string& script_path, const std::string& script) {
  {
    std::ofstream out(script_path);
    out << script;
  }
  const std::string cmd = absl::StrFormat("gnuplot '%s' 2>&1", script_path);
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return false;
  char buf[512];
  std::string output;
  while (fgets(buf, sizeof(buf), p)) output += buf;
  const int rc = pclose(p);
  if (rc != 0) {
    std::fprintf(stderr, "gnuplot failed on %s: %s\n", script_path.c_str(), output.c_str());
    return false;
  }
  return true;
}

std::string Cell(double v, int digits) {
  return std::isfinite(v) ? absl::StrFormat("%.*f", digits, v) : "—";
}

}  // namespace astroconv::cli
