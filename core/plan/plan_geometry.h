// The static rules a target assignment must keep (issue 13 §2), as a planner checks them before
// any robot moves: every robot's position in its reach, and no two robots' beta arms, nor a beta
// arm and a fiducial, within the collision buffer at their target poses as the simulator holds
// them (rounded to its 0.1-degree grid). The same rule as CheckAssignment (core/plane/
// assignment.h), cut into the pieces a search needs: one robot's arm at one position, and one
// pair at a time.
//
// A robot's place in a planned assignment is a field target (index into Field::targets()) or a
// "sky" position (no science target: a random reachable point clear of its neighbours, as jaeger
// gives a robot it gives up).
#ifndef ASTROCONV_CORE_PLAN_PLAN_GEOMETRY_H_
#define ASTROCONV_CORE_PLAN_PLAN_GEOMETRY_H_

#include <cstdint>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "core/base/random.h"
#include "core/plan/field.h"
#include "core/plane/assignment.h"
#include "core/plane/collision.h"
#include "core/plane/focal_plane.h"
#include "core/plane/pose_grid.h"
#include "core/plane/robot.h"

namespace astroconv {

inline constexpr int kSky = -1;  // PlannedAssignment::target of a robot without a science target

// An assignment as a planner makes it: for robot i, the field target (or kSky), the position and
// the parity. Convertible to the simulator's and the evaluator's Assignment.
struct PlannedAssignment {
  std::vector<int> target;
  std::vector<Vec2> position;
  std::vector<Parity> parity;

  int robots() const { return static_cast<int>(target.size()); }
  Assignment ToAssignment() const { return {position, parity}; }
};

class PlanGeometry {
 public:
  // `steps_per_turn`: the simulator's joint grid (3,600: 0.1 degree).
  PlanGeometry(const FocalPlane& plane, const ArmLengths& arms, const CollisionModel& collision,
               int steps_per_turn = 3600);

  const FocalPlane& plane() const { return *plane_; }
  const ArmLengths& arms() const { return arms_; }
  const CollisionModel& collision() const { return collision_; }
  int robots() const { return plane_->robot_count(); }
  // The robots whose arms can ever touch robot i's (bases within the pair range), ascending.
  const std::vector<int>& Near(int robot) const { return near_[static_cast<size_t>(robot)]; }

  // Robot i's beta arm with its fibre at `p` in `parity`'s half, at the grid pose the simulator
  // would hold; none when p is out of reach or the arm touches a fiducial.
  std::optional<Segment> Arm(int robot, Vec2 p, Parity parity) const;
  // True when the two arms are at least the buffer apart.
  bool Clear(const Segment& a, const Segment& b) const { return !collision_.RobotsCollide(a, b); }

  // Robot i's arm against every robot near it, whose arms `arms` holds
  // (robots listed in `ignore` left out: those being moved together); true when clear.
  bool ClearOfOthers(int robot, const Segment& arm, const std::vector<Segment>& arms,
                     const std::vector<int>& ignore = {}) const;

  // A sky position for robot i: a point drawn uniformly in its reach annulus whose arm (in
  // `parity`, or either when `free_parity`) is clear of fiducials and of every other robot's arm
  // in `arms` (only robots with placed[j] set count). Up to `tries` draws; none when all fail.
  struct Sky {
    Vec2 position;
    Parity parity;
    Segment arm;
  };
  std::optional<Sky> DrawSky(int robot, Parity parity, bool free_parity,
                             const std::vector<Segment>& arms, const std::vector<char>& placed,
                             Rng& rng, int tries = 200) const;

  // The arms of every robot of `a`. Error: INVALID_ARGUMENT naming a robot whose position is out
  // of reach or on a fiducial.
  absl::StatusOr<std::vector<Segment>> Arms(const PlannedAssignment& a) const;
  // Every rule: sizes, reach, fiducials, pairs, the field's once-per-target rule, positions equal
  // to their targets'. Error: INVALID_ARGUMENT naming the robot(s) or the target.
  absl::Status Check(const PlannedAssignment& a, const Field& field) const;

 private:
  const FocalPlane* plane_;
  ArmLengths arms_;
  CollisionModel collision_;
  PoseGrid grid_;
  std::vector<std::vector<int>> near_;
  std::vector<std::vector<int>> fiducials_near_;
};

// The weight of a science target of priority p of K: K + 1 - p (K = 3: 3, 2, 1), so that one
// priority-1 target is worth one priority-2 and one priority-3 target together. The value of an
// assignment, for the baseline and the optimizer alike, is the sum of its science targets'
// weights (expected: each weighted by its robot's P(converge)).
inline double PriorityWeight(int priority, int priorities) {
  return static_cast<double>(priorities + 1 - priority);
}

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PLAN_PLAN_GEOMETRY_H_
