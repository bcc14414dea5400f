#include "core/base/csv.h"

#include <charconv>
#include <cmath>
#include <fstream>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace astroconv::internal {

absl::StatusOr<int> CsvTable::Column(std::string_view name) const {
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  return absl::InvalidArgumentError(
      absl::StrFormat("%s: no column '%s' in the header", path, name));
}

absl::StatusOr<double> CsvTable::Number(size_t row, int column) const {
  const std::string& field = rows[row][static_cast<size_t>(column)];
  double value = 0.0;
  const char* end = field.data() + field.size();
  auto [ptr, ec] = std::from_chars(field.data(), end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s:%d: column '%s': '%s' is not a finite number", path, line_numbers[row],
                        header[static_cast<size_t>(column)], field));
  }
  return value;
}

absl::StatusOr<long long> CsvTable::Integer(size_t row, int column) const {
  const std::string& field = rows[row][static_cast<size_t>(column)];
  long long value = 0;
  const char* end = field.data() + field.size();
  auto [ptr, ec] = std::from_chars(field.data(), end, value);
  if (ec != std::errc() || ptr != end) {
    return absl::InvalidArgumentError(absl::StrFormat("%s:%d: column '%s': '%s' is not an integer",
                                                      path, line_numbers[row],
                                                      header[static_cast<size_t>(column)], field));
  }
  return value;
}

absl::StatusOr<CsvTable> ReadCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrFormat("%s: cannot open file", path));
  CsvTable table;
  table.path = path;
  std::string line;
  int line_number = 0;
  bool have_header = false;
  while (std::getline(in, line)) {
    ++line_number;
    absl::string_view view = absl::StripTrailingAsciiWhitespace(line);
    if (view.empty() || view.front() == '#') continue;
    std::vector<std::string> fields = absl::StrSplit(view, ',');
    for (auto& f : fields) f = std::string(absl::StripAsciiWhitespace(f));
    if (!have_header) {
      table.header = std::move(fields);
      have_header = true;
      continue;
    }
    if (fields.size() != table.header.size()) {
      return absl::InvalidArgumentError(absl::StrFormat("%s:%d: %d fields, the header has %d", path,
                                                        line_number, fields.size(),
                                                        table.header.size()));
    }
    table.rows.push_back(std::move(fields));
    table.line_numbers.push_back(line_number);
  }
  if (!have_header) return absl::InvalidArgumentError(absl::StrFormat("%s: empty file", path));
  return table;
}

}  // namespace astroconv::internal
