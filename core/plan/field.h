// Fields of targets for the planner loop (issue 13 §1): the science targets a target-assignment
// planner chooses among for one observation, each with a priority, and which robots can reach
// each. A field is what the planner has; an Assignment (core/sim/target_sampler.h) is what it
// chose.
//
// Generated fields: `targets_per_robot` x robots targets, uniform over the area the robots cover
// (the union of their reach annuli: a point is drawn uniformly in the disk around the plane and
// kept when some robot reaches it). With the default 2 targets a robot, every point of the
// 487-robot layout's interior is reachable by about 3 robots (an annulus of 1,395 mm^2 over a
// hexagonal cell of 434.6 mm^2: 3.2), as in SDSS-V, where a target is usually reachable by 2-3.
// Priorities 1 (most wanted) .. K: priority k is drawn with probability k / (K (K + 1) / 2), so
// that the more wanted a target, the rarer (K = 3: 1/6, 1/3, 1/2).
#ifndef ASTROCONV_CORE_PLAN_FIELD_H_
#define ASTROCONV_CORE_PLAN_FIELD_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/plane/focal_plane.h"
#include "core/plane/geometry.h"
#include "core/plane/robot.h"

namespace astroconv {

struct FieldTarget {
  long long id = 0;  // the planner's target id, unique in the field
  Vec2 position;     // mm, focal-plane frame
  int priority = 1;  // 1 = most wanted .. priorities()
};

struct FieldOptions {
  double targets_per_robot = 2.0;  // > 0
  int priorities = 3;              // 1 .. 100
};

class Field {
 public:
  // A random field (see the header comment), the same for the same seed. Errors:
  // INVALID_ARGUMENT for options out of range.
  static absl::StatusOr<Field> Generate(const FocalPlane& plane, const ArmLengths& arms,
                                        const FieldOptions& options, std::uint64_t seed);
  // A field from `targets`: those outside every robot's reach are left out and counted in
  // skipped(). Errors: INVALID_ARGUMENT for a duplicate id, a priority below 1 or a coordinate
  // that is not finite, naming the target.
  static absl::StatusOr<Field> FromTargets(const FocalPlane& plane, const ArmLengths& arms,
                                           std::vector<FieldTarget> targets);
  // Reads a CSV with the columns target_id,x_mm,y_mm,priority (any order, others ignored), then
  // FromTargets. Errors: NOT_FOUND for a missing file; INVALID_ARGUMENT naming the file and line
  // of a malformed row.
  static absl::StatusOr<Field> ReadCsv(const std::string& path, const FocalPlane& plane,
                                       const ArmLengths& arms);
  // Writes target_id,x_mm,y_mm,priority, one target a line in field order. Error:
  // PERMISSION_DENIED / DATA_LOSS when the file cannot be written.
  absl::Status WriteCsv(const std::string& path) const;

  const std::vector<FieldTarget>& targets() const { return targets_; }
  int robots() const { return static_cast<int>(targets_of_.size()); }
  // The robots that can reach target k (index into targets()), ascending.
  const std::vector<int>& RobotsReaching(int k) const {
    return robots_reaching_[static_cast<size_t>(k)];
  }
  // The targets (indices) robot r can reach, ascending.
  const std::vector<int>& TargetsOf(int robot) const {
    return targets_of_[static_cast<size_t>(robot)];
  }
  // (robot, target) pairs where the robot can reach the target.
  long long reachable_pairs() const { return reachable_pairs_; }
  // The highest priority number in the field (1 when empty).
  int priorities() const { return priorities_; }
  // Targets given to FromTargets / ReadCsv that no robot reaches (left out).
  int skipped() const { return skipped_; }

 private:
  std::vector<FieldTarget> targets_;
  std::vector<std::vector<int>> robots_reaching_;
  std::vector<std::vector<int>> targets_of_;
  long long reachable_pairs_ = 0;
  int priorities_ = 1;
  int skipped_ = 0;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PLAN_FIELD_H_
