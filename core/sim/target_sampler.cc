#include "core/sim/target_sampler.h"

#include <cmath>
#include <numbers>
#include <numeric>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"

namespace astroconv {

TargetSampler::TargetSampler(const FocalPlane& plane, const ArmLengths& arms,
                             const CollisionModel& collision, const PoseGrid& grid,
                             SamplerOptions options)
    : plane_(plane), arms_(arms), collision_(collision), grid_(grid), options_(options) {
  r_max_mm_ =
      options_.r_max_mm > 0.0 ? options_.r_max_mm : plane.MaxBaseRadiusMm() + arms.max_reach_mm();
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
            if (collision_.FiducialCollides(plane_.fiducials()[static_cast<size_t>(f)].position,
                                            seg))
              clear = false;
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

}  // namespace astroconv
