// Small helpers for the evaluation reports: data files and gnuplot (Debian's gnuplot-nox) to
// draw PNG figures from them.
#ifndef ASTROCONV_CLI_REPORT_H_
#define ASTROCONV_CLI_REPORT_H_

#include <string>
#include <vector>

#include "absl/status/status.h"

namespace astroconv::cli {

// Writes `rows` (whitespace-separated columns) under a '#'-comment header.
absl::Status WriteDataFile(const std::string& path, const std::string& header,
                           const std::vector<std::vector<double>>& rows);

// Runs gnuplot on `script` (written next to the figures as .gp). Returns false, and says why on
// stderr, when gnuplot is missing or fails; the report then lists the data files only.
bool RunGnuplot(const std::string& script_path, const std::string& script);

// A table cell: "0.754" for a fraction, "—" for NaN.
std::string Cell(double v, int digits = 3);

}  // namespace astroconv::cli

#endif  // ASTROCONV_CLI_REPORT_H_
