// The joint-angle grid robots move on: every joint turns in whole steps of `step_deg`
// (0.1 deg for SDSS-V). The simulator works in integer steps; the sampler uses the same grid
// to check that the poses robots will actually stop at are collision-free.
#ifndef ASTROCONV_CORE_PLANE_POSE_GRID_H_
#define ASTROCONV_CORE_PLANE_POSE_GRID_H_

#include <cmath>

#include "core/plane/robot.h"

namespace astroconv {

// A pose in grid steps: alpha in [0, steps_per_turn), beta in [0, steps_per_turn].
struct GridPose {
  int alpha = 0;
  int beta = 0;
};

class PoseGrid {
 public:
  // `steps_per_turn` > 0: 3600 for 0.1 deg steps.
  explicit PoseGrid(int steps_per_turn = 3600) : steps_(steps_per_turn) {}

  int steps_per_turn() const { return steps_; }
  double step_deg() const { return 360.0 / steps_; }

  // The nearest grid pose (alpha wraps; beta in [0, steps_per_turn]).
  GridPose Round(const Pose& pose) const {
    int a = static_cast<int>(std::lround(pose.alpha_deg / step_deg())) % steps_;
    if (a < 0) a += steps_;
    int b = static_cast<int>(std::lround(pose.beta_deg / step_deg()));
    if (b < 0) b = 0;
    if (b > steps_) b = steps_;
    return {a, b};
  }
  Pose ToPose(GridPose g) const { return {g.alpha * step_deg(), g.beta * step_deg()}; }

  // The beta range allowed by a parity, in steps: [0, half] or [half, steps_per_turn].
  int BetaMin(Parity p) const { return p == Parity::kClockwise ? 0 : steps_ / 2; }
  int BetaMax(Parity p) const { return p == Parity::kClockwise ? steps_ / 2 : steps_; }

  // Shortest distance between two alpha angles in [0, steps_per_turn), in steps (alpha turns
  // freely).
  int AlphaDistance(int a, int b) const {
    const int d = std::abs(a - b);
    return d > steps_ / 2 ? steps_ - d : d;
  }

 private:
  int steps_;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PLANE_POSE_GRID_H_
