// One run of the decentralized coordination planner the paper's data comes from: every robot
// starts folded and, step by step, is attracted to its target pose and repelled by the beta arms
// of nearby robots and by fiducials, under a hard no-collision constraint. Some robots deadlock;
// the run says which robots converged. docs/SIMULATOR.md gives the rules and the parameters.
//
// The simulator is deterministic: the same assignment gives the same result on any thread.
// A Simulator is immutable after construction; Run() may be called from many threads at once.
#ifndef ASTROCONV_CORE_SIM_SIMULATOR_H_
#define ASTROCONV_CORE_SIM_SIMULATOR_H_

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/plane/collision.h"
#include "core/plane/focal_plane.h"
#include "core/plane/pose_grid.h"
#include "core/plane/robot.h"
#include "core/sim/target_sampler.h"

namespace astroconv {

struct SimulatorParams {
  ArmLengths arms;
  CollisionModel collision;
  // Joint step (0.1 deg) and time step (0.25 s, only used to report times).
  int steps_per_turn = 3600;
  double dt_s = 0.25;
  // Potential of a robot: attraction_per_deg * (|d_alpha| + |d_beta|) in degrees, plus
  // repulsion_gain * (range / c - 1)^2 for every beta arm or fiducial at clearance c < range.
  double attraction_per_deg = 1.0;
  double repulsion_gain = 0.01;
  double repulsion_range_mm = 1.0;
  // Yielding: once a robot has reached its target, its attraction is scaled by this factor, so
  // a neighbour still travelling can push it aside (it returns when the neighbour has passed).
  double arrived_attraction_factor = 0.1;
  // The run stops at deadlock when no robot has come closer to its target than ever before for
  // this many steps, or after max_steps.
  int deadlock_window_steps = 200;
  int max_steps = 10000;
  // Check every robot pair for collisions after every step (slow; for tests and audits). The
  // final configuration is always checked.
  bool verify_every_step = false;
  // The planner without its shortcuts (docs/SIMULATOR.md, "Doing only the checks that can
  // matter"): every robot decides at every step, weighing all nine moves (their attraction from
  // their poses) against every pair within reach; no pair is put off, no robot sleeps and no
  // measurement is kept for the partner. The same outcome, far more work. For the tests that prove
  // the shortcuts change nothing; not part of a dataset's parameters.
  bool measure_everything = false;

  double step_deg() const { return 360.0 / steps_per_turn; }
};

enum class StopReason : std::uint8_t { kAllConverged = 0, kDeadlock = 1, kTimeLimit = 2 };
std::string_view StopReasonName(StopReason r);

struct RobotOutcome {
  // Final pose within one step of the target pose on both joints.
  bool converged = false;
  Pose final_pose;
  // Step after which the robot was last on its target for good; -1 when not converged.
  int arrival_step = -1;
  // Not converged, yet still getting closer to its target in the last deadlock window: it
  // might have arrived with more time. Only possible when the run hit max_steps.
  bool progressing_at_end = false;
};

struct RunResult {
  std::vector<RobotOutcome> robots;
  int steps = 0;
  StopReason stop_reason = StopReason::kDeadlock;
  // Collisions found by the checks (the final configuration; every step with
  // verify_every_step). The planner's hard constraint makes this 0.
  int collisions = 0;
  // Work done, for benchmarks and the cost floor in docs/BENCHMARKS.md: robot moves, candidate
  // moves weighed against near neighbours, and clearance (distance) computations.
  long moves = 0;
  long candidates = 0;
  long distance_checks = 0;

  int converged_count() const;
  double convergence_fraction() const;
};

// Receives the poses after every step (step 0: the folded start).
using TrajectoryObserver = std::function<void(int step, const std::vector<GridPose>& poses)>;

class Simulator {
 public:
  // Error: INVALID_ARGUMENT for parameters out of range (named in the message).
  static absl::StatusOr<Simulator> Create(const FocalPlane& plane, const SimulatorParams& params);

  // Runs one coordination from the folded formation to `assignment`. Errors: INVALID_ARGUMENT
  // when the assignment's size differs from the layout's or a target is out of its robot's
  // reach (naming the robot).
  absl::StatusOr<RunResult> Run(const Assignment& assignment,
                                const TrajectoryObserver& observer = nullptr) const;

  const SimulatorParams& params() const { return params_; }
  const PoseGrid& grid() const { return grid_; }
  const FocalPlane& plane() const { return *plane_; }

  // A human-readable, stable description of the parameters (stored in datasets).
  std::string ParamsJson() const;

 private:
  Simulator(const FocalPlane& plane, const SimulatorParams& params);
  // One run's state and the planner's rules (simulator.cc).
  class Coordination;

  struct Partner {
    int other;  // robot id, or fiducial id
    int pair;   // index into the wake array of that kind
  };

  const FocalPlane* plane_;
  SimulatorParams params_;
  PoseGrid grid_;
  std::vector<double> cos_;  // per grid step
  std::vector<double> sin_;
  double max_step_motion_mm_;
  int robot_pairs_ = 0;
  int fiducial_pairs_ = 0;
  // Each robot's partners, stored contiguously (one array and offsets).
  class PartnerTable {
   public:
    PartnerTable() = default;
    explicit PartnerTable(const std::vector<std::vector<Partner>>& lists);
    std::span<const Partner> operator[](size_t robot) const {
      return {all_.data() + begin_[robot], all_.data() + begin_[robot + 1]};
    }

   private:
    std::vector<Partner> all_;
    std::vector<size_t> begin_;
  };
  PartnerTable robot_partners_;
  PartnerTable fiducial_partners_;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_SIM_SIMULATOR_H_
