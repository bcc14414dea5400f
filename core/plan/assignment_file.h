// Assignment files: the targets a planner gives the robots, one or several assignments in one CSV
// (`simulate --assignment`; issue 13 §3). Columns, in any order (others are ignored):
//   robot_id, x_mm, y_mm   required: every robot of the layout exactly once per assignment;
//   parity                 optional: 0/1 or cw/ccw (default: the given default parity);
//   candidate or run_id    optional: which assignment a row belongs to (any integers; the
//                          assignments are ordered by it; without it the file is one assignment);
//   target_id              optional: the field's target (empty for a sky position); kept in
//                          target_ids (kNoTargetId where empty).
// `astroconv dataset export` writes run_id,robot_id,x_mm,y_mm,parity,..., so a dataset's runs
// read back as its assignments.
#ifndef ASTROCONV_CORE_PLAN_ASSIGNMENT_FILE_H_
#define ASTROCONV_CORE_PLAN_ASSIGNMENT_FILE_H_

#include <limits>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/plan/field.h"
#include "core/plan/plan_geometry.h"
#include "core/plane/assignment.h"
#include "core/plane/focal_plane.h"
#include "core/plane/robot.h"

namespace astroconv {

inline constexpr long long kNoTargetId = std::numeric_limits<long long>::min();

struct AssignmentFile {
  std::vector<long long> candidates;               // the candidate (or run) ids, ascending
  std::vector<Assignment> assignments;             // one per id, targets indexed by robot id
  std::vector<std::vector<long long>> target_ids;  // per assignment, per robot (kNoTargetId: sky)
  bool has_parity = false;                         // the file had a parity column
  bool has_target_id = false;                      // the file had a target_id column
};

// Reads `path` for `plane`. Errors: NOT_FOUND for a missing file; INVALID_ARGUMENT naming the
// file and line for a malformed field, an unknown robot, a robot given twice in one assignment,
// and naming the assignment and robot for a robot missing from one.
absl::StatusOr<AssignmentFile> ReadAssignmentCsv(const std::string& path, const FocalPlane& plane,
                                                 Parity default_parity);

// A file's assignment as a planner's: each robot's target_id looked up in `field` (empty: sky).
// Errors: INVALID_ARGUMENT naming the robot for a target_id not in the field or a position that
// is not its target's (1 um tolerance: the file's precision).
absl::StatusOr<PlannedAssignment> ToPlanned(const Assignment& a, const std::vector<long long>& ids,
                                            const Field& field);

// Writes robot_id,x_mm,y_mm,parity,target_id (target_id empty for sky; with `candidates`, a
// leading candidate column, one assignment per id). Positions are written to the last bit
// (the shortest text that reads back the same), so the file reads back as the same assignment.
// Error: PERMISSION_DENIED when the file cannot be written.
absl::Status WritePlannedCsv(const std::string& path, const Field& field,
                             const std::vector<PlannedAssignment>& assignments,
                             const std::vector<long long>& candidates = {});

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PLAN_ASSIGNMENT_FILE_H_
