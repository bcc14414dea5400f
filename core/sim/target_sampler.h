// Random target assignments (paper §2.2): each robot gets one reachable target and a parity.
//
// Candidate targets are uniform on the focal-plane disc (theta ~ U[-pi, pi], r^2 ~ U(0, r_max^2),
// centred on the origin); each robot takes a random candidate in its reach annulus. The candidate
// pool is continuous, so a target is used once with probability one, and "uniform on the disc,
// conditioned on the annulus" is sampled directly as uniform on annulus ∩ disc. By default, as
// real SDSS-V assignments are, no two robots' target poses may collide (on the pose grid the
// robots move on): a colliding draw is resampled.
#ifndef ASTROCONV_CORE_SIM_TARGET_SAMPLER_H_
#define ASTROCONV_CORE_SIM_TARGET_SAMPLER_H_

#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/random.h"
#include "core/plane/assignment.h"
#include "core/plane/collision.h"
#include "core/plane/focal_plane.h"
#include "core/plane/pose_grid.h"
#include "core/plane/robot.h"

namespace astroconv {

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

}  // namespace astroconv

#endif  // ASTROCONV_CORE_SIM_TARGET_SAMPLER_H_
