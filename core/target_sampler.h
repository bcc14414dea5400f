// Random target assignments (paper §2.2): each robot gets one reachable target and a parity.
//
// Candidate targets are uniform on the focal-plane disc (theta ~ U[-pi, pi], r^2 ~ U(0, r_max^2),
// centred on the origin); each robot takes a random candidate in its reach annulus. The candidate
// pool is continuous, so a target is used once with probability one, and "uniform on the disc,
// conditioned on the annulus" is sampled directly as uniform on annulus ∩ disc. By default, as
// real SDSS-V assignments are, no two robots' target poses may collide (on the pose grid the
// robots move on): a colliding draw is resampled.
#ifndef ASTROCONV_CORE_TARGET_SAMPLER_H_
#define ASTROCONV_CORE_TARGET_SAMPLER_H_

#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/collision.h"
#include "core/focal_plane.h"
#include "core/pose_grid.h"
#include "core/random.h"
#include "core/robot.h"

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

struct SamplerOptions {
  Scenario scenario = Scenario::kConstrained;
  // The parity every robot gets in the constrained scenario.
  Parity constrained_parity = Parity::kClockwise;
  // Resample targets whose poses collide with an already assigned neighbour or a fiducial.
  bool decollide = true;
  // Focal-plane radius; 0 means "every robot's whole annulus": max base radius + max reach.
  double r_max_mm = 0.0;
  // Draws per robot before the whole assignment is restarted.
  int max_draws_per_robot = 1000;
  int max_restarts = 20;
};

class TargetSampler {
 public:
  TargetSampler(const FocalPlane& plane, const ArmLengths& arms, const CollisionModel& collision,
                const PoseGrid& grid, SamplerOptions options);

  // A new random assignment. Error: RESOURCE_EXHAUSTED when no collision-free assignment was
  // found within the draw limits (a layout too dense for the buffer).
  absl::StatusOr<Assignment> Sample(Rng& rng) const;

  double r_max_mm() const { return r_max_mm_; }

 private:
  const FocalPlane& plane_;
  ArmLengths arms_;
  CollisionModel collision_;
  PoseGrid grid_;
  SamplerOptions options_;
  double r_max_mm_;
  // Per robot: robots close enough to collide, and fiducials close enough to touch.
  std::vector<std::vector<int>> robot_partners_;
  std::vector<std::vector<int>> fiducial_partners_;
};

// The checks a given assignment (a planner's, not the sampler's) must pass before it is
// simulated: one target and parity for each robot of `plane`, each target in its robot's reach,
// and no two robots' beta arms, nor a beta arm and a fiducial, colliding at their target poses
// as the simulator holds them (rounded to `grid`), the rule the sampler's decollide keeps.
// Error: INVALID_ARGUMENT naming the robot (and the other robot or the fiducial).
absl::Status CheckAssignment(const Assignment& assignment, const FocalPlane& plane, const ArmLengths& arms,
                             const CollisionModel& collision, const PoseGrid& grid);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_TARGET_SAMPLER_H_
