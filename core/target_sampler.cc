#include "core/target_sampler.h"

#include <cmath>
#include <numbers>
#include <numeric>

#include "absl/status/status.h"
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

TargetSampler::TargetSampler(const FocalPlane& plane, const ArmLengths& arms,
                             const CollisionModel& collision, const PoseGrid& grid,
                             SamplerOptions options)
    : plane_(plane), arms_(arms), collision_(collision), grid_(grid), options_(options) {
  r_max_mm_ = options_.r_max_mm > 0.0 ? options_.r_max_mm
                                      : plane.MaxBaseRadiusMm() + arms.max_reach_mm();
  const size_t n = static_cast<size_t>(plane.robot_count());
  robot_partners_.resize(n);
  fiducial_partners_.resize(n);
  for (auto [i, j] : plane.RobotPairsWithin(collision.RobotPairRangeMm(arms))) {
    robot_partners_[static_cast<size_t>(i)].push_back(j);
    robot_partners_[static_cast<size_t>(j)].push_back(i);
  }
  for (auto [i, f] : plane.FiducialPairsWithin(collision.FiducialRangeMm(arms))) {
    fiducial_partners_[static_cast<size_t>(i)].push_back(f);
  }
}

absl::StatusOr<Assignment> TargetSampler::Sample(Rng& rng) const {
  const size_t n = static_cast<size_t>(plane_.robot_count());
  const double r2_lo = arms_.min_reach_mm() * arms_.min_reach_mm();
  const double r2_hi = arms_.max_reach_mm() * arms_.max_reach_mm();
  Assignment out;
  out.targets.resize(n);
  out.parity.resize(n);
  std::vector<Segment> beta(n);
  std::vector<char> assigned(n);
  std::vector<int> order(n);
  for (int restart = 0; restart <= options_.max_restarts; ++restart) {
    for (size_t i = 0; i < n; ++i) {
      out.parity[i] = options_.scenario == Scenario::kConstrained
                          ? options_.constrained_parity
                          : (rng.Below(2) == 0 ? Parity::kClockwise : Parity::kCounterClockwise);
    }
    std::iota(order.begin(), order.end(), 0);
    for (size_t k = n; k > 1; --k) std::swap(order[k - 1], order[rng.Below(k)]);
    std::fill(assigned.begin(), assigned.end(), 0);
    bool failed = false;
    for (int id : order) {
      const size_t i = static_cast<size_t>(id);
      const Vec2 base = plane_.robot(id).base;
      bool placed = false;
      for (int draw = 0; draw < options_.max_draws_per_robot && !placed; ++draw) {
        const double r = std::sqrt(rng.Uniform(r2_lo, r2_hi));
        const double theta = rng.Uniform(-std::numbers::pi, std::numbers::pi);
        const Vec2 t = base + Vec2{r * std::cos(theta), r * std::sin(theta)};
        if (Norm(t) > r_max_mm_ || !IsReachable(arms_, base, t)) continue;
        auto pose = InverseKinematics(arms_, base, t, out.parity[i]);
        if (!pose.ok()) continue;
        const Segment seg = BetaArm(arms_, base, grid_.ToPose(grid_.Round(*pose)));
        bool clear = true;
        if (options_.decollide) {
          for (int j : robot_partners_[i]) {
            if (assigned[static_cast<size_t>(j)] &&
                collision_.RobotsCollide(seg, beta[static_cast<size_t>(j)])) {
              clear = false;
              break;
            }
          }
          for (int f : fiducial_partners_[i]) {
            if (!clear) break;
            if (collision_.FiducialCollides(plane_.fiducials()[static_cast<size_t>(f)].position, seg)) clear = false;
          }
        }
        if (!clear) continue;
        out.targets[i] = t;
        beta[i] = seg;
        assigned[i] = 1;
        placed = true;
      }
      if (!placed) {
        failed = true;
        break;
      }
    }
    if (!failed) return out;
  }
  return absl::ResourceExhaustedError(absl::StrFormat(
      "no collision-free assignment found after %d restarts (layout %s, buffer %.2f mm)",
      options_.max_restarts, plane_.name(), collision_.buffer_mm));
}

absl::Status CheckAssignment(const Assignment& assignment, const FocalPlane& plane, const ArmLengths& arms,
                             const CollisionModel& collision, const PoseGrid& grid) {
  const size_t n = static_cast<size_t>(plane.robot_count());
  if (assignment.targets.size() != n || assignment.parity.size() != n) {
    return absl::InvalidArgumentError(absl::StrFormat("the assignment has %d targets; the layout has %d robots",
                                                      assignment.targets.size(), n));
  }
  std::vector<Segment> beta(n);
  for (size_t i = 0; i < n; ++i) {
    const int id = static_cast<int>(i);
    const Vec2 base = plane.robot(id).base;
    const Vec2 t = assignment.targets[i];
    auto pose = InverseKinematics(arms, base, t, assignment.parity[i]);
    if (!IsReachable(arms, base, t) || !pose.ok()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "robot %d: target (%.7g, %.7g) is %.7g mm from its base; its reach is %.1f..%.1f mm", id, t.x, t.y,
          std::hypot(t.x - base.x, t.y - base.y), arms.min_reach_mm(), arms.max_reach_mm()));
    }
    beta[i] = BetaArm(arms, base, grid.ToPose(grid.Round(*pose)));
  }
  for (const auto& [i, j] : plane.RobotPairsWithin(collision.RobotPairRangeMm(arms))) {
    const double c = collision.RobotClearance(beta[static_cast<size_t>(i)], beta[static_cast<size_t>(j)]);
    if (c < 0.0) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "robots %d and %d collide at their targets (their beta arms are %.3f mm inside the %.1f mm buffer)", i, j,
          -c, collision.buffer_mm));
    }
  }
  for (const auto& [i, f] : plane.FiducialPairsWithin(collision.FiducialRangeMm(arms))) {
    const double c = collision.FiducialClearance(plane.fiducials()[static_cast<size_t>(f)].position, beta[static_cast<size_t>(i)]);
    if (c < 0.0) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "robot %d collides with fiducial %d at its target (%.3f mm inside the buffer)", i,
          plane.fiducials()[static_cast<size_t>(f)].id, -c));
    }
  }
  return absl::OkStatus();
}

}  // namespace astroconv
