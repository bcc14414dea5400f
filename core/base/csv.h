// A minimal reader for the comma-separated tables astroconv reads (SDSS-V wok tables, dataset
// imports): one header line naming the columns, no quoting, '#' lines ignored.
#ifndef ASTROCONV_CORE_BASE_CSV_H_
#define ASTROCONV_CORE_BASE_CSV_H_

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace astroconv::internal {

struct CsvTable {
  std::string path;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  // 1-based line number of each row in the file, for error messages.
  std::vector<int> line_numbers;

  // Column index of `name`. Error: INVALID_ARGUMENT naming the file and the column.
  absl::StatusOr<int> Column(std::string_view name) const;
  // Field `column` of row `row` as a finite double. Error: INVALID_ARGUMENT naming file, line,
  // column.
  absl::StatusOr<double> Number(size_t row, int column) const;
  absl::StatusOr<long long> Integer(size_t row, int column) const;
};

// Reads a whole table. Errors: NOT_FOUND when the file cannot be opened, INVALID_ARGUMENT for
// an empty file or a row whose field count differs from the header's.
absl::StatusOr<CsvTable> ReadCsv(const std::string& path);

}  // namespace astroconv::internal

#endif  // ASTROCONV_CORE_BASE_CSV_H_
