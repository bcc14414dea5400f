#include "core/plan/assignment_file.h"

#include <map>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "core/base/csv.h"
#include "core/base/status_macros.h"

namespace astroconv {

absl::StatusOr<AssignmentFile> ReadAssignmentCsv(const std::string& path, const FocalPlane& plane,
                                                 Parity default_parity) {
  ASTROCONV_ASSIGN_OR_RETURN(auto table, internal::ReadCsv(path));
  int cols[3];
  const char* names[3] = {"robot_id", "x_mm", "y_mm"};
  for (int c = 0; c < 3; ++c) {
    ASTROCONV_ASSIGN_OR_RETURN(auto col, table.Column(names[c]));
    cols[c] = col;
  }
  auto optional_column = [&](const char* name) {
    auto col = table.Column(name);
    return col.ok() ? *col : -1;
  };
  const int parity_col = optional_column("parity");
  int candidate_col = optional_column("candidate");
  if (candidate_col < 0) candidate_col = optional_column("run_id");
  const size_t robots = static_cast<size_t>(plane.robot_count());
  std::map<long long, Assignment> by_id;
  std::map<long long, std::vector<int>> line_of;  // per assignment, the line of each robot's row
  for (size_t row = 0; row < table.rows.size(); ++row) {
    const int line = table.line_numbers[row];
    long long candidate = 0;
    if (candidate_col >= 0) {
      ASTROCONV_ASSIGN_OR_RETURN(auto c, table.Integer(row, candidate_col));
      candidate = c;
    }
    ASTROCONV_ASSIGN_OR_RETURN(auto robot, table.Integer(row, cols[0]));
    ASTROCONV_ASSIGN_OR_RETURN(auto x, table.Number(row, cols[1]));
    ASTROCONV_ASSIGN_OR_RETURN(auto y, table.Number(row, cols[2]));
    Parity parity = default_parity;
    if (parity_col >= 0) {
      auto p = ParseParity(table.rows[row][static_cast<size_t>(parity_col)]);
      if (!p.ok()) {
        return absl::InvalidArgumentError(
            absl::StrFormat("%s:%d: column 'parity': %s", path, line, p.status().message()));
      }
      parity = *p;
    }
    if (robot < 0 || robot >= static_cast<long long>(robots)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s:%d: robot_id %d is not in layout %s (0..%d)", path, line, robot,
                          plane.name(), robots - 1));
    }
    Assignment& a = by_id[candidate];
    std::vector<int>& lines = line_of[candidate];
    if (a.targets.empty()) {
      a.targets.assign(robots, Vec2{});
      a.parity.assign(robots, default_parity);
      lines.assign(robots, 0);
    }
    const size_t k = static_cast<size_t>(robot);
    if (lines[k] != 0) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s:%d: robot %d is given twice in assignment %d (also line %d)", path,
                          line, robot, candidate, lines[k]));
    }
    lines[k] = line;
    a.targets[k] = {x, y};
    a.parity[k] = parity;
  }
  if (by_id.empty()) return absl::InvalidArgumentError(absl::StrFormat("%s: no rows", path));
  AssignmentFile out;
  out.has_parity = parity_col >= 0;
  for (auto& [id, a] : by_id) {
    const std::vector<int>& lines = line_of[id];
    for (size_t k = 0; k < robots; ++k) {
      if (lines[k] == 0) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "%s: assignment %d has no row for robot %d (every robot exactly once)", path, id, k));
      }
    }
    out.candidates.push_back(id);
    out.assignments.push_back(std::move(a));
  }
  return out;
}

}  // namespace astroconv
