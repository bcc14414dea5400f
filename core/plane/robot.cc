#include "core/plane/robot.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"

namespace astroconv {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;
constexpr double kReachToleranceMm = 1e-9;

double Rad(double deg) { return deg / kDegPerRad; }

double WrapDeg360(double deg) {
  double w = std::fmod(deg, 360.0);
  if (w < 0.0) w += 360.0;
  if (w >= 360.0) w = 0.0;
  return w;
}

}  // namespace

absl::StatusOr<Parity> ParseParity(std::string_view text) {
  if (text == "0" || text == "cw") return Parity::kClockwise;
  if (text == "1" || text == "ccw") return Parity::kCounterClockwise;
  return absl::InvalidArgumentError(
      absl::StrFormat("parity must be 0 (clockwise) or 1 (counter-clockwise), got '%s'", text));
}

Vec2 ForwardKinematics(const ArmLengths& arms, Vec2 base, const Pose& pose) {
  return BetaArm(arms, base, pose).b;
}

Segment BetaArm(const ArmLengths& arms, Vec2 base, const Pose& pose) {
  const double a = Rad(pose.alpha_deg);
  const double ab = Rad(pose.alpha_deg + pose.beta_deg);
  const Vec2 joint = base + Vec2{arms.alpha_mm * std::cos(a), arms.alpha_mm * std::sin(a)};
  const Vec2 tip = joint + Vec2{arms.beta_mm * std::cos(ab), arms.beta_mm * std::sin(ab)};
  return {joint, tip};
}

bool IsReachable(const ArmLengths& arms, Vec2 base, Vec2 target) {
  const double r = Norm(target - base);
  return r >= arms.min_reach_mm() - kReachToleranceMm &&
         r <= arms.max_reach_mm() + kReachToleranceMm;
}

absl::StatusOr<Pose> InverseKinematics(const ArmLengths& arms, Vec2 base, Vec2 target,
                                       Parity parity) {
  const Vec2 d = target - base;
  const double r = Norm(d);
  if (!IsReachable(arms, base, target)) {
    return absl::OutOfRangeError(absl::StrFormat(
        "target (%.4f, %.4f) is %.4f mm from the base, outside the reach annulus [%.4f, %.4f]",
        target.x, target.y, r, arms.min_reach_mm(), arms.max_reach_mm()));
  }
  const double l1 = arms.alpha_mm;
  const double l2 = arms.beta_mm;
  // Law of cosines for the elbow angle; clamp for targets on the annulus edges.
  const double c = std::clamp((r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2), -1.0, 1.0);
  const double beta0 = std::acos(c);  // [0, pi]: the clockwise solution
  const double beta = parity == Parity::kClockwise ? beta0 : 2.0 * std::numbers::pi - beta0;
  const double alpha =
      std::atan2(d.y, d.x) - std::atan2(l2 * std::sin(beta), l1 + l2 * std::cos(beta));
  return Pose{WrapDeg360(alpha * kDegPerRad), beta * kDegPerRad};
}

}  // namespace astroconv
