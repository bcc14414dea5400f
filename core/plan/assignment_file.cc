#include "core/plan/assignment_file.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <unordered_map>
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
  const int target_col = optional_column("target_id");
  int candidate_col = optional_column("candidate");
  if (candidate_col < 0) candidate_col = optional_column("run_id");
  const size_t robots = static_cast<size_t>(plane.robot_count());
  std::map<long long, Assignment> by_id;
  std::map<long long, std::vector<int>> line_of;  // per assignment, the line of each robot's row
  std::map<long long, std::vector<long long>> target_of;  // per assignment, each robot's target_id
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
    long long target_id = kNoTargetId;
    if (target_col >= 0 && !table.rows[row][static_cast<size_t>(target_col)].empty()) {
      ASTROCONV_ASSIGN_OR_RETURN(auto t, table.Integer(row, target_col));
      target_id = t;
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
      target_of[candidate].assign(robots, kNoTargetId);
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
    target_of[candidate][k] = target_id;
  }
  if (by_id.empty()) return absl::InvalidArgumentError(absl::StrFormat("%s: no rows", path));
  AssignmentFile out;
  out.has_parity = parity_col >= 0;
  out.has_target_id = target_col >= 0;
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
    out.target_ids.push_back(std::move(target_of[id]));
  }
  return out;
}

absl::StatusOr<PlannedAssignment> ToPlanned(const Assignment& a, const std::vector<long long>& ids,
                                            const Field& field) {
  std::unordered_map<long long, int> index;
  for (size_t k = 0; k < field.targets().size(); ++k)
    index[field.targets()[k].id] = static_cast<int>(k);
  PlannedAssignment out;
  const size_t n = a.targets.size();
  out.target.assign(n, kSky);
  out.position = a.targets;
  out.parity = a.parity;
  for (size_t i = 0; i < n; ++i) {
    if (i >= ids.size() || ids[i] == kNoTargetId) continue;
    const auto it = index.find(ids[i]);
    if (it == index.end()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "robot %d: target_id %d is not in the field (or no robot reaches it)", i, ids[i]));
    }
    const Vec2 p = field.targets()[static_cast<size_t>(it->second)].position;
    if (std::abs(p.x - a.targets[i].x) > 1e-3 || std::abs(p.y - a.targets[i].y) > 1e-3) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "robot %d: its position (%.6f, %.6f) is not that of target %d (%.6f, %.6f)", i,
          a.targets[i].x, a.targets[i].y, ids[i], p.x, p.y));
    }
    out.target[i] = it->second;
    out.position[i] = p;
  }
  return out;
}

absl::Status WritePlannedCsv(const std::string& path, const Field& field,
                             const std::vector<PlannedAssignment>& assignments,
                             const std::vector<long long>& candidates) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    return absl::PermissionDeniedError(
        absl::StrFormat("cannot write %s: %s", path, std::strerror(errno)));
  }
  const bool with_candidate = !candidates.empty();
  std::fprintf(f, "%srobot_id,x_mm,y_mm,parity,target_id\n", with_candidate ? "candidate," : "");
  for (size_t c = 0; c < assignments.size(); ++c) {
    const PlannedAssignment& a = assignments[c];
    for (int i = 0; i < a.robots(); ++i) {
      const size_t k = static_cast<size_t>(i);
      if (with_candidate) std::fprintf(f, "%lld,", candidates[c]);
      // The shortest text that reads back as the same double.
      char x[32], y[32];
      *std::to_chars(x, x + sizeof(x) - 1, a.position[k].x).ptr = '\0';
      *std::to_chars(y, y + sizeof(y) - 1, a.position[k].y).ptr = '\0';
      std::fprintf(f, "%d,%s,%s,%d,", i, x, y, static_cast<int>(a.parity[k]));
      if (a.target[k] != kSky)
        std::fprintf(f, "%lld", field.targets()[static_cast<size_t>(a.target[k])].id);
      std::fputc('\n', f);
    }
  }
  if (std::fclose(f) != 0) {
    return absl::DataLossError(absl::StrFormat("writing %s failed", path));
  }
  return absl::OkStatus();
}

}  // namespace astroconv
