#include "core/plan/plan_geometry.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"

namespace astroconv {

PlanGeometry::PlanGeometry(const FocalPlane& plane, const ArmLengths& arms,
                           const CollisionModel& collision, int steps_per_turn)
    : plane_(&plane),
      arms_(arms),
      collision_(collision),
      grid_(steps_per_turn),
      near_(static_cast<size_t>(plane.robot_count())),
      fiducials_near_(static_cast<size_t>(plane.robot_count())) {
  for (const auto& [i, j] : plane.RobotPairsWithin(collision.RobotPairRangeMm(arms))) {
    near_[static_cast<size_t>(i)].push_back(j);
    near_[static_cast<size_t>(j)].push_back(i);
  }
  for (auto& n : near_) std::sort(n.begin(), n.end());
  for (const auto& [i, f] : plane.FiducialPairsWithin(collision.FiducialRangeMm(arms)))
    fiducials_near_[static_cast<size_t>(i)].push_back(f);
}

std::optional<Segment> PlanGeometry::Arm(int robot, Vec2 p, Parity parity) const {
  const Vec2 base = plane_->robot(robot).base;
  if (!IsReachable(arms_, base, p)) return std::nullopt;
  auto pose = InverseKinematics(arms_, base, p, parity);
  if (!pose.ok()) return std::nullopt;
  const Segment arm = BetaArm(arms_, base, grid_.ToPose(grid_.Round(*pose)));
  for (int f : fiducials_near_[static_cast<size_t>(robot)]) {
    if (collision_.FiducialCollides(plane_->fiducials()[static_cast<size_t>(f)].position, arm))
      return std::nullopt;
  }
  return arm;
}

bool PlanGeometry::ClearOfOthers(int robot, const Segment& arm, const std::vector<Segment>& arms,
                                 const std::vector<int>& ignore) const {
  for (int j : near_[static_cast<size_t>(robot)]) {
    if (std::find(ignore.begin(), ignore.end(), j) != ignore.end()) continue;
    if (!Clear(arm, arms[static_cast<size_t>(j)])) return false;
  }
  return true;
}

std::optional<PlanGeometry::Sky> PlanGeometry::DrawSky(int robot, Parity parity, bool free_parity,
                                                       const std::vector<Segment>& arms,
                                                       const std::vector<char>& placed, Rng& rng,
                                                       int tries) const {
  const Vec2 base = plane_->robot(robot).base;
  const double r0 = arms_.min_reach_mm(), r1 = arms_.max_reach_mm();
  for (int t = 0; t < tries; ++t) {
    // Uniform in the annulus: r^2 uniform between the radii' squares.
    const double r = std::sqrt(rng.Uniform(r0 * r0, r1 * r1));
    const double th = rng.Uniform(-M_PI, M_PI);
    const Vec2 p{base.x + r * std::cos(th), base.y + r * std::sin(th)};
    const Parity par =
        free_parity ? (rng.Below(2) == 0 ? Parity::kClockwise : Parity::kCounterClockwise) : parity;
    const auto arm = Arm(robot, p, par);
    if (!arm) continue;
    bool clear = true;
    for (int j : near_[static_cast<size_t>(robot)]) {
      if (placed[static_cast<size_t>(j)] && !Clear(*arm, arms[static_cast<size_t>(j)])) {
        clear = false;
        break;
      }
    }
    if (clear) return Sky{p, par, *arm};
  }
  return std::nullopt;
}

absl::StatusOr<std::vector<Segment>> PlanGeometry::Arms(const PlannedAssignment& a) const {
  const int n = robots();
  if (a.robots() != n || static_cast<int>(a.position.size()) != n ||
      static_cast<int>(a.parity.size()) != n) {
    return absl::InvalidArgumentError(
        absl::StrFormat("the assignment has %d robots; the layout has %d", a.robots(), n));
  }
  std::vector<Segment> arms(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const Vec2 p = a.position[static_cast<size_t>(i)];
    const auto arm = Arm(i, p, a.parity[static_cast<size_t>(i)]);
    if (!arm) {
      const Vec2 b = plane_->robot(i).base;
      if (!IsReachable(arms_, b, p)) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "robot %d: position (%.7g, %.7g) is %.7g mm from its base; its reach is %.1f..%.1f mm",
            i, p.x, p.y, std::hypot(p.x - b.x, p.y - b.y), arms_.min_reach_mm(),
            arms_.max_reach_mm()));
      }
      return absl::InvalidArgumentError(
          absl::StrFormat("robot %d: its arm at (%.7g, %.7g) touches a fiducial", i, p.x, p.y));
    }
    arms[static_cast<size_t>(i)] = *arm;
  }
  return arms;
}

absl::Status PlanGeometry::Check(const PlannedAssignment& a, const Field& field) const {
  auto arms = Arms(a);
  if (!arms.ok()) return arms.status();
  const int n = robots();
  std::vector<int> owner(field.targets().size(), -1);
  for (int i = 0; i < n; ++i) {
    const int t = a.target[static_cast<size_t>(i)];
    if (t == kSky) continue;
    if (t < 0 || t >= static_cast<int>(field.targets().size())) {
      return absl::InvalidArgumentError(
          absl::StrFormat("robot %d: target index %d is not in the field", i, t));
    }
    const FieldTarget& ft = field.targets()[static_cast<size_t>(t)];
    if (owner[static_cast<size_t>(t)] >= 0) {
      return absl::InvalidArgumentError(absl::StrFormat("target %d is given to robots %d and %d",
                                                        ft.id, owner[static_cast<size_t>(t)], i));
    }
    owner[static_cast<size_t>(t)] = i;
    const Vec2 p = a.position[static_cast<size_t>(i)];
    if (p.x != ft.position.x || p.y != ft.position.y) {
      return absl::InvalidArgumentError(
          absl::StrFormat("robot %d: its position is not that of its target %d", i, ft.id));
    }
  }
  for (int i = 0; i < n; ++i) {
    for (int j : near_[static_cast<size_t>(i)]) {
      if (j <= i) continue;
      const double c = collision_.RobotClearance((*arms)[static_cast<size_t>(i)],
                                                 (*arms)[static_cast<size_t>(j)]);
      if (c < 0.0) {
        return absl::InvalidArgumentError(
            absl::StrFormat("robots %d and %d collide at their targets (their beta arms are %.3f "
                            "mm inside the %.1f mm buffer)",
                            i, j, -c, collision_.buffer_mm));
      }
    }
  }
  return absl::OkStatus();
}

}  // namespace astroconv
