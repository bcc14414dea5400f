// Assignment files: the targets a planner gives the robots, one or several assignments in one CSV
// (`simulate --assignment`; issue 13 §3). Columns, in any order (others are ignored):
//   robot_id, x_mm, y_mm   required: every robot of the layout exactly once per assignment;
//   parity                 optional: 0/1 or cw/ccw (default: the given default parity);
//   candidate or run_id    optional: which assignment a row belongs to (any integers; the
//                          assignments are ordered by it; without it the file is one assignment);
//   target_id              optional: the field's target (empty for a sky position); kept.
// `astroconv dataset export` writes run_id,robot_id,x_mm,y_mm,parity,..., so a dataset's runs
// read back as its assignments.
#ifndef ASTROCONV_CORE_PLAN_ASSIGNMENT_FILE_H_
#define ASTROCONV_CORE_PLAN_ASSIGNMENT_FILE_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/plane/focal_plane.h"
#include "core/plane/robot.h"
#include "core/sim/target_sampler.h"

namespace astroconv {

struct AssignmentFile {
  std::vector<long long> candidates;    // the candidate (or run) ids, ascending
  std::vector<Assignment> assignments;  // one per id, targets indexed by robot id
  bool has_parity = false;              // the file had a parity column
};

// Reads `path` for `plane`. Errors: NOT_FOUND for a missing file; INVALID_ARGUMENT naming the
// file and line for a malformed field, an unknown robot, a robot given twice in one assignment,
// and naming the assignment and robot for a robot missing from one.
absl::StatusOr<AssignmentFile> ReadAssignmentCsv(const std::string& path, const FocalPlane& plane,
                                                 Parity default_parity);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PLAN_ASSIGNMENT_FILE_H_
