#include "core/plane/assignment.h"

#include <cmath>

#include "absl/strings/str_format.h"

namespace astroconv {

std::string_view ScenarioName(Scenario s) {
  return s == Scenario::kConstrained ? "constrained" : "generalized";
}

absl::StatusOr<Scenario> ParseScenario(std::string_view text) {
  if (text == "constrained") return Scenario::kConstrained;
  if (text == "generalized") return Scenario::kGeneralized;
  return absl::InvalidArgumentError(
      absl::StrFormat("scenario must be 'constrained' or 'generalized', got '%s'", text));
}

absl::Status CheckAssignment(const Assignment& assignment, const FocalPlane& plane,
                             const ArmLengths& arms, const CollisionModel& collision,
                             const PoseGrid& grid) {
  const size_t n = static_cast<size_t>(plane.robot_count());
  if (assignment.targets.size() != n || assignment.parity.size() != n) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "the assignment has %d targets; the layout has %d robots", assignment.targets.size(), n));
  }
  std::vector<Segment> beta(n);
  for (size_t i = 0; i < n; ++i) {
    const int id = static_cast<int>(i);
    const Vec2 base = plane.robot(id).base;
    const Vec2 t = assignment.targets[i];
    auto pose = InverseKinematics(arms, base, t, assignment.parity[i]);
    if (!IsReachable(arms, base, t) || !pose.ok()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "robot %d: target (%.7g, %.7g) is %.7g mm from its base; its reach is %.1f..%.1f mm", id,
          t.x, t.y, std::hypot(t.x - base.x, t.y - base.y), arms.min_reach_mm(),
          arms.max_reach_mm()));
    }
    beta[i] = BetaArm(arms, base, grid.ToPose(grid.Round(*pose)));
  }
  for (const auto& [i, j] : plane.RobotPairsWithin(collision.RobotPairRangeMm(arms))) {
    const double c =
        collision.RobotClearance(beta[static_cast<size_t>(i)], beta[static_cast<size_t>(j)]);
    if (c < 0.0) {
      return absl::InvalidArgumentError(
          absl::StrFormat("robots %d and %d collide at their targets (their beta arms are %.3f mm "
                          "inside the %.1f mm buffer)",
                          i, j, -c, collision.buffer_mm));
    }
  }
  for (const auto& [i, f] : plane.FiducialPairsWithin(collision.FiducialRangeMm(arms))) {
    const double c = collision.FiducialClearance(plane.fiducials()[static_cast<size_t>(f)].position,
                                                 beta[static_cast<size_t>(i)]);
    if (c < 0.0) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "robot %d collides with fiducial %d at its target (%.3f mm inside the buffer)", i,
          plane.fiducials()[static_cast<size_t>(f)].id, -c));
    }
  }
  return absl::OkStatus();
}

}  // namespace astroconv
