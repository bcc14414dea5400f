// What a planner decides for one observation: a target and a parity for every robot, in one of
// the paper's two scenarios (§2.2), and the static checks such an assignment must pass before the
// robots move.
#ifndef ASTROCONV_CORE_PLANE_ASSIGNMENT_H_
#define ASTROCONV_CORE_PLANE_ASSIGNMENT_H_

#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/plane/collision.h"
#include "core/plane/focal_plane.h"
#include "core/plane/geometry.h"
#include "core/plane/pose_grid.h"
#include "core/plane/robot.h"

namespace astroconv {

enum class Scenario {
  kConstrained,  // one parity for every robot
  kGeneralized,  // an independent random parity for each robot in each run
};

std::string_view ScenarioName(Scenario s);
// "constrained" or "generalized". Error: INVALID_ARGUMENT.
absl::StatusOr<Scenario> ParseScenario(std::string_view text);

// One observation's targets: for robot id i, targets[i] (mm, focal-plane frame) and parity[i].
struct Assignment {
  std::vector<Vec2> targets;
  std::vector<Parity> parity;
};

// The checks a given assignment (a planner's, not the sampler's) must pass before it is
// simulated: one target and parity for each robot of `plane`, each target in its robot's reach,
// and no two robots' beta arms, nor a beta arm and a fiducial, colliding at their target poses
// as the simulator holds them (rounded to `grid`), the rule the sampler's decollide keeps.
// Error: INVALID_ARGUMENT naming the robot (and the other robot or the fiducial).
absl::Status CheckAssignment(const Assignment& assignment, const FocalPlane& plane,
                             const ArmLengths& arms, const CollisionModel& collision,
                             const PoseGrid& grid);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PLANE_ASSIGNMENT_H_
