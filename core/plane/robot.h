// Kinematics of one astrobot: a planar two-arm (rotational-rotational) positioner.
// The alpha arm turns about the robot's base, the beta arm about the alpha arm's tip, and the
// fibre sits at the beta arm's tip (paper eq. 1). Only the beta arm can touch other robots.
#ifndef ASTROCONV_CORE_PLANE_ROBOT_H_
#define ASTROCONV_CORE_PLANE_ROBOT_H_

#include <cstdint>
#include <string_view>

#include "absl/status/statusor.h"
#include "core/plane/geometry.h"

namespace astroconv {

// Which way the beta arm opens from the folded pose (beta = 180 deg). Paper §2.2: 0 means
// clockwise (beta decreasing into [0, 180]), 1 counter-clockwise (beta in [180, 360]). A robot
// keeps its parity's half of the beta range for the whole run.
enum class Parity : std::uint8_t { kClockwise = 0, kCounterClockwise = 1 };

// Parses "0"/"1" (also "cw"/"ccw"). Error: INVALID_ARGUMENT.
absl::StatusOr<Parity> ParseParity(std::string_view text);

// Joint angles in degrees: alpha in [0, 360), beta in [0, 360].
struct Pose {
  double alpha_deg = 0.0;
  double beta_deg = 180.0;
};

// The folded formation every run starts from.
inline constexpr Pose kFoldedPose{0.0, 180.0};

struct ArmLengths {
  double alpha_mm = 7.4;
  double beta_mm = 15.0;

  double min_reach_mm() const { return beta_mm - alpha_mm; }
  double max_reach_mm() const { return alpha_mm + beta_mm; }
};

// Fibre position of a robot whose base is at `base` (eq. 1).
Vec2 ForwardKinematics(const ArmLengths& arms, Vec2 base, const Pose& pose);

// The beta arm as a segment, from the beta joint (alpha tip) to the fibre.
Segment BetaArm(const ArmLengths& arms, Vec2 base, const Pose& pose);

// True when `target` lies in the reach annulus min_reach <= |target - base| <= max_reach.
bool IsReachable(const ArmLengths& arms, Vec2 base, Vec2 target);

// The pose that puts the fibre on `target` with the beta arm in `parity`'s half.
// alpha is returned in [0, 360), beta in [0, 180] (clockwise) or [180, 360] (counter-clockwise).
// Error: OUT_OF_RANGE when the target is outside the reach annulus (beyond a 1e-9 mm tolerance).
absl::StatusOr<Pose> InverseKinematics(const ArmLengths& arms, Vec2 base, Vec2 target,
                                       Parity parity);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PLANE_ROBOT_H_
